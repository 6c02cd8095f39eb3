"""``greedy``: BendFields' greedy rounding of the period jumps (its ``HarmonicCrossField``).

Following FORMULATIONS.md (read from BendFields' code), inside the box (1), (2):

1. Region reduction (default on): every free pixel takes the label of its nearest stroke pixel
   (each stroke pixel its own label); edges inside one label get p = 0, the others stay
   undecided.
2. Relaxed solve: minimise E_angle with the decided jumps fixed and each undecided edge's jump
   a real p_ij in [-1, 1] (its beta term, whose sign (-1)^p has no relaxation, is left out
   until the edge is decided); a box QP in (alpha, beta, p), solved by GPCG from the last
   solution.
3. Score every undecided edge: with a = (alpha_j - alpha_i) / (pi/2), try floor(a) and ceil(a)
   (a - 1, a, a + 1 when a is an integer); the cost of a jump is the edge's own energy (4) at
   the current angles; keep the cheaper.
4. Fix the cheapest edges until the costs fixed in this round reach 1 (the edge that crosses 1
   is fixed too); repeat from 2 until every edge is decided. The runner framework then solves
   the final polish QP.

Deviation: BendFields updates locally (Gauss-Seidel, then CG, then a full sparse solve when
those fail); here every round is a full warm-started GPCG solve of the box QP. When the time
limit runs out, the remaining edges are all rounded at once by their best jump (the record's
message says so).
"""

from __future__ import annotations

import math
import time

import numpy as np
import scipy.sparse as sp
from scipy import ndimage

from bendbench.energy import sign_of_parity
from bendbench.instance import Instance
from bendbench.polish import Quadratic, _gpcg, edge_lists, polish_system, unpack

from .base import RawResult, Runner, SolveRequest, Status, register

HALF_PI = math.pi / 2
#: Accuracy of the relaxed solves (projected-gradient norm, iteration cap): rounding decisions
#: need the angles, not the last digits; the final polish QP is solved tightly.
GREEDY_TOL, GREEDY_MAX_ITER = 1e-5, 10
GREEDY_CG_ITER = 200


def region_labels(inst: Instance) -> np.ndarray:
    """(H, W) int: the index (y * W + x) of each pixel's nearest stroke pixel (-1: no strokes)."""
    if inst.n_strokes == 0:
        return np.full(inst.mask.shape, -1, dtype=np.int64)
    stroke = np.zeros(inst.mask.shape, dtype=bool)
    stroke[inst.stroke_y, inst.stroke_x] = True
    _, (iy, ix) = ndimage.distance_transform_edt(~stroke, return_indices=True)
    return (iy * inst.width + ix).astype(np.int64)


def stroke_and_beta_rows(inst: Instance) -> tuple[sp.csr_matrix, np.ndarray]:
    """The stroke and w_beta rows of the polish system, which no rounding changes."""
    H, W = inst.height, inst.width
    A0, b0 = polish_system(inst, np.zeros((H, W - 1), int), np.zeros((H - 1, W), int))
    keep = np.arange(2 * inst.n_edges, A0.shape[0])
    return A0[keep], b0[keep]


def relaxed_quadratic(inst: Instance, i: np.ndarray, j: np.ndarray, p: np.ndarray,
                      decided: np.ndarray,
                      rest: tuple[sp.csr_matrix, np.ndarray] | None = None) -> Quadratic:
    """The relaxed box QP of step 2 over x = (alpha, beta, p_undecided).

    ``rest`` is :func:`stroke_and_beta_rows` of the instance, computed once by the caller.
    """
    n = inst.n_free
    A_rest, b_rest = stroke_and_beta_rows(inst) if rest is None else rest
    und = np.flatnonzero(~decided)
    k = und.size
    r2 = math.sqrt(2.0)
    d_idx = np.flatnonzero(decided)
    md = d_idx.size
    sgn = sign_of_parity(p[d_idx])
    # decided edges: alpha rows and beta rows; undecided: alpha rows with a p column
    rows = [np.arange(md), np.arange(md), md + np.arange(md), md + np.arange(md),
            2 * md + np.arange(k), 2 * md + np.arange(k), 2 * md + np.arange(k)]
    cols = [i[d_idx], j[d_idx], n + i[d_idx], n + j[d_idx], i[und], j[und], 2 * n + np.arange(k)]
    vals = [np.full(md, r2), np.full(md, -r2), r2 * sgn, np.full(md, -r2),
            np.full(k, r2), np.full(k, -r2), np.full(k, r2 * HALF_PI)]
    A_e = sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                        shape=(2 * md + k, 2 * n + k))
    b_e = np.concatenate([-r2 * HALF_PI * p[d_idx], np.zeros(md), np.zeros(k)])
    A_rest = sp.hstack([A_rest, sp.csr_matrix((A_rest.shape[0], k))]).tocsr()
    A = sp.vstack([A_e, A_rest]).tocsr()
    b = np.concatenate([b_e, b_rest])
    At = A.T.tocsr()
    lo = np.concatenate([np.zeros(n), np.full(n, -math.pi / 4), np.full(k, -1.0)])
    hi = np.concatenate([np.full(n, HALF_PI), np.full(n, math.pi / 4), np.full(k, 1.0)])
    return Quadratic((At @ A).tocsr(), At @ b, float(b @ b), lo, hi)


