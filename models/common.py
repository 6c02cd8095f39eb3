"""What every formulation shares: index sets, variables, the McCormick block, stroke terms,
option validation, the registry, the file writer with its column map, and model statistics.

Index sets. P: free pixels (x, y). E: edges (d, x, y) with d in {"right", "up"} and first end
(x, y); the second end is (x+1, y) or (x, y+1). S: stroke pixels (x, y). Variable and
constraint names in written files are ``NAME_INDEX`` with the index joined by ``_``:
``alpha_3_4``, ``p1_right_3_4``, ``c14_up_0_2``; constraints carry the paper's equation number.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pyomo.environ as pyo
from pyomo.core.expr import PowExpression, ProductExpression, SumExpression
from pyomo.core.expr.visitor import identify_variables

from bendbench.ground import colmap
from bendbench.ground.colmap import FILE_FORMATS, OBJECTIVE_FORMS
from bendbench.ground.energy import best_stroke_choice, second_theta
from bendbench.ground.errors import FormatError
from bendbench.ground.gauge import box_to_forest
from bendbench.ground.instance import Instance
from bendbench.ground.jsonio import atomic_write_with
from bendbench.ground.options import ModelClass, Option, Options, choice, resolve

PI = math.pi


MCCORMICK = choice("mccormick", ("paper", "hull"), "paper",
                   "paper: (26) z >= -pi/4; hull: the convex-hull facet z >= -(pi/4) p1")
MCCORMICK_HULL = choice("mccormick", ("paper", "hull"), "hull", MCCORMICK.description)
JUMP_BOUNDS = choice("jump_bounds", ("free", "tight"), "free",
                     "free: p2 integer unbounded (the paper); tight: p2 in {-1, 0}, p1 + p2 >= 0")
STROKES = choice("strokes", ("first", "either"), "first",
                 "first: the seed's (5), aligned with alpha + beta; either: each stroke pixel "
                 "picks its direction with a binary q (hull McCormick on q beta)")
FULLY_L1 = choice("fully_l1", (False, True), False,
                  "also 1-norm strokes and beta terms, (18)-(25)")


@dataclass(frozen=True)
class Formulation:
    """A registered formulation.

    Attributes:
        name: registry key.
        summary: one line.
        model_class: what a solver must accept to solve it.
        objective_energy: the energy its objective equals at a point with integer p and tight
            auxiliaries ("E_angle", "E_L1" or "E_mixed"), with its default options.
        exact_for_e_angle: whether its optimum is the optimum of E_angle, given its default
            options.
        options: option name -> Option.
        build: the module's build function.
        refuses: file format -> reason it cannot hold the model.
        bounds_e_angle: whether a global solver's proven bound is a lower bound on min E_angle
            whatever the options (the exact models and their relaxations).
        fixed_jumps: whether the model takes its jumps from a given solution (no jump
            columns); a solver's bound then bounds E_angle with those jumps only.
        objective_energy_if: (option, value, energy) triples: with that option value the
            objective equals that energy instead.
        relaxed_if: (option, value) pairs that make the model a relaxation, whose objective at
            a point may lie below the point's energy (never above).
        gauge_free: whether alpha is unboxed off the strokes (the gauge fixed otherwise,
            :mod:`bendbench.ground.gauge`): a point read from its columns is mapped into the
            box (1) before it is checked.
        bound_valid_below: an option U such that a solver's bound bounds min E_angle only if
            the model's point has E_angle <= U (the model holds only such points).
        arrays: the vectorised builder's function of the same model
            (:mod:`bendbench.models.arrays`; called with the instance, the name, the jumps
            of a fixed-jump model and the resolved options), None where it has none.
    """

    name: str
    summary: str
    model_class: ModelClass
    objective_energy: str
    exact_for_e_angle: bool
    options: dict[str, Option]
    build: Callable[..., pyo.ConcreteModel]
    refuses: dict[str, str] = field(default_factory=dict)
    bounds_e_angle: bool = False
    fixed_jumps: bool = False
    objective_energy_if: tuple[tuple[str, Any, str], ...] = ()
    relaxed_if: tuple[tuple[str, Any], ...] = ()
    gauge_free: bool = False
    bound_valid_below: str | None = None
    arrays: Callable[..., Any] | None = None

    @property
    def builders(self) -> tuple[str, ...]:
        """The builders that make this model: ``pyomo`` always, ``arrays`` when declared."""
        return ("pyomo", "arrays") if self.arrays is not None else ("pyomo",)

    def energy_of_objective(self, options: Mapping[str, Any]) -> str:
        """The energy the objective equals at a tight integer point, with ``options``."""
        for key, value, energy in self.objective_energy_if:
            if options.get(key) == value:
                return energy
        return self.objective_energy

    def is_relaxation(self, options: Mapping[str, Any]) -> bool:
        """Whether ``options`` make the model a relaxation of the energy it names."""
        return any(options.get(k) == v for k, v in self.relaxed_if)


FORMULATIONS: dict[str, Formulation] = {}


def register(f: Formulation) -> Formulation:
    """Add ``f`` to the registry; a duplicate name is refused."""
    if f.name in FORMULATIONS:
        raise ValueError(f"formulation {f.name!r} is registered twice")
    FORMULATIONS[f.name] = f
    return f


def get_formulation(name: str) -> Formulation:
    """The registered formulation ``name``, or a FormatError listing the known ones."""
    if name not in FORMULATIONS:
        raise FormatError(f"unknown formulation {name!r}; known: {', '.join(FORMULATIONS)}",
                          "--formulation")
    return FORMULATIONS[name]


def resolve_options(f: Formulation, options: Mapping[str, Any] | None) -> Options:
    """Validate ``options`` for ``f`` and fill in defaults (:func:`bendbench.ground.options.
    resolve`); bad input raises FormatError."""
    return resolve(f.options, options, f"formulation {f.name}")


def make(f: Formulation, inst: Instance, options: Mapping[str, Any] | None = None,
         solution: Any = None) -> pyo.ConcreteModel:
    """The Pyomo model of ``f`` on ``inst`` with ``options`` (resolved here unless they already
    are); ``solution`` (a :class:`bendbench.ground.solution.Solution`) gives the jumps of a
    formulation with fixed jumps, which no other formulation takes."""
    o = resolve_options(f, options)
    if f.fixed_jumps:
        return f.build(inst, o, solution)
    if solution is not None:
        raise FormatError(no_solution_for(f), "--solution")
    return f.build(inst, o)


def no_solution_for(f: Formulation) -> str:
    """Why ``f`` takes no solution: only the formulations with fixed jumps do (named)."""
    fixed = ", ".join(n for n, g in FORMULATIONS.items() if g.fixed_jumps)
    return f"only {fixed} (fixed jumps) takes a solution, not {f.name}"


# ---- index sets ---------------------------------------------------------------------------------
@dataclass(frozen=True)
class Grid:
    """Index sets of an instance (all lists in row-major order, y then x)."""

    pixels: list[tuple[int, int]]
    edges: list[tuple[str, int, int]]
    strokes: list[tuple[int, int]]
    theta: dict[tuple[int, int], float]
    theta2: dict[tuple[int, int], float]
    weight: dict[tuple[int, int], float]

    @staticmethod
    def of(inst: Instance) -> Grid:
        """The index sets of ``inst``."""
        ys, xs = np.nonzero(inst.mask)
        pixels = list(zip(xs.tolist(), ys.tolist(), strict=True))
        edges = []
        for d, e in (("right", inst.right_edges), ("up", inst.up_edges)):
            ey, ex = np.nonzero(e)
            edges += [(d, x, y) for x, y in zip(ex.tolist(), ey.tolist(), strict=True)]
        order = np.lexsort((inst.stroke_x, inst.stroke_y))
        sx, sy = inst.stroke_x[order].tolist(), inst.stroke_y[order].tolist()
        strokes = list(zip(sx, sy, strict=True))
        th = inst.theta[order]
        return Grid(pixels, edges, strokes,
                    dict(zip(strokes, th.tolist(), strict=True)),
                    dict(zip(strokes, second_theta(th).tolist(), strict=True)),
                    dict(zip(strokes, inst.weight[order].tolist(), strict=True)))


def second_end(e: tuple[str, int, int]) -> tuple[int, int]:
    """The second end (j) of edge e = (d, x, y)."""
    d, x, y = e
    return (x + 1, y) if d == "right" else (x, y + 1)


# ---- building blocks ----------------------------------------------------------------------------
def base_model(inst: Instance, name: str) -> tuple[pyo.ConcreteModel, Grid]:
    """A model with the sets P, E, S and the cross variables alpha, beta in the box (1), (2)."""
    g = Grid.of(inst)
    m = pyo.ConcreteModel(name=file_model_name(f"{name}:{inst.name}"))
    m.P = pyo.Set(initialize=g.pixels, dimen=2, ordered=True)
    m.E = pyo.Set(initialize=g.edges, dimen=3, ordered=True)
    m.S = pyo.Set(initialize=g.strokes, dimen=2, ordered=True)
    m.alpha = pyo.Var(m.P, bounds=(0.0, PI / 2))
    m.beta = pyo.Var(m.P, bounds=(-PI / 4, PI / 4))
    m.w_beta = inst.w_beta
    return m, g


def add_jumps(m: pyo.ConcreteModel, jump_bounds: str) -> None:
    """p = p1 + 2 p2 (7): p1 binary, p2 integer; ``tight``: p2 in {-1, 0} and p1 + p2 >= 0."""
    m.p1 = pyo.Var(m.E, domain=pyo.Binary)
    if jump_bounds == "tight":
        m.p2 = pyo.Var(m.E, domain=pyo.Integers, bounds=(-1, 0))
        m.jump_tight = pyo.Constraint(m.E, rule=lambda m, *e: m.p1[e] + m.p2[e] >= 0)
    else:
        m.p2 = pyo.Var(m.E, domain=pyo.Integers)


def jump(m: pyo.ConcreteModel, e: tuple[str, int, int]) -> Any:
    """The expression p1 + 2 p2 of edge e."""
    return m.p1[e] + 2 * m.p2[e]


def alpha_residual(m: pyo.ConcreteModel, e: tuple[str, int, int]) -> Any:
    """alpha_i - alpha_j + pi/2 (p1 + 2 p2) for edge e = (i, j)."""
    i, j = e[1:], second_end(e)
    return m.alpha[i] - m.alpha[j] + (PI / 2) * jump(m, e)


def add_mccormick(m: pyo.ConcreteModel, mccormick: str) -> None:
    """z_ij standing for p1_ij beta_i, with (26)-(29); ``hull`` replaces (26) by its facet.
    z carries the bounds [-pi/4, pi/4] that (26)-(29) imply (z <= pi/4 p1 <= pi/4, z >= -pi/4
    or -pi/4 p1): the same feasible set, but a solver's bound-based heuristics (SCIP's trivial
    heuristic, which puts every column at a bound) have them before presolve."""
    m.z = pyo.Var(m.E, bounds=(-PI / 4, PI / 4))

    def c26(m: pyo.ConcreteModel, *e: Any) -> Any:
        if mccormick == "hull":
            return m.z[e] >= -(PI / 4) * m.p1[e]
        return m.z[e] >= -PI / 4

    m.mc26 = pyo.Constraint(m.E, rule=c26)
    m.mc27 = pyo.Constraint(m.E, rule=lambda m, *e: m.z[e] <= m.beta[e[1:]]
                            - (PI / 4) * m.p1[e] + PI / 4)
    m.mc28 = pyo.Constraint(m.E, rule=lambda m, *e: m.z[e] <= (PI / 4) * m.p1[e])
    m.mc29 = pyo.Constraint(m.E, rule=lambda m, *e: m.z[e] >= m.beta[e[1:]]
                            + (PI / 4) * m.p1[e] - PI / 4)


def beta_residual_z(m: pyo.ConcreteModel, e: tuple[str, int, int]) -> Any:
    """beta_i - 2 z_ij - beta_j, which is ((1 - 2 p1) beta_i - beta_j) when z = p1 beta_i."""
    return m.beta[e[1:]] - 2 * m.z[e] - m.beta[second_end(e)]


def add_stroke_choice(m: pyo.ConcreteModel, g: Grid, strokes: str) -> None:
    """For ``strokes="either"``: binary q_s and y_s = q_s beta_s under hull McCormick."""
    if strokes != "either":
        return
    m.q = pyo.Var(m.S, domain=pyo.Binary)
    m.y = pyo.Var(m.S, bounds=(-PI / 4, PI / 4))  # implied by mq26-mq29, as z's
    m.mq26 = pyo.Constraint(m.S, rule=lambda m, *s: m.y[s] >= -(PI / 4) * m.q[s])
    m.mq27 = pyo.Constraint(m.S, rule=lambda m, *s: m.y[s] <= m.beta[s] - (PI / 4) * m.q[s]
                            + PI / 4)
    m.mq28 = pyo.Constraint(m.S, rule=lambda m, *s: m.y[s] <= (PI / 4) * m.q[s])
    m.mq29 = pyo.Constraint(m.S, rule=lambda m, *s: m.y[s] >= m.beta[s] + (PI / 4) * m.q[s]
                            - PI / 4)


def stroke_residual(m: pyo.ConcreteModel, g: Grid, s: tuple[int, int], strokes: str) -> Any:
    """The stroke residual at s: alpha + beta - theta (5), plus for ``either``
    q (pi/2 - (theta2 - theta)) - 2 y, which is the second direction's residual when q = 1."""
    r = m.alpha[s] + m.beta[s] - g.theta[s]
    if strokes == "either":
        r = r + (PI / 2 - (g.theta2[s] - g.theta[s])) * m.q[s] - 2 * m.y[s]
    return r


