"""The vectorised builder's ``minlp_cubic``: the MINLP (9) with each edge's expanded term as a
polynomial block of the objective (:mod:`bendbench.models.minlp_cubic`'s docstring), the
stroke and beta terms as squares, in :mod:`bendbench.models.arrays`'s conventions (no z, no
epigraph columns: a .nl file's epigraph form adds one a block and one a square)."""

from __future__ import annotations

import numpy as np

from bendbench.algorithms.polish import edge_lists
from bendbench.ground.instance import Instance
from bendbench.ground.options import Options
from bendbench.ground.solution import Solution

from .arrays import (
    PI,
    ArrayModel,
    _mccormick_rows,
    _mip_columns,
    _Rows,
    _squares_objective,
    stroke_terms,
)


def build_cubic(inst: Instance, formulation: str, solution: Solution | None, o: Options
                ) -> ArrayModel:
    """``minlp_cubic`` with options ``jump_bounds``, ``strokes``: columns alpha, beta, p1, p2
    (and q, y with ``strokes="either"``), the rows of the tight jumps and of the stroke
    choice, one polynomial block an edge (weight 2) and the squared stroke and beta terms."""
    n, S = inst.n_free, inst.n_strokes
    i, j, _ = edge_lists(inst, np.zeros((inst.height, inst.width - 1), int),
                         np.zeros((inst.height - 1, inst.width), int))
    m = i.size
    either = o["strokes"] == "either"
    L, lb, ub, integer = _mip_columns(n, m, S, o, l1=False, l1_terms=False, with_z=False)
    a_, b_ = L.col("alpha"), L.col("beta")
    p1, p2 = L.col("p1"), L.col("p2")
    rows = _Rows(L.N)
    if o["jump_bounds"] == "tight":
        rows.add("jump_tight", [(p1, 1.0), (p2, 1.0)], 0.0, np.inf, m)
    rs, sc = stroke_terms(inst, L, lb, ub, integer, either)
    if either:
        _mccormick_rows(rows, "mq", L.col("y"), b_[sc], L.col("q"), S, hull=True)
    c, Q, offset, residuals = _squares_objective(inst, L, [], [], rs, inst.theta, 0)
    A, lo, hi = rows.matrix()
    return ArrayModel(formulation, o, inst.name, L.blocks, lb, ub, integer, c, Q, offset, A,
                      lo, hi, rows.blocks, residuals[:2], squares=residuals[2],
                      polys=edge_polys(a_[i], a_[j], b_[i], b_[j], p1, p2))


def edge_polys(ai: np.ndarray, aj: np.ndarray, bi: np.ndarray, bj: np.ndarray, p1: np.ndarray,
               p2: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The polynomial blocks of (9), one an edge (columns of its ends' alpha and beta and of
    its jumps, each (m,)), weight 2: ai^2 + aj^2 - 2 ai aj + pi ai p1 - pi aj p1 + 2 pi ai p2
    - 2 pi aj p2 + (pi/2)^2 p1 + pi^2 p1 p2 + pi^2 p2^2 + bi^2 + bj^2 - 2 bi bj + 4 bi bj p1,
    the coefficients computed as the Pyomo model computes them."""
    m = ai.size
    none = np.full(m, -1)
    monomials = [(1.0, ai, ai, none), (1.0, aj, aj, none), (-2.0, ai, aj, none),
                 (PI, ai, p1, none), (-PI, aj, p1, none), (2 * PI, ai, p2, none),
                 (-2 * PI, aj, p2, none), ((PI / 2) ** 2, p1, none, none),
                 (PI**2, p1, p2, none), (PI**2, p2, p2, none), (1.0, bi, bi, none),
                 (1.0, bj, bj, none), (-2.0, bi, bj, none), (4.0, bi, bj, p1)]
    block = np.tile(np.arange(m), len(monomials))
    coef = np.repeat([c for c, *_ in monomials], m)
    cols = np.stack([np.concatenate([t[k] for t in monomials]) for k in (1, 2, 3)], axis=1)
    return block, coef, cols, np.full(m, 2.0)