def edge_cost(alpha_i: np.ndarray, alpha_j: np.ndarray, beta_i: np.ndarray, beta_j: np.ndarray,
              p: np.ndarray) -> np.ndarray:
    """The edge term (4) for flat arrays of ends and jumps."""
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


def greedy(inst: Instance, regions: bool = True, time_limit: float = math.inf
           ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, object]]:
    """Run the greedy rounding; return alpha, beta (H, W), p_right, p_up and statistics."""
    t0 = time.perf_counter()
    H, W = inst.height, inst.width
    i, j, _ = edge_lists(inst, np.zeros((H, W - 1), int), np.zeros((H - 1, W), int))
    m = i.size
    n = inst.n_free
    p = np.zeros(m, dtype=np.int64)
    decided = np.zeros(m, dtype=bool)
    if regions:
        lab = region_labels(inst)[inst.mask]
        decided = lab[i] == lab[j]
    initially_undecided = int((~decided).sum())
    x = np.concatenate([np.full(n, math.pi / 4), np.zeros(n)])
    rest = stroke_and_beta_rows(inst)
    rounds, rushed = 0, False
    while not decided.all():
        rounds += 1
        f = relaxed_quadratic(inst, i, j, p, decided, rest)
        k = int((~decided).sum())
        x0 = np.concatenate([x[:2 * n], np.zeros(k)])
        x, _, _ = _gpcg(f, x0, GREEDY_TOL, GREEDY_MAX_ITER, GREEDY_CG_ITER)
        x = x[:2 * n]
        a, b = x[:n], x[n:]
        und = np.flatnonzero(~decided)
        best, cost = best_rounding(a[i[und]], a[j[und]], b[i[und]], b[j[und]])
        order = np.argsort(cost, kind="stable")
        if time.perf_counter() - t0 > time_limit:
            take, rushed = order, True
        else:
            csum = np.cumsum(cost[order])
            count = int(np.searchsorted(csum, 1.0, side="left")) + 1
            take = order[:count]
        p[und[take]] = best[take]
        decided[und[take]] = True
    alpha, beta = unpack(inst, x)
    ey, ex = np.nonzero(inst.right_edges)
    fy, fx = np.nonzero(inst.up_edges)
    pr, pu = np.zeros((H, W - 1), np.int64), np.zeros((H - 1, W), np.int64)
    nr = ey.size
    pr[ey, ex] = p[:nr]
    pu[fy, fx] = p[nr:]
    stats = {"rounds": rounds, "undecided_edges": initially_undecided, "edges": m,
             "rushed": rushed}
    return alpha, beta, pr, pu, stats


def solve(req: SolveRequest) -> RawResult:
    """Run the greedy rounding under the request's time limit."""
    t = time.perf_counter()
    regions = bool(req.options.get("regions", True))
    alpha, beta, pr, pu, stats = greedy(req.instance, regions, req.time_limit)
    msg = (f"{stats['rounds']} rounds over {stats['undecided_edges']} undecided of "
           f"{stats['edges']} edges" + ("; time limit: the rest rounded at once"
                                        if stats["rushed"] else ""))
    return RawResult(Status.FEASIBLE, alpha=alpha, beta=beta, p_right=pr, p_up=pu,
                     solve_s=time.perf_counter() - t, solver_version="bendbench",
                     message=msg, extra={"greedy": stats})


RUNNER = register(Runner(
    name="greedy", summary="BendFields' greedy rounding inside the box (baseline)",
    model_classes=frozenset(), formats=(), is_global=False, accepts_start=False,
    available=lambda: None, solve=solve,
))