def squared_stroke_and_beta_terms(m: pyo.ConcreteModel, g: Grid, strokes: str) -> Any:
    """w_strokes E_strokes + w_beta E_beta with squares, (5) and (6)."""
    return (sum(g.weight[s] * stroke_residual(m, g, s, strokes) ** 2 for s in g.strokes)
            + m.w_beta * sum(m.beta[i] ** 2 for i in g.pixels))


def l1_stroke_and_beta_terms(m: pyo.ConcreteModel, g: Grid, strokes: str) -> Any:
    """The 1-norm terms (20), (21) with gamma_s, psi_i and their constraints (22)-(25)."""
    m.gamma = pyo.Var(m.S)
    m.psi = pyo.Var(m.P)
    m.c22 = pyo.Constraint(m.S, rule=lambda m, *s: m.gamma[s] >= stroke_residual(m, g, s, strokes))
    m.c23 = pyo.Constraint(m.S, rule=lambda m, *s: m.gamma[s]
                           >= -stroke_residual(m, g, s, strokes))
    m.c24 = pyo.Constraint(m.P, rule=lambda m, *i: m.psi[i] >= m.beta[i])
    m.c25 = pyo.Constraint(m.P, rule=lambda m, *i: m.psi[i] >= -m.beta[i])
    return (sum(g.weight[s] * m.gamma[s] for s in g.strokes)
            + m.w_beta * sum(m.psi[i] for i in g.pixels))


