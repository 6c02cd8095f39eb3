"""The older greedy family (modes ``local`` and ``full``): every undecided edge stays in the
relaxed system with a real jump t_e in [-1, 1] (its beta term left out); after each round the
pixels within ``radius`` steps of the decided edges are re-solved (GPCG capped at
GREEDY_MAX_ITER iterations), or the whole relaxed QP. The rounds are the core's
(:class:`bendbench.algorithms.rounding.Rounds`).
"""

from __future__ import annotations

import math
import time

import numpy as np
import scipy.sparse as sp
from scipy import ndimage

from bendbench.algorithms.polish import (
    Quadratic,
    edge_lists,
    gpcg,
)
from bendbench.algorithms.rounding import (
    GREEDY_LOCAL_CG,
    GREEDY_RADIUS,
    HALF_PI,
    STITCH_BUDGET,
    Rounds,
    label_decided,
    stroke_and_beta_rows,
)
from bendbench.ground.energy import sign_of_parity
from bendbench.ground.gauge import grid
from bendbench.ground.instance import Instance

#: The updates of :func:`relaxed_greedy`.
RELAXED_UPDATES = ("local", "full")
#: Accuracy of the relaxed solves (projected-gradient norm, iteration cap): rounding decisions
#: need the angles, not the last digits; the final polish QP is solved tightly.
GREEDY_TOL, GREEDY_MAX_ITER = 1e-5, 10


class RelaxedSystem:
    """The relaxed box QP of step 2 in a fixed layout x = (alpha, beta, t), t one real jump per
    edge, updated in place as edges are decided.

    f(x) = x'Qx - 2c'x + d is E_angle with each edge's alpha term (alpha_i - alpha_j + pi/2 t_e)^2
    and, for decided edges only, its beta term ((-1)^p_e beta_i - beta_j)^2; a decided edge has
    t_e fixed at p_e by its bounds, an undecided one t_e in [-1, 1]. Deciding edges changes four
    beta entries of Q per edge and two bounds, nothing else: Q keeps every edge's beta entries
    in its sparsity pattern (as zeros while undecided), so an update is a vectorised write into
    ``Q.data``.
    """

    def __init__(self, inst: Instance, i: np.ndarray, j: np.ndarray,
                 rest: tuple[sp.csr_matrix, np.ndarray] | None = None) -> None:
        n, m = inst.n_free, i.size
        self.n, self.m, self.i, self.j = n, m, i, j
        A_rest, b_rest = stroke_and_beta_rows(inst) if rest is None else rest
        A_rest = sp.hstack([A_rest, sp.csr_matrix((A_rest.shape[0], m))]).tocsr()
        q_rest = (A_rest.T @ A_rest).tocoo()
        e = np.arange(m)
        t = 2 * n + e
        # alpha rows r2 (a_i - a_j + pi/2 t_e): Q gets their outer products
        cols = np.stack([i, j, t])
        coef = np.stack([np.full(m, 1.0), np.full(m, -1.0), np.full(m, HALF_PI)])
        ra = np.concatenate([cols[u] for u in range(3) for _ in range(3)])
        ca = np.concatenate([cols[v] for _ in range(3) for v in range(3)])
        va = np.concatenate([2.0 * coef[u] * coef[v] for u in range(3) for v in range(3)])
        # beta entries of every edge, zero until the edge is decided
        bi, bj = n + i, n + j
        rb = np.concatenate([bi, bj, bi, bj])
        cb = np.concatenate([bi, bj, bj, bi])
        N = 2 * n + m
        Q = sp.coo_matrix((np.concatenate([va, np.zeros(4 * m), q_rest.data]),
                           (np.concatenate([ra, rb, q_rest.row]),
                            np.concatenate([ca, cb, q_rest.col]))), shape=(N, N)).tocsr()
        Q.sum_duplicates()
        Q.sort_indices()
        self.Q = Q
        keys = np.repeat(np.arange(N, dtype=np.int64), np.diff(Q.indptr)) * N + Q.indices
        self._pos = {name: np.searchsorted(keys, r.astype(np.int64) * N + c)
                     for name, r, c in (("ii", bi, bi), ("jj", bj, bj), ("ij", bi, bj),
                                        ("ji", bj, bi))}
        self.c = np.concatenate([(A_rest.T @ b_rest)])
        self.d = float(b_rest @ b_rest)
        self.lo = np.concatenate([np.zeros(n), np.full(n, -math.pi / 4), np.full(m, -1.0)])
        self.hi = np.concatenate([np.full(n, HALF_PI), np.full(n, math.pi / 4), np.full(m, 1.0)])

    def decide(self, edges: np.ndarray, p: np.ndarray, x: np.ndarray) -> None:
        """Fix ``edges`` (indices) at integer jumps ``p`` (same length): add their beta terms,
        pin t_e = p_e in the bounds and in ``x``."""
        sgn = sign_of_parity(p).astype(float)
        data = self.Q.data
        np.add.at(data, self._pos["ii"][edges], 2.0)
        np.add.at(data, self._pos["jj"][edges], 2.0)
        np.add.at(data, self._pos["ij"][edges], -2.0 * sgn)
        np.add.at(data, self._pos["ji"][edges], -2.0 * sgn)
        t = 2 * self.n + edges
        self.lo[t] = self.hi[t] = x[t] = p

    def full(self) -> Quadratic:
        """The whole relaxed QP (shares Q and the bounds)."""
        return Quadratic(self.Q, self.c, self.d, self.lo, self.hi)

    def local(self, idx: np.ndarray, x: np.ndarray) -> Quadratic:
        """The QP in the variables ``idx`` with every other variable fixed at its value in x:
        Q_SS and c_S - Q_SN x_N (the constant left out)."""
        rows = self.Q[idx]
        q_ss = rows[:, idx].tocsr()
        c_s = self.c[idx] - (rows @ x - q_ss @ x[idx])
        return Quadratic(q_ss, c_s, 0.0, self.lo[idx], self.hi[idx])


