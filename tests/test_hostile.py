"""Hostile and careless input: names that would climb out of their folder, outputs onto inputs,
a model and its map that do not belong together, fuzzed files for every reader, values past
every cap, concurrent and torn runs. Each ends in a one-line error with exit status 2 (or the
documented record), never a traceback, and nothing is written outside the output folder."""

from __future__ import annotations

import gzip
import json
import os
import stat
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from bendbench.cli import main
from bendbench.ground.colmap import seal
from bendbench.ground.errors import FormatError
from bendbench.ground.instance import MAX_CELLS, instance_from_json, read_instance
from bendbench.ground.jsonio import clean_stale, load_json
from bendbench.ground.solution import read_solution
from bendbench.harness import solution_files
from bendbench.harness.bench import LOCK_FILE, output_lock, run_suite
from bendbench.harness.best import load_best
from bendbench.harness.collection import export_collection
from bendbench.harness.external import import_solution
from bendbench.harness.feasibility import load_map
from bendbench.harness.records import read_records
from bendbench.harness.solution_files import read_solution_file
from bendbench.harness.suites import load_suite
from bendbench.instances import generate
from bendbench.models.arrays import build
from bendbench.models.arrays_point import tight_point
from bendbench.models.handover import write
from conftest import map_view, reseal_map

REPO = Path(__file__).resolve().parents[1]
LIB = REPO / "instances" / "library"


def suite_file(path: Path, name: str = "t", methods: list | None = None,
               instances: list | None = None) -> Path:
    obj = {"format": "bendbench.suite/1", "name": name, "time_limit": 5,
           "instances": instances or [{"generate": {"family": "arcs", "size": 3, "seed": 1}}],
           "methods": methods or [{"solver": "smooth_complex"}]}
    path.write_text(json.dumps(obj))
    return path


def cli(capsys: pytest.CaptureFixture, *args: str) -> tuple[int, str]:
    code = main(list(args))
    err = capsys.readouterr().err
    return code, err