def add_alpha_epigraph(m: pyo.ConcreteModel) -> None:
    """s_ij >= |alpha_i - alpha_j + pi/2 p_ij|, (11), (14), (15)."""
    m.s = pyo.Var(m.E)
    m.c14 = pyo.Constraint(m.E, rule=lambda m, *e: m.s[e] >= alpha_residual(m, e))
    m.c15 = pyo.Constraint(m.E, rule=lambda m, *e: m.s[e] >= -alpha_residual(m, e))


def add_l1_mccormick_smoothness(m: pyo.ConcreteModel, g: Grid, o: dict[str, Any]) -> Any:
    """The 1-norm smoothness of section 4 and 5: jumps (7), stroke choice, s with (14), (15),
    z with McCormick (26)-(29), t >= +-(beta_i - 2 z_ij - beta_j) for (16), (17).

    Returns the expression sum_E 2 (s_ij + t_ij).
    """
    add_jumps(m, o["jump_bounds"])
    add_stroke_choice(m, g, o["strokes"])
    add_alpha_epigraph(m)
    add_mccormick(m, o["mccormick"])
    m.t = pyo.Var(m.E)
    m.c16 = pyo.Constraint(m.E, rule=lambda m, *e: m.t[e] >= beta_residual_z(m, e))
    m.c17 = pyo.Constraint(m.E, rule=lambda m, *e: m.t[e] >= -beta_residual_z(m, e))
    return sum(2 * (m.s[e] + m.t[e]) for e in g.edges)


