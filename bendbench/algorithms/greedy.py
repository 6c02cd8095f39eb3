"""BendFields' greedy rounding of the period jumps (its ``HarmonicCrossField::
smoothWithIterativeGreedy``), inside the box (1), (2) of models/FORMULATIONS.md.

The modes ``faithful`` (the default), ``window`` and ``cascade``
(:func:`~bendbench.algorithms.greedy_stitch.stitch_greedy`) follow BendFields' released code:

1. Label map (default on): every free pixel takes the label of its nearest stroke pixel (each
   stroke pixel its own label); edges inside one label get p = 0 and enter the system, the
   others stay out of it (undecided).
2. An exact solve of that system: E_angle's terms of the decided edges, the strokes and
   w_beta, minimised in the box.
3. Each round, every undecided edge's best jump: with a = (alpha_j - alpha_i) / (pi/2),
   floor(a) or ceil(a) (a - 1, a, a + 1 when a is an integer), the cheaper by the edge's own
   energy (4) at the current angles. The cheapest are stitched while the costs stitched this
   round are below 1 (the edge that crosses 1 too).
4. The relaxed solution is updated (``update``: ``faithful``, the exact optimum of the system;
   ``window``, an exact solve near the stitched edges; ``cascade``, BendFields'
   Gauss-Seidel, CG, exact cascade), and 3 repeats until every edge is stitched. The harness
   then solves the final polish QP.

``benchmarks/greedy_faithful.py`` (results/greedy_faithful.md) measures the modes side by side:
the window mode's inexact angles change greedy's order of rounding, and with it the E_angle it
ends at, whereas faithful's own result barely moves when theta is perturbed by 1e-9 or 1e-6 rad
(modes ``faithful-noise9``, ``-noise6``). The cost of fidelity is one exact solve per round
over the touched parts, each at least one numeric Cholesky factorisation of the giant part.

The older modes ``local`` (the default until then) and ``full``
(:func:`~bendbench.algorithms.greedy_relaxed.relaxed_greedy`) keep each undecided edge in the
system with a real jump t_e in [-1, 1] (its beta term left out) and re-solve, after each round,
the pixels within ``radius`` steps of the decided edges (GPCG capped at GREEDY_MAX_ITER
iterations) or the whole relaxed QP.

When the time limit runs out, the remaining edges are all rounded at once by their best jump
(the record's message says so).

Both families run their rounds through one core (:mod:`bendbench.algorithms.rounding`); this
module names the modes and dispatches to the family.
"""

from __future__ import annotations

import math

import numpy as np

from bendbench.algorithms.greedy_relaxed import RELAXED_UPDATES, relaxed_greedy
from bendbench.algorithms.greedy_stitch import STITCH_UPDATES, stitch_greedy
from bendbench.algorithms.rounding import GREEDY_RADIUS, STITCH_BUDGET
from bendbench.ground.instance import Instance

#: The ways greedy updates its relaxed solution after a round: BendFields' system (undecided
#: edges out of it) with a window solve, the exact relaxed optimum (faithful, the default) or
#: BendFields' cascade; or the older relaxed system with real jumps t (local, full).
UPDATES = STITCH_UPDATES + RELAXED_UPDATES
__all__ = ["GREEDY_RADIUS", "STITCH_BUDGET", "UPDATES", "greedy"]


def greedy(inst: Instance, regions: bool = True, time_limit: float = math.inf,
           update: str = "faithful", radius: int = GREEDY_RADIUS, direct_max: int = 0,
           exact: str = "reuse", budget: float = STITCH_BUDGET
           ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, object]]:
    """Run the greedy rounding; return alpha, beta (H, W, radians), p_right (H, W-1), p_up
    (H-1, W) and statistics.

    ``"window"``, ``"faithful"`` and ``"cascade"`` are BendFields' algorithm
    (:func:`~bendbench.algorithms.greedy_stitch.stitch_greedy`, with ``exact``);
    ``"local"`` and ``"full"`` the older relaxed system
    (:func:`~bendbench.algorithms.greedy_relaxed.relaxed_greedy`, with ``direct_max``). Both
    stitch each round within ``budget``.
    """
    if update in STITCH_UPDATES:
        return stitch_greedy(inst, regions, time_limit, update, radius, exact, budget)
    if update not in UPDATES:
        raise ValueError(f"greedy update must be one of {UPDATES}, got {update!r}")
    return relaxed_greedy(inst, regions, time_limit, update, radius, direct_max, budget)
