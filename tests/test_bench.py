"""Bench suites, records, resume after SIGKILL, merging runs, and the report's figures."""

from __future__ import annotations

import hashlib
import json
import math
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import fake_runners  # noqa: F401  (registers fake_slow in this process too)
import numpy as np
import pytest

from bendbench.cli import main
from bendbench.ground.errors import FormatError
from bendbench.ground.jsonio import write_json
from bendbench.harness.bench import run_suite
from bendbench.harness.best import empty_store, load_best, merge, update_best
from bendbench.harness.gaps import TRIVIAL_BOUND_BY
from bendbench.harness.records import all_records, read_records, record_files
from bendbench.harness.report import report
from bendbench.harness.suites import cells, load_suite
from bendbench.harness.tables import (
    latest_cells,
    profile,
    profile_matrices,
    shifted_geomean,
    tables,
)
from conftest import fake_runner_env, sigint_as_in_a_terminal

TESTS = Path(__file__).resolve().parent


def write_suite(path: Path, instances: list[dict], methods: list[dict], **extra: object) -> Path:
    obj = {"format": "bendbench.suite/1", "name": "t", "time_limit": 20,
           "instances": instances, "methods": methods, **extra}
    path.write_text(json.dumps(obj))
    return path


def tiny_instances(k: int) -> list[dict]:
    return [{"generate": {"family": "arcs", "size": 4, "seed": s}} for s in range(k)]


def test_shipped_suites_parse_and_expand() -> None:
    for name in ("smoke", "default", "full", "certify", "certify-small", "certify-12",
                 "lagrange-16"):
        s = load_suite(name)
        assert s.name == name and cells(s)
    # the bounds' Lagrangian steps run on instances of the default suite (same names)
    assert {c.instance.name for c in cells(load_suite("lagrange-16"))} <= {
        c.instance.name for c in cells(load_suite("default"))}
    smoke = cells(load_suite("smoke"))
    assert {"corner", "greedy", "smooth_complex", "highs", "scip", "cbc", "glpk"} <= {
        c.method.solver for c in smoke}
    # the default suite runs every method the project has (lns with both window solvers)
    default = load_suite("default")
    from bendbench.runners import RUNNERS
    assert {m.solver for m in default.methods} == {n for n in RUNNERS
                                                   if not n.startswith("fake_")}
    assert {m.resolve().solver_options.get("sub_solver") for m in default.methods
            if m.solver == "lns"} == {"highs", "scip"}
    assert any(m.solver == "alternate" and m.options == {"from": "greedy"}
               for m in default.methods)
    keys = [c.key for c in smoke]
    assert len(keys) == len(set(keys))
    names = {c.instance.name for c in smoke}
    # the w_beta variants: the instance's own weight keeps its name (one instance, one name)
    assert {"mixed-8-s1", "mixed-8-s1-wb1"} <= names and "mixed-8-s1-wb1e-06" not in names


@pytest.mark.parametrize("bad,field", [
    ({"instances": [{"library": "nope-8-s1"}]}, "instances[0].library"),
    ({"methods": [{"solver": "nosuch"}]}, "methods[0]"),
    ({"methods": [{"solver": "highs", "formulation": "minlp_cubic"}]}, "methods[0]"),
    ({"methods": [{"solver": "greedy", "options": {"radius": 0}}]}, "methods[0]"),
    ({"methods": [{"solver": "greedy", "options": {"radius": 2.5}}]}, "methods[0]"),
    ({"methods": [{"solver": "greedy", "speed": 1}]}, "methods[0]"),
    ({"instances": [{"generate": {"family": "arcs", "size": 4}, "w_beta": "x"}]},
     "instances[0].w_beta"),
    ({"methods": [{"solver": "highs", "formulation": "qp_polish", "start": "nosuch"}]},
     "methods[0].start"),
    ({"methods": [{"solver": "highs", "formulation": "qp_polish", "start": "highs"}]},
     "methods[0].start"),
    ({"methods": [{"solver": "highs", "formulation": "qp_polish"}]}, "methods[0]"),
    ({"methods": [{"solver": "cbc", "formulation": "milp", "start": "greedy"}]}, "methods[0]"),
    ({"time_limit": -1}, "time_limit"),
    ({"format": "bendbench.suite/9"}, "format"),
])
def test_malformed_suites_name_the_field(bad: dict, field: str, tmp_path: Path) -> None:
    base = {"instances": tiny_instances(1), "methods": [{"solver": "greedy"}]}
    base.update(bad)
    obj = {"format": "bendbench.suite/1", "name": "t", "time_limit": 5, **base}
    obj.update({k: v for k, v in bad.items() if k in ("format", "time_limit")})
    p = tmp_path / "s.json"
    p.write_text(json.dumps(obj))
    with pytest.raises(FormatError) as exc:
        load_suite(str(p))
    assert field in str(exc.value)


