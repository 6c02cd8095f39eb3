"""``minlp_l1``: the 1-norm MINLP (10)-(17) of the paper, section 3.

    min  sum_E 2 (s_ij + t_ij) + sum_S w_i (alpha_i + beta_i - theta_i)^2 + w_beta sum_I beta_i^2
    s.t. s_ij >=  alpha_i - alpha_j + pi/2 (p1_ij + 2 p2_ij)          (14)
         s_ij >= -alpha_i + alpha_j - pi/2 (p1_ij + 2 p2_ij)          (15)
         t_ij >=  (1 - 2 p1_ij) beta_i - beta_j                       (16)
         t_ij >=  (-1 + 2 p1_ij) beta_i + beta_j                      (17)
         box (1), (2); p1 binary, p2 integer (7)

The only nonlinearity is the bilinear product p1_ij beta_i in (16), (17): a nonconvex MIQCP.
``fully_l1=True`` is the variant (18)-(25): gamma_i >= |alpha_i + beta_i - theta_i| and
psi_i >= |beta_i| replace the squared stroke and beta terms by sum_S w_i gamma_i and
w_beta sum_I psi_i. At integer p with s, t (gamma, psi) at their tight values the objective is
the mixed energy (1-norm smoothness, squared strokes and beta), or E_L1 when fully 1-norm.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import pyomo.environ as pyo

from bendbench.ground.instance import Instance

from .arrays import build_minlp_l1
from .common import (
    FULLY_L1,
    JUMP_BOUNDS,
    STROKES,
    Formulation,
    ModelClass,
    add_alpha_epigraph,
    add_jumps,
    add_stroke_choice,
    base_model,
    l1_stroke_and_beta_terms,
    register,
    resolve_options,
    second_end,
    squared_stroke_and_beta_terms,
)


def build(inst: Instance, options: Mapping[str, Any] | None = None) -> pyo.ConcreteModel:
    """The model (10)-(17) of ``inst``; options ``jump_bounds``, ``strokes``, ``fully_l1``."""
    o = resolve_options(FORMULATION, options)
    m, g = base_model(inst, FORMULATION.name)
    add_jumps(m, o["jump_bounds"])
    add_stroke_choice(m, g, o["strokes"])
    add_alpha_epigraph(m)
    m.t = pyo.Var(m.E)
    m.c16 = pyo.Constraint(m.E, rule=lambda m, *e: m.t[e] >= (1 - 2 * m.p1[e]) * m.beta[e[1:]]
                           - m.beta[second_end(e)])
    m.c17 = pyo.Constraint(m.E, rule=lambda m, *e: m.t[e] >= (-1 + 2 * m.p1[e]) * m.beta[e[1:]]
                           + m.beta[second_end(e)])
    rest = (l1_stroke_and_beta_terms(m, g, o["strokes"]) if o["fully_l1"]
            else squared_stroke_and_beta_terms(m, g, o["strokes"]))
    m.obj = pyo.Objective(expr=sum(2 * (m.s[e] + m.t[e]) for e in g.edges) + rest)
    return m


FORMULATION = register(Formulation(
    name="minlp_l1", summary="1-norm MINLP (10)-(17), bilinear p1 beta in (16), (17)",
    model_class=ModelClass.NONCONVEX_MIQCP, objective_energy="E_mixed",
    exact_for_e_angle=False,
    options={"jump_bounds": JUMP_BOUNDS, "strokes": STROKES, "fully_l1": FULLY_L1},
    build=build, arrays=build_minlp_l1, arrays_formats=("arrays", "nl", "mps", "lp"),
    objective_energy_if=(("fully_l1", True, "E_L1"),),
))