# ---- the epigraph form of .nl files ----------------------------------------------------------


def _degree(e: Any) -> int | None:
    """The polynomial degree of an expression (0 for a number, None if not a polynomial)."""
    return e.polynomial_degree() if hasattr(e, "polynomial_degree") else 0


def _variable(e: Any) -> bool:
    return hasattr(e, "is_potentially_variable") and e.is_potentially_variable()


def _is_square(e: Any) -> bool:
    return isinstance(e, PowExpression) and not _variable(e.args[1]) \
        and pyo.value(e.args[1]) == 2


def _linear(e: Any) -> bool:
    return _degree(e) in (0, 1)


def _terms(expr: Any, coef: float = 1.0) -> list[tuple[float, Any]]:
    """``expr`` as a sum of (coefficient, term): sums split, a positive constant times a sum
    of squares and linear parts distributed over it (2 [(..)^2 + (..)^2] gives two squares);
    any other product stays one term (the cubic model's edge block, whose bilinear parts
    have either sign, is one term: its whole value is a sum of squares)."""
    if isinstance(expr, SumExpression):
        return [t for a in expr.args for t in _terms(a, coef)]
    if isinstance(expr, ProductExpression):
        k, e = expr.args
        if _variable(k):
            k, e = e, k
        if not _variable(k):
            c = coef * float(pyo.value(k))
            if c > 0 and isinstance(e, SumExpression) and all(
                    _is_square(a) or _linear(a) for a in e.args):
                return _terms(e, c)
            return [(c, e)]
    return [(coef, expr)]


