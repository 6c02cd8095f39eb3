"""A lower bound of min E_angle from a 1-Lipschitz function on the crosses: the fold bound.

The crosses form a flat Mobius band M: the box (1), (2) with (0, beta) ~ (pi/2, -beta), and
the edge term with its best jump is 2 d_M(x_i, x_j)^2 (models/FORMULATIONS.md (4): the jumps are the
glide reflections (alpha, beta) -> (alpha + pi/2, -beta) of the strip's universal cover,
whose straight segments are M's geodesics). Let d1 = alpha + beta, the cross's first
direction, in [-pi/4, 3pi/4], and

    tau = fold(d1) = pi/4 - |d1 - pi/4|      (in [-pi/4, pi/4]).

tau / sqrt(2) is a function on M: at the seam, (0, beta) has d1 = beta and (pi/2, -beta) has
d1 = pi/2 - beta, which fold to the same value. It is continuous and piecewise linear with a
gradient of norm 1 in (alpha, beta), so it is 1-Lipschitz for M's path metric:
|tau_i - tau_j| <= sqrt(2) d_M(x_i, x_j). Hence at every point, whatever the jumps,

    edge term (4)  >= 2 d_M^2 >= (tau_i - tau_j)^2,
    stroke term (5) = w (d1 - theta)^2 >= w (tau - fold(theta))^2   (fold is 1-Lipschitz),
    w_beta term (6) >= 0,

and min E_angle >= min over real tau of Q(tau) = sum_E (tau_i - tau_j)^2
+ sum_S w_s (tau_s - fold(theta_s))^2: a Laplacian system. It is exact on fields whose
second direction is constant and whose first stays on one side of the fold, and gives away
what a field pays to turn both directions (near the seam, the sheared crosses of the corner
start cost twice it).

Q(tau) = tau'A tau - 2 b'tau + c with A = L + W positive definite on each part of the grid
that holds a stroke (the others contribute 0), so min Q = Q(t) - r'A^-1 r for the computed
t and its residual r = A t - b: the bound is evaluated with that correction (one more solve),
so a solver's round-off cannot lift it. Edge and stroke weights other than 1 (``edge_weight``,
``stroke_weight``: a share of each term) bound the same share of E_angle, which lets the fold
bound and exact block bounds share the terms between them (:func:`split_bound`).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components

from bendbench.ground.gauge import edge_ends
from bendbench.ground.instance import Instance

from .linsolve import Factor
from .polish import pixel_index

QUARTER_PI = math.pi / 4


def fold(t: np.ndarray) -> np.ndarray:
    """pi/4 - |t - pi/4| (any shape, radians): the fold of a first direction."""
    return QUARTER_PI - np.abs(np.asarray(t, dtype=float) - QUARTER_PI)


@dataclass(frozen=True)
class FoldBound:
    """The fold bound: its value (a lower bound of the share of E_angle it bounds), the
    minimiser tau (n,) over the free pixels (0 on parts without strokes), the correction
    r'A^-1 r taken off, and the seconds it took."""

    bound: float
    tau: np.ndarray
    correction: float
    seconds: float


def fold_terms(inst: Instance, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The fold bound's terms at tau (n,): per edge (tau_i - tau_j)^2 (m,), per stroke
    w_s (tau_s - fold(theta_s))^2 (S,)."""
    i, j = edge_ends(inst)
    s = _stroke_index(inst)
    return (tau[i] - tau[j]) ** 2, inst.weight * (tau[s] - fold(inst.theta)) ** 2


def point_terms(inst: Instance, alpha: np.ndarray, beta: np.ndarray) -> np.ndarray:
    """tau = fold(alpha + beta) (n,) of a point (alpha, beta (H, W) in the box): the fold
    bound's variables at that point (its terms there are at most the point's)."""
    return fold((alpha + beta)[inst.mask])


def _stroke_index(inst: Instance) -> np.ndarray:
    return pixel_index(inst)[inst.stroke_y, inst.stroke_x]


def fold_bound(inst: Instance, edge_weight: np.ndarray | None = None,
               stroke_weight: np.ndarray | None = None) -> FoldBound:
    """min over tau of sum_E c_e (tau_i - tau_j)^2 + sum_S c_s w_s (tau_s - fold theta_s)^2,
    with c_e = ``edge_weight`` (m,) and c_s = ``stroke_weight`` (S,) (1 by default: the
    bound of E_angle; the module doc), exactly: the correction r'A^-1 r taken off."""
    t0 = time.perf_counter()
    n = inst.n_free
    i, j = edge_ends(inst)
    ce = np.ones(i.size) if edge_weight is None else np.asarray(edge_weight, dtype=float)
    cs = np.ones(inst.n_strokes) if stroke_weight is None else np.asarray(stroke_weight,
                                                                           dtype=float)
    if (ce < 0).any() or (cs < 0).any():
        raise ValueError("the fold bound's weights must be >= 0")
    s = _stroke_index(inst)
    ws = cs * inst.weight
    target = fold(inst.theta)
    tau = np.zeros(n)
    live = ce > 0
    graph = sp.coo_matrix((np.ones(int(live.sum())), (i[live], j[live])), shape=(n, n))
    _, comp = connected_components(graph, directed=False)
    anchored = np.zeros(n, bool)
    anchored[s[ws > 0]] = True
    keep = np.isin(comp, np.unique(comp[anchored]))  # parts with a stroke; others cost 0
    if not keep.any():
        return FoldBound(0.0, tau, 0.0, time.perf_counter() - t0)
    sub = np.full(n, -1, dtype=np.int64)
    sub[keep] = np.arange(int(keep.sum()))
    e = keep[i] & keep[j] & live
    a, b, c = sub[i[e]], sub[j[e]], ce[e]
    k = int(keep.sum())
    L = sp.coo_matrix((np.concatenate([c, c, -c, -c]),
                       (np.concatenate([a, b, a, b]), np.concatenate([a, b, b, a]))),
                      shape=(k, k)).tocsr()
    diag, rhs = np.zeros(k), np.zeros(k)
    np.add.at(diag, sub[s], ws)
    np.add.at(rhs, sub[s], ws * target)
    A = (L + sp.diags(diag)).tocsc()
    factor = Factor(A)
    t = factor.solve(rhs)
    r = A @ t - rhs
    t = t - factor.solve(r)  # one step of iterative refinement
    r = A @ t - rhs
    correction = float(max(r @ factor.solve(r), 0.0))
    tau[keep] = t
    value = float((ce * (tau[i] - tau[j]) ** 2).sum() + (ws * (tau[s] - target) ** 2).sum())
    # the exact minimum is value - correction; round-off in the sums is below 1e-15 of them
    bound = value - 2.0 * correction - 1e-14 * max(value, 1.0) * (i.size + s.size)
    return FoldBound(max(bound, 0.0), tau, correction, time.perf_counter() - t0)


