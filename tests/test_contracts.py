"""The redesign's contracts: one record writer and reader, capabilities read as data, options
resolved once with declared domains, the command line's conventions, the shared solve skeleton."""

from __future__ import annotations

import ast
import csv
import json
import math
import pickle
from pathlib import Path
from typing import Any

import fake_runners  # noqa: F401  (registers the test doubles)
import numpy as np
import pytest
from test_architecture import REPO, modules

import bendbench
from bendbench.algorithms.polish import POLISH_METHODS
from bendbench.cli import build_parser, main
from bendbench.ground.colmap import FILE_FORMATS, seal
from bendbench.ground.errors import FormatError
from bendbench.ground.instance import read_instance
from bendbench.ground.options import Choice, Number, Option, Options, resolve
from bendbench.harness import external
from bendbench.harness.records import RecordFile, read_records, repair
from bendbench.harness.solve import resolve_method
from bendbench.harness.tables import cell_time
from bendbench.harness.verify import bound_meaning
from bendbench.instances import FAMILIES, generate
from bendbench.models import FORMULATIONS
from bendbench.models.common import MCCORMICK, Formulation
from bendbench.runners import RUNNERS, Kind, Status
from bendbench.runners.base import ModelSize, RawResult, SolveRequest, holds
from bendbench.runners.solver import ModelInput, Outcome, ladder, solve_with
from conftest import committed_e_angle, map_view

LIB = REPO / "instances" / "library"


# ---- one record writer and reader ------------------------------------------------------------
def test_solve_record_then_report_records(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    """``solve --record F`` twice, then ``report --records F``: both runs are tabulated."""
    inst = LIB / "mixed-8-s1.json"
    rec = tmp_path / "runs.jsonl"
    for solver in ("greedy", "smooth_complex"):
        assert main(["solve", str(inst), "--solver", solver, "--time-limit", "30",
                     "--record", str(rec), "-o", str(tmp_path / f"{solver}.json")]) == 0
    recs, torn = read_records(rec)
    assert not torn and [r["solver"] for r in recs] == ["greedy", "smooth_complex"]
    assert {r["suite"] for r in recs} == {"solve"} and len({r["run_id"] for r in recs}) == 2
    assert all(r["cell"].startswith("mixed-8-s1|") and r["E_angle"] is not None for r in recs)
    out = tmp_path / "report"
    assert main(["report", "--out", str(out), "--records", str(rec), "--no-plots"]) == 0
    methods = (out / "methods.csv").read_text()
    assert "greedy" in methods and "smooth_complex" in methods
    with open(out / "cells.csv", newline="") as fh:
        assert [r["instance"] for r in csv.DictReader(fh)] == ["mixed-8-s1"] * 2
    best = json.loads((out / "best.json").read_text())
    known = committed_e_angle(read_instance(inst))  # the committed bests are merged in
    assert best["instances"]["mixed-8-s1"]["E_angle"] == min(
        [r["E_angle"] for r in recs] + ([known] if known is not None else []))
    assert "the committed bests" in (out / "summary.md").read_text()


def test_an_append_repairs_a_missing_final_newline(tmp_path: Path) -> None:
    """A file cut short mid-line gets a newline first: the torn line stays one bad line, the
    next record is whole; ``repair`` then drops the torn one."""
    p = tmp_path / "r.jsonl"
    f = RecordFile(p)
    f.append({"cell": "a", "x": 1})
    with open(p, "a") as fh:
        fh.write('{"cell": "b", "x"')  # a write cut short by a kill
    recs, torn = read_records(p)
    assert [r["cell"] for r in recs] == ["a"] and torn
    f.append({"cell": "c", "x": 3})
    lines = p.read_text().splitlines()
    assert lines[1] == '{"cell": "b", "x"' and json.loads(lines[2])["cell"] == "c"
    with pytest.raises(FormatError, match="line 2: bad JSON"):
        read_records(p)  # the torn line is no longer last: the file says so
    p.write_text(p.read_text().replace('{"cell": "b", "x"\n', ""))
    f.append({"cell": "d"})
    assert [r["cell"] for r in repair(p)] == ["a", "c", "d"]


def _calls(tree: ast.AST) -> list[tuple[str, ast.Call]]:
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Call):
            fn = node.func
            name = fn.id if isinstance(fn, ast.Name) else fn.attr if isinstance(
                fn, ast.Attribute) else ""
            out.append((name, node))
    return out


