"""Points and bounds shared among twin models of a collection (bendbench.harness.
collection_twins): models of one instance whose objectives name one energy. The milp with
the hull's McCormick rows and the fully 1-norm minlp_l1 are both exact for E_L1: a point of
one is a point of the other at the same value, and a bound proven on one bounds the other;
a relaxation (the paper's McCormick) neither gives nor takes a bound."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from test_collection_bench import small_suite, solu
from test_collection_shared import _answers

from bendbench.ground.colmap import column_names, map_path
from bendbench.ground.energy import energy
from bendbench.harness.collection import export_collection
from bendbench.harness.collection_bench import _models, bench_collection, plan
from bendbench.harness.collection_twins import (
    TWIN_POINT,
    energy_class,
    twin_bounds,
    twin_points,
)
from bendbench.harness.collection_values import TWIN_BOUND, reference
from bendbench.harness.external import find_instance
from bendbench.harness.feasibility import check_point, load_map
from bendbench.harness.solution_files import read_solution_file
from bendbench.runners.model_files import FileLimits

MILP, L1 = "cbsmall_milp_jt-mch-sf", "cbsmall_minlp_l1_l1-jt-sf"
EXPORT = {"model_objective": "", "model_status": "unknown", "model_bound": ""}


@pytest.fixture(scope="module")
def twins(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The 3x3 instance's milp and minlp_l1 variants as .mps, the milps solved by HiGHS."""
    d = tmp_path_factory.mktemp("twins")
    small_suite(d)
    export_collection(str(d / "suite.json"), d / "c", ["milp", "minlp_l1"], ("mps",),
                      which="all", builder="arrays")
    bench_collection(d / "c", ["highs"], FileLimits(100000, 30.0), formulations=["milp"])
    return d / "c"


def test_the_energy_classes_of_the_variants(twins: Path) -> None:
    """The hull milp and the fully 1-norm minlp_l1 are exact for E_L1, the paper's McCormick
    is a relaxation, and the squared-strokes minlp_l1 is E_mixed."""
    _, by_name = _models(twins.resolve())
    cls = {n: energy_class(next(iter(f.values()))) for n, f in by_name.items()}
    assert cls[MILP] == cls[L1] == ("E_L1", "first", True)
    assert cls["cbsmall_milp_jf-mch-se"] == ("E_L1", "either", True)
    assert cls["cbsmall_milp_jt-mcp-sf"] == ("E_L1", "first", False)
    assert cls["cbsmall_minlp_l1_sq-jt-sf"] == ("E_mixed", "first", True)


def test_an_exact_models_point_reaches_its_twin_at_the_same_value(twins: Path) -> None:
    """The milp's optimum, mapped through the grid into minlp_l1's columns, checks feasible
    there (its written .sol read back and checked again) at the same E_L1; a strokes-either
    model gets it no higher (its energy is never above the first's at a point)."""
    root = twins.resolve()
    answers = _answers(twins)
    _, by_name = _models(root)
    got = twin_points(root, by_name, answers, lambda n: None)
    v = answers[MILP][0]["objective_rescored"]
    a = got[L1][0]
    assert a["status"] == TWIN_POINT and a["feasible"] and a["solver"].startswith("highs on ")
    assert a["objective_rescored"] == pytest.approx(v, rel=1e-9, abs=1e-12)
    file = root / next(iter(by_name[L1].values()))["file"]
    values = read_solution_file(root / a["point_file"]).values
    colmap = load_map(file)
    mine = {n: values[n] for n in column_names(colmap)}
    assert check_point(find_instance(colmap, map_path(file), None), colmap, mine).feasible
    se = "cbsmall_minlp_l1_l1-jt-se"
    assert got[se][0]["objective_rescored"] <= v + 1e-9
    # a model already valued at least as well gets nothing
    none = twin_points(root, by_name, answers, lambda n: -1.0)
    assert not none


