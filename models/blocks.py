"""A block subproblem (:mod:`bendbench.ground.subproblem`) as a convex MIQP in array form.

Columns (blocks, in this order):

    alpha[n] beta[n] r[v] p1[v] p2[w] z[v] q[s] y[s]

over the n pixels, the v edges with a free jump and the s strokes with a branch. A free edge's
jump is p = p_lo + p1 + 2 p2 with p1 binary and p2 in [0, (p_hi - p_lo) // 2], a column only on
the w edges whose range has three values or more (a row keeps p1 + 2 p2 <= p_hi - p_lo where
the range is odd-sized). Its parity is p_lo's flipped by p1, so with z = p1 beta_i (made exact
by the hull McCormick rows: models/FORMULATIONS.md, the convex hull of z = p1 beta at binary p1) and
s = (-1)^p_lo, (-1)^p beta_i - beta_j = s (beta_i - 2 z) - beta_j. r_e = alpha_i - alpha_j +
pi/2 p is a column bounded by the cap (its square is the objective's, so no product of a jump
and an alpha reaches the solver, as in ``miqp_gauge``). A fixed edge is two squares of affine
functions and nothing else (its cap, a restriction some minimiser meets anyway, is left out).
A stroke with a branch has q binary and y = q beta (hull rows) with alpha confined to the
branch's side, and the stroke residual alpha + beta + shift q - 2 y - theta. The objective is
the subproblem's energy: the weighted squares plus the tilt and the offset, so at every
integer point it equals :func:`bendbench.ground.subproblem.sub_energy` (tested). Fewer
columns and rows than ``miqp_gauge`` writes let CPLEX's Community Edition (1000 of each)
take larger blocks.
"""

from __future__ import annotations

import math

import numpy as np
import scipy.sparse as sp

from bendbench.ground.subproblem import HALF_PI, QUARTER_PI, SubPoint, Subproblem

from .arrays import ArrayModel, _Layout, _Rows

INF = np.inf
KINDS = ("alpha", "beta", "r", "p1", "p2", "z", "q", "y")