def test_a_method_with_a_start_runs_from_the_baselines_field(tmp_path: Path) -> None:
    """``"start": "greedy"``: each cell polishes greedy's jumps (the polish QP), its label and
    key say so, and its record names the start; its E_angle is at most greedy's own."""
    from bendbench.harness.cells import CellTask, execute_cell

    p = write_suite(tmp_path / "s.json", tiny_instances(1),
                    [{"solver": "greedy"},
                     {"solver": "highs", "formulation": "qp_polish", "start": "greedy"}])
    s = load_suite(str(p))
    polish, = [c for c in cells(s) if c.method.solver == "highs"]
    greedy, = [c for c in cells(s) if c.method.solver == "greedy"]
    assert polish.method.label == "highs/qp_polish[start=greedy]"
    assert '"start": "greedy"' in polish.key
    recs = {c.method.solver: execute_cell(CellTask(c, "s", "r")).record for c in (polish, greedy)}
    assert recs["highs"]["status"] == "optimal" and recs["highs"]["start"] == "greedy"
    assert recs["highs"]["E_angle"] <= recs["greedy"]["E_angle"] + 1e-9


def test_size_caps_and_filters(tmp_path: Path) -> None:
    p = write_suite(tmp_path / "s.json", [{"generate": {"family": "arcs", "size": 4}},
                                          {"generate": {"family": "arcs", "size": 8}}],
                    [{"solver": "greedy"}, {"solver": "highs", "formulation": "milp",
                                            "max_free_pixels": 20}])
    s = load_suite(str(p))
    got = {(c.instance.name, c.method.solver) for c in cells(s)}
    assert got == {("arcs-4-s0", "greedy"), ("arcs-8-s0", "greedy"), ("arcs-4-s0", "highs")}
    assert {c.method.solver for c in cells(s, solvers=["highs"])} == {"highs"}
    assert all(c.time_limit == 3 for c in cells(s, time_limit=3))


def _env() -> dict[str, str]:
    return fake_runner_env()


@pytest.mark.slow
def test_resume_after_sigkill_loses_no_finished_cell(tmp_path: Path) -> None:
    suite = write_suite(tmp_path / "s.json", tiny_instances(6), [{"solver": "fake_slow"}])
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "bendbench.cli", "bench", "--suite", str(suite), "--out",
           str(out), "--quiet", "--no-plots"]
    proc = subprocess.Popen(cmd, env=_env(), stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, start_new_session=True)
    deadline = time.time() + 120
    files: list[Path] = []
    while time.time() < deadline:
        files = record_files(out) if (out / "records").exists() else []
        if files and len(read_records(files[0])[0]) >= 2:
            break
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    assert len(files) == 1
    before_text = files[0].read_text()
    before, _ = read_records(files[0])
    assert 2 <= len(before) < 6  # killed mid-suite
    res = subprocess.run(cmd + ["--resume"], env=_env(), capture_output=True, text=True,
                         timeout=300)
    assert res.returncode == 0, res.stderr
    after, torn = read_records(files[0])
    assert record_files(out) == files  # same run, same file
    assert not torn and files[0].read_text().startswith(before_text)
    assert sorted(r["cell"] for r in after) == sorted(c.key for c in cells(load_suite(str(
        suite))))  # every cell exactly once
    assert {r["run_id"] for r in after} == {before[0]["run_id"]}
    assert all(r["status"] == "feasible" for r in after)
    best = json.loads((out / "best.json").read_text())
    # every instance of the run has its entry (beside the committed bests the store starts from)
    assert {f"arcs-4-s{s}" for s in range(6)} <= set(best["instances"])


