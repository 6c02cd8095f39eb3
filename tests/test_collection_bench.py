"""bench-collection: reference values from the solvers run on a collection's own files, every
point checked and re-scored, bounds that contradict a point left out, answers that resume."""

from __future__ import annotations

import csv
import gzip
import io
import json
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from bendbench.algorithms.polish import polish
from bendbench.cli import main
from bendbench.ground.colmap import map_path
from bendbench.ground.instance import Instance, read_instance
from bendbench.ground.solution import read_solution
from bendbench.harness.collection import export_collection
from bendbench.harness.collection_bench import bench_collection
from bendbench.harness.collection_values import proves
from bendbench.harness.external import find_instance, map_jumps
from bendbench.harness.feasibility import check_point, load_map
from bendbench.harness.manifest import read_manifest
from bendbench.harness.solution_files import read_solution_file
from bendbench.runners.model_files import FileLimits
from conftest import brute_force_once, tiny

pytest.importorskip("pyscipopt")

LIMITS = FileLimits(100000, 15.0)  # SCIP proves every model here within it
FORMULATIONS = ["milp", "miqp_exact", "qp_polish"]  # the cubic: a slow test of its own


def small() -> Instance:
    mask = np.ones((3, 3), bool)
    mask[2, 2] = mask[2, 0] = False  # 8 edges: brute force enumerates 3^8 jumps
    return tiny(3, 3, [(0, 0, 0.3, 1.0), (1, 1, 2.2, 0.5), (2, 0, -0.6, 2.0)], mask=mask,
                name="cbsmall")


def small_suite(folder: Path) -> Path:
    """A suite file in ``folder`` naming the 3x3 instance beside it."""
    small().write(folder / "cbsmall.json")
    (folder / "suite.json").write_text(json.dumps({
        "format": "bendbench.suite/1", "name": "cbsuite", "time_limit": 10,
        "instances": [{"file": "cbsmall.json"}], "methods": [{"solver": "greedy"}]}))
    return folder / "suite.json"


def solu(root: Path) -> dict[str, tuple[str, float | None]]:
    """NAME -> (=opt=/=best=/=unkn=, value) of a collection's .solu (=bestdual= lines left)."""
    out: dict[str, tuple[str, float | None]] = {}
    for line in (root / "collection.solu").read_text().splitlines():
        tok = line.split()
        if tok[0] != "=bestdual=":
            out[tok[1]] = (tok[0], float(tok[2]) if len(tok) > 2 else None)
    return out


def bestdual(root: Path) -> dict[str, float]:
    """NAME -> BOUND of the .solu's =bestdual= lines."""
    return {t[1]: float(t[2]) for t in (line.split() for line in
                                        (root / "collection.solu").read_text().splitlines())
            if t[0] == "=bestdual="}


