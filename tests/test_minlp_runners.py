"""Bonmin, Ipopt (casadi) and SHOT (shotpy): labels by model class, limits that hold, and the
refusals their algorithms need. Their contract on the 2x2 grid is in ``test_runners.py``."""

from __future__ import annotations

from pathlib import Path

import pytest

from bendbench.ground.errors import FormatError
from bendbench.ground.instance import read_instance
from bendbench.harness.solve import resolve_method
from bendbench.harness.solve import run_method as run
from bendbench.models import FORMULATIONS
from bendbench.runners import RUNNERS, Kind
from bendbench.runners.run import grace_for
from conftest import brute_force_once, tiny

LIBRARY = Path(__file__).resolve().parents[1] / "instances" / "library"
MINLP_RUNNERS = ("bonmin", "shot")


def _need(solver: str) -> None:
    why = RUNNERS[solver].available()
    if why:
        pytest.skip(why)


def test_kind_follows_the_model_class() -> None:
    """Bonmin and SHOT are exact on the convex classes and heuristics on the nonconvex ones;
    a runner without ``exact_on`` keeps its kind on every class."""
    for name in MINLP_RUNNERS:
        r = RUNNERS[name]
        assert r.kind_for(FORMULATIONS["miqp_exact"]) is Kind.EXACT
        assert r.kind_for(FORMULATIONS["minlp_cubic"]) is Kind.HEURISTIC
        assert r.kind_for(FORMULATIONS["minlp_l1"]) is Kind.HEURISTIC
    assert RUNNERS["scip"].kind_for(FORMULATIONS["minlp_cubic"]) is Kind.EXACT


@pytest.mark.parametrize("solver", MINLP_RUNNERS)
def test_nonconvex_runs_are_heuristic_records(solver: str) -> None:
    """On the cubic MINLP (9) the record says heuristic, never optimal, and has no bound;
    the point is still verified (E_angle at least the brute-force optimum)."""
    _need(solver)
    inst = tiny(2, 2, [(0, 0, 0.4, 1.0), (1, 1, 2.2, 1.0)], name="two")
    best = brute_force_once(inst).energy
    rec = run(inst, solver, "minlp_cubic", {"jump_bounds": "tight"}, time_limit=5).record
    assert rec["solver_kind"] == "heuristic"
    assert rec["status"] in ("feasible", "no_solution"), rec["message"]
    assert rec["bound"] is None and rec["bound_of"] is None
    if rec["status"] == "feasible":
        assert rec["polished"]["E_angle"] >= best - 1e-7


def test_bonmin_outer_approximation_needs_bounded_jumps() -> None:
    """B-OA with p2 free is refused before anything runs (Cbc calls it infeasible)."""
    with pytest.raises(FormatError, match="jump_bounds=tight"):
        resolve_method("bonmin", "miqp_exact", {"algorithm": "B-OA"})
    resolve_method("bonmin", "miqp_exact", {"algorithm": "B-OA", "jump_bounds": "tight"})


@pytest.mark.parametrize("solver,options", [
    ("bonmin", {}), pytest.param("bonmin", {"algorithm": "B-OA", "jump_bounds": "tight"},
                                 marks=pytest.mark.slow), ("shot", {}),
])
def test_time_limit_holds_within_the_default_grace(solver: str, options: dict) -> None:
    """On crossing-16-s1's exact MIQP (none of them finishes in 4 s) the run stops by itself:
    it is not killed, and its wall time stays within the limit plus the default grace."""
    _need(solver)
    limit = 4.0
    inst = read_instance(LIBRARY / "crossing-16-s1.json")
    rec = run(inst, solver, "miqp_exact", options, time_limit=limit).record
    assert rec["status"] in ("feasible", "no_solution", "optimal"), rec["message"]
    assert rec["wall_s"] <= limit + grace_for(limit)


def test_solvers_lists_the_ones_not_runnable_here() -> None:
    """``bendbench solvers --elsewhere --json``: BARON, Knitro, Couenne and GAMS, each with a
    reason and a way to use the exported .nl (or .gms) files; none of them is a runner."""
    import json
    import subprocess
    import sys

    out = subprocess.run([sys.executable, "-m", "bendbench", "solvers", "--elsewhere",
                          "--json"], capture_output=True, text=True, check=True).stdout
    rows = {r["name"]: r for r in json.loads(out)}
    assert set(rows) == {"baron", "knitro", "couenne", "gams"}
    for name, r in rows.items():
        assert name not in RUNNERS and r["reason"] and r["use"]
    assert all(".nl" in rows[n]["use"] for n in ("baron", "knitro", "couenne"))
    listed = json.loads(subprocess.run([sys.executable, "-m", "bendbench", "solvers", "--json"],
                                       capture_output=True, text=True, check=True).stdout)
    bonmin = next(r for r in listed if r["name"] == "bonmin")
    assert bonmin["exact_on"] == ["convex MIQP"]