def epigraph_form(m: pyo.ConcreteModel, on: bool) -> None:
    """Switch ``m`` between its own objective and the epigraph form (in place; idempotent).

    The epigraph form is MINLPLib's habit: one variable ``epi_k`` per nonlinear term of the
    objective (each square of (9)'s sum of squares; an edge block of the cubic (9)), a row
    ``epidef_k``: term_k - epi_k <= 0, and the linear objective sum_k c_k epi_k plus the
    objective's linear part. With every c_k > 0 the minimum, and the objective at a point whose
    epi_k equal their terms, are the model's own: the file states the same model, while a
    solver sees small nonlinear rows instead of one dense nonlinear objective (SCIP checks the
    curvature of that one with a dense eigenvalue decomposition; results/scip_input.md). Off,
    the epigraph parts are deactivated and ``obj`` is active again (a model written as .nl
    and then as .lp keeps its quadratic objective in the .lp).
    """
    if not hasattr(m, "epi"):
        if not on:
            return
        terms = _terms(m.obj.expr)
        nonlin = [(c, e) for c, e in terms if not _linear(e)]
        linear = sum(c * e for c, e in terms if _linear(e))
        if any(c <= 0 for c, _ in nonlin):
            raise ValueError("epigraph form needs positive coefficients on nonlinear terms")
        m.EPI = pyo.RangeSet(0, len(nonlin) - 1)
        # epi_k >= 0: every term is nonnegative at the model's feasible points (a square; the
        # cubic's edge block, a sum of two squares once p1 is 0 or 1), and a solver without
        # that bound has none on the epigraph of a nonconvex term (SCIP reported a dual bound
        # of -1e20 on the 2x2 cubic with p2 free)
        m.epi = pyo.Var(m.EPI, bounds=(0, None))
        # the term inline, not a named Expression: those become .nl "common expressions",
        # which SHOT's reader refuses ("unsupported: common expression")
        m.epidef = pyo.Constraint(m.EPI, rule=lambda m, k: nonlin[k][1] - m.epi[k] <= 0)
        m.epi_obj = pyo.Objective(expr=sum(c * m.epi[k] for k, (c, _) in enumerate(nonlin))
                                  + linear)
    for comp in (m.epidef, m.epi_obj):
        comp.activate() if on else comp.deactivate()
    m.obj.deactivate() if on else m.obj.activate()


