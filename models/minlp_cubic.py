"""``minlp_cubic``: the nonconvex MINLP (9) of the paper, section 2.

With p_ij = p1_ij + 2 p2_ij, p1 binary, p2 integer (7), and (-1)^p = 1 - 2 p1, the smoothness
term (8) expanded with p1^2 = p1 is (9):

    E_smooth^ij = 2 [ alpha_i^2 + alpha_j^2 - 2 alpha_i alpha_j + pi alpha_i p1 - pi alpha_j p1
                      + 2 pi alpha_i p2 - 2 pi alpha_j p2 + (pi/2)^2 p1 + pi^2 p1 p2 + pi^2 p2^2
                      + beta_i^2 + beta_j^2 - 2 beta_i beta_j + 4 beta_i beta_j p1 ]

minimised with the squared stroke term (5) and w_beta * (6) over the box (1), (2). Bilinear
terms and one trilinear term beta_i beta_j p1 per edge: only .nl can hold it. At every point
with integer p its objective equals E_angle exactly.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import pyomo.environ as pyo

from bendbench.ground.instance import Instance

from .arrays_cubic import build_cubic
from .common import (
    JUMP_BOUNDS,
    PI,
    STROKES,
    Formulation,
    ModelClass,
    add_jumps,
    add_stroke_choice,
    base_model,
    register,
    resolve_options,
    second_end,
    squared_stroke_and_beta_terms,
)


def build(inst: Instance, options: Mapping[str, Any] | None = None) -> pyo.ConcreteModel:
    """The model (9) of ``inst``; options ``jump_bounds``, ``strokes``."""
    o = resolve_options(FORMULATION, options)
    m, g = base_model(inst, FORMULATION.name)
    add_jumps(m, o["jump_bounds"])
    add_stroke_choice(m, g, o["strokes"])

    def smooth(e: tuple[str, int, int]) -> Any:
        i, j = e[1:], second_end(e)
        ai, aj, bi, bj = m.alpha[i], m.alpha[j], m.beta[i], m.beta[j]
        p1, p2 = m.p1[e], m.p2[e]
        return 2 * (ai**2 + aj**2 - 2 * ai * aj + PI * ai * p1 - PI * aj * p1
                    + 2 * PI * ai * p2 - 2 * PI * aj * p2 + (PI / 2) ** 2 * p1
                    + PI**2 * p1 * p2 + PI**2 * p2**2
                    + bi**2 + bj**2 - 2 * bi * bj + 4 * bi * bj * p1)

    m.obj = pyo.Objective(expr=sum(smooth(e) for e in g.edges)
                          + squared_stroke_and_beta_terms(m, g, o["strokes"]))
    return m


_CUBIC = ("its objective has the trilinear terms beta_i beta_j p1_ij of (9), which only the "
          ".nl format can hold")
FORMULATION = register(Formulation(
    name="minlp_cubic", summary="nonconvex MINLP (9), p = p1 + 2 p2",
    model_class=ModelClass.MINLP, objective_energy="E_angle", exact_for_e_angle=True,
    options={"jump_bounds": JUMP_BOUNDS, "strokes": STROKES}, build=build,
    refuses={"mps": _CUBIC, "lp": _CUBIC},
    bounds_e_angle=True, arrays=build_cubic, arrays_formats=("nl",),
))