@pytest.mark.slow
def test_scip_proves_spiral_4_with_its_default_options() -> None:
    """SCIP at full strength: spiral-4-s1's exact MIQP proven optimal within 120 s by
    ``bendbench solve --solver scip --formulation miqp_exact`` with no option (34 s here;
    before the squares were handed over as powers, 120 s ended at bound 0.24)."""
    _need("scip")
    from bendbench.instances.registry import generate

    inst = generate("spiral", 4, seed=1)
    assert inst.name == "spiral-4-s1"
    rec = run(inst, "scip", "miqp_exact", {}, time_limit=120).record
    assert rec["status"] == "optimal", rec["message"]
    assert rec["bound_of"] == "min E_angle"
    e = rec["polished"]["E_angle"]
    assert e - rec["bound"] <= 1e-4 * e + rec["tolerances"]["objective_abs"]


def test_an_optimum_outside_exact_on_is_read_as_a_local_one() -> None:
    """``local_only``: an "optimal" from a runner outside its exact classes becomes
    ``feasible`` and its bound is dropped, both said in the message (no solver needed)."""
    from bendbench.harness.solve import local_only
    from bendbench.runners.base import RawResult, Status

    raw = RawResult(Status.OPTIMAL, objective=1.5, bound=1.4, message="SUCCESS")
    local_only(RUNNERS["bonmin"], FORMULATIONS["minlp_cubic"], raw)
    assert raw.status is Status.FEASIBLE and raw.bound is None
    assert "local" in raw.message and "1.4" in raw.message and "MINLP" in raw.message
    raw = RawResult(Status.FEASIBLE, objective=1.5, message="LIMIT_EXCEEDED")
    local_only(RUNNERS["shot"], FORMULATIONS["minlp_l1"], raw)
    assert raw.status is Status.FEASIBLE and raw.message == "LIMIT_EXCEEDED"


def test_each_runner_reads_the_nl_form_it_declares(tmp_path: Path) -> None:
    """SCIP reads the epigraph form, Bonmin, Ipopt and SHOT the objective form; the file the
    solve writes says which (``objective_form`` of its map), and both forms hold the same
    columns but the epigraphs."""
    from bendbench.ground.colmap import OBJECTIVE_FORMS
    from bendbench.runners.base import SolveRequest
    from bendbench.runners.files import write_for

    assert {n: RUNNERS[n].nl_form for n in ("scip", "bonmin", "ipopt", "shot")} == {
        "scip": "epigraph", "bonmin": "objective", "ipopt": "objective", "shot": "objective"}
    inst = tiny(2, 2, [(0, 0, 0.4, 1.0), (1, 1, 2.2, 1.0)], name="two")
    req = SolveRequest(inst, "miqp_exact", resolve_method("scip", "miqp_exact").options, 10.0)
    cols = {}
    for form in OBJECTIVE_FORMS:
        (tmp_path / form).mkdir()
        w = write_for(req, "nl", tmp_path / form, form)
        assert w.colmap["objective_form"] == form
        cols[form] = [c["name"] for c in w.colmap["columns"]]
    assert sorted(cols["objective"]) == sorted(c for c in cols["epigraph"]
                                               if not c.startswith("epi_"))
    assert len(cols["epigraph"]) > len(cols["objective"])


def test_ipopt_bounds_a_miqp_by_its_continuous_relaxation() -> None:
    """Ipopt on miqp_exact solves the continuous relaxation: no point, and a bound on min
    E_angle at most the brute-force optimum (the relaxation's minimum is below it)."""
    _need("ipopt")
    inst = tiny(2, 2, [(0, 0, 0.4, 1.0), (1, 1, 2.2, 1.0)], name="two")
    best = brute_force_once(inst).energy
    rec = run(inst, "ipopt", "miqp_exact", {}, time_limit=20).record
    assert rec["status"] == "no_solution" and "relaxation" in rec["message"]
    assert rec["bound_of"] == "min E_angle" and rec["bound"] <= best
    assert RUNNERS["ipopt"].relaxes == frozenset({FORMULATIONS["miqp_exact"].model_class})