def tighten_epigraphs(m: pyo.ConcreteModel) -> None:
    """Set every epigraph variable of ``m`` (if it has any) to its term's value at the current
    point: the tight value, at which the epigraph objective equals the model's own."""
    if hasattr(m, "epi"):
        for k in m.EPI:  # epidef's body is term_k - epi_k
            m.epi[k].set_value(0.0, skip_validation=True)
            m.epi[k].set_value(float(pyo.value(m.epidef[k].body)), skip_validation=True)


def active_objective(m: pyo.ConcreteModel) -> Any:
    """The objective ``m`` has active (``obj``, or ``epi_obj`` in the epigraph form)."""
    return next(iter(m.component_data_objects(pyo.Objective, active=True)))


# ---- writing ------------------------------------------------------------------------------------
def label(obj: Any) -> str:
    """File name of a variable or constraint: component name, then its index joined by ``_``."""
    name = obj.parent_component().local_name
    idx = obj.index()
    if idx is None:
        return name
    parts = idx if isinstance(idx, tuple) else (idx,)
    return "_".join([name, *map(str, parts)])


def column_entry(var: Any) -> dict[str, Any]:
    """A column map's entry for a variable: name, kind and its edge and pixel."""
    kind = var.parent_component().local_name
    if kind == "ONE_VAR_CONSTANT":  # the LP writer's column for an objective constant
        return {"name": kind, "kind": "constant"}
    idx = var.index()
    entry: dict[str, Any] = {"name": label(var), "kind": kind}
    if isinstance(idx, tuple) and len(idx) == 3:
        entry.update(edge=idx[0], x=idx[1], y=idx[2])
    elif isinstance(idx, tuple) and len(idx) == 2:
        entry.update(x=idx[0], y=idx[1])
    return entry


def refusal(f: Formulation, fmt: str) -> str | None:
    """Why format ``fmt`` cannot hold formulation ``f`` (None when it can)."""
    if fmt not in FILE_FORMATS:
        return f"unknown format {fmt!r}; known: {', '.join(FILE_FORMATS)}"
    return f.refuses.get(fmt)


#: The longest model name a written file states (an MPS ``NAME`` line, an LP comment):
#: CBC 2.10 crashes (SIGSEGV) reading an MPS file whose NAME is 300 characters.
MAX_FILE_MODEL_NAME = 64


def file_model_name(name: str) -> str:
    """``name`` as a model file states it: itself up to MAX_FILE_MODEL_NAME characters, else
    its first characters, ``~`` and 8 hex digits of its sha256 (deterministic, distinct)."""
    if len(name) <= MAX_FILE_MODEL_NAME:
        return name
    tail = hashlib.sha256(name.encode("utf-8", "surrogatepass")).hexdigest()[:8]
    return f"{name[:MAX_FILE_MODEL_NAME - 9]}~{tail}"