@pytest.fixture(scope="module")
def benched(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A 3x3 collection (default variants of four formulations, .mps/.lp/.nl) benched once by
    HiGHS and SCIP."""
    d = tmp_path_factory.mktemp("cb")
    small_suite(d)
    export_collection(str(d / "suite.json"), d / "c", FORMULATIONS, ("mps", "lp", "nl"),
                      which="default")
    summary = bench_collection(d / "c", ["highs", "scip"], LIMITS, jobs=2)
    assert summary.ran > 0 and not summary.contradictions
    return d / "c"


def test_every_model_gets_a_value_and_the_exact_ones_the_brute_force_optimum(benched: Path
                                                                           ) -> None:
    values = solu(benched)
    assert values and all(st in ("=opt=", "=best=") for st, _ in values.values())
    best = brute_force_once(small()).energy  # every jump in {-1, 0, 1}^E, each polished
    st, v = values["cbsmall_miqp_exact_jf-mch-sf"]
    assert st == "=opt=" and v is not None and proves(v, best) and proves(best, v)


@pytest.mark.slow
def test_the_cubic_value_and_bound_bracket_the_brute_force_optimum(tmp_path: Path) -> None:
    """SCIP does not prove the 3x3 cubic within 15 s: its verified point lies at or above the
    optimum, its bound at or below."""
    small_suite(tmp_path)
    export_collection(str(tmp_path / "suite.json"), tmp_path / "c", ["minlp_cubic"], ("nl",),
                      which="default")
    bench_collection(tmp_path / "c", ["scip"], LIMITS)
    best = brute_force_once(small()).energy
    st, v = solu(tmp_path / "c")["cbsmall_minlp_cubic_jf-sf"]
    dual = bestdual(tmp_path / "c").get("cbsmall_minlp_cubic_jf-sf", 0.0)
    assert v is not None and v >= best - 1e-9 and dual <= best + 1e-9


def test_qp_polish_value_is_the_polish_qp_at_the_exported_jumps(benched: Path) -> None:
    st, v = solu(benched)["cbsmall_qp_polish_sf"]
    inst = read_instance(benched / "instances" / "cbsmall.json")
    jumps = read_solution(benched / "models" / "cbsmall_qp_polish_sf.jumps.json", inst)
    ref = polish(inst, jumps.p_right, jumps.p_up).energy
    assert st == "=opt=" and v is not None and abs(v - ref) <= 1e-6 * max(1.0, ref)


def test_both_solvers_agree_where_both_prove_the_milp(benched: Path) -> None:
    answers = [json.loads(p.read_text()) for p in (benched / "bench" / "answers").glob(
        "cbsmall_milp_*.json")]
    proved = [a for a in answers if a["status"] == "optimal"]
    assert {a["solver"] for a in proved} == {"highs", "scip"}
    vals = [a["objective_rescored"] for a in proved]
    assert max(vals) - min(vals) <= 1e-4 * max(1.0, max(vals))


def test_each_sol_beside_a_model_is_feasible_at_its_solu_value(benched: Path) -> None:
    values = solu(benched)
    rows = [r for r in read_manifest(benched / "manifest.csv") if r["sol_file"]]
    assert {r["format"] for r in rows} == {"mps", "lp", "nl"}
    for r in rows:
        model = benched / r["file"]
        colmap = load_map(model)
        mp = map_path(model)
        inst = find_instance(colmap, mp, None)
        sol = read_solution_file(benched / r["sol_file"])
        assert sol.values is not None
        check = check_point(inst, colmap, sol.values, map_jumps(colmap, mp, inst))
        assert check.feasible, r["sol_file"]
        # the file's own objective there is the value: an .nl's epigraphs are tight
        assert check.objective == pytest.approx(values[r["name"]][1], rel=1e-9, abs=1e-12)
        assert sol.objective == pytest.approx(check.objective, rel=1e-12, abs=1e-15)


def test_a_tampered_point_is_solved_again_and_a_false_bound_is_left_out(benched: Path) -> None:
    before = solu(benched)
    answers = benched / "bench" / "answers"
    pt = benched / "bench" / "points" / "cbsmall_milp_jf-mcp-sf.highs.sol"
    lines = pt.read_text().splitlines()
    name, value = lines[1].split()
    lines[1] = f"{name} {float(value) + 0.25!r}"
    pt.write_text("\n".join(lines) + "\n")  # the point no longer hashes to its answer
    a = answers / "cbsmall_qp_polish_sf.highs.json"
    ans = json.loads(a.read_text())
    ans["bound"] = ans["objective_rescored"] + 1.0  # a bound above the verified point
    ans["objective_rescored"] = 0.0  # and a value the point does not score
    a.write_text(json.dumps(ans))
    summary = bench_collection(benched, ["highs", "scip"], LIMITS)
    assert summary.ran == 1  # the tampered point's solve, again
    assert any("cbsmall_qp_polish_sf" in c and "highs" in c for c in summary.contradictions)
    after = solu(benched)
    assert after == before  # SCIP's proof stands; the re-scored point gives the same value


def run_cli(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "bendbench", *args], capture_output=True,
                          text=True, timeout=300)


def test_cli_bad_input_is_one_line_and_exit_2(tmp_path: Path, benched: Path,
                                             capsys: pytest.CaptureFixture) -> None:
    def cli(*args: str) -> tuple[int, str]:  # in this process: the same main() as the command
        code = main(list(args))
        return code, capsys.readouterr().err

    code, err = cli("bench-collection", str(tmp_path))
    assert code == 2 and len(err.strip().splitlines()) == 1
    assert "manifest.csv" in err
    code, err = cli("bench-collection", str(benched), "--solvers", "nosuch")
    assert code == 2 and "unknown file solver 'nosuch'" in err
    code, err = cli("bench-collection", str(benched), "--nodes", "0")
    assert code == 2 and len(err.strip().splitlines()) == 1
    copy = tmp_path / "copy"
    shutil.copytree(benched, copy)
    text = (copy / "manifest.csv").read_text().splitlines()
    head = text[0].split(",")
    row = next(csv.reader([text[1]]))
    row[head.index("model_class")] = "MINLP?"
    buf = io.StringIO()
    csv.writer(buf, lineterminator="\n").writerow(row)
    (copy / "manifest.csv").write_text("\n".join([text[0], buf.getvalue().strip(), *text[2:]])
                                       + "\n")
    code, err = cli("bench-collection", str(copy), "--kept-only")
    assert code == 2 and "line 2: model_class" in err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err
    shutil.rmtree(copy)
    shutil.copytree(benched, copy)
    res = subprocess.run([sys.executable, "-m", "bendbench", "bench-collection", "copy",
                          "--kept-only"], cwd=tmp_path, capture_output=True, text=True,
                         timeout=300)  # a folder named relative to the working one
    assert res.returncode == 0, res.stderr
    assert solu(copy) == solu(benched)


def _plain_copy(path: Path, tmp: Path) -> Path:
    """A gzipped model file decompressed into ``tmp`` (SCIP's .nl reader takes no gzip)."""
    out = tmp / path.name.removesuffix(".gz")
    out.write_bytes(gzip.decompress(path.read_bytes()) if path.suffix == ".gz"
                    else path.read_bytes())
    return out


def quadratic_objective(path: Path) -> bool:
    """Whether an .mps or .lp file's objective has quadratic terms (its QUADOBJ / QMATRIX
    section; a ``[ ... ]`` part before the .lp's constraints)."""
    text = path.read_text()
    if path.suffix == ".mps":
        return "\nQUADOBJ" in text or "\nQMATRIX" in text
    if path.suffix == ".lp":
        head = re.split(r"\n(?:s\.t\.|subject to)", text, maxsplit=1, flags=re.I)[0]
        return "[" in head
    return False


@pytest.mark.parametrize("builder", ["pyomo", "arrays"])
def test_manifest_counts_are_what_highs_and_scip_read(builder: str, tmp_path: Path) -> None:
    """Columns, rows (and HiGHS's nonzeros) of every written file as the manifest states them;
    SCIP adds one column and one row of its own for a quadratic objective in .mps and .lp."""
    import highspy
    import pyscipopt

    small_suite(tmp_path)
    export_collection(str(tmp_path / "suite.json"), tmp_path / "c", None, ("mps", "lp", "nl"),
                      gzip_files=True, which="default", builder=builder)
    rows = [r for r in read_manifest(tmp_path / "c" / "manifest.csv") if r["written"] == "True"]
    assert len(rows) >= 15
    for r in rows:
        path = _plain_copy(tmp_path / "c" / r["file"], tmp_path)
        cols = sum(int(r[k]) for k in ("continuous", "binary", "integer"))
        cons = int(r["constraints"])
        where = f"{r['name']}.{r['format']}"
        m = pyscipopt.Model()
        m.hideOutput()
        m.readProblem(str(path))
        quad = quadratic_objective(path)
        assert (m.getNVars(), m.getNConss()) == (cols + quad, cons + quad), where
        if r["format"] == "nl" or r["formulation"] in ("minlp_l1", "minlp_cubic"):
            continue  # HiGHS reads no .nl and no quadratic row
        h = highspy.Highs()
        h.setOptionValue("output_flag", False)
        h.readModel(str(path))
        assert (h.getNumCol(), h.getNumRow(), h.getNumNz()) == (cols, cons, int(r["nonzeros"])), \
            where


def test_the_readme_loads_every_sol_in_scip_and_highs_reads_them(benched: Path,
                                                                tmp_path: Path) -> None:
    """The collection README's pyscipopt recipe, run as it is on every .sol beside a model:
    SCIP finds the point feasible at the .sol's objective; HiGHS reads the .mps and .lp ones."""
    import highspy

    readme = (benched / "README.md").read_text()
    code = re.search(r"```python\n(.*?)```", readme, re.S)
    assert code is not None
    script = tmp_path / "load.py"
    script.write_text(code.group(1))
    rows = [r for r in read_manifest(benched / "manifest.csv") if r["sol_file"]]
    for r in rows:
        model, sol = benched / r["file"], benched / r["sol_file"]
        res = subprocess.run([sys.executable, str(script), str(model), str(sol)],
                             capture_output=True, text=True, timeout=120)
        m = re.search(r"objective (\S+) \(the \.sol says (\S+)\); feasible: (\w+)", res.stdout)
        assert m is not None, res.stdout + res.stderr
        assert m.group(3) == "True", r["sol_file"]
        assert float(m.group(1)) == pytest.approx(float(m.group(2)), rel=1e-9, abs=1e-12)
        if r["format"] == "nl":
            continue
        h = highspy.Highs()
        h.setOptionValue("output_flag", False)
        h.readModel(str(model))
        assert h.readSolution(str(sol), 0) == highspy.HighsStatus.kOk
        values = read_solution_file(sol).values or {}
        got = dict(zip(h.getLp().col_names_, h.getSolution().col_value, strict=True))
        assert all(got[n] == pytest.approx(v, abs=1e-12) for n, v in values.items())


def _tree(root: Path) -> dict[str, bytes]:
    return {p.relative_to(root).as_posix(): p.read_bytes()
            for p in sorted(root.rglob("*")) if p.is_file()}


def test_export_resume_keeps_what_checks_and_writes_again_what_does_not(tmp_path: Path) -> None:
    small_suite(tmp_path)
    args = (str(tmp_path / "suite.json"), tmp_path / "c", ["milp", "qp_polish", "minlp_cubic"],
            ("mps", "lp", "nl"))
    lines: list[str] = []
    first = export_collection(*args, gzip_files=True, which="default", progress=lines.append)
    assert first.kept == 0 and len(lines) == 3 and lines[-1].startswith("[3/3] ")
    before = _tree(tmp_path / "c")
    models = tmp_path / "c" / "models"
    (models / "cbsmall_milp_jf-mcp-sf.lp.gz").write_bytes(b"not the model")  # replaced
    mp = models / "cbsmall_qp_polish_sf.map.json"
    cm = json.loads(mp.read_text())
    cm["files"]["mps"]["counts"]["constraints"] += 1  # a map edited (its seal no longer holds)
    mp.write_text(json.dumps(cm))
    stale = models / ".cbsmall_milp_jf-mcp-sf.mps.gz.999999999.tmpabc.gz.tmp"
    stale.write_bytes(b"left by a killed export")
    again = export_collection(*args, gzip_files=True, which="default", resume=True)
    assert again.kept == first.written - 2
    assert _tree(tmp_path / "c") == before  # the two written again, the stale file gone


def test_sigterm_ends_bench_collection_with_one_line_and_no_answer_of_the_killed_solve(
        tmp_path: Path) -> None:
    import signal
    import time

    small_suite(tmp_path)
    export_collection(str(tmp_path / "suite.json"), tmp_path / "c", ["minlp_cubic"], ("nl",),
                      which="default")
    proc = subprocess.Popen([sys.executable, "-m", "bendbench", "bench-collection",
                             str(tmp_path / "c"), "--solvers", "scip", "--seconds", "60"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    def has_child() -> bool:  # of any of its threads (a pool thread starts the solve)
        try:
            return any(t.read_text().strip()
                       for t in Path(f"/proc/{proc.pid}/task").glob("*/children"))
        except OSError:
            return False

    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and not has_child():
        time.sleep(0.2)  # until the solve's fork server runs: the command is past its start
    time.sleep(2)  # SCIP is inside the cubic's solve (it does not prove it in 15 s)
    t0 = time.monotonic()
    proc.send_signal(signal.SIGTERM)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 130 and time.monotonic() - t0 < 20
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err
    answers = tmp_path / "c" / "bench" / "answers"
    assert not answers.exists() or not any(answers.iterdir())
    assert not [p for p in (tmp_path / "c").rglob("*") if p.name.endswith(".tmp")]


def test_a_second_run_keeps_the_exports_values_apart_from_its_own(tmp_path: Path,
                                                                   benched: Path) -> None:
    """The export's values are saved when bench-collection first reads the manifest the export
    wrote; later runs read them from there, never from the manifest they rewrote, and a new
    export's manifest is taken as the export's again. --kept-only takes answers made under
    other limits."""
    copy = tmp_path / "copy"
    shutil.copytree(benched, copy)
    fields = ("model_objective", "model_status", "model_bound")
    export_collection(str(benched.parent / "suite.json"), copy, FORMULATIONS,
                      ("mps", "lp", "nl"), which="default", resume=True)
    exported = {r["name"]: {k: r[k] for k in fields} for r in read_manifest(copy / "manifest.csv")}
    for limits in (FileLimits(7, 1.0), None):  # other limits: nothing solved, all kept
        summary = bench_collection(copy, ["highs", "scip"], limits, solve=False)
        assert summary.ran == 0 and summary.unsolved == 0 and summary.kept > 0
        saved = json.loads((copy / "bench" / "export_values.json").read_text())["models"]
        assert saved == exported
        assert solu(copy) == solu(benched)
    assert any(exported[n]["model_status"] != st.strip("=") for n, (st, _) in solu(copy).items())


FREE_EDITIONS = ["copt", "cplex", "gurobi", "xpress"]


@pytest.mark.parametrize("solver", FREE_EDITIONS)
def test_a_free_edition_proves_the_brute_force_optimum_of_the_exact_models(
        solver: str, benched: Path, tmp_path: Path) -> None:
    """Each free edition that runs here reads the 3x3 files as they are: where it proves a
    model, its re-scored point and bound bracket the brute-force optimum; stopped by a node
    limit of 1, it reports ``stopped`` with a bound at most the optimum."""
    from bendbench.runners.model_files import FILE_SOLVERS

    why = FILE_SOLVERS[solver].cannot_run_here()
    if why:
        pytest.skip(why)
    copy = tmp_path / "c"
    shutil.copytree(benched, copy)
    bench_collection(copy, [solver], LIMITS)
    best = brute_force_once(small()).energy
    answers = {json.loads(p.read_text())["name"]: json.loads(p.read_text())
               for p in (copy / "bench" / "answers").glob(f"*.{solver}.json")}
    exact = [a for n, a in answers.items() if "miqp_exact_jf-mch" in n or "miqp_gauge" in n]
    for a in answers.values():
        assert a["status"] in ("optimal", "stopped"), a
        assert a["feasible"], a
    for a in exact:
        assert a["bound"] <= best + 1e-6 * max(1.0, best)
        assert a["objective_rescored"] >= best - 1e-9
        if a["status"] == "optimal":
            assert proves(a["objective_rescored"], best)
    one = tmp_path / "one"
    shutil.copytree(benched, one)
    shutil.rmtree(one / "bench")
    bench_collection(one, [solver], FileLimits(1, 15.0))
    for p in (one / "bench" / "answers").glob(f"cbsmall_miqp_exact_jf-mch*.{solver}.json"):
        a = json.loads(p.read_text())
        assert a["status"] in ("optimal", "stopped") and not a["hit_wall"]
        assert a["bound"] is None or a["bound"] <= best + 1e-6 * max(1.0, best)


def test_a_model_over_a_free_edition_is_left_out_before_its_file_is_read(benched: Path) -> None:
    """The plan counts a model from its manifest row: one column over CPLEX's 1000 is left out
    with the edition's reason, one at the limit is planned."""
    from bendbench.harness.collection_bench import _models, plan
    from bendbench.runners.model_files import FILE_SOLVERS

    if FILE_SOLVERS["cplex"].cannot_run_here():
        pytest.skip("CPLEX does not run here")
    _, by_name = _models(benched.resolve())
    name = "cbsmall_milp_jf-mcp-sf"
    files = {name: dict(by_name[name])}
    row = dict(files[name]["lp"])
    for cols, kept in ((1001, False), (1000, True)):
        files[name]["lp"] = dict(row, continuous=str(cols - int(row["binary"])
                                                    - int(row["integer"])))
        refused: list[str] = []
        tasks = plan(benched.resolve(), files, ["cplex"], refused=refused)
        assert (len(tasks), len(refused)) == ((1, 0) if kept else (0, 1))
        if not kept:
            assert "1001 variables > 1000" in refused[0]


def test_an_export_on_two_jobs_writes_the_same_collection(tmp_path: Path) -> None:
    small_suite(tmp_path)
    for jobs in (1, 2):
        export_collection(str(tmp_path / "suite.json"), tmp_path / f"j{jobs}", None,
                          ("mps", "lp", "nl"), gzip_files=True, which="default",
                          builder="arrays", jobs=jobs)
    one, two = _tree(tmp_path / "j1"), _tree(tmp_path / "j2")
    assert len(one) > 20 and one == two


@pytest.mark.parametrize("jobs", [1, 2])
def test_an_interrupt_that_lands_before_a_writers_cleanup_leaves_no_temporary_file(
        jobs: int, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """A model's writer interrupted after it made its temporary file and before its own
    cleanup runs (as a signal between the two can do): the export ends, its workers ended,
    and removes that file (the writer's process, a worker or the export itself)."""
    import os

    from bendbench.harness import collection

    def group(self: collection._Writer, ts: list) -> list:  # type: ignore[type-arg]
        (self.models / f".{ts[0].stem}.mps.{os.getpid()}.tmpabc123.mps").write_text("half")
        raise KeyboardInterrupt

    small_suite(tmp_path)
    monkeypatch.setattr(collection._Writer, "group", group)  # a forked worker's too
    with pytest.raises(KeyboardInterrupt):
        export_collection(str(tmp_path / "suite.json"), tmp_path / "c", ["milp"], ("mps",),
                          which="default", builder="arrays", jobs=jobs)
    assert not [p.name for p in (tmp_path / "c").rglob("*") if ".tmp" in p.name]


@pytest.mark.parametrize("sig,jobs", [  # the other two pairs: the slow tests
    ("SIGTERM", 1), ("SIGINT", 2), pytest.param("SIGTERM", 2, marks=pytest.mark.slow),
    pytest.param("SIGINT", 1, marks=pytest.mark.slow)])
def test_an_interrupted_export_leaves_no_temporary_file(jobs: int, sig: str,
                                                        tmp_path: Path) -> None:
    """Stopped while it writes (after its first model), the export ends with one line (after
    the models' progress lines) and exit 130, its workers with it; what it wrote is whole
    and no temporary file is left."""
    import signal
    import time

    suite = tmp_path / "suite.json"
    suite.write_text(json.dumps({"format": "bendbench.suite/1", "name": "big",
                                 "time_limit": 1, "instances": [{"library": "mixed-32-s1"}],
                                 "methods": [{"solver": "greedy"}]}))
    out = tmp_path / "c"
    proc = subprocess.Popen([sys.executable, "-m", "bendbench", "export-collection", "--suite",
                             str(suite), "--gzip", "--builder", "arrays", "--jobs", str(jobs),
                             "-o", str(out)], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)
    assert proc.stderr is not None
    first = proc.stderr.readline()  # the first model's line: the export is writing
    assert first.startswith("[1/"), first
    time.sleep(0.5)
    proc.send_signal(getattr(signal, sig))
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    lines = err.strip().splitlines()  # the models' lines, then one line of the stop
    assert "interrupted" in lines[-1] and "Traceback" not in err
    assert all(ln.startswith("[") for ln in lines[:-1])
    left = [p.name for p in out.rglob("*") if ".tmp" in p.name]
    assert not left
    assert not (out / "manifest.csv").exists()
    for gz in (out / "models").glob("*.gz"):
        gzip.decompress(gz.read_bytes())  # every file written is whole


@pytest.mark.parametrize("fmt", ["mps", "lp"])
@pytest.mark.parametrize("solver", [*FREE_EDITIONS, "highs", "scip"])
def test_every_solver_reads_the_objective_of_each_file_the_vectorised_builder_writes(
        solver: str, fmt: str, tmp_path: Path) -> None:
    """Each solver that runs here reads the .mps and the .lp of every model of an arrays
    export as the model is: no answer is an error (COPT refused HiGHS's empty ``semi``
    section; Gurobi, CPLEX and COPT a column HiGHS's .mps left undeclared, which Xpress
    dropped), each point checks feasible, and the objective the solver reports is the
    model's own there (Gurobi's LP reader took a bare objective constant for a column)."""
    from bendbench.runners.model_files import FILE_SOLVERS

    why = FILE_SOLVERS[solver].cannot_run_here()
    if why:
        pytest.skip(why)
    small_suite(tmp_path)
    export_collection(str(tmp_path / "suite.json"), tmp_path / "c", None, (fmt,),
                      which="default", builder="arrays")
    bench_collection(tmp_path / "c", [solver], FileLimits(200, 15.0))
    answers = [json.loads(p.read_text()) for p in (tmp_path / "c" / "bench" / "answers").glob(
        f"*.{solver}.json")]
    assert answers and all(a["file_format"] == fmt for a in answers)
    assert all(a["status"] != "error" for a in answers), [
        (a["name"], a["message"]) for a in answers if a["status"] == "error"]
    assert all(a["feasible"] for a in answers), [
        (a["name"], a["check"]) for a in answers if not a["feasible"]]
    mark = " ONE_VAR_CONSTANT = 1" if fmt == "lp" else "RHS_V     Obj"  # a constant's line
    assert any(mark in f.read_text() for f in (tmp_path / "c" / "models").glob(f"*.{fmt}"))
    for a in answers:
        assert a["objective"] == pytest.approx(a["objective_rescored"], rel=1e-6, abs=1e-6), a


def test_formulations_limit_the_solves_and_keep_every_answer(benched: Path, tmp_path: Path
                                                              ) -> None:
    """bench-collection --formulations: only those models are solved; the others keep their
    answers and values."""
    copy = tmp_path / "c"
    shutil.copytree(benched, copy)
    before = solu(copy)
    for a in (copy / "bench" / "answers").glob("cbsmall_qp_polish_*.json"):
        a.unlink()
    summary = bench_collection(copy, ["highs"], LIMITS, formulations=["qp_polish"])
    assert summary.ran == 1
    assert solu(copy) == before
    assert main(["bench-collection", str(copy), "--formulations", "nosuch"]) == 2


def test_the_export_gives_qp_polish_its_polished_point(tmp_path: Path) -> None:
    """Before any solve, a qp_polish model's value is the polish QP's at its jumps (a point
    in the box, its .sol beside the model), not unknown."""
    small_suite(tmp_path)
    export_collection(str(tmp_path / "suite.json"), tmp_path / "c", ["qp_polish"],
                      ("mps", "lp", "nl"), which="default")
    st, v = solu(tmp_path / "c")["cbsmall_qp_polish_sf"]
    inst = read_instance(tmp_path / "c" / "instances" / "cbsmall.json")
    jumps = read_solution(tmp_path / "c" / "models" / "cbsmall_qp_polish_sf.jumps.json", inst)
    ref = polish(inst, jumps.p_right, jumps.p_up).energy
    assert st == "=best=" and v is not None and abs(v - ref) <= 1e-9 * max(1.0, ref)
    rows = [r for r in read_manifest(tmp_path / "c" / "manifest.csv") if r["sol_file"]]
    assert {r["format"] for r in rows} == {"mps", "lp", "nl"}