def build(sub: Subproblem) -> ArrayModel:
    """The MIQP of ``sub`` (module doc): an :class:`~bendbench.models.arrays.ArrayModel` with
    ``residuals`` (the squares) and ``linear`` (the tilt) set."""
    n = sub.n
    free = np.flatnonzero(~sub.fixed)
    fixed = np.flatnonzero(sub.fixed)
    span = (sub.p_hi - sub.p_lo)[free]
    wide = np.flatnonzero(span >= 2)  # positions in ``free`` with a p2 column
    br = np.flatnonzero(sub.shift != 0)
    sizes = {"alpha": n, "beta": n, "r": free.size, "p1": free.size, "p2": wide.size,
             "z": free.size, "q": br.size, "y": br.size}
    L = _Layout(sizes, KINDS)
    N = L.N
    lb, ub = np.full(N, -INF), np.full(N, INF)
    integer = np.zeros(N, bool)
    a_, b_, r_ = L.col("alpha"), L.col("beta"), L.col("r")
    lb[a_], ub[a_] = sub.alpha_lo, sub.alpha_hi
    lb[b_], ub[b_] = -QUARTER_PI, QUARTER_PI
    lb[r_], ub[r_] = -sub.r_cap[free], sub.r_cap[free]
    p1, p2, z = L.col("p1"), L.col("p2"), L.col("z")
    lb[p1], ub[p1] = 0.0, 1.0
    lb[p2], ub[p2] = 0.0, span[wide] // 2
    integer[p1] = integer[p2] = True
    lb[z], ub[z] = -QUARTER_PI, QUARTER_PI
    q, y = L.col("q"), L.col("y")
    lb[q], ub[q] = 0.0, 1.0
    integer[q] = True
    lb[y], ub[y] = -QUARTER_PI, QUARTER_PI
    rows = _Rows(N)
    i, j = sub.edge_i, sub.edge_j
    fi, fj = i[free], j[free]
    base = sub.p_lo[free].astype(float)
    # r = alpha_i - alpha_j + pi/2 (p_lo + p1 + 2 p2)
    rows.add("r_free", [(r_, 1.0), (a_[fi], -1.0), (a_[fj], 1.0), (p1, -HALF_PI)],
             HALF_PI * base, HALF_PI * base, free.size)
    rows.extend("r_free", wide, p2, -math.pi)
    # p1 + 2 p2 reaches 1 + 2 (span // 2): past the span where the span is even (an
    # odd-sized range of jumps); where it is odd, the column bounds keep it in already
    even = np.flatnonzero(span[wide] % 2 == 0)
    rows.add("p_range", [(p1[wide[even]], 1.0), (p2[even], 2.0)], -INF,
             span[wide[even]].astype(float), even.size)
    _hull(rows, "z", z, p1, b_[fi], free.size)
    if br.size:
        s = sub.stroke[br]
        _hull(rows, "y", y, q, b_[s], br.size)
        lo, hi = sub.alpha_lo[s], sub.alpha_hi[s]
        below = sub.shift[br] > 0
        # below: q = 0 -> alpha >= 0, q = 1 -> alpha <= 0 ; above: q = 0 -> alpha <= pi/2,
        # q = 1 -> alpha >= pi/2 (alpha's own bounds give the other ends)
        rows.add("branch_lo", [(a_[s], 1.0), (q, np.where(below, -lo, -(HALF_PI - lo)))],
                 np.where(below, 0.0, lo), INF, br.size)
        rows.add("branch_hi", [(a_[s], 1.0), (q, np.where(below, hi, -(hi - HALF_PI)))],
                 -INF, np.where(below, hi, HALF_PI), br.size)
    Rm, rv = _squares(sub, L, free, fixed, br)
    Rm = Rm.tocsr()
    tilt = np.zeros(N)
    tilt[a_], tilt[b_] = sub.tilt[:, 0], sub.tilt[:, 1]
    Q = (2.0 * (Rm.T @ Rm)).tocsr()
    c = -2.0 * (Rm.T @ rv) + tilt
    A, lo_, hi_ = rows.matrix()
    return ArrayModel("block", {}, sub.name, L.blocks, lb, ub, integer, c, Q,
                      float(rv @ rv) + sub.offset, A, lo_, hi_, rows.blocks,
                      (Rm, np.asarray(rv)), linear=tilt, linear_offset=float(sub.offset))


def _squares(sub: Subproblem, L: _Layout, free: np.ndarray, fixed: np.ndarray,
             br: np.ndarray) -> tuple[sp.csr_matrix, np.ndarray]:
    """The residual rows (R, r) of the block's squares: per edge w (alpha residual)^2 and
    w (beta residual)^2 (``fixed`` edges at their jumps, ``free`` ones through r and z),
    w_s (stroke residual)^2 (``br``: the strokes whose direction a binary q picks), wb beta^2."""
    a_, b_, r_, z = L.col("alpha"), L.col("beta"), L.col("r"), L.col("z")
    q, y = L.col("q"), L.col("y")
    i, j = sub.edge_i, sub.edge_j
    fi, fj = i[free], j[free]
    R = _Rows(L.N)
    sw = np.sqrt(sub.edge_weight)
    xi, xj, pf = i[fixed], j[fixed], sub.p_lo[fixed]
    R.add("alpha_fixed", [(a_[xi], sw[fixed]), (a_[xj], -sw[fixed])],
          -sw[fixed] * HALF_PI * pf, -sw[fixed] * HALF_PI * pf, fixed.size)
    R.add("alpha_free", [(r_, sw[free])], 0.0, 0.0, free.size)
    sgn = 1.0 - 2.0 * np.mod(pf, 2)
    R.add("beta_fixed", [(b_[xi], sw[fixed] * sgn), (b_[xj], -sw[fixed])], 0.0, 0.0,
          fixed.size)
    sb = (1.0 - 2.0 * np.mod(sub.p_lo[free], 2)) * sw[free]
    R.add("beta_free", [(b_[fi], sb), (z, -2.0 * sb), (b_[fj], -sw[free])], 0.0, 0.0,
          free.size)
    ss = np.sqrt(sub.weight)
    st = sub.stroke
    plain = np.flatnonzero(sub.shift == 0)
    R.add("strokes", [(a_[st[plain]], ss[plain]), (b_[st[plain]], ss[plain])],
          ss[plain] * sub.theta[plain], ss[plain] * sub.theta[plain], plain.size)
    R.add("strokes_branch", [(a_[st[br]], ss[br]), (b_[st[br]], ss[br]),
                             (q, ss[br] * sub.shift[br]), (y, -2.0 * ss[br])],
          ss[br] * sub.theta[br], ss[br] * sub.theta[br], br.size)
    wb = np.flatnonzero(sub.beta_weight > 0)
    R.add("beta", [(b_[wb], np.sqrt(sub.beta_weight[wb]))], 0.0, 0.0, wb.size)
    Rm, rv, _ = R.matrix()
    return Rm, rv