def write_model(m: pyo.ConcreteModel, f: Formulation, fmt: str, path: str | os.PathLike[str],
                meta: dict[str, Any], nl_form: str = "epigraph") -> dict[str, Any]:
    """Write ``m`` as ``fmt`` to ``path`` and its column map to ``path + '.map.json'``.

    Refuses (FormatError, nothing written) a format that cannot hold the formulation. Both
    files are written atomically. An .nl file states the model in its epigraph form
    (:func:`epigraph_form`, switched on in ``m``; the map says ``objective_form``), or with
    ``nl_form="objective"`` in the model's own form (one nonlinear objective: what an NLP
    solver such as Ipopt is fastest on). LP files
    spell squares ``x^2`` (SCIP's LP reader rejects Pyomo's ``x ^ 2``; HiGHS reads both).
    Returns the column map.
    """
    why = refusal(f, fmt)
    if why:
        raise FormatError(f"formulation {f.name} cannot be written as .{fmt}: {why}", "--format")
    target = Path(path)
    columns: list[dict[str, Any]] = []
    if nl_form not in OBJECTIVE_FORMS:
        raise FormatError(f"must be one of {', '.join(OBJECTIVE_FORMS)}", "--nl-form")
    form = nl_form if fmt == "nl" else "objective"
    epigraph_form(m, form == "epigraph")

    def write(tmp: str) -> None:
        if fmt == "nl":
            # No symbolic labels: they put comments in the file, which readers other than
            # AMPL's (casadi's import_nl) reject; the symbol map names column K "vK". Presolve
            # off so every variable of the model is a column of the file.
            _, smap_id = m.write(tmp, io_options={"symbolic_solver_labels": False,
                                                  "linear_presolve": False})
            smap = m.solutions.symbol_map[smap_id]
            cols = {int(sym[1:]): obj for sym, obj in smap.bySymbol.items()
                    if sym[:1] == "v" and sym[1:].isdigit()}
            if sorted(cols) != list(range(len(cols))):
                raise FormatError("Pyomo's .nl symbol map does not number the columns 0..n-1",
                                  "--format")
            columns.extend(column_entry(cols[k]) for k in range(len(cols)))
        else:
            # The format follows from the suffix (Pyomo warns when both are given).
            _, smap_id = m.write(tmp, io_options={"labeler": label})
            smap = m.solutions.symbol_map[smap_id]
            for obj in smap.bySymbol.values():
                if getattr(obj, "is_variable_type", lambda: False)():
                    columns.append(column_entry(obj))
            text = Path(tmp).read_text()
            # Pyomo writes an objective constant as a column fixed at 1.
            if "ONE_VAR_CONSTANT" in text and not any(c["name"] == "ONE_VAR_CONSTANT"
                                                      for c in columns):
                columns.append({"name": "ONE_VAR_CONSTANT", "kind": "constant"})
            if fmt == "lp":
                Path(tmp).write_text(text.replace(" ^ 2", "^2"))

    atomic_write_with(target, write)
    return colmap.named(target, fmt, meta, form, columns)


def model_stats(m: pyo.ConcreteModel) -> dict[str, int]:
    """Counts of a built model: variables by type, constraints, constraint nonzeros (distinct
    variables per constraint, summed) and the distinct variables of the objective."""
    cont = binary = integer = 0
    for v in m.component_data_objects(pyo.Var, descend_into=True):
        if v.is_binary():
            binary += 1
        elif v.is_integer():
            integer += 1
        else:
            cont += 1
    cons = nnz = 0
    for c in m.component_data_objects(pyo.Constraint, active=True, descend_into=True):
        cons += 1
        nnz += len({id(v) for v in identify_variables(c.body, include_fixed=False)})
    obj_vars = 0
    for o in m.component_data_objects(pyo.Objective, active=True, descend_into=True):
        obj_vars += len({id(v) for v in identify_variables(o.expr, include_fixed=False)})
    return {"continuous": cont, "binary": binary, "integer": integer, "constraints": cons,
            "nonzeros": nnz, "objective_vars": obj_vars}