def test_torn_last_line_is_dropped_and_rewritten(tmp_path: Path) -> None:
    suite = load_suite(str(write_suite(tmp_path / "s.json", tiny_instances(2),
                                       [{"solver": "smooth_complex"}])))
    out = tmp_path / "out"
    s1 = run_suite(suite, out, quiet=True)
    path = s1.records_path
    recs, _ = read_records(path)
    # cut the last record in half, as a kill during the write would
    text = path.read_text()
    path.write_text(text[: len(text) - len(json.dumps(recs[-1])) // 2 - 1])
    kept, torn = read_records(path)
    assert torn and len(kept) == 1
    s2 = run_suite(suite, out, resume=True, quiet=True)
    assert s2.resumed == 1 and s2.to_run == 1
    final, torn = read_records(path)
    assert not torn and len(final) == 2


def test_two_runs_merge_without_loss_and_report_takes_the_latest(tmp_path: Path) -> None:
    suite = load_suite(str(write_suite(tmp_path / "s.json", tiny_instances(2),
                                       [{"solver": "greedy"}, {"solver": "smooth_complex"}])))
    out = tmp_path / "out"
    a = run_suite(suite, out, quiet=True)
    b = run_suite(suite, out, quiet=True)
    assert a.run_id != b.run_id and a.records_path != b.records_path
    merged = all_records(record_files(out))
    assert len(merged) == 8  # nothing overwritten
    assert len(all_records(record_files(out) * 2)) == 8  # the same file twice: no duplicates
    latest = latest_cells(merged)
    assert len(latest) == 4 and {r["run_id"] for r in latest} == {b.run_id}
    written = report(out, plots=True)
    text = written["summary.md"].read_text()
    assert "greedy" in text and "smooth_complex" in text
    assert (out / "cells.csv").exists() and (out / "profile_time.png").exists()


def _rec(inst: str, method: str, e: float | None, t: float, status: str = "feasible",
         solver: str = "greedy", bound: float | None = None, n: int = 16) -> dict:
    return {"cell": f"{inst}|{method}", "run_id": "r", "instance": inst, "method": method,
            "instance_sha256": hashlib.sha256(inst.encode()).hexdigest(),
            "solver": solver, "status": status, "E_angle": e, "total_s": t,
            "time_limit": 60.0, "free_pixels": n, "finished_at": "2026-01-01T00:00:00",
            "bound": bound, "bound_of": "min E_angle" if bound is not None else None}


def test_report_figures_on_hand_made_records(tmp_path: Path) -> None:
    recs = [
        _rec("a", "A", 1.0, 2.0), _rec("a", "B", 2.0, 1.0),
        _rec("a", "S", 1.0, 30.0, "optimal", "scip", bound=0.99995),
        _rec("b", "A", 4.0, 5.0), _rec("b", "B", 4.0002, 4.0),
        _rec("b", "S", 5.0, 60.0, "feasible", "scip", bound=3.0),
        _rec("c", "A", None, 1.0, "error"), _rec("c", "B", 3.0, 2.0),
        _rec("c", "S", None, 0.0, "skipped", "scip"),
    ]
    cells_df, methods_df, best = tables(recs, merge(load_best(tmp_path / "none.json"), recs))
    assert (best["a"]["E_angle"], best["a"]["bound"], best["a"]["status"]) == (1.0, 0.99995,
                                                                              "certified")
    assert (best["b"]["E_angle"], best["b"]["bound"], best["b"]["status"]) == (4.0, 3.0, "open")
    g = cells_df.set_index(["instance", "method"])
    assert g.loc[("a", "B"), "gap_to_best"] == pytest.approx(1.0)
    assert g.loc[("b", "B"), "gap_to_best"] == pytest.approx(5e-5)
    assert bool(g.loc[("b", "B"), "solved"]) and not bool(g.loc[("a", "B"), "solved"])
    assert g.loc[("b", "S"), "bound_gap"] == pytest.approx(0.25)
    assert g.loc[("b", "S"), "bound_E_angle"] == 3.0 and g.loc[("b", "S"), "instance_status"] \
        == "open"
    milp = dict(_rec("b", "M", 4.5, 1.0, "feasible", "highs", bound=4.776), bound_of="min E_L1")
    c2, _, b2 = tables(recs + [milp], merge(load_best(None), recs + [milp]))
    row = c2.set_index(["instance", "method"]).loc[("b", "M")]
    assert row["bound_E_L1"] == 4.776 and math.isnan(row["bound_E_angle"])  # its own column
    assert b2["b"]["bound"] == 3.0  # an E_L1 bound never bounds E_angle
    m = methods_df.set_index("method")
    # best on counts where another method has a point too: B alone on c is best on nothing
    assert (m.loc["A", "best_on"], m.loc["B", "best_on"], m.loc["S", "best_on"]) == (2, 0, 1)
    assert (m.loc["A", "compared_on"], m.loc["B", "compared_on"], m.loc["S", "compared_on"]
            ) == (2, 2, 2)
    assert m.loc["A", "solved"] == 2 and m.loc["B", "solved"] == 2 and m.loc["S", "solved"] == 1
    assert m.loc["A", "failed"] == 1 and m.loc["S", "skipped"] == 1
    # SGM: A's error counts at the limit; S's unproven run counts at the limit
    assert m.loc["A", "sgm_time_s"] == pytest.approx(
        math.exp((math.log(12) + math.log(15) + math.log(70)) / 3) - 10)
    assert m.loc["S", "sgm_time_s"] == pytest.approx(math.exp((math.log(40) + math.log(70))
                                                              / 2) - 10)
    assert shifted_geomean([0.0, 0.0]) == pytest.approx(0.0)
    methods, insts, T, E = profile_matrices(cells_df)
    # S ran only a and b: fewer than 3 instances common to all, so S (fewest) is left out
    assert insts == ["a", "b", "c"] and methods == ["A", "B"]
    k = {mm: j for j, mm in enumerate(methods)}
    assert E[0, k["B"]] == pytest.approx((2 + 1e-6) / (1 + 1e-6))
    assert E[2, k["A"]] == math.inf and E[2, k["B"]] == pytest.approx(1.0)
    assert T[0, k["A"]] == pytest.approx(1.0) and T[0, k["B"]] == math.inf  # B not solved
    assert T[1, k["B"]] == pytest.approx(1.0) and T[1, k["A"]] == pytest.approx(5.0 / 4.0)
    taus = np.array([1.0, 1.25, 100.0])
    rho = profile(T, taus)
    assert rho[:, k["A"]].tolist() == pytest.approx([1 / 3, 2 / 3, 2 / 3])
    assert rho[:, k["B"]].tolist() == pytest.approx([2 / 3, 2 / 3, 2 / 3])
    best_file = tmp_path / "best.json"
    # a value read from a file counts only when its point re-scores to it: these records
    # name no solution file, so the store keeps their bounds and none of their values
    stored = update_best(best_file, recs)
    assert stored["instances"]["a"].get("E_angle") is None
    assert stored["instances"]["b"]["bound"] == 3.0
    b = merge(empty_store(), [dict(r, status=r["status"]) for r in recs])
    assert b["instances"]["a"]["found_by"]["method"] in ("A", "S")
    assert b["instances"]["b"]["bound"] == 3.0
    b2 = merge(b, [_rec("b", "C", 3.5, 1.0)])  # merging keeps the old entries
    assert b2["instances"]["b"]["E_angle"] == 3.5 and b2["instances"]["a"]["E_angle"] == 1.0
    # a solver whose objective disagreed: its checked point counts, its bound does not; the
    # point lies below S's proven bound, which is then flagged and certifies nothing
    liar = _rec("a", "L", 0.5, 1.0, "objective_mismatch", "scip", bound=0.1)
    b3 = merge(b2, [liar])
    a = b3["instances"]["a"]
    assert a["E_angle"] == 0.5 and a["found_by"]["method"] == "L"
    assert a["bound"] == 0.0 and a["bound_by"] == TRIVIAL_BOUND_BY  # only the trivial bound
    assert a["status"] == "open" and [f["bound"] for f in a["flags"]] == [0.99995]
    _, m2, best2 = tables(recs + [liar], merge(load_best(tmp_path / "none.json"), recs + [liar]))
    assert best2["a"]["E_angle"] == 0.5 and best2["a"]["status"] == "open"
    assert m2.set_index("method").loc["L", "mismatch"] == 1


def _update(p: Path, recs: list[dict], file: str | None = None) -> dict:
    """update_best's merge without its re-scoring (these records have no points): load,
    merge, write, as the store is kept between runs."""
    best = merge(load_best(p), recs, file)
    write_json(p, best)
    return best


def test_best_merge_keeps_the_first_finder_of_a_tie(tmp_path: Path) -> None:
    """The same field re-scored by a later run (last bits apart) keeps its first finder; a
    point better by more than the tie tolerance takes over."""
    p = tmp_path / "best.json"
    _update(p, [_rec("x", "A", 2.0, 1.0)])
    b = _update(p, [_rec("x", "B", 2.0 * (1 - 1e-15), 1.0)])["instances"]["x"]
    assert b["found_by"]["method"] == "A" and b["E_angle"] == 2.0
    b = _update(p, [_rec("x", "C", 2.0 * (1 - 1e-9), 1.0)])["instances"]["x"]
    assert b["found_by"]["method"] == "C"


def test_best_merge_keeps_the_better_entry_with_its_provenance(tmp_path: Path) -> None:
    """Two files, each better at one thing: the merge keeps the better point and the better
    bound, each with the record and file that gave it; a bound above the point is flagged."""
    p = tmp_path / "best.json"
    one = [dict(_rec("x", "A", 2.0, 1.0), git_commit="c1", suite="s1"),
           dict(_rec("x", "S", 2.5, 9.0, "feasible", "scip", bound=1.0), suite="s1")]
    two = [dict(_rec("x", "B", 1.5, 1.0), git_commit="c2", suite="s2", run_id="r2"),
           dict(_rec("x", "T", 3.0, 9.0, "optimal", "cplex", bound=1.4999), run_id="r2")]
    _update(p, one, "records/one.jsonl")
    b = _update(p, two, "records/two.jsonl")["instances"]["x"]
    assert b["E_angle"] == 1.5 and b["found_by"] == {
        "method": "B", "solver": "greedy", "suite": "s2", "run_id": "r2", "cell": "x|B",
        "git_commit": "c2", "finished_at": "2026-01-01T00:00:00", "total_s": 1.0,
        "file": "records/two.jsonl"}
    assert b["bound"] == 1.4999 and b["bound_by"]["method"] == "T"
    assert b["status"] == "certified" and b["gap"] == pytest.approx(1e-4 / 1.5)
    assert _update(p, one, "records/one.jsonl")["instances"]["x"] == b  # idempotent
    high = dict(_rec("x", "U", 4.0, 9.0, "optimal", "gurobi", bound=1.6), run_id="r3")
    b = _update(p, [high], "records/three.jsonl")["instances"]["x"]
    assert b["bound"] == 1.4999 and b["status"] == "certified"
    assert [(f["bound"], f["by"]["method"]) for f in b["flags"]] == [(1.6, "U")]
    lower = _rec("x", "V", 1.0, 1.0)  # a better point than T's bound allows: T is flagged
    b = _update(p, [lower])["instances"]["x"]
    assert b["status"] == "open" and b["bound_by"] == TRIVIAL_BOUND_BY
    assert sorted(f["by"]["method"] for f in b["flags"]) == ["T", "U"]


def _certify_module():
    import importlib.util

    path = Path(__file__).resolve().parents[1] / "benchmarks" / "certify.py"
    spec = importlib.util.spec_from_file_location("certify_bench", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_certification_report_counts_proofs_and_speedups() -> None:
    cert = _certify_module()

    def rec(inst: str, solver: str, mc: str, jb: str, e: float, b: float | None, t: float,
            status: str = "optimal", side: int = 4) -> dict:
        return dict(_rec(inst, f"{solver}/{mc}+{jb}", e, t, status, solver, bound=b),
                    options={"mccormick": mc, "jump_bounds": jb}, width=side, height=side,
                    time_limit=600.0, nodes=10)

    recs = [
        rec("a", "scip", "hull", "tight", 1.0, 0.99995, 5.0),
        rec("a", "scip", "paper", "free", 1.0, 0.99995, 50.0),
        rec("z", "scip", "hull", "tight", 1e-24, -4e-9, 1.0),   # E = 0: 0 is the bound
        rec("z", "scip", "paper", "free", 1e-24, -4e-9, 2.0),
        rec("c", "scip", "hull", "tight", 2.0, 1.0, 600.0, "feasible", side=5),
        rec("d", "scip", "hull", "tight", 2.0, 1.999, 9.0, side=5),  # gap 5e-4: not certified
    ]
    assert cert.certified(recs[0]) and cert.certified(recs[2])
    assert not cert.certified(recs[4]) and not cert.certified(recs[5])
    text = cert.report(recs)
    assert "2 of 2 at 4x4, 0 of 2 at 5x5" in text
    assert "Largest size with every instance certified within the cells' limits: 4x4." in text
    sgm = {k: math.exp(sum(math.log(t + 10) for t in ts) / 2) - 10
           for k, ts in (("paper", (50.0, 2.0)), ("hull", (5.0, 1.0)))}
    row = [ln for ln in text.splitlines() if ln.startswith("| 4 | scip | paper+free |")
           and ln.count("|") == 8]
    # the paper's McCormick: "optimal" for the solver, but its point is worse than its bound
    loose = rec("a", "scip", "paper", "tight", 1.2, 0.9, 3.0)
    assert not cert.certified(loose) and cert.certify_time(loose) == 600.0
    assert row and row[0].split("|")[7].strip() == f"{sgm['paper'] / sgm['hull']:.3g}"


def test_progress_to_a_file_is_one_plain_line_per_cell(tmp_path: Path) -> None:
    """Not on a terminal, progress is one line per finished cell, no carriage returns."""
    suite = tmp_path / "s.json"
    suite.write_text(json.dumps({
        "format": "bendbench.suite/1", "name": "p", "time_limit": 5,
        "instances": [{"generate": {"family": "arcs", "size": s, "seed": 1}} for s in (3, 4)],
        "methods": [{"solver": "smooth_complex"}, {"solver": "greedy"}]}))
    out = subprocess.run([sys.executable, "-m", "bendbench", "bench", "--suite", str(suite),
                          "--out", str(tmp_path / "out"), "--no-plots"],
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    lines = [ln for ln in out.stderr.splitlines() if ln.startswith("[")]
    assert "\r" not in out.stderr
    assert [ln.split("]")[0] for ln in lines] == [f"[{k}/4" for k in range(1, 5)]
    assert all("E_angle" in ln and "left)" in ln for ln in lines)


def test_git_commit_is_dirty_for_code_changes_not_for_results(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """A record's commit names the code: the benchmark's own outputs under results/ (which a
    rerun rewrites) do not make it dirty; any other tracked change does."""
    from bendbench.harness import provenance

    if shutil.which("git") is None:
        pytest.skip("git is not installed")
    run = lambda *a: subprocess.run(["git", *a], cwd=tmp_path, check=True,  # noqa: E731
                                    capture_output=True)
    run("init", "-q")
    (tmp_path / "results").mkdir()
    (tmp_path / "results" / "summary.md").write_text("old\n")
    (tmp_path / "code.py").write_text("x = 1\n")
    run("add", ".")
    run("-c", "user.name=t", "-c", "user.email=t@t", "commit", "-qm", "c")
    monkeypatch.setattr(provenance, "REPO", tmp_path)

    def commit() -> str:
        provenance.git_commit.cache_clear()
        return provenance.git_commit()

    clean = commit()
    assert clean != "unknown" and not clean.endswith("+dirty")
    (tmp_path / "results" / "summary.md").write_text("new\n")
    (tmp_path / "results" / "summary.md").unlink()
    assert commit() == clean
    (tmp_path / "code.py").write_text("x = 2\n")
    assert commit() == clean + "+dirty"
    provenance.git_commit.cache_clear()


def test_a_cell_run_k_times_counts_as_its_median_run() -> None:
    """Three repeats: solved and best on follow the median run, so one lucky run (or one
    unlucky) does not decide them; the spread says how far the runs were apart."""
    from bendbench.harness.tables import median_repeat, spread

    def rep(inst: str, method: str, e: float | None, k: int, t: float = 1.0) -> dict:
        return dict(_rec(inst, method, e, t, "feasible" if e is not None else "error"),
                    cell=f"{inst}|{method}|r{k}", repeat=k, repeats=3)

    lucky = [rep("a", "L", 1.0, 0), rep("a", "L", 3.0, 1), rep("a", "L", 3.0, 2)]
    steady = [rep("a", "S", 2.0, k) for k in range(3)]
    assert median_repeat(lucky)["E_angle"] == 3.0
    assert median_repeat([rep("a", "U", None, 0), rep("a", "U", 2.0, 1),
                          rep("a", "U", 2.5, 2)])["E_angle"] == 2.5
    assert median_repeat(lucky[:2])["E_angle"] == 3.0  # even k: the upper median
    s = spread(lucky)
    assert (s["repeats"], s["outcomes"], s["E_angle_min"], s["E_angle_max"]) == (3, 2, 1.0, 3.0)
    assert spread(steady)["outcomes"] == 1
    recs = lucky + steady
    cells_df, methods_df, _ = tables(recs, merge(empty_store(), recs))
    m = methods_df.set_index("method")
    # L's one run at 1.0 would be best on a and solved; its median run (3.0) is neither
    assert m.loc["S", "best_on"] == 1 and m.loc["L", "best_on"] == 0
    assert m.loc["L", "unstable"] == 1 and m.loc["S", "unstable"] == 0
    assert m.loc["L", "repeats"] == 3 and len(cells_df) == 2
    assert m.loc["L", "E_angle_spread"] == pytest.approx(2.0)  # (3 - 1) / 1
    assert m.loc["S", "E_angle_spread"] == 0.0 and m.loc["S", "time_spread"] == 1.0


def test_repeats_run_every_cell_k_times_with_seeds(tmp_path: Path) -> None:
    """A suite's repeats: k records per cell (keys ``|rK``), repeat r > 0 with seed r on a
    runner that takes one, none on one that does not; the report shows one row per cell and
    the repeats, a work limit from the suite's work_limits in the method."""
    from bendbench.runners import RUNNERS

    methods = [{"solver": "greedy"}]
    if not RUNNERS["highs"].available():
        methods.append({"solver": "highs", "formulation": "milp",
                        "options": {"jump_bounds": "tight"}})
    suite = tmp_path / "s.json"
    suite.write_text(json.dumps({
        "format": "bendbench.suite/1", "name": "rep", "time_limit": 30, "repeats": 3,
        "work_limits": {"highs": 50},
        "instances": [{"generate": {"family": "arcs", "size": 3, "seed": 1}}],
        "methods": methods}))
    out = tmp_path / "out"
    assert main(["bench", "--suite", str(suite), "--out", str(out), "--quiet", "--no-plots",
                 "--no-site"]) == 0
    recs, _ = read_records(next((out / "records").glob("*.jsonl")))
    assert len(recs) == 3 * len(methods)
    for r in recs:
        assert r["cell"].endswith(f"|r{r['repeat']}") and r["repeats"] == 3
        if r["solver"] == "highs":
            assert r.get("seed") == (r["repeat"] or None)
            assert r["method"] == "highs/milp[jump_bounds=tight,work_limit=50]"
        else:
            assert "seed" not in r
    import pandas as pd

    cells = pd.read_csv(out / "cells.csv")
    assert len(cells) == len(methods) and set(cells["repeats"]) == {3}
    assert "Repeats: each cell ran k times" in (out / "summary.md").read_text()


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    with open(f"/proc/{pid}/stat") as fh:  # a zombie is dead
        return fh.read().rsplit(")", 1)[1].split()[0] != "Z"


@pytest.mark.parametrize("sig", [pytest.param(signal.SIGINT, marks=pytest.mark.slow),
                                 signal.SIGTERM])
def test_an_interrupted_bench_ends_at_once_in_one_line_and_keeps_its_records(
        tmp_path: Path, sig: signal.Signals) -> None:
    """Ctrl-C (or SIGTERM) with cells in flight: the command ends within seconds, not after
    its cells; one line, no traceback, exit 130; the finished cells' records stay whole and no
    temporary file is left; the cells' children are gone."""
    pids = tmp_path / "pids"
    pids.mkdir()
    suite = write_suite(tmp_path / "s.json", tiny_instances(4),
                        [{"solver": "fake_slow"}, {"solver": "fake_sleep"}], time_limit=120)
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "bendbench.cli", "bench", "--suite", str(suite), "--out",
           str(out), "--quiet", "--no-plots", "--jobs", "2"]
    proc = subprocess.Popen(cmd, env={**_env(), fake_runners.PIDS_ENV: str(pids)},
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                            preexec_fn=sigint_as_in_a_terminal)
    deadline = time.time() + 120
    def written() -> int:
        files = record_files(out) if (out / "records").exists() else []
        return len(read_records(files[0])[0]) if files else 0

    while time.time() < deadline and (len(list(pids.iterdir())) < 2 or written() < 4):
        time.sleep(0.05)  # the fake_slow cells are recorded, both jobs' cells are sleeping
    children = [int(p.name) for p in pids.iterdir()]
    assert len(children) == 2 and all(_alive(c) for c in children)
    t = time.time()
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=30)
    assert time.time() - t < 15  # not the cells' 60 s
    assert proc.returncode == 130, err
    assert err.strip().count("\n") == 0 and "interrupted" in err and "Traceback" not in err
    assert not any(_alive(c) for c in children)
    (records,) = record_files(out)
    recs, torn = read_records(records)
    assert not torn and len(recs) == 4 and {r["solver"] for r in recs} == {"fake_slow"}
    assert not [p for p in out.rglob("*") if ".tmp" in p.name or p.name.endswith(".part")]


def test_an_interrupted_solve_ends_in_one_line_and_leaves_no_child(tmp_path: Path) -> None:
    pids = tmp_path / "pids"
    pids.mkdir()
    inst = tmp_path / "i.json"
    assert main(["generate", "--family", "arcs", "--size", "4", "-o", str(inst)]) == 0
    cmd = [sys.executable, "-m", "bendbench.cli", "solve", str(inst), "--solver", "fake_sleep",
           "--time-limit", "120", "-o", str(tmp_path / "s.json")]
    proc = subprocess.Popen(cmd, env={**_env(), fake_runners.PIDS_ENV: str(pids)},
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                            preexec_fn=sigint_as_in_a_terminal)
    deadline = time.time() + 60
    while time.time() < deadline and not list(pids.iterdir()):
        time.sleep(0.05)
    (child,) = [int(p.name) for p in pids.iterdir()]
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=30)
    assert proc.returncode == 130 and err.strip().count("\n") == 0 and "Traceback" not in err
    assert not _alive(child) and not (tmp_path / "s.json").exists()
