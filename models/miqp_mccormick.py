"""``miqp_mccormick``: the convex MINLP of the paper, section 4.

Formulation ``minlp_l1`` with the product p1_ij beta_i replaced by z_ij and the McCormick
inequalities

    z_ij >= -pi/4                                   (26)   [hull: z_ij >= -(pi/4) p1_ij]
    z_ij <= beta_i - (pi/4) p1_ij + pi/4            (27)
    z_ij <= (pi/4) p1_ij                            (28)
    z_ij >= beta_i + (pi/4) p1_ij - pi/4            (29)

so (16), (17) become t_ij >= +-(beta_i - 2 z_ij - beta_j); strokes and beta terms stay
quadratic: a convex MIQP. With the paper's (26) it is a relaxation (p1 = 0 lets z < 0); with
``mccormick="hull"`` the four inequalities force z = p1 beta at every integer p1.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import pyomo.environ as pyo

from bendbench.ground.instance import Instance

from .arrays import build_mccormick
from .common import (
    JUMP_BOUNDS,
    MCCORMICK,
    STROKES,
    Formulation,
    ModelClass,
    add_l1_mccormick_smoothness,
    base_model,
    register,
    resolve_options,
    squared_stroke_and_beta_terms,
)


def build(inst: Instance, options: Mapping[str, Any] | None = None) -> pyo.ConcreteModel:
    """The convex MIQP of ``inst``; options ``mccormick``, ``jump_bounds``, ``strokes``."""
    o = resolve_options(FORMULATION, options)
    m, g = base_model(inst, FORMULATION.name)
    smooth = add_l1_mccormick_smoothness(m, g, o)
    m.obj = pyo.Objective(expr=smooth + squared_stroke_and_beta_terms(m, g, o["strokes"]))
    return m


FORMULATION = register(Formulation(
    name="miqp_mccormick", summary="convex MIQP: minlp_l1 with McCormick z = p1 beta (26)-(29)",
    model_class=ModelClass.CONVEX_MIQP, objective_energy="E_mixed",
    exact_for_e_angle=False,
    options={"mccormick": MCCORMICK, "jump_bounds": JUMP_BOUNDS, "strokes": STROKES},
    build=build, arrays=build_mccormick,
    relaxed_if=(("mccormick", "paper"),),
))