def one_line(err: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err, err
    return lines[0]


# ---- names that become paths -----------------------------------------------------------------
@pytest.mark.parametrize("bad", ["../../escape", "/abs/escape", "a/b", "a\\b", ".hidden", "",
                                 "x" * 300, "..", "a..b"])
def test_suite_names_must_be_plain(bad: str, tmp_path: Path) -> None:
    with pytest.raises(FormatError, match="not a plain name"):
        load_suite(str(suite_file(tmp_path / "s.json", name=bad)))


@pytest.mark.parametrize("bad", ["/abs/path", "../lines-8-s1", "library/../x", "a/b"])
def test_library_references_must_be_plain(bad: str, tmp_path: Path) -> None:
    p = suite_file(tmp_path / "s.json", instances=[{"library": bad}])
    with pytest.raises(FormatError, match="not a plain name"):
        load_suite(str(p))


@pytest.mark.parametrize("bad", ["../../escaped", "/tmp/escaped-abs", "sub/dir"])
def test_collection_refuses_instance_names_that_are_paths(bad: str, tmp_path: Path) -> None:
    inst = generate("arcs", 3, seed=1, name="x")
    obj = inst.to_json()
    obj["name"] = bad
    (tmp_path / "in").mkdir()
    (tmp_path / "in" / "i.json").write_text(json.dumps(obj))
    p = suite_file(tmp_path / "in" / "s.json", instances=[{"file": "i.json"}])
    out = tmp_path / "out" / "collection"
    with pytest.raises(FormatError, match="not a plain name"):
        export_collection(str(p), out, ["milp"], ("lp",), which="default")
    written = {str(q.relative_to(tmp_path)) for q in tmp_path.rglob("*") if q.is_file()}
    assert written == {"in/i.json", "in/s.json"}  # nothing beside or above the collection
    assert not Path("/tmp/escaped-abs").exists()


def test_resume_finds_its_run_by_the_suite_in_the_records(tmp_path: Path) -> None:
    """Suites certify and certify-small share a file-name prefix: resuming one never touches
    the other's run."""
    small = load_suite(str(suite_file(tmp_path / "a.json", name="certify-small")))
    big = load_suite(str(suite_file(tmp_path / "b.json", name="certify")))
    out = tmp_path / "out"
    s1 = run_suite(small, out, quiet=True)
    before = (s1.records_path).read_text()
    s2 = run_suite(big, out, resume=True, quiet=True)
    assert s2.records_path != s1.records_path and s2.resumed == 0 and s2.to_run == 1
    assert s1.records_path.read_text() == before
    assert {r["suite"] for r in read_records(s2.records_path)[0]} == {"certify"}
    s3 = run_suite(big, out, resume=True, quiet=True)  # now it has a run of its own
    assert s3.records_path == s2.records_path and s3.to_run == 0


def test_duplicate_methods_are_refused(tmp_path: Path) -> None:
    p = suite_file(tmp_path / "s.json", methods=[{"solver": "greedy"}, {"solver": "corner"},
                                                 {"solver": "greedy"}])
    with pytest.raises(FormatError, match=r"methods\[2\].*the same method as methods\[0\]"):
        load_suite(str(p))


def test_a_second_bench_on_one_folder_is_refused(tmp_path: Path) -> None:
    suite = load_suite(str(suite_file(tmp_path / "s.json")))
    out = tmp_path / "out"
    with output_lock(out):
        assert (out / LOCK_FILE).read_text() == str(os.getpid())
        with pytest.raises(FormatError, match="another bendbench bench"):
            run_suite(suite, out, quiet=True)
    assert run_suite(suite, out, quiet=True).to_run == 1  # released with its holder


# ---- no output onto an input -----------------------------------------------------------------
def test_solve_refuses_to_overwrite_its_instance(tmp_path: Path,
                                                 capsys: pytest.CaptureFixture) -> None:
    inst = tmp_path / "X.json"
    generate("arcs", 3, seed=1).write(inst)
    before = inst.read_bytes()
    code, err = cli(capsys, "solve", str(inst), "--solver", "greedy", "--time-limit", "5",
                    "-o", str(inst))
    assert code == 2 and "-o" in one_line(err) and str(inst) in err
    assert inst.read_bytes() == before
    link = tmp_path / "link.json"
    link.symlink_to(inst)
    code, err = cli(capsys, "solve", str(link), "--solver", "greedy", "--time-limit", "5",
                    "-o", str(inst))
    assert code == 2 and inst.read_bytes() == before
    code, err = cli(capsys, "solve", str(inst), "--solver", "greedy", "--time-limit", "5",
                    "-o", str(tmp_path))
    assert code == 2 and "is a directory" in one_line(err)


def _exported(tmp_path: Path, fmt: str = "mps") -> tuple[Path, Path]:
    inst_path = tmp_path / "i.json"
    inst = generate("mixed", 4, seed=1)
    inst.write(inst_path)
    model = build(inst, "milp", mccormick="hull", jump_bounds="tight")
    path = tmp_path / f"m.{fmt}"
    write(model, inst, fmt, path)
    cm = map_view(tmp_path / f"m.{fmt}")
    cm["instance_file"] = "i.json"
    seal(cm, tmp_path / f"m.{fmt}")  # the map's own hash follows the edit
    x = tight_point(inst, model, np.where(inst.mask, 0.0, np.nan),
                    np.where(inst.mask, 0.0, np.nan), np.zeros((4, 3), int), np.zeros((3, 4), int))
    sol = tmp_path / "x.sol"
    sol.write_text("".join(f"c{k} {float(v)!r}\n" for k, v in enumerate(x)))
    return path, sol


def test_import_solution_refuses_to_overwrite_its_sol(tmp_path: Path,
                                                      capsys: pytest.CaptureFixture) -> None:
    model, sol = _exported(tmp_path)
    before = sol.read_bytes()
    code, err = cli(capsys, "import-solution", str(model), str(sol), "--no-record", "-o",
                    str(sol))
    assert code == 2 and "solution file" in one_line(err) and sol.read_bytes() == before


def test_export_refuses_a_file_name_of_another_format(tmp_path: Path,
                                                      capsys: pytest.CaptureFixture) -> None:
    inst = tmp_path / "i.json"
    generate("arcs", 3, seed=1).write(inst)
    code, err = cli(capsys, "export", str(inst), "--formulation", "milp", "--format", "lp",
                    "-o", str(tmp_path / "x.mps"))
    assert code == 2 and "ends in .lp" in one_line(err)
    assert sorted(os.listdir(tmp_path)) == ["i.json"]
    code, err = cli(capsys, "export", str(inst), "--formulation", "milp", "--format", "lp",
                    "-o", str(inst))
    assert code == 2 and sorted(os.listdir(tmp_path)) == ["i.json"]


# ---- a model and its map are one unit --------------------------------------------------------
def test_the_map_carries_the_model_hash_and_import_checks_it(tmp_path: Path) -> None:
    model, sol = _exported(tmp_path)
    cm = map_view(tmp_path / "m.mps")
    assert cm["file_format"] == "mps" and len(cm["sha256"]) == 64
    res = import_solution(str(model), str(sol), str(tmp_path / "o.json"), record=False)
    assert res.written
    # a model replaced after its map (a kill between the renames, another export's file)
    model.write_text(model.read_text().replace("c0 ", "c0  ", 1))
    with pytest.raises(FormatError, match="sha256.*not this model's map"):
        import_solution(str(model), str(sol), str(tmp_path / "o2.json"), record=False)
    assert not (tmp_path / "o2.json").exists()


def test_a_tampered_map_is_refused(tmp_path: Path) -> None:
    inst = generate("mixed", 4, seed=1)
    inst.write(tmp_path / "i.json")
    from bendbench.models.export import export

    export(inst, "milp", "lp", tmp_path / "m.lp", {"mccormick": "hull"})
    mp = tmp_path / "m.map.json"
    raw = json.loads(mp.read_text())
    raw["files"]["lp"]["columns"][0]["count"] += 0  # untouched: the seal holds
    raw["instance"] = raw["instance"] + "x"
    mp.write_text(json.dumps(raw))
    with pytest.raises(FormatError, match="map_sha256"):  # the map's own hash: edited
        load_map(tmp_path / "m.lp")
    cm = map_view(tmp_path / "m.lp")
    cm["instance_file"] = "i.json"
    cm["instance"] = cm["instance"][:-1]
    cols = [c for c in cm["columns"] if c["kind"] == "alpha"]
    cols[0]["x"], cols[1]["x"] = cols[1]["x"], cols[0]["x"]  # two columns' pixels swapped
    seal(cm, tmp_path / "m.lp")  # the hash recomputed: the columns give it away
    sol = tmp_path / "x.sol"
    sol.write_text("alpha_0_0 0.1\n")
    res = None
    with pytest.raises(FormatError, match="was the map edited"):
        res = import_solution(str(tmp_path / "m.lp"), str(sol), str(tmp_path / "o.json"),
                              record=False)
    assert res is None and not (tmp_path / "o.json").exists()
    good = mp.read_text()
    for bad in ({"columns": "x"}, {"columns": [{"name": 3}]}, {"columns": [{"kind": "alpha"}]},
                {"columns": [{"kind": "alpha", "count": 2, "cells": "AA=="}]},
                {"columns": [{"kind": "alpha", "count": 1, "cells": "!!"}]},
                {"columns": [{"kind": "epi", "first": -1, "count": 3}]},
                {"columns": [{"kind": "epi", "first": 0, "count": 10**12}]},
                {"width": 10**9}, {"options": {"mccormick": "nope"}}, {"sha256": None},
                {"file_format": "exe"}, {"files": []}):
        mp.write_text(good)
        reseal_map(tmp_path / "m.lp", **bad)
        with pytest.raises(FormatError):
            load_map(tmp_path / "m.lp")


def test_stale_temporary_files_of_killed_writers_are_cleaned(tmp_path: Path) -> None:
    dead = 2 ** 22 + 12345  # above any pid this machine hands out
    stale = tmp_path / f".m.mps.{dead}.tmpabc123.mps"
    stale.write_text("half a model")
    mine = tmp_path / f".m.mps.{os.getpid()}.tmpdef456.mps"
    mine.write_text("being written")
    alive = tmp_path / f".m.lp.{os.getppid()}.tmpghi789.lp"  # a running writer's
    alive.write_text("being written elsewhere")
    assert clean_stale(tmp_path) == [stale]
    assert not stale.exists() and mine.exists()
    # after an interrupt, with none of its writers open, a process removes its own too
    assert clean_stale(tmp_path, mine=True) == [mine]
    assert not mine.exists() and alive.exists()


def test_outputs_get_the_mode_of_the_umask(tmp_path: Path) -> None:
    old = os.umask(0o022)
    try:
        p = tmp_path / "i.json"
        generate("arcs", 3, seed=1).write(p)
    finally:
        os.umask(old)
    assert stat.S_IMODE(p.stat().st_mode) == 0o644


# ---- every reader, fuzzed --------------------------------------------------------------------
def _reads(path: Path, kind: str) -> None:
    inst = generate("arcs", 3, seed=1)
    if kind == "instance":
        read_instance(path)
    elif kind == "solution":
        read_solution(path, inst)
    elif kind == "suite":
        load_suite(str(path))
    elif kind == "best":
        load_best(path)
    elif kind == "map":
        path.rename(path.with_name("m.map.json"))
        (path.parent / "m.lp").write_text("")
        load_map(path.parent / "m.lp")
    else:
        read_solution_file(path, kind)


KINDS = ["instance", "solution", "suite", "map", "best", "auto", "miplib", "highs", "ampl"]
FUZZ = settings(max_examples=25, deadline=None,
                suppress_health_check=[HealthCheck.function_scoped_fixture])


@pytest.mark.parametrize("kind", KINDS)
@FUZZ
@given(data=st.binary(max_size=400))
def test_random_bytes_end_in_a_format_error(kind: str, data: bytes, tmp_path: Path) -> None:
    p = tmp_path / f"f-{abs(hash(data))}.json"
    p.write_bytes(data)
    try:
        _reads(p, kind)
    except FormatError:
        pass


JSONISH = st.recursive(
    st.none() | st.booleans() | st.integers(min_value=-10**30, max_value=10**30)
    | st.floats(allow_nan=False, allow_infinity=False) | st.text(max_size=20),
    lambda kids: st.lists(kids, max_size=5) | st.dictionaries(st.text(max_size=10), kids,
                                                              max_size=5), max_leaves=20)


@pytest.mark.parametrize("kind", ["instance", "solution", "suite", "map", "best"])
@FUZZ
@given(obj=JSONISH)
def test_random_json_ends_in_a_format_error(kind: str, obj: object, tmp_path: Path) -> None:
    p = tmp_path / f"f-{abs(hash(repr(obj)))}.json"
    p.write_text(json.dumps(obj))
    try:
        _reads(p, kind)
    except FormatError:
        pass


@pytest.mark.parametrize("kind", KINDS)
def test_deep_nesting_and_huge_values_are_format_errors(kind: str, tmp_path: Path) -> None:
    p = tmp_path / "deep.json"
    p.write_text("[" * 100_000 + "]" * 100_000)
    with pytest.raises(FormatError):
        _reads(p, kind)


@pytest.mark.parametrize("store", [
    {"instances": [1, 2]},
    {"instances": {"a": 3}},
    {"instances": {"a": {"E_angle": "1.0"}}},
    {"instances": {"a": {"E_angle": 1.0, "flags": [{"bound": None}]}}},
    {"models": {"a|milp|{}": {"objective": 1.0, "status": "proven"}}},
])
def test_a_malformed_best_file_is_a_format_error(store: dict, tmp_path: Path,
                                                 capsys: pytest.CaptureFixture[str]) -> None:
    p = tmp_path / "best.json"
    p.write_text(json.dumps({"format": "bendbench.best/2", **store}))
    with pytest.raises(FormatError):
        load_best(p)
    assert main(["export-collection", "--suite", "smoke", "--best", str(p), "--formats",
                 "lp", "-o", str(tmp_path / "c")]) == 2
    assert len(capsys.readouterr().err.strip().splitlines()) == 1
    assert not (tmp_path / "c" / "manifest.csv").exists()


def test_instance_size_and_value_caps(tmp_path: Path) -> None:
    base = generate("arcs", 3, seed=1).to_json()
    for bad, field in (({"width": 10**9, "height": 1}, "width"),
                       ({"width": 5000, "height": 5000}, "width"),
                       ({"w_beta": 1e300}, "w_beta")):
        with pytest.raises(FormatError, match=field):
            instance_from_json({**base, **bad})
    strokes = dict(base["strokes"], weight=[1.7e308] * len(base["strokes"]["x"]))
    with pytest.raises(FormatError, match="strokes.weight"):
        instance_from_json({**base, "strokes": strokes})
    assert MAX_CELLS >= 1024 * 1024  # the real sketches at full resolution fit


def test_huge_jumps_are_refused(tmp_path: Path) -> None:
    inst = generate("arcs", 3, seed=1)
    from bendbench.algorithms.complex_field import smooth_complex
    from bendbench.ground.solution import Solution

    p = tmp_path / "s.json"
    Solution(inst.name, *smooth_complex(inst)).write(p, inst)
    obj = json.loads(p.read_text())
    obj["p_right"][0] = 10**19
    p.write_text(json.dumps(obj))
    with pytest.raises(FormatError, match="p_right"):
        read_solution(p, inst)


def test_broken_gzip_files_are_format_errors(tmp_path: Path) -> None:
    good = gzip.compress(b"c0 1.0\nc1 2.0\n" * 100)
    cases = {"truncated": good[: len(good) // 2],
             "bad crc": good[:-8] + bytes(8),
             "not deflate": b"\x1f\x8b" + os.urandom(200)}
    for what, data in cases.items():
        p = tmp_path / f"{what}.sol.gz"
        p.write_bytes(data)
        with pytest.raises(FormatError, match="not a readable gzip file") as exc:
            read_solution_file(p)
        assert "None" not in str(exc.value), what


def test_huge_tokens_are_refused_and_never_copied_whole(tmp_path: Path) -> None:
    p = tmp_path / "x.sol"
    p.write_text("c0 " + "1" * 10_000_000 + "\n")
    with pytest.raises(FormatError) as exc:
        read_solution_file(p)
    assert len(str(exc.value)) < 400
    p.write_text("c" * 10_000_000 + " 1.0\n")
    with pytest.raises(FormatError) as exc:
        read_solution_file(p)
    assert len(str(exc.value)) < 400


def test_gunzipped_size_is_capped(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(solution_files, "MAX_TEXT_BYTES", 1000)
    p = tmp_path / "big.sol.gz"
    p.write_bytes(gzip.compress(b"c0 1.0\n" * 1000))
    with pytest.raises(FormatError, match="decompresses to more than the 1000 bytes"):
        read_solution_file(p)


def test_an_objective_its_values_do_not_have_is_a_mismatch(tmp_path: Path) -> None:
    """=obj= -1e300 on the paper's McCormick (a relaxation: its objective may lie below the
    point's energy, but never off the model's own objective at the file's values)."""
    inst = generate("mixed", 4, seed=1)
    inst.write(tmp_path / "i.json")
    model = build(inst, "milp", mccormick="paper", jump_bounds="tight")
    write(model, inst, "mps", tmp_path / "m.mps")
    cm = map_view(tmp_path / "m.mps")
    cm["instance_file"] = "i.json"
    seal(cm, tmp_path / "m.mps")
    x = tight_point(inst, model, np.where(inst.mask, 0.0, np.nan),
                    np.where(inst.mask, 0.0, np.nan), np.zeros((4, 3), int), np.zeros((3, 4), int))
    lines = "".join(f"c{k} {float(v)!r}\n" for k, v in enumerate(x))
    for obj, status in ((model.objective(x), "feasible"), (-1e300, "objective_mismatch")):
        sol = tmp_path / "x.sol"
        sol.write_text(f"=obj= {obj!r}\n" + lines)
        res = import_solution(str(tmp_path / "m.mps"), str(sol), str(tmp_path / "o.json"),
                              record=False)
        assert res.record["status"] == status, res.record["message"]


# ---- the command line's numbers --------------------------------------------------------------
@pytest.mark.parametrize("limit", ["nan", "inf", "1e308", "-1", "0"])
def test_time_limits_must_be_finite_and_positive(limit: str, tmp_path: Path,
                                                 capsys: pytest.CaptureFixture) -> None:
    inst = tmp_path / "i.json"
    generate("arcs", 3, seed=1).write(inst)
    code, err = cli(capsys, "solve", str(inst), "--solver", "greedy", "--time-limit", limit,
                    "-o", str(tmp_path / "o.json"))
    assert code == 2 and "--time-limit" in one_line(err)
    assert not (tmp_path / "o.json").exists()
    s = json.loads(suite_file(tmp_path / "s.json").read_text())
    s["time_limit"] = float(limit)
    (tmp_path / "s.json").write_text(json.dumps(s) if limit not in ("nan", "inf") else
                                     json.dumps(s).replace(f"{float(limit)}", "1e999"))
    with pytest.raises(FormatError):
        load_suite(str(tmp_path / "s.json"))


def test_render_stride_and_an_unwritable_out(tmp_path: Path,
                                             capsys: pytest.CaptureFixture) -> None:
    inst = tmp_path / "i.json"
    generate("arcs", 3, seed=1).write(inst)
    code, err = cli(capsys, "render", str(inst), "--stride", "0", "-o", str(tmp_path / "r.png"))
    assert code == 2 and "--stride" in one_line(err)
    blocker = tmp_path / "afile"
    blocker.write_text("x")
    code, err = cli(capsys, "bench", "--suite", str(suite_file(tmp_path / "s.json")),
                    "--out", str(blocker / "sub"), "--quiet", "--no-plots")
    assert code == 2 and one_line(err)


def test_json_outputs_are_strict_json(tmp_path: Path) -> None:
    inst = tmp_path / "i.json"
    generate("arcs", 3, seed=1).write(inst)
    sol = tmp_path / "s.json"
    out = subprocess.run([sys.executable, "-m", "bendbench", "solve", str(inst), "--solver",
                          "smooth_complex", "--time-limit", "5", "--json", "-o", str(sol)],
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 0
    json.loads(out.stdout, parse_constant=lambda c: pytest.fail(f"{c} in JSON output"))
    ev = subprocess.run([sys.executable, "-m", "bendbench", "evaluate", str(inst), str(sol),
                         "--json"], capture_output=True, text=True, timeout=120)
    json.loads(ev.stdout, parse_constant=lambda c: pytest.fail(f"{c} in JSON output"))
    assert load_json(sol)["format"] == "bendbench.solution/1"


def test_no_command_writes_over_one_of_its_inputs(tmp_path: Path, capsys) -> None:
    """The fixed names a command writes (summary.md, manifest.csv, ...) and the folders it
    rewrites are compared with every input, by resolved path: a match is exit 2 with the
    input untouched."""
    from bendbench.cli import main as cli

    out = tmp_path / "out"
    out.mkdir()
    suite = out / "summary.md"  # a suite file named like the report's summary
    suite.write_text('{"format": "bendbench.suite/1", "name": "s", "description": "x", '
                     '"time_limit": 5, "instances": [{"library": "arcs-8-s1"}], '
                     '"methods": [{"solver": "greedy"}]}')
    before = suite.read_text()
    assert cli(["bench", "--suite", str(suite), "--out", str(out), "--quiet"]) == 2
    assert "summary.md" in capsys.readouterr().err and suite.read_text() == before
    recs = out / "cells.csv"
    recs.write_text("{}\n")
    assert cli(["report", "--out", str(out), "--records", str(recs)]) == 2
    assert recs.read_text() == "{}\n"
    site = out / "site"
    site.mkdir()
    (site / "r.jsonl").write_text("")
    assert cli(["report", "--out", str(out), "--records", str(site / "r.jsonl")]) == 2
    coll = tmp_path / "c"
    coll.mkdir()
    best = coll / "manifest.csv"
    best.write_text('{"format": "bendbench.best/3", "instances": {}, "models": {}}')
    assert cli(["export-collection", "--suite", "smoke", "--best", str(best), "-o",
                str(coll)]) == 2
    assert best.read_text().startswith('{"format"')
    err = capsys.readouterr().err
    assert err.count("\n") == 3 and "would be overwritten" in err and "rewrites" in err


@pytest.mark.parametrize("run_id", ["../ESCAPE", "/tmp/abs-escape", "20261218T000000Z-00zz"])
def test_a_planted_run_id_never_becomes_a_path(run_id: str, tmp_path: Path, capsys) -> None:
    from bendbench.cli import main as cli

    out = tmp_path / "out"
    (out / "records").mkdir(parents=True)
    suite = tmp_path / "s.json"
    suite.write_text('{"format": "bendbench.suite/1", "name": "s", "description": "x", '
                     '"time_limit": 5, "instances": [{"library": "arcs-8-s1"}], '
                     '"methods": [{"solver": "greedy"}, {"solver": "corner"}]}')
    (out / "records" / "s-planted.jsonl").write_text(json.dumps(
        {"cell": "x", "suite": "s", "run_id": run_id}) + "\n")
    assert cli(["bench", "--suite", str(suite), "--out", str(out), "--resume", "--quiet"]) == 2
    assert "run_id" in capsys.readouterr().err
    assert not (tmp_path / "ESCAPE").exists() and not Path("/tmp/abs-escape").exists()
    assert not (out / "solutions").exists()


def test_resume_refuses_a_run_of_a_changed_suite(tmp_path: Path, capsys) -> None:
    from bendbench.cli import main as cli

    suite = tmp_path / "s.json"
    body = {"format": "bendbench.suite/1", "name": "s", "description": "x", "time_limit": 5,
            "instances": [{"library": "arcs-8-s1"}], "methods": [{"solver": "greedy"}]}
    suite.write_text(json.dumps(body))
    out = tmp_path / "out"
    assert cli(["bench", "--suite", str(suite), "--out", str(out), "--quiet", "--no-plots",
                "--no-site"]) == 0
    body["methods"].append({"solver": "corner"})
    suite.write_text(json.dumps(body))
    capsys.readouterr()
    assert cli(["bench", "--suite", str(suite), "--out", str(out), "--resume", "--quiet"]) == 2
    assert "suite file changed" in capsys.readouterr().err
    recs = [json.loads(x) for f in (out / "records").glob("*.jsonl")
            for x in f.read_text().splitlines()]
    assert [r["solver"] for r in recs] == ["greedy"]


def test_methods_equal_after_defaults_are_one_method(tmp_path: Path) -> None:
    from bendbench.harness.suites import load_suite

    suite = tmp_path / "s.json"
    suite.write_text(json.dumps({
        "format": "bendbench.suite/1", "name": "s", "description": "x", "time_limit": 5,
        "instances": [{"library": "arcs-8-s1"}],
        "methods": [{"solver": "highs", "formulation": "milp"},
                    {"solver": "highs", "formulation": "milp",
                     "options": {"mccormick": "paper"}, "time_limit": 5}]}))
    with pytest.raises(FormatError, match="the same method as methods"):
        load_suite(str(suite))


def test_a_point_with_a_jump_past_the_solution_cap_is_rejected() -> None:
    """A model point may be feasible with a jump of 2^21 (p2 unbounded); the polished
    solution could not be read back, so the point is rejected before anything is written."""
    from bendbench.harness.verify import checked_point
    from bendbench.runners.base import RawResult, Status
    from conftest import tiny

    inst = tiny(3, 2, [(0, 0, 0.3, 1.0)])
    pr = np.zeros((2, 2))
    pr[0, 0] = 2.0 ** 21
    raw = RawResult(Status.FEASIBLE, alpha=np.full((2, 3), 0.5), beta=np.zeros((2, 3)),
                    p_right=pr, p_up=np.zeros((1, 3)))
    with pytest.raises(FormatError, match="more than the 1048576"):
        checked_point(inst, raw)


@pytest.mark.parametrize("gen, field", [
    ({"family": "arcs", "size": "4x4"}, "generate.size"),
    ({"family": "arcs", "size": None}, "generate.size"),
    ({"family": "arcs", "size": 1e999}, "generate.size"),
    ({"family": "arcs", "size": 4, "seed": "x"}, "generate.seed"),
    ({"family": "arcs", "size": 4, "noise": "big"}, "generate.noise"),
    ({"family": "arcs"}, "generate"),
])
def test_a_suite_s_generate_entry_is_typed(gen: dict, field: str, tmp_path: Path) -> None:
    from bendbench.harness.suites import load_suite

    suite = tmp_path / "s.json"
    text = json.dumps({"format": "bendbench.suite/1", "name": "s", "description": "x",
                       "time_limit": 5, "instances": [{"generate": gen}],
                       "methods": [{"solver": "greedy"}]}).replace("Infinity", "1e999")
    suite.write_text(text)
    with pytest.raises(FormatError, match=field.replace(".", r"\.")):
        load_suite(str(suite))


@pytest.mark.parametrize("rec, field", [
    ({"cell": "x", "instance": 5, "method": "m"}, "instance"),
    ({"cell": "x", "instance": ["a"], "method": "m"}, "instance"),
    ({"cell": "x"}, "instance"),
    ({"cell": ["x"], "instance": "a", "method": "m"}, "cell"),
    ({"cell": "x", "instance": "a", "method": "m", "E_angle": "abc"}, "E_angle"),
])
def test_report_refuses_records_of_the_wrong_shape(rec: dict, field: str, tmp_path: Path,
                                                   capsys) -> None:
    from bendbench.cli import main as cli

    (tmp_path / "records").mkdir()
    (tmp_path / "records" / "a.jsonl").write_text(json.dumps(rec) + "\n")
    assert cli(["report", "--out", str(tmp_path), "--no-plots", "--no-site"]) == 2
    err = capsys.readouterr().err
    assert f"record 1.{field}" in err and err.count("\n") == 1


def test_a_method_label_with_math_text_is_plotted_as_it_is(tmp_path: Path) -> None:
    from bendbench.cli import main as cli

    (tmp_path / "records").mkdir()
    recs = [{"cell": f"arcs-4-s1|{m}", "instance": "arcs-4-s1", "method": m,
             "status": "feasible", "E_angle": e, "free_pixels": 16, "total_s": 1.0,
             "solver": "greedy", "time_limit": 10}
            for m, e in (("$\\foo{$", 1.0), ("plain", 2.0), ("$x", 3.0))]
    (tmp_path / "records" / "a.jsonl").write_text("".join(json.dumps(r) + "\n" for r in recs))
    assert cli(["report", "--out", str(tmp_path), "--no-site"]) == 0


@pytest.mark.parametrize("entry, field", [
    ({"file": "/etc/passwd"}, "file"),  # a regular file, but no instance
    ({"file": "../outside.json"}, "file"),  # "{}": no instance either
    ({"file": "/dev/null"}, "file"),  # not a regular file
    ({"file": "fifo"}, "file"),
    ({"file": "loop.json"}, "file"),  # a loop of links
    ({"file": "."}, "file"),  # a folder
    ({"generate": {"family": "arcs", "size": 4}, "downsample": 2}, "downsample"),
    ({"generate": {"family": "arcs", "size": 4}, "w_beta": [1e7]}, "w_beta"),
    ({"generate": {"family": "arcs", "size": 4}, "w_beta": [0.0] * 65}, "w_beta"),
    ({"generate": {"family": "arcs", "size": 1}}, "generate.size"),
    ({"generate": {"family": "arcs", "size": 100000}}, "generate.size"),
    ({"generate": {"family": "arcs", "width": 8192, "height": 4096}}, "generate.size"),
    ({"generate": {"family": "nosuch", "size": 4}}, "generate.family"),
    ({"generate": {"family": "arcs", "size": 4, "noise": 2}}, "generate.noise"),
    ({"generate": {"family": "arcs", "size": 4, "gaps": 1}}, "generate.gaps"),
    ({"generate": {"family": "arcs", "size": 4, "seed": -1}}, "generate.seed"),
    ({"generate": {"family": "arcs", "size": 4, "mask": "moon"}}, "generate.mask"),
])
def test_a_suite_s_instance_entries_are_checked_by_the_schema(entry: dict, field: str,
                                                             tmp_path: Path) -> None:
    """Every instance field has a type and a range, checked when the suite is read (before
    anything is generated or opened); a file entry must be a regular file holding an
    instance."""
    import os

    from bendbench.harness.suites import load_suite

    d = tmp_path / "suite"
    d.mkdir()
    (tmp_path / "outside.json").write_text("{}")
    os.mkfifo(d / "fifo")
    (d / "loop.json").symlink_to(d / "loop2.json")
    (d / "loop2.json").symlink_to(d / "loop.json")
    suite = suite_file(d / "s.json", instances=[entry])
    with pytest.raises(FormatError, match=field.replace(".", r"\.")) as exc:
        load_suite(str(suite))
    assert len(str(exc.value).splitlines()) == 1


def test_a_suite_names_instance_files_wherever_the_user_keeps_them(tmp_path: Path) -> None:
    """As benchopt's and MIPLIB's test sets do: a path relative to the suite's folder (below
    it or beside it), an absolute one, a link; a suite in one folder runs an instance kept in
    another."""
    from bendbench.harness.bench import run_suite
    from bendbench.harness.records import read_records, record_files
    from bendbench.harness.suites import load_suite

    d = tmp_path / "suite"
    (d / "sub").mkdir(parents=True)
    (tmp_path / "data").mkdir()
    generate("arcs", 3, seed=1).write(d / "sub" / "mine.json")
    generate("waves", 3, seed=2).write(tmp_path / "data" / "theirs.json")
    (d / "link.json").symlink_to(tmp_path / "data" / "theirs.json")
    s = load_suite(str(suite_file(d / "s.json", instances=[
        {"file": "sub/mine.json"}, {"file": str(LIB / "arcs-10-s1.json")}])))
    assert [spec.name for spec in s.instances] == ["mine", "arcs-10-s1"]
    for path in ("../data/theirs.json", str(tmp_path / "data" / "theirs.json"), "link.json"):
        s = load_suite(str(suite_file(d / "s.json", instances=[{"file": path}])))
        assert [spec.name for spec in s.instances] == ["theirs"]
    other = load_suite(str(suite_file(d / "o.json", instances=[{"file": "../data/theirs.json"}])))
    out = tmp_path / "out"
    summary = run_suite(other, out, quiet=True)
    assert summary.done == 1 and summary.failed == 0
    (rec,) = read_records(record_files(out)[0])[0]
    assert rec["instance"] == "theirs" and rec["status"] == "feasible"
    bad = {"format": "bendbench.suite/1", "name": "t", "time_limit": 5, "description": 5,
           "instances": [{"library": "arcs-4-s1"}], "methods": [{"solver": "greedy"}]}
    (d / "bad.json").write_text(json.dumps(bad))
    with pytest.raises(FormatError, match="description"):
        load_suite(str(d / "bad.json"))


def test_a_manifest_that_is_not_utf8_or_has_a_huge_field_is_one_line(tmp_path: Path,
                                                                     capsys) -> None:
    from bendbench.harness.manifest import MANIFEST_COLUMNS

    head = ",".join(MANIFEST_COLUMNS) + "\n"
    for body in (b"\xff\xfe not utf-8\n", ("x" * 200_000 + "\n").encode(),
                 head.encode() + b'"' + b"y" * 200_000 + b'"\n', head.encode() + b"a,b\n"):
        c = tmp_path / "c"
        c.mkdir(exist_ok=True)
        (c / "manifest.csv").write_bytes(body)
        out = tmp_path / "o"
        out.mkdir(exist_ok=True)
        code, err = cli(capsys, "report", "--out", str(out), "--no-plots", "--collection",
                        str(c))
        assert code == 2 and "manifest.csv" in one_line(err)


# ---- outputs never over an input, never through a link ----------------------------------------
@pytest.mark.parametrize("where", ["cells.csv", "summary.md", "methods.csv", "best.json",
                                   "site/victim.json", "records/victim.json",
                                   "best-points/victim.json", "sketch_victim.png"])
def test_bench_refuses_a_suite_whose_instance_file_it_would_overwrite(
        where: str, tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    out = tmp_path / "out"
    victim = out / where
    victim.parent.mkdir(parents=True)
    generate("arcs", 3, seed=1).write(victim)
    before = victim.read_bytes()
    suite = suite_file(tmp_path / "s.json", instances=[{"file": str(victim)}])
    code, err = cli(capsys, "bench", "--suite", str(suite), "--out", str(out), "--quiet",
                    "--no-plots")
    line = one_line(err)
    assert code == 2 and ("overwritten" in line or "rewrites" in line), line
    assert victim.read_bytes() == before
    assert not list((out / "records").glob("*.jsonl")) if (out / "records").is_dir() else True


@pytest.mark.parametrize("link", [".bench.lock", "records", "best-points", "site",
                                  "solutions", "summary.md", "best.json"])
def test_bench_and_report_write_through_no_link(link: str, tmp_path: Path,
                                                capsys: pytest.CaptureFixture) -> None:
    out, elsewhere = tmp_path / "out", tmp_path / "elsewhere"
    out.mkdir()
    elsewhere.mkdir()
    target = elsewhere / "target"
    target.mkdir() if "." not in link else target.write_text("keep")
    (out / link).symlink_to(target)
    suite = suite_file(tmp_path / "s.json")
    for args in (("bench", "--suite", str(suite)), ("report",)):
        code, err = cli(capsys, *args, "--out", str(out), "--quiet", "--no-plots") \
            if args[0] == "bench" else cli(capsys, *args, "--out", str(out), "--no-plots")
        assert code == 2 and "symbolic link" in one_line(err)
    assert list(elsewhere.rglob("*")) == [target] and (target.is_dir() or
                                                       target.read_text() == "keep")


def test_a_record_file_that_is_a_link_is_not_appended_through(tmp_path: Path) -> None:
    from bendbench.harness.records import RecordFile

    victim = tmp_path / "victim.jsonl"
    victim.write_text("")
    (tmp_path / "records").mkdir()
    link = tmp_path / "records" / "t-x.jsonl"
    link.symlink_to(victim)
    with pytest.raises(FormatError, match="symbolic link"):
        RecordFile(link).append({"cell": "c", "instance": "i", "method": "m"})
    assert victim.read_text() == ""


@pytest.mark.parametrize("command", [["bench", "--suite", "smoke"], ["report"],
                                     ["bound", "--suite", "smoke"]])
def test_an_empty_out_is_refused(command: list[str], tmp_path: Path,
                                 capsys: pytest.CaptureFixture, monkeypatch) -> None:  # noqa: ANN001
    monkeypatch.chdir(tmp_path)
    code, err = cli(capsys, *command, "--out", "")
    assert code == 2 and "--out" in one_line(err)
    assert list(tmp_path.iterdir()) == []


def test_a_complete_record_with_stray_bytes_is_refused_not_dropped(tmp_path: Path) -> None:
    from bendbench.harness.records import repair

    p = tmp_path / "r.jsonl"
    whole = json.dumps({"cell": "a", "instance": "i", "method": "m"})
    p.write_text(whole + "\n" + whole.replace('"a"', '"b"') + "xyz")
    with pytest.raises(FormatError, match="line 2"):
        repair(p)
    assert p.read_text().endswith("xyz")  # nothing dropped
    p.write_text(whole + "\n" + whole[:-9])  # a record cut short: that one is torn
    assert [r["cell"] for r in repair(p)] == ["a"]


def test_resume_refuses_a_run_whose_records_do_not_state_their_suite(tmp_path: Path) -> None:
    suite = load_suite(str(suite_file(tmp_path / "s.json", instances=[
        {"generate": {"family": "arcs", "size": 3, "seed": s}} for s in (1, 2)])))
    out = tmp_path / "out"
    s = run_suite(suite, out, quiet=True)
    recs = read_records(s.records_path)[0]
    s.records_path.write_text("".join(json.dumps({k: v for k, v in r.items()
                                                  if k != "suite_sha256"}) + "\n"
                                      for r in recs[:1]))
    with pytest.raises(FormatError, match="do not state the sha256"):
        run_suite(suite, out, resume=True, quiet=True)


def test_a_record_s_names_never_put_a_sketch_picture_or_a_read_outside(tmp_path: Path) -> None:
    from bendbench.harness.plots import plot_sketches

    out = tmp_path / "a" / "b" / "out"
    (out / "solutions").mkdir(parents=True)
    # any file: no picture may even be attempted for these records
    (out / "solutions" / "s.json").write_text(json.dumps(generate("arcs", 3, seed=1).to_json()))
    base = {"status": "feasible", "E_angle": 1.0, "solution_file": "solutions/s.json",
            "solver": "greedy", "method": "greedy", "cell": "c"}
    recs = [{**base, "instance": "x/../../../ESCAPED_sketch", "source": "sketch:bag/l1"},
            {**base, "instance": "plain", "source": "sketch:../../../../etc/x"}]
    assert plot_sketches(recs, out, out) == []
    assert not list(tmp_path.rglob("*ESCAPED*"))
    with pytest.raises(FormatError, match="plain names"):
        from bendbench.instances.sketch import layer_files, sketches_dir
        layer_files(sketches_dir(), "../../etc/passwd")


@pytest.mark.parametrize("named", ["../outside/i.json", "ABS", "/etc/passwd", "link/i.json"])
def test_a_map_never_makes_import_read_a_file_outside_its_collection(
        named: str, tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    d = tmp_path / "col" / "models"
    d.mkdir(parents=True)
    model, sol = _exported(d)
    outside = tmp_path / "col" / "outside"
    outside.mkdir()
    (d / "i.json").replace(outside / "i.json")
    (d / "link").symlink_to(outside)
    cm = map_view(d / "m.mps")
    cm["instance_file"] = str(outside / "i.json") if named == "ABS" else named
    seal(cm, model)
    code, err = cli(capsys, "import-solution", str(model), str(sol), "--no-record", "-o",
                    str(tmp_path / "o.json"))
    assert code == 2 and "outside" in one_line(err) and not (tmp_path / "o.json").exists()


@pytest.mark.parametrize("target", ["instance", "best", "records", "solutions"])
def test_import_solution_writes_over_no_input_and_no_result_file(
        target: str, tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    model, sol = _exported(tmp_path)
    res = tmp_path / "res"
    (res / "records").mkdir(parents=True)
    (res / "best.json").write_text('{"format": "bendbench.best/1", "instances": {}}')
    (res / "records" / "external.jsonl").write_text("")
    out = {"instance": tmp_path / "i.json", "best": res / "best.json",
           "records": res / "records" / "external.jsonl",
           "solutions": res / "solutions" / "x.json"}[target]
    before = out.read_bytes() if out.exists() else None
    code, err = cli(capsys, "import-solution", str(model), str(sol), "--results", str(res),
                    "-o", str(out))
    assert code == 2 and "-o" in one_line(err)
    assert (out.read_bytes() if out.exists() else None) == before


def test_a_map_resealed_with_other_options_and_writers_gives_no_model_value(
        tmp_path: Path) -> None:
    """A map whose options and writers are both edited and resealed cannot be compared with
    its file (no byte comparison across writers): the import records the point (re-scored:
    its E_angle counts) but the store takes no value of the model the map names."""
    import highspy

    from bendbench.models.export import export

    inst = generate("waves", 4, seed=9)  # an instance no committed entry knows
    inst.write(tmp_path / "i.json")
    model = tmp_path / "m.mps"
    export(inst, "milp", "mps", model, {"mccormick": "hull"})
    h = highspy.Highs()
    h.setOptionValue("output_flag", False)
    h.readModel(str(model))
    h.run()
    h.writeSolution(str(tmp_path / "h.sol"), 0)
    cm = map_view(tmp_path / "m.mps")
    cm["instance_file"] = "i.json"
    cm["options"] = {**cm["options"], "mccormick": "paper"}
    cm["writer"] = {"pyomo": "0.0", "highspy": "0.0"}
    seal({k: v for k, v in cm.items() if k != "map_sha256"}, model)
    res = import_solution(str(model), str(tmp_path / "h.sol"), str(tmp_path / "o.json"),
                          "hand", str(tmp_path / "res"))
    assert res.record["model_regenerated"] is False and res.record["model_note"]
    assert res.record["status"] in ("feasible", "optimal")
    best = json.loads((tmp_path / "res" / "best.json").read_text())
    assert not [m for m in best["models"].values() if m["by"]["run_id"] == res.record["run_id"]]
    entry = next(e for e in best["instances"].values()
                 if e.get("sha256") == res.record["instance_sha256"])
    assert entry["E_angle"] == pytest.approx(res.record["E_angle"])
