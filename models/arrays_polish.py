"""The vectorised builder's fixed-jump model: ``qp_polish``, the polish QP's least-squares
system as a box QP, with its squares apart from their weights (:mod:`bendbench.models.arrays`'s
conventions)."""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from bendbench.algorithms.polish import edge_lists, pixel_index
from bendbench.ground.energy import best_stroke_choice, second_theta
from bendbench.ground.errors import FormatError
from bendbench.ground.instance import Instance
from bendbench.ground.options import Options
from bendbench.ground.solution import Solution

from .arrays import PI, ArrayModel, _Layout, _Rows, _weighted, square_weights


def build_qp_polish(inst: Instance, formulation: str, solution: Solution | None, o: Options
                    ) -> ArrayModel:
    """``qp_polish``: the polish QP's least-squares system as a box QP."""
    H, W = inst.height, inst.width
    if solution is None:
        pr, pu = np.zeros((H, W - 1), np.int64), np.zeros((H - 1, W), np.int64)
        q = None
    else:
        if solution.instance != inst.name:
            raise FormatError(f"solution is for {solution.instance!r}, not {inst.name!r}",
                              "--solution")
        pr, pu = solution.p_right, solution.p_up
        q = (best_stroke_choice(inst, np.where(inst.mask, solution.alpha, 0.0),
                                np.where(inst.mask, solution.beta, 0.0))
             if o["strokes"] == "either" else None)
    n = inst.n_free
    L = _Layout({"alpha": n, "beta": n})
    lb = np.concatenate([np.zeros(n), np.full(n, -PI / 4)])
    ub = np.concatenate([np.full(n, PI / 2), np.full(n, PI / 4)])
    c, Q, offset, (R, r, squares) = _weighted(*_polish_squares(inst, L, pr, pu, q))
    return ArrayModel("qp_polish", o, inst.name, L.blocks, lb, ub, np.zeros(2 * n, bool), c, Q,
                      offset, sp.csr_matrix((0, 2 * n)), np.zeros(0), np.zeros(0), {}, (R, r),
                      squares=squares)


def _polish_squares(inst: Instance, L: _Layout, pr: np.ndarray, pu: np.ndarray,
                    q: np.ndarray | None) -> tuple[sp.csr_matrix, np.ndarray, np.ndarray]:
    """The polish QP's squares apart from their weights (R0, r0, w): the rows of
    :func:`~bendbench.algorithms.polish.polish_system` without its weights, in its order,
    2 (a_i - a_j + pi/2 p)^2 and 2 ((-1)^p b_i - b_j)^2 per edge, w (a + b - theta)^2 per
    stroke (a - b - (theta' - pi/2) where q picks the second direction), w_beta b^2."""
    i, j, p = edge_lists(inst, pr, pu)
    m, n, S = i.size, inst.n_free, inst.n_strokes
    a_, b_ = L.col("alpha"), L.col("beta")
    sc = pixel_index(inst)[inst.stroke_y, inst.stroke_x]
    qq = np.zeros(S, np.int64) if q is None else np.asarray(q, dtype=np.int64)
    R = _Rows(L.N)
    R.add("alpha", [(a_[i], 1.0), (a_[j], -1.0)], -PI / 2 * p, -PI / 2 * p, m)
    R.add("beta", [(b_[i], 1.0 - 2.0 * np.mod(p, 2)), (b_[j], -1.0)], 0.0, 0.0, m)
    target = np.where(qq == 1, second_theta(inst.theta) - PI / 2, inst.theta)
    R.add("strokes", [(a_[sc], 1.0), (b_[sc], np.where(qq == 1, -1.0, 1.0))], target, target, S)
    R.add("w_beta", [(b_, 1.0)], 0.0, 0.0, n)
    R0, r0, _ = R.matrix()
    return R0.tocsr(), r0, square_weights(inst, m)