def epigraph_counts(m: pyo.ConcreteModel) -> dict[str, int]:
    """What the epigraph form (:func:`epigraph_form`) adds to :func:`model_stats`' counts of
    the model's own form: a continuous column and a row per epigraph, and each row's
    nonzeros (its term's variables and its epigraph column). Zeros without the form."""
    if not hasattr(m, "epi"):
        return {"continuous": 0, "constraints": 0, "nonzeros": 0}
    nnz = sum(len({id(v) for v in identify_variables(m.epidef[k].body, include_fixed=False)})
              for k in m.EPI)
    return {"continuous": len(m.EPI), "constraints": len(m.EPI), "nonzeros": nnz}


def timed(fn: Callable[[], Any]) -> tuple[Any, float]:
    """Run ``fn()``; return its value and the wall seconds it took."""
    t = time.perf_counter()
    out = fn()
    return out, time.perf_counter() - t


def set_point(m: pyo.ConcreteModel, inst: Instance, alpha: np.ndarray, beta: np.ndarray,
              p_right: np.ndarray, p_up: np.ndarray) -> None:
    """Set every variable of ``m`` to the point (alpha, beta, p) with tight auxiliaries.

    Sets p1, p2 from p (p1 = p mod 2), z = p1 beta_i, s, t at the absolute values, q at the
    better stroke direction with y = q beta, gamma, psi at the absolute values: the point at
    which every formulation's objective equals its energy.
    """
    if getattr(m, "gauge_forest", False):  # the model's gauge: every tree edge's jump 0
        alpha, beta, p_right, p_up = box_to_forest(inst, alpha, beta, p_right, p_up)
    g = Grid.of(inst)
    for i in g.pixels:
        if hasattr(m, "alpha") and i in m.alpha:
            m.alpha[i].set_value(float(alpha[i[1], i[0]]), skip_validation=True)
            m.beta[i].set_value(float(beta[i[1], i[0]]), skip_validation=True)
    for e in g.edges:
        d, x, y = e
        p = int(p_right[y, x] if d == "right" else p_up[y, x])
        p1 = p % 2
        if hasattr(m, "p1") and e in m.p1:
            m.p1[e].set_value(p1, skip_validation=True)
            m.p2[e].set_value((p - p1) // 2, skip_validation=True)
        i, j = (x, y), second_end(e)
        bi, bj = float(beta[y, x]), float(beta[j[1], j[0]])
        if hasattr(m, "z") and e in m.z:
            m.z[e].set_value(p1 * bi, skip_validation=True)
        ai, aj = float(alpha[y, x]), float(alpha[j[1], j[0]])
        if hasattr(m, "s"):
            m.s[e].set_value(abs(ai - aj + PI / 2 * p), skip_validation=True)
        if hasattr(m, "r"):  # miqp_gauge's residual variable
            m.r[e].set_value(ai - aj + PI / 2 * p, skip_validation=True)
        if hasattr(m, "t"):
            m.t[e].set_value(abs((1 - 2 * p1) * bi - bj), skip_validation=True)
    if hasattr(m, "q"):
        q = best_stroke_choice(inst, alpha, beta)
        qmap = dict(zip(zip(inst.stroke_x.tolist(), inst.stroke_y.tolist(), strict=True),
                        q.tolist(), strict=True))
        for s in g.strokes:
            m.q[s].set_value(qmap[s], skip_validation=True)
            m.y[s].set_value(qmap[s] * float(beta[s[1], s[0]]), skip_validation=True)
    strokes = "either" if hasattr(m, "q") else "first"
    if hasattr(m, "gamma"):
        for s in g.strokes:
            m.gamma[s].set_value(abs(pyo.value(stroke_residual(m, g, s, strokes))),
                                 skip_validation=True)
    if hasattr(m, "psi"):
        for i in g.pixels:
            m.psi[i].set_value(abs(float(beta[i[1], i[0]])), skip_validation=True)
    tighten_epigraphs(m)


def dump_meta(inst: Instance, f: Formulation, options: dict[str, Any]) -> dict[str, Any]:
    """The metadata written into a column map."""
    return {"instance": inst.name, "formulation": f.name,
            "options": json.loads(json.dumps(dict(options))), "width": inst.width,
            "height": inst.height}