def test_records_are_appended_by_the_records_module_alone() -> None:
    """Outside harness/records.py nothing opens a file for appending (``O_APPEND`` or mode
    ``"a"``), and outside runners/ nothing builds a Runner (no fake runner dresses an external
    point for verification)."""
    bad = []
    for name, path in modules().items():
        tree = ast.parse(path.read_text())
        for fn, call in _calls(tree):
            modes = [a.value for a in call.args[1:2] if isinstance(a, ast.Constant)]
            modes += [k.value.value for k in call.keywords
                      if k.arg == "mode" and isinstance(k.value, ast.Constant)]
            if fn == "open" and any(isinstance(m, str) and "a" in m for m in modes) \
                    and name != "bendbench.harness.records":
                bad.append(f"{name}: open(..., 'a')")
            if fn == "Runner" and not name.startswith("bendbench.runners"):
                bad.append(f"{name}: Runner(...)")
        if "O_APPEND" in path.read_text() and name != "bendbench.harness.records":
            bad.append(f"{name}: O_APPEND")
    assert not bad, bad


def test_import_solution_goes_through_the_harness_verification(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """An external point is verified by the same function as a solver's: counted here."""
    from bendbench.ground.instance import read_instance
    from bendbench.models.arrays import build
    from bendbench.models.handover import write

    inst_path = LIB / "arcs-8-s1.json"
    inst = read_instance(inst_path)
    model = build(inst, "milp", mccormick="hull", jump_bounds="tight")
    mps = tmp_path / "m.mps"
    write(model, inst, "mps", mps)
    colmap = map_view(mps)
    inst.write(tmp_path / "arcs-8-s1.json")  # a map names files beside its model only
    colmap["instance_file"] = "arcs-8-s1.json"
    seal(colmap, mps)
    from bendbench.models.arrays_point import tight_point

    x = tight_point(inst, model, np.where(inst.mask, 0.0, np.nan),
                    np.where(inst.mask, 0.0, np.nan), np.zeros((8, 7), int),
                    np.zeros((7, 8), int))
    sol = tmp_path / "x.sol"
    sol.write_text("".join(f"c{k} {float(v)!r}\n" for k, v in enumerate(x)))
    calls: list[dict[str, Any]] = []
    real = external.verify_and_polish

    def spy(*a: Any, **k: Any) -> Any:
        calls.append(k)
        return real(*a, **k)

    monkeypatch.setattr(external, "verify_and_polish", spy)
    res = external.import_solution(str(mps), str(sol), str(tmp_path / "out.json"), "mine",
                                   str(tmp_path / "results"))
    assert res.written and res.record["status"] == "feasible"
    assert len(calls) == 1 and calls[0]["solver"] == "mine" and calls[0]["kind"] == "external"
    assert res.record["solver_kind"] == "external"
    assert read_records(tmp_path / "results" / "records" / "external.jsonl")[0][0]["cell"] \
        == res.record["cell"]


# ---- capabilities are read -------------------------------------------------------------------
def test_a_start_for_a_runner_that_takes_none_is_an_error(
        tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    inst = str(LIB / "mixed-8-s1.json")
    assert main(["solve", inst, "--solver", "greedy", "--start", "smooth_complex",
                 "--time-limit", "10", "-o", str(tmp_path / "g.json")]) == 2
    err = capsys.readouterr().err
    assert "--start" in err and "greedy" in err and err.count("\n") == 1
    assert not (tmp_path / "g.json").exists()
    assert main(["solve", inst, "--solver", "alternate", "--start", "missing.json",
                 "--time-limit", "10", "-o", str(tmp_path / "a.json")]) == 2
    assert "neither a solution file nor a baseline" in capsys.readouterr().err


class _Stop(Exception):
    """Raised by the spies once they have seen the model input asked for."""


def _spy_inputs(monkeypatch: pytest.MonkeyPatch) -> list[str]:
    """Patch every place a runner turns a request into a model input; record the format."""
    import importlib

    from bendbench.runners import solver

    seen: list[str] = []

    def spy(req: Any, fmt: str, directory: Any, *form: Any) -> Any:
        seen.append(fmt)
        raise _Stop

    monkeypatch.setattr(solver, "prepare", spy)
    for name in RUNNERS:
        mod = importlib.import_module(RUNNERS[name].solve.__module__)
        if hasattr(mod, "write_for"):
            monkeypatch.setattr(mod, "write_for", spy)
    return seen


CASES = [(n, f) for n in sorted(RUNNERS) if RUNNERS[n].reads and not n.startswith("fake_")
         for f in sorted(FORMULATIONS) if RUNNERS[n].refuses(FORMULATIONS[f]) is None
         and not FORMULATIONS[f].fixed_jumps]


@pytest.mark.parametrize("name,formulation", CASES)
def test_a_runner_reads_the_first_declared_input_that_holds_the_model(
        name: str, formulation: str, monkeypatch: pytest.MonkeyPatch) -> None:
    r = RUNNERS[name]
    if r.available():
        pytest.skip(r.available())
    seen = _spy_inputs(monkeypatch)
    method = resolve_method(name, formulation)
    req = SolveRequest(generate("lines", 3), formulation, method.options, 5.0,
                       solver_options=method.solver_options)
    with pytest.raises(_Stop):
        r.solve(req)
    first = next(fmt for fmt in r.formats if holds(fmt, FORMULATIONS[formulation]))
    assert seen == [first] == [r.input_for(FORMULATIONS[formulation])]


def test_scip_reads_arrays_or_the_nl_file_as_asked(monkeypatch: pytest.MonkeyPatch) -> None:
    r = RUNNERS["scip"]
    if r.available():
        pytest.skip(r.available())
    assert r.formats == ("arrays", "nl")
    for form, read, expect in (("miqp_exact", "auto", "arrays"), ("miqp_exact", "nl", "nl"),
                               ("minlp_cubic", "auto", "nl")):
        seen = _spy_inputs(monkeypatch)
        method = resolve_method("scip", form, {"read": read})
        with pytest.raises(_Stop):
            r.solve(SolveRequest(generate("lines", 3), form, method.options, 5.0,
                                 solver_options=method.solver_options))
        assert seen == [expect]
    with pytest.raises(FormatError, match="cannot hold minlp_cubic"):
        resolve_method("scip", "minlp_cubic", {"read": "arrays"})


def test_file_solvers_declare_only_formats_they_read_right() -> None:
    """Gurobi and CPLEX misread Pyomo's MPS QUADOBJ section (their docstrings): they declare
    the LP file alone, and every declared input is one the project writes."""
    for r in RUNNERS.values():
        assert set(r.formats) <= {"arrays", *FILE_FORMATS}, r.name
        if r.kind is Kind.BASELINE:
            assert not r.formats and not r.model_classes
    assert RUNNERS["gurobi"].formats == ("lp",) and RUNNERS["cplex"].formats == ("lp",)


def test_the_time_rule_follows_the_declared_kind() -> None:
    """A baseline or heuristic that stopped counts its time; an exact solver without a proof
    is charged its limit, whatever its name (fake_slow is a baseline not named greedy)."""
    base = {"status": "feasible", "time_limit": 10.0, "total_s": 1.5}
    assert RUNNERS["fake_slow"].kind is Kind.BASELINE
    assert cell_time({**base, "solver": "fake_slow"}) == 1.5  # an old record: the registry
    assert cell_time({**base, "solver": "anything", "solver_kind": "baseline"}) == 1.5
    assert cell_time({**base, "solver": "anything", "solver_kind": "heuristic"}) == 1.5
    assert cell_time({**base, "solver": "greedy", "solver_kind": "exact"}) == 10.0
    assert cell_time({**base, "solver": "highs", "status": "optimal"}) == 1.5
    assert cell_time({**base, "solver": "highs"}) == 10.0
    assert math.isnan(cell_time({**base, "solver": "highs", "status": "skipped"}))


def test_bound_meaning_reads_the_formulation_flags() -> None:
    exact = RUNNERS["highs"]
    kw = {"summary": "", "model_class": FORMULATIONS["milp"].model_class,
          "objective_energy": "E_L1", "exact_for_e_angle": False, "options": {},
          "build": lambda *a: None}
    plain = Formulation(name="zz_plain", **kw)
    bounding = Formulation(name="zz_bounds", bounds_e_angle=True, **kw)
    fixed = Formulation(name="zz_fixed", fixed_jumps=True, **kw)
    switch = Formulation(name="zz_switch", objective_energy_if=(("l1", True, "E_x"),), **kw)
    assert bound_meaning(exact, plain, {}) == "min E_L1"
    assert bound_meaning(exact, bounding, {}) == "min E_angle"
    assert bound_meaning(exact, fixed, {}) == "min E_angle with the given jumps"
    assert bound_meaning(exact, switch, {"l1": True}) == "min E_x"
    assert bound_meaning(RUNNERS["lns"], bounding, {}) is None  # a heuristic proves nothing
    assert bound_meaning(exact, None, {}) is None
    f = FORMULATIONS["miqp_exact"]  # the paper's McCormick is a relaxation: still a bound
    assert f.is_relaxation({"mccormick": "paper"}) and f.bounds_e_angle


def _string_constants(node: ast.AST) -> list[str]:
    if isinstance(node, ast.Constant) and isinstance(node.value, str):
        return [node.value]
    if isinstance(node, ast.Tuple | ast.List | ast.Set):
        return [s for e in node.elts for s in _string_constants(e)]
    return []


def test_no_registered_name_is_tested_outside_the_registries() -> None:
    """No comparison with a registered runner or formulation name, outside the modules that
    register them (the runners' and formulations' own files)."""
    names = set(RUNNERS) | set(FORMULATIONS)
    bad = []
    for mod, path in modules().items():
        if mod.startswith("bendbench.runners.") or (
                mod.startswith("bendbench.models.") and mod.rpartition(".")[2] in FORMULATIONS):
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Compare):
                for side in [node.left, *node.comparators]:
                    hits = names & set(_string_constants(side))
                    if hits:
                        bad.append(f"{mod}:{node.lineno}: {sorted(hits)}")
    assert not bad, bad


# ---- options ----------------------------------------------------------------------------------
def test_options_resolve_once_into_a_frozen_object() -> None:
    spec = {"k": Option("k", 4, Number(int, lo=2), "a side"),
            "t": Option("t", 2.0, Number(float, lo=0.0, lo_open=True), "seconds"),
            "m": Option("m", "a", Choice(("a", "b")), "a switch")}
    o = resolve(spec, {"k": 20, "t": 3}, "x")
    assert o == {"k": 20, "t": 3.0, "m": "a"} and isinstance(o["t"], float)
    assert resolve(spec, o, "x") is o  # already resolved: passed through, not checked again
    assert resolve(spec, o, "y") is not o
    with pytest.raises(TypeError, match="frozen"):
        o["k"] = 3  # type: ignore[index]
    assert pickle.loads(pickle.dumps(o)) == o and json.loads(json.dumps(o)) == dict(o)
    for bad in ({"k": 1}, {"k": 2.5}, {"k": True}, {"t": 0}, {"t": math.inf}, {"m": "c"},
                {"z": 1}):
        with pytest.raises(FormatError):
            resolve(spec, bad, "x")


def test_numeric_option_domains_take_values_no_list_named() -> None:
    m = resolve_method("lns", "milp", {"window_time": 3, "window": 7})
    assert m.solver_options["window_time"] == 3.0 and m.solver_options["window"] == 7
    assert resolve_method("greedy", None, {"radius": 20}).solver_options["radius"] == 20
    assert isinstance(m.options, Options) and set(m.options) == set(FORMULATIONS["milp"].options)
    with pytest.raises(FormatError, match="window_time"):
        resolve_method("lns", "milp", {"window_time": -1})


# ---- the command line -------------------------------------------------------------------------
def test_version_and_solvers(capsys: pytest.CaptureFixture) -> None:
    with pytest.raises(SystemExit) as exc:
        main(["--version"])
    assert exc.value.code == 0 and capsys.readouterr().out.strip() == \
        f"bendbench {bendbench.__version__}"
    assert main(["solvers", "--json"]) == 0
    rows = {r["name"]: r for r in json.loads(capsys.readouterr().out)}
    assert set(rows) == set(RUNNERS)
    for name, r in rows.items():
        assert r["available"] is (RUNNERS[name].available() is None)
        assert r["available"] or r["reason"]
        assert r["kind"] == RUNNERS[name].kind.value
        if RUNNERS[name].edition is not None:
            assert r["edition"]["linear"]
    assert main(["solvers"]) == 0
    text = capsys.readouterr().out
    assert all(name in text for name in RUNNERS)


def _choices(parser: Any, command: str, flag: str) -> list[Any]:
    sub = next(a for a in parser._actions if a.dest == "command").choices[command]
    return list(next(a for a in sub._actions if flag in a.option_strings).choices)


def test_choice_lists_come_from_the_registries() -> None:
    from bendbench.harness.solution_files import SOLUTION_FORMATS
    from bendbench.models.common import JUMP_BOUNDS, STROKES

    p = build_parser()
    assert _choices(p, "generate", "--family") == sorted(FAMILIES)
    assert _choices(p, "solve", "--polish") == list(POLISH_METHODS)
    for cmd in ("solve", "export"):
        assert _choices(p, cmd, "--mccormick") == list(MCCORMICK.choices)
        assert _choices(p, cmd, "--jump-bounds") == list(JUMP_BOUNDS.choices)
        assert _choices(p, cmd, "--strokes") == list(STROKES.choices)
    assert _choices(p, "export", "--format") == list(FILE_FORMATS)
    assert _choices(p, "import-solution", "--sol-format") == list(SOLUTION_FORMATS)


# ---- the solve skeleton -----------------------------------------------------------------------
def test_the_status_ladder() -> None:
    assert ladder(True, False, True) is Status.OPTIMAL
    assert ladder(False, True, False) is Status.INFEASIBLE
    assert ladder(False, False, True) is Status.FEASIBLE
    assert ladder(False, False, False) is Status.NO_SOLUTION


class _Fake:
    """An adapter that says what it is told, and remembers what it was asked."""

    errors = (RuntimeError,)
    infinity = 1e20

    def __init__(self, outcome: Outcome | None = None, fail: str | None = None) -> None:
        self.said, self.fail, self.asked = outcome, fail, []

    def version(self) -> str:
        return "0"

    def open(self, inp: ModelInput) -> Any:
        if self.fail:
            raise RuntimeError(self.fail)
        return inp

    def size(self, m: Any) -> ModelSize:
        return ModelSize(10**6, 1, True, False)

    def configure(self, m: Any, time_limit: float, threads: int, gap: float) -> None:
        self.asked.append(("limits", threads, gap))

    def is_mip(self, m: Any) -> bool:
        return True

    def set_start(self, m: Any, inp: ModelInput) -> float | None:
        self.asked.append("start")
        return inp.start_objective

    def watch(self, m: Any, incumbents: list[float]) -> None:
        incumbents.append(-1.0)

    def optimize(self, m: Any) -> None:
        self.asked.append("optimize")

    def outcome(self, m: Any, is_mip: bool) -> Outcome:
        assert self.said is not None
        return self.said

    def values(self, m: Any, inp: ModelInput) -> np.ndarray:
        assert inp.model is not None
        return np.zeros(inp.model.n_cols)

    def is_size_error(self, exc: BaseException) -> bool:
        return "size" in str(exc)

    def close(self, m: Any) -> None:
        self.asked.append("close")


def test_the_skeleton_runs_every_adapter_the_same_way() -> None:
    inst = generate("lines", 3)
    highs = RUNNERS["highs"]  # reads arrays, no edition
    method = resolve_method("highs", "milp")
    zero = (np.zeros((3, 3)), np.zeros((3, 3)), np.zeros((3, 2), int), np.zeros((2, 3), int))
    req = SolveRequest(inst, "milp", method.options, 5.0, threads=2, start=zero, gap=1e-3)
    a = _Fake(Outcome(False, False, True, objective=1.0, bound=1e25, nodes=3, message="m"))
    out = solve_with(a, highs, req)  # type: ignore[arg-type]
    assert out.status is Status.FEASIBLE and out.bound is None  # 1e25: "no bound" here
    assert out.alpha is not None and out.objective == 1.0 and out.nodes == 3
    assert out.start_objective is not None and out.extra["first_incumbent"] == -1.0
    assert a.asked == [("limits", 2, 1e-3), "start", "optimize", "close"]
    for fail, status in (("size limit", Status.SKIPPED), ("boom", Status.ERROR)):
        out = solve_with(_Fake(fail=fail), highs, req)  # type: ignore[arg-type]
        assert out.status is status and fail in out.message
    edition = RUNNERS["cplex"]  # over its free edition's limit: skipped before it optimises
    if edition.available() is None and edition.restricted():
        from dataclasses import replace
        r = replace(edition, formats=("arrays",))
        a = _Fake(Outcome(True, False, True))
        out = solve_with(a, r, req)  # type: ignore[arg-type]
        assert out.status is Status.SKIPPED and "optimize" not in a.asked
    assert isinstance(RawResult(Status.FEASIBLE).extra, dict)


def test_a_whole_hostile_last_line_is_refused_not_dropped_as_torn(tmp_path: Path) -> None:
    """Only a line whose JSON ends too early is a torn write; a whole line the strict parser
    refuses (a 5000-digit number, a lone surrogate) is an error naming the line."""
    for bad in ('{"cell": "b", "x": ' + "9" * 5000 + "}", '{"cell": "\\ud800"}'):
        p = tmp_path / "r.jsonl"
        p.write_text('{"cell": "a"}\n' + bad + "\n")
        with pytest.raises(FormatError, match="line 2"):
            read_records(p)


# ---- one question before a run -------------------------------------------------------------
def test_can_run_answers_every_question_with_what_it_is_about() -> None:
    """``Runner.can_run`` refuses each wrong request with the flag it concerns (the method's
    errors) or as a skip (this machine, the edition), and lets a right one through."""
    from dataclasses import replace

    from bendbench.runners.base import Ask, ModelSize

    def about(runner: str, ask: Ask) -> str | None:
        why = RUNNERS[runner].can_run(ask)
        return None if why is None else why.about

    assert about("greedy", Ask("milp")) == "--formulation"          # a baseline: none
    assert about("highs", Ask(None)) == "--formulation"             # a solver needs one
    assert about("highs", Ask("minlp_cubic")) == "--formulation"    # not its class
    assert about("highs", Ask("milp")) is None
    lns = resolve_method("lns", "milp")
    assert about("lns", Ask("milp", {**lns.merged, "sub_solver": "scip"})) == "--option"
    assert about("lns", Ask("milp", lns.merged)) is None
    assert about("glpk", Ask("milp", start=True)) == "--start"      # takes no start
    assert about("highs", Ask("qp_polish", start=False)) == "--start"  # needs one
    assert about("highs", Ask("qp_polish", start=True)) is None
    gone = replace(RUNNERS["highs"], available=lambda: "not installed here")
    why = gone.can_run(Ask("milp", here=True))
    assert why is not None and why.about == "here" and why.skips and str(why) == \
        "not installed here"
    assert gone.can_run(Ask("milp")) is None  # this machine is asked only when asked
    small = replace(RUNNERS["cplex"], restricted=lambda: True)
    big = ModelSize(5000, 5000, True, True)
    why = small.can_run(Ask(method=False, size=big))
    assert why is not None and why.about == "size" and why.skips and "5000" in why.reason
    assert small.can_run(Ask(method=False, size=ModelSize(10, 10, True, True))) is None
    for r in RUNNERS.values():  # every registered runner answers the bare question
        assert r.can_run(Ask(method=False)) is None


def test_a_solver_adapter_is_one_class_under_its_declaration() -> None:
    """Every solver module that has an adapter class registers it with ``@solver_adapter``
    (no module-level ``solve`` or ``RUNNER = register(...)`` repeats the skeleton), and
    outside the runner contract nothing asks ``available``, ``refuses``, ``validate`` or an
    edition's ``refusal`` itself: ``can_run`` is the one question."""
    bad = []
    adapters = 0
    trees = {mod: ast.parse(path.read_text()) for mod, path in modules().items()}
    # the protocol and the bases other adapters extend are not solvers themselves
    bases = {"Protocol"} | {getattr(b, "id", "") for t in trees.values() for n in t.body
                            if isinstance(n, ast.ClassDef) for b in n.bases}
    for mod, tree in trees.items():
        classes = [n for n in tree.body if isinstance(n, ast.ClassDef)
                   and n.name.endswith("Adapter") and mod.startswith("bendbench.runners.")
                   and n.name not in bases
                   and not any(getattr(b, "id", "") == "Protocol" for b in n.bases)]
        for c in classes:
            decos = [d for d in c.decorator_list if isinstance(d, ast.Call)
                     and getattr(d.func, "id", "") == "solver_adapter"]
            if not decos:
                bad.append(f"{mod}: {c.name} is not registered by @solver_adapter")
            adapters += bool(decos)
            if decos and any(isinstance(n, ast.FunctionDef) and n.name == "solve"
                             for n in tree.body):
                bad.append(f"{mod}: a module-level solve beside the adapter")
        if mod == "bendbench.runners.base":
            continue
        for node in ast.walk(tree):
            if not (isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute)):
                continue
            fn = node.func
            edition = fn.attr == "refusal" and isinstance(fn.value, ast.Attribute) \
                and fn.value.attr.lower() == "edition"  # a free edition, asked directly
            if fn.attr in ("available", "refuses", "validate") or edition:
                bad.append(f"{mod}:{node.lineno}: .{fn.attr}(...)")
    assert adapters >= 11, adapters
    assert not bad, "\n".join(bad)