def _hull(rows: _Rows, name: str, w: np.ndarray, b: np.ndarray, beta: np.ndarray,
          k: int) -> None:
    """The hull of w = b beta at binary b, beta in [-pi/4, pi/4]: -pi/4 b <= w <= pi/4 b and
    beta - pi/4 (1 - b) <= w <= beta + pi/4 (1 - b)."""
    rows.add(f"{name}_lo", [(w, 1.0), (b, QUARTER_PI)], 0.0, INF, k)
    rows.add(f"{name}_hi", [(w, 1.0), (b, -QUARTER_PI)], -INF, 0.0, k)
    rows.add(f"{name}_up", [(w, 1.0), (beta, -1.0), (b, QUARTER_PI)], -INF, QUARTER_PI, k)
    rows.add(f"{name}_dn", [(w, 1.0), (beta, -1.0), (b, -QUARTER_PI)], -QUARTER_PI, INF, k)


def columns(model: ArrayModel, sub: Subproblem, pt: SubPoint) -> np.ndarray:
    """The (N,) column vector of a subproblem point with every auxiliary tight (r the
    residuals, p1 = p mod 2, p2 = (p - p1) / 2, z = p1 beta_i, y = q beta)."""
    x = np.zeros(model.n_cols)
    B = model.blocks

    def put(kind: str, v: np.ndarray) -> None:
        if kind in B:
            f, k = B[kind]
            x[f:f + k] = v

    p = np.asarray(pt.p, dtype=np.int64)
    put("alpha", pt.alpha)
    put("beta", pt.beta)
    free = np.flatnonzero(~sub.fixed)
    pf = p[free]
    put("r", pt.alpha[sub.edge_i[free]] - pt.alpha[sub.edge_j[free]] + HALF_PI * pf)
    d = pf - sub.p_lo[free]
    put("p1", np.mod(d, 2))
    put("p2", (d // 2)[(sub.p_hi - sub.p_lo)[free] >= 2])
    put("z", np.mod(d, 2) * pt.beta[sub.edge_i[free]])
    br = np.flatnonzero(sub.shift != 0)
    qq = np.asarray(pt.q, dtype=float)[br]
    put("q", qq)
    put("y", qq * pt.beta[sub.stroke[br]])
    return x


def point(model: ArrayModel, sub: Subproblem, x: np.ndarray) -> SubPoint:
    """The subproblem point of a column vector (jumps and branches rounded to integers)."""
    B = model.blocks

    def get(kind: str) -> np.ndarray:
        if kind not in B:
            return np.zeros(0)
        f, k = B[kind]
        return np.asarray(x[f:f + k], dtype=float)

    p = sub.p_lo.astype(np.int64).copy()
    free = np.flatnonzero(~sub.fixed)
    p2 = np.zeros(free.size)
    p2[(sub.p_hi - sub.p_lo)[free] >= 2] = get("p2")
    p[free] = sub.p_lo[free] + np.rint(get("p1") + 2 * p2).astype(np.int64)
    q = np.zeros(sub.stroke.size, dtype=np.int64)
    q[np.flatnonzero(sub.shift != 0)] = np.rint(get("q")).astype(np.int64)
    return SubPoint(get("alpha"), get("beta"), p, q)


def row_violation(model: ArrayModel, x: np.ndarray) -> float:
    """The largest amount by which ``x`` breaks a row or a column bound of ``model``."""
    ax = model.A @ x if model.A.shape[0] else np.zeros(0)
    parts = [model.lb - x, x - model.ub, model.lo - ax, ax - model.hi]
    return float(max((np.max(v, initial=0.0) for v in parts), default=0.0))
