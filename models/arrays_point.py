"""A point as the vectorised builder's column vector: :func:`tight_point`, every auxiliary
at its tight value (:mod:`bendbench.models.arrays`'s layout)."""

from __future__ import annotations

import numpy as np

from bendbench.algorithms.polish import edge_lists, pixel_index
from bendbench.ground.energy import best_stroke_choice, second_theta
from bendbench.ground.gauge import box_to_forest
from bendbench.ground.instance import Instance

from .arrays import PI, ArrayModel


def tight_point(inst: Instance, model: ArrayModel, alpha: np.ndarray, beta: np.ndarray,
                p_right: np.ndarray, p_up: np.ndarray) -> np.ndarray:
    """The (N,) column vector of the point (alpha, beta (H, W), integer jumps) with every
    auxiliary at its tight value, as :func:`bendbench.models.common.set_point` sets it: p1 = p
    mod 2, p2 = (p - p1) / 2, z = p1 beta_i, s, t, gamma, psi the absolute residuals, q the
    better stroke direction and y = q beta."""
    if model.gauge_free:  # the model's gauge: every tree edge's jump 0
        alpha, beta, p_right, p_up = box_to_forest(inst, alpha, beta, p_right, p_up)
    a = np.asarray(alpha, dtype=float)[inst.mask]
    b = np.asarray(beta, dtype=float)[inst.mask]
    i, j, p = edge_lists(inst, p_right, p_up)
    x = np.zeros(model.n_cols)
    je = np.arange(i.size) if model.jump_edges is None else model.jump_edges

    def put(kind: str, v: np.ndarray) -> None:
        if kind in model.blocks:
            f, k = model.blocks[kind]
            x[f:f + k] = v

    put("alpha", a)
    put("beta", b)
    p1 = np.mod(p, 2)
    put("p1", p1[je])
    put("p2", ((p - p1) // 2)[je])
    put("z", (p1 * b[i])[je])
    put("r", a[i] - a[j] + PI / 2 * p)
    put("s", np.abs(a[i] - a[j] + PI / 2 * p))
    put("t", np.abs((1 - 2 * p1) * b[i] - b[j]))
    sc = pixel_index(inst)[inst.stroke_y, inst.stroke_x]
    r = a[sc] + b[sc] - inst.theta
    if "q" in model.blocks:
        q = best_stroke_choice(inst, np.where(inst.mask, alpha, 0.0), np.where(inst.mask, beta,
                                                                                0.0))
        put("q", q)
        put("y", q * b[sc])
        r = r + (PI / 2 - (second_theta(inst.theta) - inst.theta)) * q - 2 * q * b[sc]
    put("gamma", np.abs(r))
    put("psi", np.abs(b))
    return x