def fold_shares(inst: Instance, block: np.ndarray, lam: np.ndarray
                ) -> tuple[np.ndarray, np.ndarray]:
    """The fold's share of every edge term (m,) and stroke term (S,) when block k gives it
    lambda_k (K,) of its own: lambda_k inside block k, (lambda_k + lambda_l) / 2 on a cut
    edge between k and l (each block holds half of it)."""
    i, j = edge_ends(inst)
    bi, bj = block[i], block[j]
    return (np.where(bi != bj, 0.5 * (lam[bi] + lam[bj]), lam[bi]),
            lam[block[_stroke_index(inst)]])


@dataclass(frozen=True)
class SplitBound:
    """The fold bound and block bounds combined (:func:`split_bound`): the bound, the share
    lambda (K,) of each block's terms given to the fold, and how many fold solves it took."""

    bound: float
    lam: np.ndarray
    evaluations: int


def split_value(inst: Instance, block: np.ndarray, block_bounds: np.ndarray,
                lam: np.ndarray) -> float:
    """F(lambda) of :func:`split_bound` at one ``lam`` (K,) in [0, 1]^K: a lower bound of
    min E_angle for every such lambda, given proven block bounds ``block_bounds`` (K,) of the
    plain blocks of ``block`` (n,); one weighted fold solve. A lambda outside [0, 1]^K or of
    another length is a ValueError."""
    lam = np.asarray(lam, dtype=float)
    L = np.asarray(block_bounds, dtype=float)
    if lam.shape != L.shape or not np.all((lam >= 0.0) & (lam <= 1.0)):
        raise ValueError("lambda must lie in [0, 1]^K, one share per block")
    ew, sw = fold_shares(inst, block, lam)
    return fold_bound(inst, edge_weight=ew, stroke_weight=sw).bound \
        + float(((1.0 - lam) * L).sum())


def split_bound(inst: Instance, block: np.ndarray, block_bounds: np.ndarray,
                iterations: int = 200) -> SplitBound:
    """max over lambda in [0, 1]^K of F(lambda) = fold(lambda) + sum_k (1 - lambda_k) L_k.

    ``block`` (n,) is each pixel's block and ``block_bounds`` (K,) a proven lower bound L_k of
    each block's plain subproblem (:mod:`bendbench.algorithms.decompose` with no multipliers:
    its own pixels' stroke and beta terms, its internal edges, half of each of its cut edges).
    Every term of E_angle is shared: a block's terms (1 - lambda_k) to that block, lambda_k to
    the fold, a cut edge between k and l (lambda_k + lambda_l) / 2 to the fold, and as every
    share's bound is below that share of E_angle (the fold's by the module doc, the block's as
    L_k scales with its terms), F(lambda) <= min E_angle for every lambda. F is concave
    (the fold's part is a minimum of functions linear in lambda) with supergradient
    Q_k - L_k, Q_k the fold terms of block k's share at the fold's minimiser; projected
    steps, halved when F falls, keep the best F met (lambda = 1: the fold bound; lambda = 0:
    the block bound)."""
    i, j = edge_ends(inst)
    bi, bj = block[i], block[j]
    cut = bi != bj
    sb = block[_stroke_index(inst)]
    K = int(block_bounds.size)
    L = np.asarray(block_bounds, dtype=float)

    def value(lam: np.ndarray) -> tuple[float, np.ndarray]:
        ew, sw = fold_shares(inst, block, lam)
        fb = fold_bound(inst, edge_weight=ew, stroke_weight=sw)
        fe, fs = fold_terms(inst, fb.tau)
        q = np.zeros(K)
        np.add.at(q, bi[~cut], fe[~cut])
        np.add.at(q, bi[cut], 0.5 * fe[cut])
        np.add.at(q, bj[cut], 0.5 * fe[cut])
        np.add.at(q, sb, fs)
        return fb.bound + float(((1.0 - lam) * L).sum()), q - L

    ones, zeros = np.ones(K), np.zeros(K)
    f1, g1 = value(ones)
    f0, g0 = value(zeros)
    lam, f, g = (ones, f1, g1) if f1 >= f0 else (zeros, f0, g0)
    best, best_lam, evals, step = f, lam, 2, 0.5
    for _ in range(iterations):
        norm = float(np.abs(g).max())
        if norm < 1e-15 or step < 1e-6:
            break
        cand = np.clip(lam + step * g / norm, 0.0, 1.0)
        fc, gc = value(cand)
        evals += 1
        if fc > f:
            lam, f, g = cand, fc, gc
            step *= 1.2
            if f > best:
                best, best_lam = f, lam
        else:
            step *= 0.5
    return SplitBound(best, best_lam, evals)