def test_a_bound_proven_on_an_exact_model_bounds_its_twins_only(twins: Path) -> None:
    """HiGHS's optimum on the hull milp makes minlp_l1's value opt; the paper's McCormick
    (a relaxation of lower optimum) neither gives its bound to the exact models nor takes
    theirs, nor does a model of the other stroke rule."""
    root = twins.resolve()
    answers = _answers(twins)
    _, by_name = _models(root)
    bounds = twin_bounds(by_name, answers)
    assert any(a["solver"] == f"highs on {MILP}" and a["status"] == TWIN_BOUND
               for a in bounds[L1])
    for name, got in bounds.items():
        assert energy_class(next(iter(by_name[name].values())))[2], name
        for a in got:
            src = a["solver"].split(" on ", 1)[1]
            assert "mcp" not in src and src.rsplit("-", 1)[1] == name.rsplit("-", 1)[1]
    assert not any("mcp" in n for n in bounds)
    row = next(iter(by_name[L1].values()))
    pts = twin_points(root, by_name, answers, lambda n: None)
    ref = reference(row, pts[L1] + bounds[L1], EXPORT)
    assert ref.status == "opt" and not ref.contradictions
    assert reference(row, pts[L1], EXPORT).status == "best"  # the point alone proves nothing


def test_a_twins_bound_above_a_checked_point_is_a_contradiction(twins: Path) -> None:
    """A claimed optimum on one exact model that another's point undercuts is listed, not
    used: the check MINLPLib's maintainers make across formulations of one problem."""
    root = twins.resolve()
    answers = _answers(twins)
    _, by_name = _models(root)
    v = answers[MILP][0]["objective_rescored"]
    liar = dict(answers[MILP][0], solver="liar", status="optimal", bound=v + 0.5)
    bounds = twin_bounds(by_name, {MILP: [liar]})
    pts = twin_points(root, by_name, answers, lambda n: None)
    ref = reference(next(iter(by_name[L1].values())), pts[L1] + bounds[L1], EXPORT)
    assert ref.status == "best" and len(ref.contradictions) == 1
    assert f"liar on {MILP}" in ref.contradictions[0]


def test_bench_collection_values_the_twins(twins: Path) -> None:
    """The whole run: minlp_l1's fully 1-norm models, which no solver here ran, are opt at the
    milp's optimum in the .solu, with a .sol beside their files."""
    out = bench_collection(twins, ["highs"], FileLimits(100000, 30.0), formulations=["milp"])
    s = solu(twins)
    v = _answers(twins)[MILP][0]["objective_rescored"]
    assert s[L1][0] == "=opt=" and s[L1][1] == pytest.approx(v, rel=1e-9, abs=1e-12)
    assert out.twins >= 1
    _, by_name = _models(twins.resolve())
    assert next(iter(by_name[L1].values()))["sol_file"]


def test_the_plan_takes_name_patterns_and_the_open_models_only(twins: Path) -> None:
    """``--models`` keeps the names a shell pattern matches; ``--open-only`` leaves out the
    models the manifest holds proven, so a longer run goes where the values are open."""
    root = twins.resolve()
    _, by_name = _models(root)
    tasks = plan(root, by_name, ["highs"], models=["*_milp_jt-*"])
    assert tasks and {t.name for t in tasks} == {n for n in by_name if "_milp_jt-" in n}
    status = {n: next(iter(f.values()))["model_status"] for n, f in by_name.items()}
    open_ = plan(root, by_name, ["highs"], open_only=True)
    assert {t.name for t in open_} == {t.name for t in plan(root, by_name, ["highs"])
                                       if status[t.name] != "opt"}
    assert any(s == "opt" for s in status.values())


def test_a_point_of_one_energy_is_scored_in_the_models_of_the_others(twins: Path) -> None:
    """The milp's optimum (exact for E_L1) reaches the squared-strokes minlp_l1 (E_mixed) as a
    checked point whose value is E_mixed at that grid point, and the E_mixed models hold no
    answer of their own: the point is the only one they have."""
    root = twins.resolve()
    answers = _answers(twins)
    _, by_name = _models(root)
    got = twin_points(root, by_name, answers, lambda n: None)
    sq = "cbsmall_minlp_l1_sq-jt-sf"
    assert sq not in answers and got[sq][0]["feasible"]
    a = answers[MILP][0]
    file = root / next(iter(by_name[MILP].values()))["file"]
    colmap = load_map(file)
    values = read_solution_file(root / a["point_file"]).values
    inst = find_instance(colmap, map_path(file), None)
    check = check_point(inst, colmap, {n: values[n] for n in column_names(colmap)})
    pt = check.point
    assert pt is not None
    e = energy(inst, pt[0], pt[1], np.rint(pt[2]), np.rint(pt[3])).E_mixed
    assert got[sq][0]["objective_rescored"] == pytest.approx(e, rel=1e-9, abs=1e-12)
