"""Exact global optimum of E_angle on tiny instances by enumeration (a test oracle).

By the bounded-jumps fact of models/FORMULATIONS.md, for any fixed alpha, beta the best jump of each
edge lies in {-1, 0, 1}; so the global minimum of E_angle over the box and all integer jumps is
the minimum, over the 3^|E| assignments of jumps in {-1, 0, 1}, of the polish QP's optimum.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np

from bendbench.algorithms.polish import polish_exact
from bendbench.ground.instance import Instance

#: Refuse enumerations larger than this (3^9 polish solves).
MAX_EDGES = 9


@dataclass(frozen=True)
class BruteForceResult:
    """The optimum: E_angle, the jumps (H, W-1), (H-1, W) and angles (H, W) attaining it."""

    energy: float
    p_right: np.ndarray
    p_up: np.ndarray
    alpha: np.ndarray
    beta: np.ndarray
    assignments: int


def brute_force(inst: Instance) -> BruteForceResult:
    """Enumerate every jump assignment in {-1, 0, 1}^E, polish each, return the best."""
    ne = inst.n_edges
    if ne > MAX_EDGES:
        raise ValueError(f"brute force over 3^{ne} assignments refused (max {MAX_EDGES} edges)")
    er, eu = inst.right_edges, inst.up_edges
    nr = int(er.sum())
    best: BruteForceResult | None = None
    count = 0
    for combo in itertools.product((-1, 0, 1), repeat=ne):
        pr = np.zeros(er.shape, np.int64)
        pu = np.zeros(eu.shape, np.int64)
        pr[er] = combo[:nr]
        pu[eu] = combo[nr:]
        alpha, beta, e = polish_exact(inst, pr, pu)
        count += 1
        if best is None or e < best.energy:
            best = BruteForceResult(e, pr, pu, alpha, beta, 0)
    assert best is not None
    return BruteForceResult(best.energy, best.p_right, best.p_up, best.alpha, best.beta, count)
