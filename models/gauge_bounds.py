"""The bounds of ``miqp_gauge`` (:mod:`bendbench.models.miqp_gauge`'s docstring) on an
instance, as arrays: what its Pyomo model and its array model
(:mod:`bendbench.models.arrays_gauge`) both state."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from bendbench.algorithms.polish import polish
from bendbench.ground.gauge import forest
from bendbench.ground.instance import Instance
from bendbench.ground.options import AUTO

PI = math.pi


def default_upper_bound(inst: Instance) -> float:
    """The E_angle of the polish of jumps all 0: a feasible point's energy, >= the optimum."""
    H, W = inst.height, inst.width
    res = polish(inst, np.zeros((H, W - 1), np.int64), np.zeros((H - 1, W), np.int64))
    return float(res.energy)


@dataclass(frozen=True)
class GaugeBounds:
    """What the module doc's bounds come to on an instance (arrays in the builders' orders:
    free pixels row-major, edges right then up).

    Attributes:
        U: the upper bound on E_angle they hold for (rounded up against round-off).
        s: the bound c = min(pi/2, sqrt(U / 2)) on every edge's residual r_ij.
        forest: the breadth-first forest (:func:`bendbench.ground.gauge.forest`).
        lo, hi: (n,) alpha's bounds (the box on the strokes and the roots).
        cycle: (K,) the edges off the forest, in edge order: the ones with jumps.
        p_lo, p_hi: (K,) the bounds of p1 + 2 p2 on those edges.
    """

    U: float
    s: float
    forest: Any
    lo: np.ndarray
    hi: np.ndarray
    cycle: np.ndarray
    p_lo: np.ndarray
    p_hi: np.ndarray


def gauge_bounds(inst: Instance, upper_bound: Any) -> GaugeBounds:
    """The bounds of the module doc on ``inst`` for the option ``upper_bound`` (AUTO: the
    jumps-0 polish's energy)."""
    U = default_upper_bound(inst) if upper_bound == AUTO else float(upper_bound)
    U = max(float(U), 0.0) * (1 + 1e-9) + 1e-12  # round-off must not cut the optimum
    s = min(PI / 2, math.sqrt(U / 2))
    f = forest(inst)
    boxed = f.stroke | (f.depth == 0)
    r = np.minimum(f.depth * s, np.sqrt(f.depth * U / 2))
    lo = np.where(boxed, 0.0, -r)
    hi = np.where(boxed, PI / 2, PI / 2 + r)
    cycle = np.flatnonzero(~f.tree)
    a, b = f.i[cycle], f.j[cycle]
    # pi/2 p in [-s - (hi_a - lo_b), s - (lo_a - hi_b)]
    p_lo = np.ceil((-s - (hi[a] - lo[b])) / (PI / 2) - 1e-9).astype(np.int64)
    p_hi = np.floor((s - (lo[a] - hi[b])) / (PI / 2) + 1e-9).astype(np.int64)
    return GaugeBounds(U, s, f, lo, hi, cycle, p_lo, p_hi)
