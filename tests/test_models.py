"""Formulations: registry and options, objective = energy at integer points, McCormick facts."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pyomo.environ as pyo
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from bendbench.ground.energy import energy
from bendbench.ground.errors import FormatError
from bendbench.ground.instance import Instance
from bendbench.ground.options import ModelClass
from bendbench.ground.solution import Solution
from bendbench.models import FORMULATIONS, build
from bendbench.models.common import Grid
from bendbench.models.writer import set_point
from conftest import tiny

PI = math.pi
REQUIRED = {"minlp_cubic", "minlp_l1", "miqp_mccormick", "milp", "miqp_exact", "qp_polish"}


def test_registry_and_docstrings() -> None:
    assert REQUIRED <= set(FORMULATIONS)
    for f in FORMULATIONS.values():
        mod = __import__(f.build.__module__, fromlist=["_"])
        assert mod.__doc__ and f.name in mod.__doc__
        assert isinstance(f.model_class, ModelClass)
    assert FORMULATIONS["minlp_cubic"].refuses.keys() == {"mps", "lp"}


@pytest.mark.parametrize("opts,field", [
    ({"mccormick": "tight"}, "mccormick"), ({"jump_bounds": "bounded"}, "jump_bounds"),
    ({"strokes": "second"}, "strokes"), ({"colour": 1}, "colour"),
])
def test_bad_options_rejected(opts: dict[str, Any], field: str) -> None:
    inst = tiny(2, 2, [(0, 0, 0.3, 1.0)])
    with pytest.raises(FormatError) as info:
        build("milp", inst, **opts)
    assert info.value.field == field


def test_option_not_of_this_formulation_rejected() -> None:
    with pytest.raises(FormatError, match="minlp_cubic has no option 'mccormick'"):
        build("minlp_cubic", tiny(2, 2, []), mccormick="hull")


@st.composite
def instances(draw: st.DrawFn) -> Instance:
    W, H = draw(st.integers(3, 5)), draw(st.integers(3, 5))
    mask = np.ones((H, W), bool)
    if draw(st.booleans()):
        holes = draw(st.lists(st.tuples(st.integers(0, W - 1), st.integers(0, H - 1)),
                              max_size=W * H // 3))
        for x, y in holes:
            mask[y, x] = False
        mask[0, 0] = True
    free = [tuple(v) for v in np.argwhere(mask)[:, ::-1].tolist()]
    chosen = draw(st.lists(st.sampled_from(free), unique=True, max_size=len(free)))
    strokes = [(x, y, draw(st.floats(-PI / 4, 3 * PI / 4, exclude_max=True)),
                draw(st.floats(0.1, 3))) for x, y in chosen]
    return tiny(W, H, strokes, mask=mask, w_beta=draw(st.sampled_from([1e-6, 1e-2, 1.0])))


def random_integer_point(inst: Instance, seed: int, p_range: int
                         ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    H, W = inst.height, inst.width
    alpha = np.where(inst.mask, rng.uniform(0, PI / 2, (H, W)), np.nan)
    beta = np.where(inst.mask, rng.uniform(-PI / 4, PI / 4, (H, W)), np.nan)
    pr = np.where(inst.right_edges, rng.integers(-p_range, p_range + 1, (H, W - 1)), 0)
    pu = np.where(inst.up_edges, rng.integers(-p_range, p_range + 1, (H - 1, W)), 0)
    return alpha, beta, pr, pu


def max_violation(m: pyo.ConcreteModel) -> float:
    """Largest violation of any constraint or variable bound at the current point."""
    worst = 0.0
    for c in m.component_data_objects(pyo.Constraint, active=True):
        v = pyo.value(c.body)
        if c.has_lb():
            worst = max(worst, pyo.value(c.lower) - v)
        if c.has_ub():
            worst = max(worst, v - pyo.value(c.upper))
    for x in m.component_data_objects(pyo.Var):
        if x.lb is not None:
            worst = max(worst, x.lb - x.value)
        if x.ub is not None:
            worst = max(worst, x.value - x.ub)
    return worst


# (formulation, options, energy key) - the energy each objective equals at a tight point.
CASES = [
    ("minlp_cubic", {}, "E_angle"),
    ("miqp_exact", {"mccormick": "hull"}, "E_angle"),
    ("minlp_l1", {}, "E_mixed"),
    ("minlp_l1", {"fully_l1": True}, "E_L1"),
    ("miqp_mccormick", {"mccormick": "hull"}, "E_mixed"),
    ("miqp_mccormick", {"mccormick": "paper"}, "E_mixed"),
    ("milp", {"mccormick": "hull"}, "E_L1"),
    ("milp", {"mccormick": "paper"}, "E_L1"),
]


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(inst=instances(), seed=st.integers(0, 2**32 - 1), tight=st.booleans(),
       strokes=st.sampled_from(["first", "either"]))
def test_objective_equals_energy_at_integer_points(inst: Instance, seed: int, tight: bool,
                                                   strokes: str) -> None:
    alpha, beta, pr, pu = random_integer_point(inst, seed, p_range=1 if tight else 3)
    e = energy(inst, alpha, beta, pr, pu, strokes=strokes).as_dict()
    jb = "tight" if tight else "free"
    for name, opts, key in CASES:
        m = build(name, inst, jump_bounds=jb, strokes=strokes, **opts)
        set_point(m, inst, alpha, beta, pr, pu)
        assert pyo.value(m.obj) == pytest.approx(e[key], rel=1e-10, abs=1e-12), (name, opts)
        assert max_violation(m) <= 1e-12, (name, opts)  # the tight point is feasible
    sol = Solution(inst.name, alpha, beta, pr, pu)
    m = build("qp_polish", inst, solution=sol, strokes=strokes)
    set_point(m, inst, alpha, beta, pr, pu)
    assert pyo.value(m.obj) == pytest.approx(e["E_angle"], rel=1e-10, abs=1e-12)


def z_range(inst: Instance, name: str, mccormick: str, alpha: np.ndarray, beta: np.ndarray,
            pr: np.ndarray, pu: np.ndarray) -> tuple[float, float, float]:
    """min and max of sum z over the model's constraints with every other variable fixed at
    the point, and sum p1 beta_i (solved as LPs by HiGHS through Pyomo)."""
    solver = pyo.SolverFactory("appsi_highs")
    m = build(name, inst, mccormick=mccormick)
    set_point(m, inst, alpha, beta, pr, pu)
    for v in m.component_data_objects(pyo.Var):
        if v.parent_component().local_name not in ("z", "t", "s", "gamma", "psi"):
            v.fix()
    target = sum(pyo.value(m.p1[e]) * pyo.value(m.beta[e[1:]]) for e in m.E)
    m.obj.deactivate()
    out = []
    for sense in (pyo.minimize, pyo.maximize):
        m.zobj = pyo.Objective(expr=sum(m.z[e] for e in m.E), sense=sense)
        res = solver.solve(m)
        assert str(res.solver.termination_condition) == "optimal"
        out.append(pyo.value(m.zobj))
        m.del_component(m.zobj)
    return out[0], out[1], target


@pytest.mark.parametrize("name", ["milp", "miqp_mccormick", "miqp_exact"])
@pytest.mark.parametrize("seed", range(4))
def test_hull_mccormick_forces_z_equal_p1_beta(name: str, seed: int) -> None:
    mask = np.ones((3, 4), bool)
    mask[2, 3] = False
    inst = tiny(4, 3, [(0, 0, 0.2, 1.0), (2, 1, 1.0, 2.0)], mask=mask)
    alpha, beta, pr, pu = random_integer_point(inst, seed, p_range=3)
    lo, hi, target = z_range(inst, name, "hull", alpha, beta, pr, pu)
    # Separable per edge, so min sum = max sum = sum p1 beta means every z_ij = p1_ij beta_i.
    assert lo == pytest.approx(target, abs=1e-9) and hi == pytest.approx(target, abs=1e-9)


@pytest.mark.parametrize("name", ["milp", "miqp_mccormick"])
def test_paper_mccormick_admits_z_not_p1_beta(name: str) -> None:
    # One edge, p = 0 (p1 = 0), beta_i = -0.5, beta_j = 0.3: the paper's (26) z >= -pi/4
    # lets z = -0.4, so t >= |beta_i - 2 z - beta_j| = 0 although |beta_i - beta_j| = 0.8.
    inst = tiny(2, 1, [])
    alpha, beta = np.array([[0.3, 0.3]]), np.array([[-0.5, 0.3]])
    pr, pu = np.zeros((1, 1), int), np.zeros((0, 2), int)
    lo, hi, target = z_range(inst, name, "paper", alpha, beta, pr, pu)
    assert target == 0.0 and hi == pytest.approx(0.0, abs=1e-12)
    assert lo == pytest.approx(-PI / 4, abs=1e-9)
    e = ("right", 0, 0)
    for mc, feasible in (("paper", True), ("hull", False)):
        m = build(name, inst, mccormick=mc)
        set_point(m, inst, alpha, beta, pr, pu)
        m.z[e].set_value(-0.4)
        m.t[e].set_value(0.0)
        assert (max_violation(m) <= 1e-12) == feasible, mc
        if feasible:  # strictly below the 1-norm energy of the same angles and jumps
            ref = energy(inst, alpha, beta, pr, pu)
            assert pyo.value(m.obj) < (ref.E_L1 if name == "milp" else ref.E_mixed) - 1.5


def test_grid_index_sets_respect_mask() -> None:
    mask = np.array([[1, 1, 0], [1, 1, 1]], bool)
    g = Grid.of(tiny(3, 2, [(2, 1, 0.1, 1.0)], mask=mask))
    assert g.pixels == [(0, 0), (1, 0), (0, 1), (1, 1), (2, 1)]
    assert g.edges == [("right", 0, 0), ("right", 0, 1), ("right", 1, 1), ("up", 0, 0),
                       ("up", 1, 0)]