def relaxed_greedy(inst: Instance, regions: bool = True, time_limit: float = math.inf,
                   update: str = "local", radius: int = GREEDY_RADIUS, direct_max: int = 0,
                   budget: float = STITCH_BUDGET
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, object]]:
    """The older greedy rounding; return alpha, beta (H, W), p_right, p_up and statistics.

    ``update="local"`` (the relaxed system with real jumps t of the undecided edges) re-solves
    after each round only the pixels within ``radius`` (4-neighbour steps inside the mask) of
    the edges just decided, with the undecided jumps touching them, everything else fixed;
    ``"full"`` re-solves that whole relaxed QP. Rounds stitch within ``budget``
    (:class:`~bendbench.algorithms.rounding.Rounds`).
    """
    if update not in RELAXED_UPDATES:
        raise ValueError(f"greedy update must be one of {RELAXED_UPDATES}, got {update!r}")
    t0 = time.perf_counter()
    H, W = inst.height, inst.width
    i, j, _ = edge_lists(inst, np.zeros((H, W - 1), int), np.zeros((H - 1, W), int))
    m = i.size
    n = inst.n_free
    system = RelaxedSystem(inst, i, j)
    x = np.concatenate([np.full(n, math.pi / 4), np.zeros(n), np.zeros(m)])
    decided = label_decided(inst, i, j, regions)
    rounds = Rounds(i, j, decided, t0 + time_limit, budget)
    system.decide(np.flatnonzero(decided), rounds.p[decided], x)
    initially_undecided = int((~decided).sum())
    x, _, _ = gpcg(system.full(), x, GREEDY_TOL, GREEDY_MAX_ITER)
    py, px = np.nonzero(inst.mask)
    local_vars = 0
    while (edges := rounds.next(x[:n], x[n:2 * n])) is not None:
        system.decide(edges, rounds.p[edges], x)
        if rounds.done:
            break
        if update == "full":
            x, _, _ = gpcg(system.full(), x, GREEDY_TOL, GREEDY_MAX_ITER)
            continue
        seed = np.zeros((H, W), dtype=bool)
        ends = np.concatenate([i[edges], j[edges]])
        seed[py[ends], px[ends]] = True
        near = ndimage.binary_dilation(seed, iterations=radius, mask=inst.mask)[inst.mask]
        touching = np.flatnonzero(~decided & (near[i] | near[j]))
        pix = np.flatnonzero(near)
        idx = np.concatenate([pix, n + pix, 2 * n + touching])
        local_vars += idx.size
        xs, _, _ = gpcg(system.local(idx, x), x[idx], GREEDY_TOL, GREEDY_MAX_ITER,
                        GREEDY_LOCAL_CG, direct_max=direct_max)
        x[idx] = xs
    alpha, beta, pr, pu = grid(inst, x[:n], x[n:2 * n], rounds.p)
    local = update == "local"
    stats = {"rounds": rounds.count, "undecided_edges": initially_undecided, "edges": m,
             "rushed": rounds.rushed, "update": update, "radius": radius if local else None,
             "mean_local_variables": local_vars / max(rounds.count, 1) if local else None}
    return alpha, beta, pr, pu, stats
