"""``miqp_exact``: the exact convex MIQP reformulation of (9) (models/FORMULATIONS.md).

With z_ij = p1_ij beta_i enforced exactly by the hull McCormick inequalities

    z_ij >= -(pi/4) p1_ij,  z_ij <= beta_i - (pi/4) p1_ij + pi/4,
    z_ij <= (pi/4) p1_ij,   z_ij >= beta_i + (pi/4) p1_ij - pi/4,

((1 - 2 p1) beta_i - beta_j)^2 = (beta_i - 2 z_ij - beta_j)^2, so (9) becomes

    min sum_E 2 [(alpha_i - alpha_j + pi/2 (p1 + 2 p2))^2 + (beta_i - 2 z_ij - beta_j)^2]
        + sum_S w_i (alpha_i + beta_i - theta_i)^2 + w_beta sum_I beta_i^2

a sum of squares of affine functions: a convex MIQP with the optimum of ``minlp_cubic``.
``mccormick="paper"`` (the paper's (26)) turns it into a relaxation, for comparison.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import pyomo.environ as pyo

from bendbench.ground.instance import Instance

from .arrays import build_miqp
from .common import (
    JUMP_BOUNDS,
    MCCORMICK_HULL,
    STROKES,
    Formulation,
    ModelClass,
    add_jumps,
    add_mccormick,
    add_stroke_choice,
    alpha_residual,
    base_model,
    beta_residual_z,
    register,
    resolve_options,
    squared_stroke_and_beta_terms,
)


def build(inst: Instance, options: Mapping[str, Any] | None = None) -> pyo.ConcreteModel:
    """The exact convex MIQP of ``inst``; options ``mccormick``, ``jump_bounds``, ``strokes``."""
    o = resolve_options(FORMULATION, options)
    m, g = base_model(inst, FORMULATION.name)
    add_jumps(m, o["jump_bounds"])
    add_stroke_choice(m, g, o["strokes"])
    add_mccormick(m, o["mccormick"])
    m.obj = pyo.Objective(expr=sum(2 * (alpha_residual(m, e) ** 2 + beta_residual_z(m, e) ** 2)
                                   for e in g.edges)
                          + squared_stroke_and_beta_terms(m, g, o["strokes"]))
    return m


FORMULATION = register(Formulation(
    name="miqp_exact", summary="exact convex MIQP of (9): squares, hull McCormick z = p1 beta",
    model_class=ModelClass.CONVEX_MIQP, objective_energy="E_angle", exact_for_e_angle=True,
    options={"mccormick": MCCORMICK_HULL, "jump_bounds": JUMP_BOUNDS, "strokes": STROKES},
    build=build, arrays=build_miqp,
    bounds_e_angle=True, relaxed_if=(("mccormick", "paper"),),
))
