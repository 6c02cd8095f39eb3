"""Points shared among sibling models of a collection (bendbench.harness.collection_shared):
a point of the variant with tight jump bounds is one of the variant with free ones, and a
claimed bound above it is a contradiction."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from test_collection_bench import small_suite

from bendbench.harness.collection import export_collection
from bendbench.harness.collection_bench import _models, bench_collection
from bendbench.harness.collection_shared import SHARED, shared_points
from bendbench.harness.collection_values import reference
from bendbench.runners.model_files import FileLimits


@pytest.fixture(scope="module")
def milps(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Every milp variant of the 3x3 instance as .mps, solved by HiGHS."""
    d = tmp_path_factory.mktemp("shared")
    small_suite(d)
    export_collection(str(d / "suite.json"), d / "c", ["milp"], ("mps",), which="all",
                      builder="arrays")
    bench_collection(d / "c", ["highs"], FileLimits(100000, 30.0))
    return d / "c"


def _answers(root: Path) -> dict[str, list[dict]]:
    out: dict[str, list[dict]] = {}
    for p in (root / "bench" / "answers").glob("*.json"):
        a = json.loads(p.read_text())
        out.setdefault(a["name"], []).append(a)
    return out


def test_the_tight_variants_point_is_shared_with_the_free_one(milps: Path) -> None:
    """Free jump bounds hold the tight ones, and the two models have the same columns and
    objective: the tight model's point comes to the free one at the same value. Models of
    other columns (strokes "either" adds the choice columns) share nothing."""
    answers = _answers(milps)
    _, by_name = _models(milps.resolve())
    shared = shared_points(milps.resolve(), by_name, answers)
    for mc in ("mcp", "mch"):
        for st in ("sf", "se"):
            tight, free = f"cbsmall_milp_jt-{mc}-{st}", f"cbsmall_milp_jf-{mc}-{st}"
            got = [a for a in shared.get(free, []) if a["solver"] == f"highs on {tight}"]
            assert len(got) == 1 and got[0]["status"] == SHARED and got[0]["feasible"]
            own = answers[tight][0]["objective_rescored"]
            assert got[0]["objective_rescored"] == pytest.approx(own, rel=1e-9, abs=1e-12)
    for name, got in shared.items():
        for a in got:
            src = a["solver"].split(" on ", 1)[1]
            assert src.rsplit("-", 1)[1] == name.rsplit("-", 1)[1]  # sf with sf, se with se


def test_a_bound_a_shared_point_undercuts_is_a_contradiction(milps: Path) -> None:
    """A solver's claimed optimum above a sibling's checked point is listed and not used."""
    answers = _answers(milps)
    rows, by_name = _models(milps.resolve())
    shared = shared_points(milps.resolve(), by_name, answers)
    free, tight = "cbsmall_milp_jf-mcp-sf", "cbsmall_milp_jt-mcp-sf"
    v = answers[tight][0]["objective_rescored"]
    liar = {"solver": "liar", "status": "optimal", "bound": v + 0.5, "feasible": None,
            "objective_rescored": None, "point_file": None}
    row = next(iter(by_name[free].values()))
    export = {"model_objective": "", "model_status": "unknown", "model_bound": ""}
    ref = reference(row, [liar, *shared[free]], export)
    assert ref.value == pytest.approx(v) and ref.status == "best"
    assert len(ref.contradictions) == 1 and "liar's bound" in ref.contradictions[0]
    alone = reference(row, [liar], export)
    assert not alone.contradictions  # without the shared point nothing contradicts the liar


def test_a_distrusted_solvers_bound_is_checked_but_never_used(milps: Path) -> None:
    """A bound at the value proves it, unless its solver is distrusted
    (runners/model_files.DISTRUSTED, CPLEX here): then it is still listed when a point
    undercuts it."""
    from bendbench.runners.model_files import FILE_SOLVERS

    assert FILE_SOLVERS["cplex"].distrusted and FILE_SOLVERS["highs"].distrusted is None
    answers = _answers(milps)
    _, by_name = _models(milps.resolve())
    name = "cbsmall_milp_jt-mcp-sf"
    point = dict(answers[name][0], bound=None, status="stopped")
    v = point["objective_rescored"]
    row = next(iter(by_name[name].values()))
    export = {"model_objective": "", "model_status": "unknown", "model_bound": ""}
    claim = {"solver": "x", "status": "optimal", "bound": v, "objective_rescored": None}
    assert reference(row, [point, claim], export).status == "opt"
    ref = reference(row, [point, dict(claim, distrusted=True)], export)
    assert ref.status == "best" and ref.bound is None and not ref.contradictions
    ref = reference(row, [point, dict(claim, distrusted=True, bound=v + 1)], export)
    assert ref.bound is None and len(ref.contradictions) == 1
