"""R_0, the least E_angle of a point without singular faces, by branch and bound over the
stroke pixels' periods: with B_sing (:mod:`bendbench.algorithms.singularities`) it bounds
min E_angle >= min(B_sing, R_0).

**Lifting.** On a grid whose cycles are all sums of unit faces (no holes: V - E + F equals the
number of connected parts), a point whose faces all have index k_f = 0 has jumps
p_e = n_i - n_j for integers n (integrate p along a spanning tree), and a = alpha + pi/2 n,
b = (-1)^n beta lift it to real angles a (free) and b in [-pi/4, pi/4] with

    E_angle = sum_E 2 [(a_i - a_j)^2 + (b_i - b_j)^2] + w_beta sum b^2
              + sum_S w_s (a_s - pi/2 k_s + (-1)^k_s b_s - theta_s)^2,

k_s = floor(a_s / (pi/2)) the period of stroke pixel s (either one on a period's edge); each
lifted (a, b) maps back to such a point (:func:`unlift`). The shift (a + pi/2, -b) keeps this
energy and adds 1 to every k_s, so one stroke's period is 0. So

    min E_angle = min(min over singular points, R_0) >= min(B_sing, R_0),
    R_0 = min over k in Z^S of a convex box QP in (a, b) (a_s in [pi/2 k_s, pi/2 (k_s + 1)]).

**Branch and bound** (:func:`lifted_bound`) over the k_s, depth first, against an upper value U.
The grid's parts without a stroke cost 0 (a = b = 0) and are left out; each part with one has
its own root stroke (the shift acts on each part alone). Every point with E_angle < U has
2 (a_t - a_r)^2 <= U R_t (r its part's root stroke, R_t the effective resistance between the
two pixels, unit conductances): that bounds each a, so each period k_t to a finite range.

A node fixes some periods and narrows the others; its QP keeps the fixed strokes' terms and
every stroke's box (a_t within its periods) and drops the unfixed strokes' terms (each >= 0).
With x* the QP's computed minimiser, g its gradient and H its Hessian (f(x) = x'Hx - 2c'x + d),
for every x in the node's box

    f(x) >= f(x*) - gap + (x - x*)' H (x - x*),
    gap = -sum_i min(g_i (l_i - x*_i), g_i (u_i - x*_i)),

so the node's QP value is at least f(x*) - gap whatever the solver's accuracy. An unfixed
stroke t in period k adds w_t (e_k'x - c_k)^2 (e_k = e_a + (-1)^k e_b); with r its residual at
x*, A = w r^2 and B = w e_k' H^-1 e_k, minimising mu (x - x*)'H(x - x*) plus that term over all
x gives A mu / (mu + B). So a period with f(x*) - gap + A / (1 + B) >= U holds no point of the
node below U and is dropped (mu = 1), a stroke left with one period is fixed, and for shares
mu_t >= 0 summing to at most 1 (:func:`split_gain`) the node's bound is f(x*) - gap + sum_t
min_k A mu_t / (mu_t + B), or, where larger, f(x*) - gap + sum_t min_k A / (1 + w Lam (D_a +
D_b)) with D the diagonal of H^-1 at the unfixed strokes and Lam the largest eigenvalue of
D^-1/2 H^-1 D^-1/2 there (:func:`joint_gain`). The node branches on the stroke whose second
cheapest period's A / (1 + B) is largest. The bound returned is the least of U and the bounds
of the leaves (every period fixed: the QP's own bound) and of the nodes left open (at a node
or time limit).

**The stroke rule "either"** (models/FORMULATIONS.md): a stroke's term is the lesser of the
first direction's and the second's, alpha + pi/2 - beta - theta2 = a - pi/2 (k_s - 1)
- (-1)^k_s b - theta2 (theta2 = :func:`~bendbench.ground.energy.second_theta`). In period k
the two residuals are a + b and a - b (one for each parity of k) less constants; each line's
term with one constant holds over two neighbouring periods. So a stroke's options are the
pairs (line, offset pi j), each a term w (a +- b - c)^2 over a box of two periods
(:meth:`_Lifted.option`, :meth:`_Lifted.box`), and the least lesser term is the least over
the options: the search branches over options as it does over periods (the shift keeps the
energy, so one stroke's a is still in period 0), and its bound is of min E_either.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components
from threadpoolctl import threadpool_limits

from bendbench.ground.energy import STROKE_MODES, second_theta
from bendbench.ground.gauge import edge_ends
from bendbench.ground.instance import Instance

from .liftgains import BLOCK_RTOL, joint_gain, split_gain
from .lifting import HALF_PI, QUARTER_PI, cut, lifted_energy, periods, unlift
from .linsolve import FaceFactor, Factor
from .polish import Quadratic, gpcg, pixel_index
from .singularities import without_holes

#: The lifting's functions and the node gains are this module's too
#: (:mod:`bendbench.algorithms.lifting`, :mod:`bendbench.algorithms.liftgains`).
__all__ = ["BLOCK_RTOL", "HALF_PI", "QUARTER_PI", "LiftResult", "cut", "joint_gain",
           "lifted_bound", "lifted_energy", "periods", "split_gain", "unlift"]


@dataclass(frozen=True)
class LiftResult:
    """R_0's branch and bound (:func:`lifted_bound`): ``bound`` <= R_0; ``best`` the least
    lifted energy met at a leaf (inf if none was below U) with its point ``a``, ``b`` (n,)
    and strokes' periods ``k`` (S,);
    ``complete`` whether the tree was closed (else ``bound`` is the least open node's);
    node and QP counts and seconds."""

    bound: float
    best: float
    a: np.ndarray | None
    b: np.ndarray | None
    k: np.ndarray | None
    complete: bool
    nodes: int
    leaves: int
    qps: int
    seconds: float
    upper: float


@dataclass
class _Node:
    lo: np.ndarray  # (S,) least option of each stroke (:meth:`_Lifted.option`)
    hi: np.ndarray  # (S,) greatest
    x: np.ndarray  # (2n,) a start for the QP
    parent_bound: float = field(default=-math.inf)
    M: np.ndarray | None = None  # (2S, 2S) H^-1 at the strokes' (a, b), for ``in_M``'s terms
    in_M: np.ndarray | None = None  # (S,) the strokes whose terms M holds
    updates: int = 0  # rank-one updates since M was solved for


class _Lifted:
    """The lifted problem's fixed parts on the parts of the grid that hold a stroke (the
    others cost 0 at a = b = 0, their least energy): edges, strokes, the Laplacian, each part's
    root stroke (the first of the part, its period fixed to 0), each a's range and the
    strokes' options (:meth:`option`)."""

    def __init__(self, inst: Instance, upper: float, q: np.ndarray | None = None,
                 strokes: str = "first") -> None:
        if strokes not in STROKE_MODES:
            raise ValueError(f"strokes must be one of {STROKE_MODES}, got {strokes!r}")
        self.inst = inst
        self.either = strokes == "either"
        i0, j0 = edge_ends(inst)
        s0 = pixel_index(inst)[inst.stroke_y, inst.stroke_x]
        N = inst.n_free
        graph = sp.coo_matrix((np.ones(i0.size), (i0, j0)), shape=(N, N))
        _, comp = connected_components(graph, directed=False)
        keep = np.isin(comp, comp[s0])
        local = np.full(N, -1, dtype=np.int64)
        local[keep] = np.arange(int(keep.sum()))
        self.keep = keep
        n = self.n = int(keep.sum())
        e = keep[i0]
        i, j = self.i, self.j = local[i0[e]], local[j0[e]]
        qe = np.zeros(i0.size, dtype=np.int64) if q is None else np.asarray(q, np.int64)
        self.off = HALF_PI * qe[e]  # each edge's offset pi/2 q_e and the sign of its b term
        self.sq = 1.0 - 2.0 * np.mod(qe[e], 2)
        self.s, self.s0 = local[s0], s0
        self.w = np.asarray(inst.weight, dtype=float)
        self.theta = np.asarray(inst.theta, dtype=float)
        self.theta2 = second_theta(self.theta)
        m = i.size
        L = sp.coo_matrix((np.concatenate([np.ones(m), np.ones(m), -np.ones(m), -np.ones(m)]),
                           (np.concatenate([i, j, i, j]), np.concatenate([i, j, j, i]))),
                          shape=(n, n)).tocsr()
        plain = self.off == 0.0  # the ranges from the edges without a jump of their own
        L0 = sp.coo_matrix((np.ones(int(plain.sum())), (i[plain], j[plain])), shape=(n, n))
        L0 = (sp.diags(np.asarray((L0 + L0.T).sum(axis=1)).ravel()) - L0 - L0.T).tocsr()
        # each part's root: its first stroke; the effective resistance of every pixel to it
        part = comp[keep]
        _, first = np.unique(part[self.s], return_index=True)
        self.roots = np.sort(first)
        ground = np.zeros(n, dtype=bool)
        ground[self.s[self.roots]] = True
        free = np.flatnonzero(~ground)
        R = np.zeros(n)
        if free.size:
            R[free] = np.diag(np.linalg.inv(L0[free][:, free].toarray()))
        reach = np.sqrt(np.maximum(upper, 0.0) * R / 2.0) * (1 + 1e-9) + 1e-9
        self.a_lo = -reach
        self.a_hi = HALF_PI + reach
        self.a_lo[self.s[self.roots]], self.a_hi[self.s[self.roots]] = 0.0, HALF_PI  # period 0
        # under "either" each line's box starts -pi/2 or 0 from a multiple of pi (``box``)
        low = self.theta < QUARTER_PI
        self.shift = np.stack([np.where(low, -HALF_PI, 0.0), np.where(low, 0.0, -HALF_PI)])
        self.k_lo, self.k_hi = self._options()
        Lb = sp.coo_matrix((np.concatenate([np.ones(m), np.ones(m), -self.sq, -self.sq]),
                            (np.concatenate([i, j, i, j]), np.concatenate([i, j, j, i]))),
                           shape=(n, n)).tocsr()
        base = sp.bmat([[2.0 * L, None], [None, 2.0 * Lb + inst.w_beta * sp.eye(n)]]).tocoo()
        # one pattern for every node's Hessian: the base's and every stroke's (a, b) block
        S, s = self.s.size, self.s
        rows = np.concatenate([s, s, n + s, n + s])
        cols = np.concatenate([s, n + s, s, n + s])
        pat = (base.tocsr() + sp.coo_matrix((np.ones(4 * S), (rows, cols)),
                                         shape=(2 * n, 2 * n))).tocsr()
        pat.sort_indices()
        where = sp.csr_matrix((np.arange(1.0, pat.nnz + 1), pat.indices, pat.indptr),
                              shape=pat.shape)
        self.indices, self.indptr = pat.indices, pat.indptr
        self.base_data = np.zeros(pat.nnz)
        np.add.at(self.base_data, np.asarray(where[base.row, base.col]).ravel().astype(int) - 1,
                  base.data)
        self.pos = (np.asarray(where[rows, cols]).ravel().astype(int) - 1).reshape(4, S)
        self.face: FaceFactor | None = None
        self.c0 = np.zeros(2 * n)  # 2 (a_i - a_j + o)^2: -2 c'x gets 4 o (a_i - a_j)
        np.add.at(self.c0, i, -2.0 * self.off)
        np.add.at(self.c0, j, 2.0 * self.off)
        self.d0 = float(2.0 * (self.off ** 2).sum())

    def _options(self) -> tuple[np.ndarray, np.ndarray]:
        """(S,) each stroke's least and greatest option (:meth:`option`) whose box meets its
        a's range; the root strokes' the options of period 0."""
        if self.either:
            lo, hi = self.a_lo[self.s], self.a_hi[self.s]
            j_lo = np.ceil((lo[None] - math.pi - self.shift) / math.pi).astype(np.int64)
            j_hi = np.floor((hi[None] - self.shift) / math.pi).astype(np.int64)
            line = np.arange(2)[:, None]
            k_lo, k_hi = (2 * j_lo + line).min(axis=0), (2 * j_hi + line).max(axis=0)
            k_lo[self.roots], k_hi[self.roots] = 0, 1
            return k_lo, k_hi
        k_lo = np.floor(self.a_lo[self.s] / HALF_PI).astype(np.int64)
        k_hi = np.floor(self.a_hi[self.s] / HALF_PI).astype(np.int64)
        k_lo[self.roots] = k_hi[self.roots] = 0
        return k_lo, k_hi

    def option(self, t: np.ndarray, m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(sign, c) of option m of stroke t (any shapes that broadcast): its term is
        w_t (a_t + sign b_t - c)^2 for a_t in the option's :meth:`box`. Under the seed's rule
        option m is period m; under ``strokes="either"`` option 2j + l is line l (0: the
        first direction's a + b, 1: the second's a - b) offset by pi j (module doc)."""
        if not self.either:
            return 1.0 - 2.0 * np.mod(m, 2), self.theta[t] + HALF_PI * m
        j, line = np.floor_divide(m, 2), np.mod(m, 2)
        c = np.where(line == 1, self.theta2[t] - HALF_PI + math.pi * j,
                     self.theta[t] + math.pi * j)
        return 1.0 - 2.0 * line, c

    def box(self, t: np.ndarray, m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(lo, hi): the a_t of option m of stroke t (:meth:`option`): its period, or under
        ``strokes="either"`` the two periods in which that line's term has that offset."""
        if not self.either:
            return HALF_PI * m, HALF_PI * (m + 1)
        j, line = np.floor_divide(m, 2), np.mod(m, 2)
        lo = math.pi * j + np.where(line == 1, self.shift[1][t], self.shift[0][t])
        return lo, lo + math.pi

    def periods_at(self, m: np.ndarray, a: np.ndarray) -> np.ndarray:
        """(S,) the period of each stroke at its a (S,) in its option m (S,)'s box in which
        the option's term is E_angle's (or E_either's second direction's) stroke residual."""
        if not self.either:
            return np.asarray(m, dtype=np.int64)
        lo, _ = self.box(np.arange(self.s.size), m)
        half = np.clip(np.floor((a - lo) / HALF_PI), 0, 1)
        return (np.rint(lo / HALF_PI) + half).astype(np.int64)

    def full(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(a, b) over every free pixel (n_free,) of a node's x (2n,): 0 off the kept parts."""
        a = np.zeros(self.inst.n_free)
        b = np.zeros(self.inst.n_free)
        a[self.keep] = x[:self.n]
        b[self.keep] = x[self.n:]
        return a, b

    def quadratic(self, lo: np.ndarray, hi: np.ndarray) -> tuple[Quadratic, np.ndarray]:
        """The node's QP (strokes with lo == hi kept) and the fixed strokes' mask."""
        n, s = self.n, self.s
        fixed = lo == hi
        sf, wf = s[fixed], self.w[fixed]
        sign, cst = self.option(np.flatnonzero(fixed), lo[fixed])
        data = self.base_data.copy()
        np.add.at(data, self.pos[:, fixed].ravel(),
                  np.concatenate([wf, wf * sign, wf * sign, wf]))
        Q = sp.csr_matrix((data, self.indices, self.indptr), shape=(2 * n, 2 * n))
        c = self.c0.copy()
        np.add.at(c, sf, wf * cst)
        np.add.at(c, n + sf, wf * sign * cst)
        xlo = np.concatenate([self.a_lo, np.full(n, -QUARTER_PI)])
        xhi = np.concatenate([self.a_hi, np.full(n, QUARTER_PI)])
        t = np.arange(s.size)
        (b_lo, _), (_, b_hi) = self.box(t, lo), self.box(t, hi)
        if self.either:  # the two lines' boxes interleave: the union's ends are among two
            b_lo = np.minimum(b_lo, np.where(lo < hi, self.box(t, lo + 1)[0], np.inf))
            b_hi = np.maximum(b_hi, np.where(lo < hi, self.box(t, hi - 1)[1], -np.inf))
        xlo[s] = np.maximum(xlo[s], b_lo)
        xhi[s] = np.minimum(xhi[s], b_hi)
        return Quadratic(Q, c, self.d0 + float((wf * cst ** 2).sum()), xlo, xhi), fixed

    def value(self, x: np.ndarray, lo: np.ndarray, fixed: np.ndarray) -> float:
        """The node QP's objective at x, as a sum of squares (no cancellation)."""
        n, i, j = self.n, self.i, self.j
        a, b = x[:n], x[n:]
        sf = self.s[fixed]
        sign, cst = self.option(np.flatnonzero(fixed), lo[fixed])
        r = a[sf] + sign * b[sf] - cst
        return float(2.0 * (((a[i] - a[j] + self.off) ** 2).sum()
                            + ((self.sq * b[i] - b[j]) ** 2).sum())
                     + self.inst.w_beta * (b ** 2).sum() + (self.w[fixed] * r ** 2).sum())


def _node_bound(P: _Lifted, node: _Node, tol: float) -> tuple[float, np.ndarray, Quadratic,
                                                                np.ndarray]:
    """(f(x*) - gap, x*, the QP, fixed mask) of a node (module doc)."""
    f, fixed = P.quadratic(node.lo, node.hi)
    if (f.lo > f.hi).any():  # a fixed option's box outside its stroke's range: no point
        return math.inf, node.x, f, fixed
    if P.face is None:
        P.face = FaceFactor(f.Q)
    else:
        P.face.set_values(f.Q)
    x, _, _ = gpcg(f, node.x, tol=tol, max_iter=500, direct_max=f.Q.shape[0], face=P.face)
    g = f.grad(x)
    gap = -float(np.minimum(g * (f.lo - x), g * (f.hi - x)).sum())
    value = P.value(x, node.lo, fixed)
    return value - max(gap, 0.0) - 1e-13 * max(value, 1.0) * x.size, x, f, fixed


#: Rank-one updates of a node's H^-1 block before it is solved for again (round-off).
REFRESH = 32


def _inverse_block(P: _Lifted, f: Quadratic, node: _Node, fixed: np.ndarray
                   ) -> np.ndarray | None:
    """H^-1 (2S, 2S) at the strokes' a then b of the node's Hessian (its fixed strokes'
    terms): the parent's block updated by Sherman-Morrison for each stroke fixed since (each
    term w e e', e = e_a + (-1)^k e_b, is rank one), or, at the root and every REFRESH
    updates, solved for from an unshifted sparse factorisation (a shift would shrink H^-1 and
    with it the bound's denominators); None when H is not positive definite (w_beta = 0
    leaves a constant a -+ b free)."""
    S, n = P.s.size, P.n
    new = fixed & ~node.in_M if node.M is not None and node.in_M is not None else None
    if new is None or node.updates + int(new.sum()) > REFRESH:
        try:
            factor = Factor(f.Q.tocsc(), shift=0.0)
        except (ArithmeticError, RuntimeError):  # not positive definite
            return None
        E = np.zeros((2 * n, 2 * S))
        E[P.s, np.arange(S)] = 1.0
        E[n + P.s, S + np.arange(S)] = 1.0
        M = factor.solve(E).reshape(2 * n, 2 * S)[np.concatenate([P.s, n + P.s])]
        if not np.isfinite(M).all():
            return None
        node.M, node.in_M, node.updates = 0.5 * (M + M.T), fixed.copy(), 0
        return node.M
    M = node.M
    for t in np.flatnonzero(new):
        sign = float(P.option(t, node.lo[t])[0])
        u = M[:, t] + sign * M[:, S + t]
        M = M - np.outer(u, u) * (P.w[t] / (1.0 + P.w[t] * (u[t] + sign * u[S + t])))
    node.M, node.in_M, node.updates = M, fixed.copy(), node.updates + int(new.sum())
    return M


def _deltas(P: _Lifted, f: Quadratic, x: np.ndarray, node: _Node, free: np.ndarray
            ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """For the unfixed strokes t (``free``, (T,) indices) and their options k = lo_t + c
    (c < K, the widest range), (A, B, valid), each (T, K): A = w r^2 and B = w e_k' H^-1 e_k
    (module doc; Delta_tk = A / (1 + B); H^-1 from :func:`_inverse_block`, e'H^-1 e raised by
    4 BLOCK_RTOL of the block's largest entry against its round-off; A = 0 where H is not
    positive definite), ``valid`` where lo_t + c <= hi_t."""
    n, S = P.n, P.s.size
    st = P.s[free]
    M = _inverse_block(P, f, node, ~np.isin(np.arange(S), free))
    if M is None:
        M = np.zeros((2 * S, 2 * S))
        x = np.zeros_like(x)
        singular = True
    else:
        singular = False
    maa = M[free, free]
    mab = M[S + free, free]
    mbb = M[S + free, S + free]
    width = node.hi[free] - node.lo[free] + 1
    K = int(width.max())
    c = np.arange(K)
    valid = c[None, :] < width[:, None]
    sign, cst = P.option(free[:, None], node.lo[free][:, None] + c[None, :])
    r = x[st][:, None] + sign * x[n + st][:, None] - cst
    slack = 4.0 * BLOCK_RTOL * float(np.abs(M).max(initial=0.0))  # e'Me's error at most
    m = np.maximum(maa[:, None] + 2.0 * sign * mab[:, None] + mbb[:, None] + slack, 0.0)
    w = P.w[free][:, None]
    A = np.zeros_like(r) if singular else w * r ** 2 * (1 - 1e-12)
    return A, w * m, valid


def lifted_bound(inst: Instance, upper: float, node_limit: int = 100000,
                 time_limit: float = math.inf, tol: float = 1e-11, q: np.ndarray | None = None,
                 strokes: str = "first", joint: bool = True) -> LiftResult:
    """R_0's branch and bound (module doc) against the upper value ``upper`` (a verified
    E_angle, or any value): a lower bound of the least E_angle of a singularity-free point,
    or ``upper`` when no such point lies below it; with edge jumps ``q`` (m,) on top of the
    lift's (:func:`cut`), of every point whose jumps are n_i - n_j + q_e; ``joint``: the joint
    gain tried where the split gain does not prune. On one BLAS thread: its dense solves are
    small, and more threads only wait on each other and on what runs beside. ValueError on a
    grid with holes or without strokes."""
    t0 = time.perf_counter()
    if inst.n_strokes == 0 or not without_holes(inst):
        raise ValueError("the lifted bound needs a stroke pixel and a grid without holes")
    with threadpool_limits(limits=1):
        return _search(inst, float(upper), node_limit, time_limit, tol, q, strokes, joint, t0)


def _search(inst: Instance, U: float, node_limit: int, time_limit: float, tol: float,
            q: np.ndarray | None, strokes: str, joint: bool, t0: float) -> LiftResult:
    """:func:`lifted_bound`'s search against ``U``, its clock started at ``t0``."""
    P = _Lifted(inst, U, q, strokes)
    n = P.n
    x0 = np.zeros(2 * n)
    stack = [_Node(P.k_lo.copy(), P.k_hi.copy(), x0)]
    nodes = leaves = qps = 0
    low_leaf = math.inf
    best, best_x, best_k, open_low = math.inf, None, None, math.inf
    while stack:
        if nodes >= node_limit or time.perf_counter() - t0 > time_limit:
            open_low = min(nd.parent_bound for nd in stack)
            break
        node = stack.pop()
        nodes += 1
        while True:
            lb, x, f, fixed = _node_bound(P, node, tol)
            qps += 1
            if lb >= U:
                break
            free = np.flatnonzero(~fixed)
            if free.size == 0:
                leaves += 1
                low_leaf = min(low_leaf, lb)
                a, b = P.full(x)
                k = P.periods_at(node.lo, a[P.s0])
                e = lifted_energy(inst, a, b, k, q, strokes)
                if e < best:
                    best, best_x, best_k = e, (a, b), k
                break
            A, B, valid = _deltas(P, f, x, node, free)
            with np.errstate(invalid="ignore"):
                D = np.where(valid, A / (1.0 + B), np.inf)
            ok = lb + D < U
            if not ok.any(axis=1).all():
                lb = U
                break
            first = np.argmax(ok, axis=1)
            last = ok.shape[1] - 1 - np.argmax(ok[:, ::-1], axis=1)
            nlo, nhi = node.lo[free] + first, node.lo[free] + last
            if (nlo != node.lo[free]).any() or (nhi != node.hi[free]).any():
                node.lo[free], node.hi[free] = nlo, nhi
                node.x = x
                continue
            gain = split_gain(A, B, valid)
            if joint and lb + gain < U:
                gain = max(gain, joint_gain(A, P.w[free], node.M, free, valid, U - lb))
            if lb + gain >= U:
                lb = U
                break
            # branch on the stroke whose second-cheapest period costs most
            second = np.sort(D, axis=1)[:, 1]
            pick = int(np.argmax(second))
            t = int(free[pick])
            d = D[pick][: node.hi[t] - node.lo[t] + 1]
            for off in np.argsort(-d):
                k = node.lo[t] + int(off)
                if lb + d[off] >= U:
                    continue
                lo, hi = node.lo.copy(), node.hi.copy()
                lo[t] = hi[t] = k
                stack.append(_Node(lo, hi, x.copy(), lb + gain, node.M,
                                   node.in_M, node.updates))
            break
    bound = min(U, low_leaf, open_low)
    a, b = best_x if best_x is not None else (None, None)
    return LiftResult(bound, best, a, b, best_k, not stack, nodes, leaves, qps,
                      time.perf_counter() - t0, U)
