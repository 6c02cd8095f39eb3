"""``qp_polish``: the box-constrained convex QP of the paper's section 5, integers fixed.

With p_ij fixed (from any solution) the true energy

    min sum_E 2 [(alpha_i - alpha_j + pi/2 p_ij)^2 + ((-1)^p_ij beta_i - beta_j)^2]
        + sum_S w_i (alpha_i + beta_i - theta_i)^2 + w_beta sum_I beta_i^2
    s.t. 0 <= alpha_i <= pi/2, -pi/4 <= beta_i <= pi/4

is a sparse convex QP in 2|I| variables. With ``strokes="either"`` each stroke pixel's
direction choice q is fixed too, at the better direction for the given solution's angles.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
import pyomo.environ as pyo

from bendbench.ground.energy import best_stroke_choice, second_theta
from bendbench.ground.errors import FormatError
from bendbench.ground.instance import Instance
from bendbench.ground.solution import Solution

from .arrays_polish import build_qp_polish
from .common import (
    PI,
    STROKES,
    Formulation,
    ModelClass,
    base_model,
    register,
    resolve_options,
    second_end,
)


def build(inst: Instance, options: Mapping[str, Any] | None = None,
          solution: Solution | None = None) -> pyo.ConcreteModel:
    """The polish QP of ``inst`` with the jumps (and stroke choices) of ``solution``.

    Without a solution every jump is 0 (the field with no period jumps).
    """
    o = resolve_options(FORMULATION, options)
    m, g = base_model(inst, FORMULATION.name)
    H, W = inst.height, inst.width
    if solution is None:
        pr, pu = np.zeros((H, W - 1), np.int64), np.zeros((H - 1, W), np.int64)
        q = np.zeros(inst.n_strokes, np.int64)
    else:
        if solution.instance != inst.name:
            raise FormatError(f"solution is for {solution.instance!r}, not {inst.name!r}",
                              "--solution")
        pr, pu = solution.p_right, solution.p_up
        a = np.where(inst.mask, solution.alpha, 0.0)
        b = np.where(inst.mask, solution.beta, 0.0)
        q = best_stroke_choice(inst, a, b)
    m.p = {e: int(pr[e[2], e[1]] if e[0] == "right" else pu[e[2], e[1]]) for e in g.edges}

    def smooth(e: tuple[str, int, int]) -> Any:
        i, j = e[1:], second_end(e)
        p = m.p[e]
        return 2 * ((m.alpha[i] - m.alpha[j] + (PI / 2) * p) ** 2
                    + ((-1) ** (p % 2) * m.beta[i] - m.beta[j]) ** 2)

    qmap = dict(zip(zip(inst.stroke_x.tolist(), inst.stroke_y.tolist(), strict=True),
                    q.tolist(), strict=True))
    th2 = dict(zip(g.strokes, second_theta(np.array([g.theta[s] for s in g.strokes])).tolist(),
                   strict=True))

    def stroke(s: tuple[int, int]) -> Any:
        if o["strokes"] == "either" and qmap[s]:
            return m.alpha[s] + PI / 2 - m.beta[s] - th2[s]
        return m.alpha[s] + m.beta[s] - g.theta[s]

    m.obj = pyo.Objective(expr=sum(smooth(e) for e in g.edges)
                          + sum(g.weight[s] * stroke(s) ** 2 for s in g.strokes)
                          + m.w_beta * sum(m.beta[i] ** 2 for i in g.pixels))
    return m


FORMULATION = register(Formulation(
    name="qp_polish", summary="box-constrained convex QP in alpha, beta with p fixed",
    model_class=ModelClass.CONVEX_QP, objective_energy="E_angle", exact_for_e_angle=True,
    options={"strokes": STROKES}, build=build, arrays=build_qp_polish,
    fixed_jumps=True,
))
