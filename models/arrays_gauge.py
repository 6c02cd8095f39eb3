"""The vectorised builder's ``miqp_gauge``: ``miqp_exact`` with the gauge fixed on a spanning
forest (:mod:`bendbench.models.miqp_gauge`'s docstring), in :mod:`bendbench.models.arrays`'s
conventions. Its jump blocks p1, p2 and the products z cover the cycle edges only (the edges
off the forest, in edge order: ``ArrayModel.jump_edges``, which the forest of the instance
gives again), a block r holds every edge's residual alpha_i - alpha_j + pi/2 p, and alpha is
unboxed off the strokes (``ArrayModel.gauge_free``: a point maps back into the box)."""

from __future__ import annotations

import numpy as np

from bendbench.algorithms.polish import edge_lists
from bendbench.ground.instance import Instance
from bendbench.ground.options import Options
from bendbench.ground.solution import Solution

from .arrays import (
    PI,
    ArrayModel,
    _Layout,
    _mccormick_rows,
    _Rows,
    _weighted,
    square_weights,
    stroke_terms,
)
from .gauge_bounds import gauge_bounds


def build_gauge(inst: Instance, formulation: str, solution: Solution | None, o: Options
                ) -> ArrayModel:
    """``miqp_gauge`` with options ``strokes``, ``upper_bound``: columns alpha (bounded as the
    forest allows), beta, p1, p2, z on the cycle edges, r on every edge (and q, y with
    ``strokes="either"``); rows p_lo, p_hi (the jumps' range), hull McCormick z = p1 beta_i,
    the stroke choice, r_def (r = the residual); the squares of r, of beta_i - 2 z - beta_j
    (z on the cycle edges only), of the strokes and of beta."""
    gb = gauge_bounds(inst, o["upper_bound"])
    n, S = inst.n_free, inst.n_strokes
    i, j, _ = edge_lists(inst, np.zeros((inst.height, inst.width - 1), int),
                         np.zeros((inst.height - 1, inst.width), int))
    m, cyc = i.size, gb.cycle
    K = cyc.size
    either = o["strokes"] == "either"
    L = _Layout({"alpha": n, "beta": n, "p1": K, "p2": K, "z": K, "r": m,
                 "q": S if either else 0, "y": S if either else 0})
    N = L.N
    lb, ub = np.full(N, -np.inf), np.full(N, np.inf)
    integer = np.zeros(N, bool)
    a_, b_, p1, p2, z, r = (L.col(k) for k in ("alpha", "beta", "p1", "p2", "z", "r"))
    lb[a_], ub[a_] = gb.lo, gb.hi
    lb[b_], ub[b_] = -PI / 4, PI / 4
    lb[p1], ub[p1] = 0.0, 1.0
    lb[p2], ub[p2] = np.ceil((gb.p_lo - 1) / 2), np.floor(gb.p_hi / 2)
    integer[p1] = integer[p2] = True
    lb[z], ub[z] = -PI / 4, PI / 4
    lb[r], ub[r] = -gb.s, gb.s
    rs, sc = stroke_terms(inst, L, lb, ub, integer, either)
    if either:
        y = L.col("y")
        lb[y], ub[y] = -PI / 4, PI / 4
    rows = _Rows(N)
    inf = np.inf
    rows.add("p_lo", [(p1, 1.0), (p2, 2.0)], gb.p_lo.astype(float), inf, K)
    rows.add("p_hi", [(p1, 1.0), (p2, 2.0)], -inf, gb.p_hi.astype(float), K)
    _mccormick_rows(rows, "mc", z, b_[i[cyc]], p1, K, hull=True)
    if either:
        _mccormick_rows(rows, "mq", L.col("y"), b_[sc], L.col("q"), S, hull=True)
    # r - (alpha_i - alpha_j) - pi/2 (p1 + 2 p2) = 0, the jumps on the cycle edges only
    rows.add("r_def", [(r, 1.0), (a_[i], -1.0), (a_[j], 1.0)], 0.0, 0.0, m)
    rows.extend("r_def", cyc, p1, -PI / 2)
    rows.extend("r_def", cyc, p2, -PI)
    sq = _Rows(N)
    sq.add("alpha", [(r, 1.0)], 0.0, 0.0, m)
    sq.add("beta", [(b_[i], 1.0), (b_[j], -1.0)], 0.0, 0.0, m)
    sq.extend("beta", cyc, z, -2.0)
    sq.add("strokes", rs, inst.theta, inst.theta, S)
    sq.add("w_beta", [(b_, 1.0)], 0.0, 0.0, n)
    R0, r0, _ = sq.matrix()
    c, Q, offset, (R, rr, squares) = _weighted(R0, r0, square_weights(inst, m))
    A, lo, hi = rows.matrix()
    return ArrayModel(formulation, o, inst.name, L.blocks, lb, ub, integer, c, Q, offset, A,
                      lo, hi, rows.blocks, (R, rr), squares=squares, jump_edges=cyc,
                      gauge_free=True)
