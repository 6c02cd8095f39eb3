"""The rounding core of greedy (BendFields' ``smoothWithIterativeGreedy``, steps 1 and 3): the
label map that decides the first edges, each undecided edge's best jump and its cost, and the
rounds that stitch the cheapest edges within a budget. Both greedy families
(:mod:`bendbench.algorithms.greedy_stitch`, :mod:`bendbench.algorithms.greedy_relaxed`) run
their rounds through :class:`Rounds`; they differ in the relaxed system and its update."""

from __future__ import annotations

import math
import time

import numpy as np
import scipy.sparse as sp
from scipy import ndimage

from bendbench.algorithms.polish import polish_system
from bendbench.ground.energy import sign_of_parity
from bendbench.ground.instance import Instance

HALF_PI = math.pi / 2
#: BendFields' stitching budget per round (MAXACCUMSTITCH).
STITCH_BUDGET = 1.0
#: Radius (pixels) of the local re-solve after each round.
GREEDY_RADIUS = 16
#: CG iterations per GPCG phase of a local re-solve (smaller caps tried were faster but
#: changed the rounding order, for worse on some instances).
GREEDY_LOCAL_CG = 200


def region_labels(inst: Instance) -> np.ndarray:
    """(H, W) int: the index (y * W + x) of each pixel's nearest stroke pixel (-1: no strokes)."""
    if inst.n_strokes == 0:
        return np.full(inst.mask.shape, -1, dtype=np.int64)
    _, (iy, ix) = ndimage.distance_transform_edt(~inst.stroke_mask, return_indices=True)
    return (iy * inst.width + ix).astype(np.int64)


def stroke_and_beta_rows(inst: Instance) -> tuple[sp.csr_matrix, np.ndarray]:
    """The stroke and w_beta rows of the polish system, which no rounding changes."""
    H, W = inst.height, inst.width
    A0, b0 = polish_system(inst, np.zeros((H, W - 1), int), np.zeros((H - 1, W), int))
    keep = np.arange(2 * inst.n_edges, A0.shape[0])
    return A0[keep], b0[keep]


def label_decided(inst: Instance, i: np.ndarray, j: np.ndarray, regions: bool) -> np.ndarray:
    """Step 1: the (m,) boolean mask of the edges (ends i, j: free-pixel indices) decided at
    p = 0 before the first round: those inside one label of :func:`region_labels` (none
    without ``regions``)."""
    if not regions:
        return np.zeros(i.size, dtype=bool)
    lab = region_labels(inst)[inst.mask]
    return lab[i] == lab[j]


def edge_cost(alpha_i: np.ndarray, alpha_j: np.ndarray, beta_i: np.ndarray, beta_j: np.ndarray,
              p: np.ndarray) -> np.ndarray:
    """The edge term (4) for flat arrays of ends (radians) and jumps."""
    return 2.0 * ((alpha_i - alpha_j + HALF_PI * p) ** 2
                  + (sign_of_parity(p) * beta_i - beta_j) ** 2)


def best_rounding(alpha_i: np.ndarray, alpha_j: np.ndarray, beta_i: np.ndarray,
                  beta_j: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Step 3: the cheaper of floor(a), ceil(a) (a - 1, a, a + 1 if integral) and its cost."""
    a = (alpha_j - alpha_i) / HALF_PI
    lo, hi = np.floor(a), np.ceil(a)
    integral = lo == hi
    cands = [np.where(integral, a - 1, lo), np.where(integral, a, hi), np.where(integral, a + 1,
                                                                               hi)]
    costs = [edge_cost(alpha_i, alpha_j, beta_i, beta_j, c.astype(np.int64)) for c in cands]
    pick = np.argmin(np.stack(costs), axis=0)
    best = np.choose(pick, [c.astype(np.int64) for c in cands])
    return best, np.choose(pick, costs)


def stitch_count(costs: np.ndarray, budget: float = STITCH_BUDGET) -> int:
    """How many of the cheapest edges (``costs`` sorted ascending) one round stitches: while
    the costs stitched so far are below ``budget``, the next one is stitched (so the edge that
    crosses the budget is stitched too, and at least one per round)."""
    csum = np.cumsum(costs)
    return min(int(np.searchsorted(csum, budget, side="left")) + 1, int(costs.size))


class Rounds:
    """Step 3, round after round: ``decided`` (m,) and the jumps ``p`` (m,) of the edges with
    ends ``i``, ``j`` (free-pixel indices), updated in place by :meth:`next`.

    Each round every undecided edge gets its best jump and cost at the current angles
    (:func:`best_rounding`), sorted by cost (stable: ties keep the edges' order), and the
    cheapest are stitched within ``budget`` (:func:`stitch_count`). Past ``deadline`` (a
    ``time.perf_counter()`` value) every remaining edge is stitched at once (``rushed``).
    """

    def __init__(self, i: np.ndarray, j: np.ndarray, decided: np.ndarray, deadline: float,
                 budget: float = STITCH_BUDGET) -> None:
        if not budget > 0:
            raise ValueError(f"greedy's stitching budget must be positive, got {budget!r}")
        self.i, self.j, self.decided = i, j, decided
        self.p = np.zeros(i.size, dtype=np.int64)
        self.deadline, self.budget = deadline, budget
        self.count, self.rushed = 0, False

    @property
    def done(self) -> bool:
        """Every edge is decided."""
        return bool(self.decided.all())

    def next(self, alpha: np.ndarray, beta: np.ndarray) -> np.ndarray | None:
        """Stitch one round at the angles ``alpha``, ``beta`` (n,) of the free pixels: set the
        jumps of the edges it stitches and mark them decided; return their indices, or None
        when every edge was decided already."""
        if self.done:
            return None
        self.count += 1
        i, j = self.i, self.j
        und = np.flatnonzero(~self.decided)
        best, cost = best_rounding(alpha[i[und]], alpha[j[und]], beta[i[und]], beta[j[und]])
        order = np.argsort(cost, kind="stable")
        if time.perf_counter() > self.deadline:
            take, self.rushed = order, True
        else:
            take = order[:stitch_count(cost[order], self.budget)]
        edges = und[take]
        self.p[edges] = best[take]
        self.decided[edges] = True
        return edges
