"""What every formulation shares: the registry (a formulation's declared data), option
validation, index sets, variables, the McCormick block and the stroke terms. Writing a model
(files, names, statistics, the tight point) is :mod:`bendbench.models.writer`'s.

Index sets. P: free pixels (x, y). E: edges (d, x, y) with d in {"right", "up"} and first end
(x, y); the second end is (x+1, y) or (x, y+1). S: stroke pixels (x, y).
"""

from __future__ import annotations

import hashlib
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pyomo.environ as pyo

from bendbench.ground.energy import second_theta
from bendbench.ground.errors import FormatError
from bendbench.ground.instance import Instance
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
        arrays_formats: what the vectorised builder hands this model over as: ``arrays`` a
            solver in process (:mod:`bendbench.models.handover`), and the file formats it
            writes (HiGHS's writer takes no product in a row: such a model's .mps and .lp
            come from Pyomo; a polynomial objective goes to .nl only).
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
    arrays_formats: tuple[str, ...] = ("arrays", "nl", "mps", "lp")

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
