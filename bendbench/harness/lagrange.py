"""The Lagrangian steps of ``bendbench bound --method lagrange``
(:mod:`bendbench.harness.bounds`): supergradient steps on the multipliers of the copies of
the edges between blocks, from the plain block bound, Polyak's step towards the reference's
E_angle."""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np

from bendbench.algorithms.decompose import (
    Block,
    Decomposition,
    Multipliers,
    Point,
    build_block,
    supergradient,
    to_block,
)
from bendbench.ground.subproblem import SubPoint
from bendbench.ground.subproblem import violation as sub_violation
from bendbench.harness.gaps import CERTIFY_GAP, relative_gap
from bendbench.runners.blocks import BlockAnswer


def lagrange(name: str, dec: Decomposition, ans: dict[int, BlockAnswer], ref: Point, U: float,
             L0: float, iterations: int, step: float,
             iteration: Callable[[dict[int, Block], dict[int, SubPoint | None]],
                                 tuple[float, dict[int, BlockAnswer]]],
             remaining: Callable[[], float], record: Callable[[float], None],
             progress: Callable[[str], None] | None) -> tuple[float, dict[int, BlockAnswer]]:
    """Supergradient steps on the copies' multipliers from the plain bound ``L0`` (its block
    answers ``ans``), at most ``iterations``, Polyak's factor ``step`` to start (module doc of
    :mod:`bendbench.harness.bounds`): a step that raises the bound moves there, another halves
    the step; each
    trial's bound is ``record``-ed. Stops at the iteration cap, the time left or a certified
    gap to ``U``. Returns the best bound and its block answers."""
    K = dec.n_blocks
    best, best_ans = L0, ans
    mu: Multipliers = np.zeros((dec.i.size, 2, 2))
    free_blocks = {k: build_block(dec, k, mu) for k in range(K)}
    points = _points(free_blocks, ans, dec, ref)
    L, last, theta = L0, 0.0, step
    g = supergradient(dec, free_blocks, points)  # at the best multipliers met
    for it in range(iterations):
        if remaining() < max(1.0, last) or relative_gap(U, best) <= CERTIFY_GAP:
            break
        gn = float((g**2).sum())
        if gn < 1e-18:
            break
        trial = mu + theta * max(U - best, 0.0) / gn * g
        trial_blocks = {k: build_block(dec, k, trial) for k in range(K)}
        t1 = time.monotonic()
        L, ans = iteration(trial_blocks, points)
        last = time.monotonic() - t1
        record(L)
        if L > best:  # a serious step: move there
            best, best_ans, mu, free_blocks = L, ans, trial, trial_blocks
            points = _points(free_blocks, ans, dec, ref)
            g = supergradient(dec, free_blocks, points)
        else:  # a null step: stay at the best multipliers, halve the step
            theta *= 0.5
        if progress:
            progress(f"{name}: iteration {it + 1}: L {L:.6g}, best {best:.6g} "
                     f"({best / max(U, 1e-12):.3f} of E_angle) in {last:.1f} s")
    return best, best_ans


def _points(blocks: dict[int, Block], ans: dict[int, BlockAnswer], dec: Decomposition,
            ref: Point) -> dict[int, SubPoint]:
    """Each block's minimiser for the supergradient: its solver's incumbent, or the reference
    mapped into the block where it has none that is a point of the block."""
    out = {}
    for k, b in blocks.items():
        pt = ans[k].point if k in ans else None
        if pt is None or sub_violation(b.sub, pt) is not None:
            pt = to_block(dec, b, ref)
        out[k] = pt
    return out
