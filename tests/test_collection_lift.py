"""The project's own lift search as a file solver of bench-collection (runners/lift_file.py):
it takes the exact ``miqp_gauge`` models only, under either stroke rule, and its checked point
and bound bracket the brute-force optimum of each; the twins then carry its proof to the other
exact models of that energy and rule."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest
from test_collection_bench import solu
from test_liftbound_either import enumerate_either

from bendbench.algorithms.foldbound import fold_bound
from bendbench.ground.instance import Instance
from bendbench.harness.collection import export_collection
from bendbench.harness.collection_bench import bench_collection
from bendbench.harness.collection_values import proves
from bendbench.runners.lift_file import takes
from bendbench.runners.model_files import FileLimits
from conftest import brute_force_once, tiny


def square() -> Instance:
    """The instance of this file's collection."""
    return tiny(2, 2, [(0, 0, 0.0, 1.0), (1, 1, 1.2, 3.0)], name="lsquare")


@pytest.fixture(scope="module")
def lifted(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A 2x2 collection (every variant of miqp_gauge and of miqp_exact, .mps/.lp/.nl) benched
    by the lift search alone."""
    d = tmp_path_factory.mktemp("cl")
    square().write(d / "lsquare.json")
    (d / "suite.json").write_text(json.dumps({
        "format": "bendbench.suite/1", "name": "clsuite", "time_limit": 10,
        "instances": [{"file": "lsquare.json"}], "methods": [{"solver": "greedy"}]}))
    export_collection(str(d / "suite.json"), d / "c", ["miqp_gauge", "miqp_exact"],
                      ("mps", "lp", "nl"), which="all", builder="arrays")
    bench_collection(d / "c", ["lift"], FileLimits(100000, 60.0))
    return d / "c"


def test_the_lift_search_proves_each_rule_s_brute_force_optimum(lifted: Path) -> None:
    """Each exact gauge model, under "first" and under "either", gets an optimal answer whose
    re-scored point and bound bracket the enumerated optimum; no other model is solved."""
    optimum = {"first": brute_force_once(square()).energy,
               "either": min(enumerate_either(square()).values())}
    answers = [json.loads(p.read_text()) for p in (lifted / "bench" / "answers").glob("*.json")]
    rules = set()
    for a in answers:
        assert "miqp_gauge" in a["name"] and a["solver"] == "lift"
        rule = "either" if "_se" in a["name"] else "first"
        rules.add(rule)
        best = optimum[rule]
        assert a["status"] == "optimal" and a["feasible"], a
        assert a["objective_rescored"] == pytest.approx(best, rel=1e-7, abs=1e-9)
        assert a["bound"] <= best + 1e-9
        assert proves(a["objective_rescored"], a["bound"])
    assert rules == {"first", "either"}
    assert optimum["either"] < optimum["first"] - 1e-3  # the two rules differ here


def test_the_twins_carry_the_proof_to_the_exact_models_of_each_rule(lifted: Path) -> None:
    """The exact miqp_exact models (hull McCormick) of each rule are =opt= at the gauge's
    value, though the lift solved none of them."""
    values = solu(lifted)
    gauge = {("se" if "_se" in n else "sf"): v for n, v in values.items() if "miqp_gauge" in n
             and "-ua" in n}
    hull = [n for n in values if "miqp_exact" in n and "mch" in n]
    assert {n[-2:] for n in hull} == {"sf", "se"}
    for name in hull:
        status, value = values[name]
        rule = "se" if name.endswith("-se") else "sf"
        assert status == "=opt=" and value == pytest.approx(gauge[rule][1], rel=1e-7,
                                                             abs=1e-9), name


def test_lift_takes_only_the_exact_gauge_models() -> None:
    row = {"formulation": "miqp_gauge", "options": json.dumps({"upper_bound": "auto"})}
    assert takes(row)
    assert not takes({**row, "options": json.dumps({"upper_bound": 3.0})})
    assert not takes({**row, "formulation": "miqp_exact"})
    assert not takes({**row, "options": "{not json"})


def test_a_search_stopped_by_its_node_limit_keeps_the_fold_under_the_first_rule(
        lifted: Path, tmp_path: Path) -> None:
    """With one node a search, the first rule's answer is stopped or optimal with a bound no
    lower than the fold bound (which bounds min E_angle) and no higher than the optimum."""
    copy = tmp_path / "c"
    shutil.copytree(lifted, copy)
    shutil.rmtree(copy / "bench")
    bench_collection(copy, ["lift"], FileLimits(1, 60.0))
    fold = fold_bound(square()).bound
    best = brute_force_once(square()).energy
    first = [json.loads(p.read_text())
             for p in (copy / "bench" / "answers").glob("*sf-ua.lift.json")]
    assert first
    for a in first:
        assert a["status"] in ("optimal", "stopped")
        assert fold - 1e-12 <= a["bound"] <= best + 1e-9
