"""``miqp_gauge``: ``miqp_exact`` with the gauge fixed on a spanning forest
(models/FORMULATIONS.md, "Gauge").

Off the strokes, the box 0 <= alpha <= pi/2 of (1) is a choice of gauge
(:mod:`bendbench.ground.gauge`): shifting alpha_c by k pi/2, negating beta_c when k is odd
and moving the jumps of c's edges by -+k changes no term of (9). This model fixes the gauge
differently: on the breadth-first forest grown from the stroke pixels
(:func:`bendbench.ground.gauge.forest`), every tree edge has p = 0 and no jump variables, the
pixels off the strokes (but the root of a part without strokes) have alpha unboxed, and only
the other edges (one per independent cycle of the grid graph) keep p = p1 + 2 p2 with hull
McCormick z = p1 beta_i, as in ``miqp_exact``:

    min sum_T 2 [(alpha_i - alpha_j)^2 + (beta_i - beta_j)^2]
      + sum_N 2 [(alpha_i - alpha_j + pi/2 (p1 + 2 p2))^2 + (beta_i - 2 z_ij - beta_j)^2]
      + sum_S w_i (alpha_i + beta_i - theta_i)^2 + w_beta sum_I beta_i^2.

Every point of ``miqp_exact`` maps to one of this model with the same energy
(:func:`~bendbench.ground.gauge.to_forest_gauge`) and back
(:func:`~bendbench.ground.gauge.to_box`), so the optima agree. Bounds that replace the
box, valid for every point with E_angle <= U (``upper_bound``; by default the energy of the
jumps-0 polish, a feasible point, so U >= the optimum):

- the residual r_ij = alpha_i - alpha_j + pi/2 p_ij of an edge is the same in every gauge,
  and moving p_ij by 2 keeps the beta term (same parity) while the nearest p of a parity has
  |r_ij| <= pi/2: some optimum has |r_ij| <= pi/2 on every edge (the argument behind
  ``miqp_exact``'s tight jumps); each edge's term alone is at most U, so |r_ij| <= s too, with
  s = sqrt(U / 2). Hence -c <= r_ij <= c, c = min(pi/2, s), on every edge: r_ij is a
  variable of the model (r_ij = alpha_i - alpha_j + pi/2 p_ij, a linear constraint) with
  those bounds, and the objective squares r_ij;
- along the tree path from its root (in the box) to c, d_c edges with p = 0 give
  |alpha_c - alpha_root| <= min(d_c c, sqrt(d_c U / 2)) (the second by Cauchy-Schwarz on
  sum 2 r^2 <= U), which bounds alpha_c around [0, pi/2];
- on a cycle edge, those alpha bounds and c bound pi/2 p, so p1 + 2 p2 in [p_lo, p_hi].

A given ``upper_bound`` below the optimum would cut the optimum off: a solver's bound on this
model bounds min E_angle only when the model's point has E_angle <= U, which the verification
checks (``Formulation.bound_valid_below``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import pyomo.environ as pyo

from bendbench.ground.instance import Instance
from bendbench.ground.options import AUTO, AutoOr, Number, Option

from .arrays_gauge import build_gauge
from .common import (
    PI,
    STROKES,
    Formulation,
    Grid,
    ModelClass,
    add_stroke_choice,
    file_model_name,
    register,
    resolve_options,
    second_end,
    squared_stroke_and_beta_terms,
)
from .gauge_bounds import gauge_bounds

UPPER_BOUND = Option("upper_bound", AUTO, AutoOr(Number(float, lo=0.0, lo_open=True), 0.0),
                     "U: an E_angle some point reaches (auto, the default: the jumps-0 "
                     "polish's; 0, as earlier versions wrote auto, reads as auto); bounds and "
                     "cuts hold for points with E_angle <= U")


def build(inst: Instance, options: Mapping[str, Any] | None = None) -> pyo.ConcreteModel:
    """The gauge-fixed exact MIQP of ``inst``; options ``strokes``, ``upper_bound``."""
    o = resolve_options(FORMULATION, options)
    gb = gauge_bounds(inst, o["upper_bound"])
    U, s, f, lo, hi = gb.U, gb.s, gb.forest, gb.lo, gb.hi
    g = Grid.of(inst)
    pix = {c: k for k, c in enumerate(g.pixels)}
    tree = [e for k, e in enumerate(g.edges) if f.tree[k]]
    cyc = [e for k, e in enumerate(g.edges) if not f.tree[k]]
    m = pyo.ConcreteModel(name=file_model_name(f"{FORMULATION.name}:{inst.name}"))
    m.P = pyo.Set(initialize=g.pixels, dimen=2, ordered=True)
    m.E = pyo.Set(initialize=g.edges, dimen=3, ordered=True)
    m.T = pyo.Set(initialize=tree, dimen=3, ordered=True)
    m.N = pyo.Set(initialize=cyc, dimen=3, ordered=True)
    m.S = pyo.Set(initialize=g.strokes, dimen=2, ordered=True)
    m.alpha = pyo.Var(m.P, bounds=lambda m, *c: (float(lo[pix[c]]), float(hi[pix[c]])))
    m.beta = pyo.Var(m.P, bounds=(-PI / 4, PI / 4))
    m.w_beta = inst.w_beta
    m.gauge_forest = True  # set_point maps a box point into this gauge

    rng = {e: (int(a), int(b)) for e, a, b in zip(cyc, gb.p_lo.tolist(), gb.p_hi.tolist(),
                                                   strict=True)}
    m.p1 = pyo.Var(m.N, domain=pyo.Binary)
    m.p2 = pyo.Var(m.N, domain=pyo.Integers,
                   bounds=lambda m, *e: (math.ceil((rng[e][0] - 1) / 2),
                                         math.floor(rng[e][1] / 2)))
    m.p_lo = pyo.Constraint(m.N, rule=lambda m, *e: m.p1[e] + 2 * m.p2[e] >= rng[e][0])
    m.p_hi = pyo.Constraint(m.N, rule=lambda m, *e: m.p1[e] + 2 * m.p2[e] <= rng[e][1])
    m.z = pyo.Var(m.N, bounds=(-PI / 4, PI / 4))
    m.mc26 = pyo.Constraint(m.N, rule=lambda m, *e: m.z[e] >= -(PI / 4) * m.p1[e])
    m.mc27 = pyo.Constraint(m.N, rule=lambda m, *e: m.z[e] <= m.beta[e[1:]]
                            - (PI / 4) * m.p1[e] + PI / 4)
    m.mc28 = pyo.Constraint(m.N, rule=lambda m, *e: m.z[e] <= (PI / 4) * m.p1[e])
    m.mc29 = pyo.Constraint(m.N, rule=lambda m, *e: m.z[e] >= m.beta[e[1:]]
                            + (PI / 4) * m.p1[e] - PI / 4)
    add_stroke_choice(m, g, o["strokes"])

    def a_res(m: pyo.ConcreteModel, e: tuple[str, int, int]) -> Any:
        d = m.alpha[e[1:]] - m.alpha[second_end(e)]
        return d + (PI / 2) * (m.p1[e] + 2 * m.p2[e]) if e in m.N else d

    def b_res(m: pyo.ConcreteModel, e: tuple[str, int, int]) -> Any:
        d = m.beta[e[1:]] - m.beta[second_end(e)]
        return d - 2 * m.z[e] if e in m.N else d

    # r_ij = alpha_i - alpha_j + pi/2 p_ij as a variable in [-c, c] (the cuts as its bounds):
    # the objective then squares continuous variables only, with no product of a jump and an
    # unboxed alpha (CPLEX linearises such products from the variables' bounds, which are
    # wide here: with (alpha_i - alpha_j + pi/2 p)^2 written out its root bound on
    # ellipse-5-s1 was -483)
    m.r = pyo.Var(m.E, bounds=(-s, s))
    m.r_def = pyo.Constraint(m.E, rule=lambda m, *e: m.r[e] == a_res(m, e))
    m.obj = pyo.Objective(expr=sum(2 * (m.r[e] ** 2 + b_res(m, e) ** 2) for e in g.edges)
                          + squared_stroke_and_beta_terms(m, g, o["strokes"]))
    m.upper_bound = U
    return m


FORMULATION = register(Formulation(
    name="miqp_gauge", summary="exact convex MIQP of (9) with the gauge fixed on a spanning "
    "forest: jumps only on cycle edges, alpha unboxed off the strokes",
    model_class=ModelClass.CONVEX_MIQP, objective_energy="E_angle", exact_for_e_angle=True,
    options={"strokes": STROKES, "upper_bound": UPPER_BOUND},
    build=build, arrays=build_gauge, arrays_formats=("nl", "mps", "lp"),
    bounds_e_angle=True, gauge_free=True, bound_valid_below="upper_bound",
))
