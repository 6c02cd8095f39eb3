"""``milp``: the MILP of the paper, section 5.

    min  sum_E 2 (s_ij + t_ij) + sum_S w_i gamma_i + w_beta sum_I psi_i
    s.t. s_ij >= +-(alpha_i - alpha_j + pi/2 (p1_ij + 2 p2_ij))        (14), (15)
         t_ij >= +-(beta_i - 2 z_ij - beta_j)                          (16), (17) with z
         gamma_i >= +-(alpha_i + beta_i - theta_i)                     (22), (23)
         psi_i >= +-beta_i                                             (24), (25)
         McCormick (26)-(29) for z_ij = p1_ij beta_i  [hull: (26) is z_ij >= -(pi/4) p1_ij]
         box (1), (2); p1 binary, p2 integer

At integer p with the hull inequalities, z = p1 beta exactly and the objective at tight
auxiliaries is E_L1; with the paper's (26) it is a relaxation of that.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import pyomo.environ as pyo

from bendbench.ground.instance import Instance

from .arrays import build_milp
from .common import (
    JUMP_BOUNDS,
    MCCORMICK,
    STROKES,
    Formulation,
    ModelClass,
    add_l1_mccormick_smoothness,
    base_model,
    l1_stroke_and_beta_terms,
    register,
    resolve_options,
)


def build(inst: Instance, options: Mapping[str, Any] | None = None) -> pyo.ConcreteModel:
    """The MILP of ``inst``; options ``mccormick``, ``jump_bounds``, ``strokes``."""
    o = resolve_options(FORMULATION, options)
    m, g = base_model(inst, FORMULATION.name)
    smooth = add_l1_mccormick_smoothness(m, g, o)
    m.obj = pyo.Objective(expr=smooth + l1_stroke_and_beta_terms(m, g, o["strokes"]))
    return m


FORMULATION = register(Formulation(
    name="milp", summary="MILP of section 5 (1-norm everywhere, McCormick z)",
    model_class=ModelClass.MILP, objective_energy="E_L1", exact_for_e_angle=False,
    options={"mccormick": MCCORMICK, "jump_bounds": JUMP_BOUNDS, "strokes": STROKES},
    build=build, arrays=build_milp,
    relaxed_if=(("mccormick", "paper"),),
))
