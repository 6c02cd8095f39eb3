"""The external-solver loop: the exported collection, solution readers, the model check, and
round trips through every writer / reader pair available here."""

from __future__ import annotations

import csv
import json
import math
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from bendbench.algorithms.polish import polish
from bendbench.ground.colmap import map_path, seal
from bendbench.ground.energy import energy
from bendbench.ground.errors import FormatError
from bendbench.ground.instance import read_instance
from bendbench.ground.jsonio import sha256_of
from bendbench.ground.solution import read_solution
from bendbench.harness.best import load_best
from bendbench.harness.collection import export_collection, model_name, variants
from bendbench.harness.external import import_solution
from bendbench.harness.feasibility import check_point, load_map
from bendbench.harness.manifest import SOLU_FILE, read_manifest
from bendbench.harness.records import POINTS, read_records
from bendbench.harness.rescore import committed_path, score_point
from bendbench.harness.solution_files import column_values, read_solution_file
from bendbench.models.common import get_formulation, make, resolve_options
from bendbench.models.writer import model_stats
from conftest import built_once, committed_e_angle, map_view

MILP = "milp_jt-mch-sf"
MIQP = "miqp_exact_jt-mch-sf"
#: arcs-4-s1's certified optimum and bound, as the committed results/best.json has them
_REF = load_best(committed_path())["instances"]["arcs-4-s1"]
E_REF, B_REF = float(_REF["E_angle"]), float(_REF["bound"])


@pytest.fixture(scope="module")
def collection() -> Path:
    """The smoke suite's milp, miqp_exact, minlp_cubic and qp_polish, default options plus
    the tight-jump hull variants, in all three formats, with a best.json for one instance
    (built once for every worker; the tests only read it)."""
    return built_once("external-collection", _build_collection)


def _build_collection(root: Path) -> Path:
    """The ``collection`` fixture's folder, built in ``root``."""
    best = root / "best.json"
    # a value counts only with its point (re-scored): the committed point of arcs-4-s1
    (root / "best-points").mkdir()
    shutil.copy(committed_path().parent / "best-points" / "arcs-4-s1.best.json.gz",
                root / "best-points")
    # and a bound only with the record that states it: the committed one's
    results = committed_path().parent
    for f in results.glob(f"**/records/*-{_REF['bound_by']['run_id']}.jsonl"):
        (root / f.relative_to(results)).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy(f, root / f.relative_to(results))
    best.write_text(json.dumps({"format": "bendbench.best/1", "instances": {
        "arcs-4-s1": {"free_pixels": 16, "E_angle": E_REF, "bound": B_REF,
                      "gap": 3e-8, "found_by": {"method": "greedy", "solver": "greedy"},
                      "point": {"file": "best-points/arcs-4-s1.best.json.gz"},
                      "bound_by": _REF["bound_by"]}}}))
    export_collection("smoke", root / "c", ["milp", "miqp_exact", "minlp_cubic", "qp_polish"],
                      ("mps", "lp", "nl"), which="all", best=best)
    return root / "c"


def test_solu_file_gives_each_model_its_own_reference(collection: Path) -> None:
    """collection.solu: one line per model name (not per file); the exact MIQP of the
    certified instance is =opt= at its E_angle under the seed's stroke rule; its other models
    with free jumps (strokes=either: another energy; the MILP: E_L1) =best= at their value at
    the shipped point; qp_polish =best= at the polish QP's value at its jumps; the other
    instances' models (no point) unknown."""
    lines = (collection / SOLU_FILE).read_text().splitlines()
    rows = [r for r in read_manifest(collection / "manifest.csv") if r["written"] == "True"]
    names = {r["name"] for r in rows}
    by_name = {ln.split()[1]: ln.split() for ln in lines}
    assert len(lines) == len(names) == len(by_name) and set(by_name) == names
    assert len({r["name"] for r in read_manifest(collection / "manifest.csv")}) * 3 == len(
        read_manifest(collection / "manifest.csv"))  # one name, three formats
    for r in rows:
        tag = by_name[r["name"]]
        assert r["file"].startswith(f"models/{r['name']}.")
        # E_angle under the seed's stroke rule only: strokes=either is another energy
        exact = r["formulation"] in ("miqp_exact", "minlp_cubic") and (
            r["formulation"] == "minlp_cubic" or '"mccormick": "hull"' in r["options"]) \
            and '"strokes": "either"' not in r["options"]
        if r["instance"] == "arcs-4-s1" and exact:
            assert tag[0] == "=opt=" and float(tag[2]) == E_REF, r["name"]
            assert r["model_status"] == "opt"
        elif r["instance"] == "arcs-4-s1" and r["formulation"] != "qp_polish":
            # the shipped point is a point of every model with free jumps: its value there
            assert tag[0] == "=best=" and r["model_status"] == "best", r["name"]
            at = _at_shipped_point(collection, r)
            assert float(tag[2]) == pytest.approx(at, rel=1e-12), r["name"]
        elif r["formulation"] == "qp_polish":
            inst = read_instance(collection / "instances" / f"{r['instance']}.json")
            jumps = read_solution(collection / "models" / f"{r['name']}.jumps.json", inst)
            ref = polish(inst, jumps.p_right, jumps.p_up).energy
            assert tag[0] == "=best=" and float(tag[2]) == pytest.approx(ref, rel=1e-12)
        else:
            assert tag == ["=unkn=", r["name"]], r["name"]


def _at_shipped_point(collection: Path, r: dict[str, str]) -> float:
    """The energy model row ``r``'s objective names (with its stroke rule) at arcs-4-s1's
    committed best point, by the energy code."""
    inst = read_instance(collection / "instances" / "arcs-4-s1.json")
    sol, _ = score_point(committed_path().parent / "best-points" / "arcs-4-s1.best.json.gz",
                         inst)
    opts = json.loads(r["options"])
    e = energy(inst, sol.alpha, sol.beta, sol.p_right, sol.p_up, opts.get("strokes", "first"))
    return float(getattr(e, get_formulation(r["formulation"]).energy_of_objective(opts)))


def test_model_names_are_unique_and_shell_safe(collection: Path) -> None:
    import re

    from bendbench.harness.collection import VARIANT_TAGS, variant_tag
    from bendbench.models import FORMULATIONS

    rows = read_manifest(collection / "manifest.csv")
    names = {(r["instance"], r["formulation"], r["options"]): r["name"] for r in rows}
    assert len(set(names.values())) == len(names)
    assert all(re.fullmatch(r"[A-Za-z0-9][A-Za-z0-9._-]*", n) for n in names.values())
    for f in FORMULATIONS.values():  # every choice of every option has its tag
        for k, opt in f.options.items():
            for v in opt.choices:
                assert variant_tag({k: v}) == VARIANT_TAGS[k][v]
    assert variant_tag({"upper_bound": "auto"}) == "ua"


def model(collection: Path, stem: str, fmt: str, inst: str = "arcs-4-s1") -> Path:
    """The model file ``INSTANCE_STEM.FMT`` of the collection (STEM: formulation and tags)."""
    return collection / "models" / f"{inst}_{stem}.{fmt}"


def _highs_solve(path: Path, sol: Path, style: int) -> float:
    import highspy

    h = highspy.Highs()
    h.setOptionValue("output_flag", False)
    assert h.readModel(str(path)) != highspy.HighsStatus.kError
    h.run()
    assert h.getModelStatus() == highspy.HighsModelStatus.kOptimal
    h.writeSolution(str(sol), style)
    return float(h.getInfo().objective_function_value)


# ---- the collection ---------------------------------------------------------------------------
def test_manifest_lists_every_model_and_what_was_refused(collection: Path) -> None:
    rows = read_manifest(collection / "manifest.csv")
    n_inst = len(list((collection / "instances").glob("*.json")))
    n_var = sum(len(variants(f)) for f in ("milp", "miqp_exact", "minlp_cubic", "qp_polish"))
    assert len(rows) == n_inst * n_var * 3
    for r in rows:
        if r["formulation"] == "minlp_cubic" and r["format"] in ("mps", "lp"):
            assert r["written"] == "False" and "trilinear" in r["reason"]
            assert r["file"] == ""
            continue
        assert r["written"] == "True", r
        path = collection / r["file"]
        assert sha256_of(path) == r["sha256"] and path.stat().st_size == int(r["bytes"])
        assert (collection / r["map_file"]).exists()
    refused = [r for r in rows if r["written"] == "False"]
    assert refused and all(r["formulation"] == "minlp_cubic" for r in refused)


def test_manifest_counts_are_the_models_and_best_values_are_carried(collection: Path) -> None:
    rows = [r for r in read_manifest(collection / "manifest.csv")
            if r["instance"] == "arcs-4-s1" and r["format"] == "mps"
            and r["formulation"] == "milp"]
    inst = read_instance(collection / "instances" / "arcs-4-s1.json")
    f = get_formulation("milp")
    for r in rows:
        opts = json.loads(r["options"])
        stats = model_stats(make(f, inst, opts))
        for k in ("continuous", "binary", "integer", "constraints", "nonzeros"):
            assert int(r[k]) == stats[k], (r["options"], k)
        assert float(r["best_E_angle"]) == E_REF and float(r["best_bound"]) == B_REF
        assert r["status"] == "certified"
        # E_L1 is this model's objective: its value at the shipped point, not proven
        assert r["model_status"] == "best"
        at = _at_shipped_point(collection, r)
        assert float(r["model_objective"]) == pytest.approx(at, rel=1e-12)
        assert r["file"] == f"models/{model_name('arcs-4-s1', 'milp', opts)}.mps"
        assert r["name"] == model_name("arcs-4-s1", "milp", opts)
    other = [r for r in read_manifest(collection / "manifest.csv")
             if r["instance"] != "arcs-4-s1"]
    assert all(r["best_E_angle"] == "" for r in other)


def test_variants_cover_every_option_combination_defaults_first() -> None:
    v = variants("milp")
    assert len(v) == 8 and len({json.dumps(o, sort_keys=True) for o in v}) == 8
    assert v[0] == resolve_options(get_formulation("milp"), {})
    assert variants("milp", "default") == [v[0]]
    with pytest.raises(FormatError, match="--variants"):
        variants("milp", "some")


def test_gzip_collection_reads_back(tmp_path: Path) -> None:
    out = export_collection("smoke", tmp_path / "z", ["milp"], ("mps",), gzip_files=True,
                            which="default")
    assert out.written == out.rows == 4
    rows = read_manifest(tmp_path / "z" / "manifest.csv")
    path = tmp_path / "z" / rows[0]["file"]
    assert path.suffix == ".gz" and sha256_of(path) == rows[0]["sha256"]
    colmap = load_map(path)
    assert colmap["file"] == path.name and colmap["compression"] == "gzip"
    obj = _highs_solve(path, tmp_path / "z.sol", 0)
    res = import_solution(str(path), str(tmp_path / "z.sol"), str(tmp_path / "z.json"),
                          "highs", str(tmp_path / "res"))
    assert res.record["status"] in POINTS and res.check is not None
    # The paper McCormick relaxation's optimum lies below E_L1; its objective is the model's.
    assert res.check.objective == pytest.approx(obj, abs=1e-6)


# ---- round trips ------------------------------------------------------------------------------
@pytest.mark.parametrize("fmt,style", [("mps", 0), ("lp", 0), ("mps", 4)])
def test_highs_round_trip(collection: Path, tmp_path: Path, fmt: str, style: int) -> None:
    path = model(collection, MILP, fmt)
    obj = _highs_solve(path, tmp_path / "h.sol", style)
    res = import_solution(str(path), str(tmp_path / "h.sol"), str(tmp_path / "h.json"),
                          "highs", str(tmp_path / "res"))
    rec = res.record
    assert res.written and res.check is not None and res.check.feasible, rec["message"]
    assert rec["status"] == "feasible" and rec["external"] is True
    # The MILP's optimum has tight auxiliaries: its objective is the E_L1 of its point.
    assert rec["E_L1_raw"] == pytest.approx(obj, abs=1e-6)
    assert res.check.objective == pytest.approx(obj, abs=1e-6)
    assert rec["E_angle"] <= rec["E_angle_raw"] + 1e-9
    inst = read_instance(collection / "instances" / "arcs-4-s1.json")
    sol = read_solution(tmp_path / "h.json", inst)
    e = energy(inst, sol.alpha, sol.beta, sol.p_right, sol.p_up)
    assert e.E_angle == pytest.approx(rec["E_angle"], abs=1e-12)
    recs, _ = read_records(tmp_path / "res" / "records" / "external.jsonl")
    assert [r["cell"] for r in recs] == [rec["cell"]]
    best = json.loads((tmp_path / "res" / "best.json").read_text())
    known = committed_e_angle(inst)  # a new results folder starts from the committed bests
    assert best["instances"]["arcs-4-s1"]["E_angle"] == pytest.approx(
        min(rec["E_angle"], known if known is not None else math.inf))


@pytest.mark.parametrize("fmt", ["lp", "mps", "nl"])
def test_scip_round_trip(collection: Path, tmp_path: Path, fmt: str) -> None:
    """SCIP reads the MILP in each format and writes its .sol (names; ``xK`` for .nl)."""
    pyscipopt = pytest.importorskip("pyscipopt")
    path = model(collection, MILP, fmt)
    m = pyscipopt.Model()
    m.hideOutput()
    m.readProblem(str(path))
    m.setParam("limits/time", 60.0)
    m.optimize()
    assert m.getStatus() == "optimal"
    m.writeBestSol(str(tmp_path / "s.sol"))
    res = import_solution(str(path), str(tmp_path / "s.sol"), str(tmp_path / "s.json"),
                          "scip", str(tmp_path / "res"))
    assert res.written and res.record["status"] == "feasible", res.record["message"]
    # SCIP's auxiliaries may sit below the absolute values by its feasibility tolerance per
    # row: the runners' objective tolerance (runners/run.py) applies.
    tol = res.record["tolerances"]["objective_abs"] + 1e-5 * abs(m.getObjVal())
    assert res.record["E_L1_raw"] == pytest.approx(m.getObjVal(), abs=tol)


def test_hand_written_ampl_sol_for_nl(collection: Path, tmp_path: Path) -> None:
    """An AMPL .sol (values in the .nl's column order) gives the same point as HiGHS's named
    solution of the same model in .mps."""
    _highs_solve(model(collection, MILP, "mps"), tmp_path / "h.sol", 0)
    named = read_solution_file(tmp_path / "h.sol").values
    assert named is not None
    nl = model(collection, MILP, "nl")
    names = [c["name"] for c in load_map(nl)["columns"]]
    lines = ["a solver's message", "", "Options", "3", "1", "1", "0", "260", "0",
             str(len(names)), str(len(names)), *[repr(named.get(n, 0.0)) for n in names],
             "objno 0 0"]
    (tmp_path / "a.sol").write_text("\n".join(lines) + "\n")
    a = import_solution(str(nl), str(tmp_path / "a.sol"), str(tmp_path / "a.json"), "hand",
                        str(tmp_path / "res"))
    h = import_solution(str(model(collection, MILP, "mps")), str(tmp_path / "h.sol"),
                        str(tmp_path / "h.json"), "highs", str(tmp_path / "res"))
    assert a.record["solution_format"] == "ampl" and a.record["status"] in POINTS
    assert a.record["E_angle_raw"] == h.record["E_angle_raw"]
    assert a.record["E_angle"] == pytest.approx(h.record["E_angle"], abs=1e-12)
    short = lines[:-3] + ["objno 0 0"]
    (tmp_path / "short.sol").write_text("\n".join(short) + "\n")
    with pytest.raises(FormatError, match="primal values"):
        import_solution(str(nl), str(tmp_path / "short.sol"), str(tmp_path / "b.json"), "hand",
                        str(tmp_path / "res"))


def test_qp_polish_round_trip_at_the_exported_jumps(collection: Path, tmp_path: Path) -> None:
    path = model(collection, "qp_polish_sf", "mps")
    _highs_solve(path, tmp_path / "q.sol", 0)
    res = import_solution(str(path), str(tmp_path / "q.sol"), str(tmp_path / "q.json"),
                          "highs", str(tmp_path / "res"))
    assert res.record["status"] in POINTS
    inst = read_instance(collection / "instances" / "arcs-4-s1.json")
    jumps = read_solution(path.with_name(path.name.replace(".mps", ".jumps.json")), inst)
    sol = read_solution(tmp_path / "q.json", inst)
    assert np.array_equal(sol.p_right, jumps.p_right) and np.array_equal(sol.p_up, jumps.p_up)


def test_gurobi_sol_round_trip(collection: Path, tmp_path: Path) -> None:
    gp = pytest.importorskip("gurobipy")
    path = model(collection, MILP, "lp")
    try:
        m = gp.read(str(path))
    except gp.GurobiError as exc:  # no licence at all
        pytest.skip(str(exc))
    m.Params.OutputFlag = 0
    m.optimize()
    m.write(str(tmp_path / "g.sol"))
    res = import_solution(str(path), str(tmp_path / "g.sol"), str(tmp_path / "g.json"),
                          "gurobi", str(tmp_path / "res"))
    assert res.record["status"] in POINTS
    assert res.record["E_L1_raw"] == pytest.approx(m.ObjVal, abs=1e-5)


def test_vectorised_builder_file_round_trip(tmp_path: Path) -> None:
    from bendbench.instances import generate
    from bendbench.models.arrays import build
    from bendbench.models.handover import write

    inst = generate("arcs", 4, seed=1)
    inst.write(tmp_path / "i.json")
    m = build(inst, "milp", mccormick="hull", jump_bounds="tight")
    write(m, inst, "mps", tmp_path / "m.mps")
    obj = _highs_solve(tmp_path / "m.mps", tmp_path / "m.sol", 0)
    res = import_solution(str(tmp_path / "m.mps"), str(tmp_path / "m.sol"),
                          str(tmp_path / "m.json"), "highs", str(tmp_path / "res"),
                          instance=str(tmp_path / "i.json"))
    assert res.record["status"] in POINTS
    assert res.record["E_L1_raw"] == pytest.approx(obj, abs=1e-6)


# ---- rejections -------------------------------------------------------------------------------
def _values(path: Path) -> list[list[str]]:
    return [ln.split() for ln in path.read_text().splitlines()]


def test_infeasible_solution_names_the_violated_constraint(collection: Path,
                                                           tmp_path: Path) -> None:
    """alpha of one pixel moved inside its box: the epigraph rows of its edges break, by the
    amount moved; nothing is written and the record says rejected."""
    path = model(collection, MILP, "mps")
    _highs_solve(path, tmp_path / "h.sol", 0)
    vals = read_solution_file(tmp_path / "h.sol").values
    assert vals is not None
    old = vals["alpha_1_1"]
    new = 0.2 if old > 0.7 else 1.2
    text = (tmp_path / "h.sol").read_text().replace(f"alpha_1_1 {old!r}", f"alpha_1_1 {new}")
    lines = [ln for ln in text.splitlines() if ln.startswith("alpha_1_1 ")]
    assert lines == [f"alpha_1_1 {new}"], "the HiGHS file prints repr(value)"
    (tmp_path / "bad.sol").write_text(text)
    res = import_solution(str(path), str(tmp_path / "bad.sol"), str(tmp_path / "bad.json"),
                          "highs", str(tmp_path / "res"))
    assert res.record["status"] == "rejected" and not res.written
    assert not (tmp_path / "bad.json").exists()
    assert res.check is not None and not res.check.feasible
    worst = res.check.violations[0]
    assert worst.kind == "constraint" and worst.name.startswith("c1")  # no bound broken
    assert worst.amount > 1e-3 and worst.name in res.record["message"]
    recs, _ = read_records(tmp_path / "res" / "records" / "external.jsonl")
    assert recs[-1]["status"] == "rejected" and recs[-1]["check"]["violations"] >= 1
    if (tmp_path / "res" / "best.json").exists():  # the rejected point is nobody's best
        entry = json.loads((tmp_path / "res" / "best.json").read_text())["instances"].get(
            "arcs-4-s1", {})
        assert (entry.get("found_by") or {}).get("suite") != "external"


def test_check_catches_bounds_and_integrality(collection: Path, tmp_path: Path) -> None:
    path = model(collection, MILP, "mps")
    _highs_solve(path, tmp_path / "h.sol", 0)
    colmap = load_map(path)
    inst = read_instance(collection / "instances" / "arcs-4-s1.json")
    vals = column_values(colmap, read_solution_file(tmp_path / "h.sol"), "h.sol")
    assert check_point(inst, colmap, vals).feasible
    p1 = next(c["name"] for c in colmap["columns"] if c["kind"] == "p1")
    off = dict(vals, **{p1: vals[p1] + 0.3})
    kinds = {v.kind for v in check_point(inst, colmap, off).violations if v.name == p1}
    assert "integrality" in kinds
    out = dict(vals, alpha_0_0=-0.01)
    v = [x for x in check_point(inst, colmap, out).violations if x.name == "alpha_0_0"]
    assert v and v[0].kind == "bound" and v[0].amount == pytest.approx(0.01)
    within = dict(vals, alpha_0_0=-5e-7)  # inside the 1e-6 tolerance
    assert not [x for x in check_point(inst, colmap, within).violations
                if x.name == "alpha_0_0"]


def test_unreadable_files_name_the_line_and_leave_no_record(collection: Path,
                                                           tmp_path: Path) -> None:
    path = model(collection, MILP, "mps")
    cases = {"junk.sol": ("x 1 2 3\n", "line 1"),
             "unknown.sol": ("alpha_0_0 0.5\nnot_a_column 1\n", "not_a_column"),
             "nan.sol": ("alpha_0_0 zero\n", "line 1"),
             "twice.sol": ("alpha_0_0 0.5\nalpha_0_0 0.6\n", "twice"),
             "pretty.sol": ("Columns\n    Index Status Lower Upper Primal Dual Name\n"
                            "        0 BS 0 1.5708 1.5708 0 alpha_0_0\nRows\n", "style 0"),
             "huge.sol": ("Model status\nOptimal\n\n# Primal solution values\nFeasible\n"
                          "Objective 1\n# Columns " + "9" * 5000 + "\n", "Columns")}
    for name, (text, needle) in cases.items():
        (tmp_path / name).write_text(text)
        with pytest.raises(FormatError, match=needle):
            import_solution(str(path), str(tmp_path / name), str(tmp_path / "o.json"), "x",
                            str(tmp_path / "res"))
    assert not (tmp_path / "res" / "records").exists()
    (tmp_path / "none.sol").write_text("=infeas=\n")
    res = import_solution(str(path), str(tmp_path / "none.sol"), str(tmp_path / "o.json"),
                          "x", str(tmp_path / "res"))
    assert res.record["status"] == "no_solution" and not res.written
    recs, _ = read_records(tmp_path / "res" / "records" / "external.jsonl")
    assert len(recs) == 1 and not (tmp_path / "o.json").exists()


def test_reader_formats() -> None:
    from bendbench.harness.solution_files import _read_highs, _read_miplib

    gurobi = ["# Solution for model x", "# Objective value = 1.5", "a 1", "b 0.5"]
    s = _read_miplib(gurobi, "g.sol")
    assert s.values == {"a": 1.0, "b": 0.5} and s.objective == 1.5
    cplex = ["Incumbent solution", "Variable Name           Solution Value",
             "a                             1.000000",
             "All other variables in the range 1-3 are 0."]
    assert _read_miplib(cplex, "c.sol").values == {"a": 1.0}
    scip = ["solution status: optimal solution found", "objective value:   2",
            "a   1 \t(obj:1)"]
    s = _read_miplib(scip, "s.sol")
    assert s.values == {"a": 1.0} and s.objective == 2.0
    miplib = ["=obj= 3", "a 1e-1"]
    s = _read_miplib(miplib, "m.sol")
    assert s.objective == 3.0 and s.values == {"a": 0.1}
    highs_none = ["Model status", "Infeasible", "", "# Primal solution values", "None"]
    assert _read_highs(highs_none, "h.sol").claim == "no_solution"
    with pytest.raises(FormatError, match="line 2"):
        _read_miplib(["a 1", "b"], "bad.sol")


def test_cli_import_solution_exit_codes(collection: Path, tmp_path: Path) -> None:
    path = model(collection, MILP, "mps")
    _highs_solve(path, tmp_path / "h.sol", 0)
    cmd = [sys.executable, "-m", "bendbench", "import-solution", str(path),
           str(tmp_path / "h.sol"), "--solver", "highs", "--results", str(tmp_path / "res"),
           "-o", str(tmp_path / "o.json")]
    ok = subprocess.run(cmd, capture_output=True, text=True, check=False)
    assert ok.returncode == 0, ok.stderr
    assert "polished" in ok.stdout and (tmp_path / "o.json").exists()
    good = read_solution_file(tmp_path / "h.sol").values
    assert good is not None
    (tmp_path / "bad.sol").write_text("".join(f"{k} {9.0 if k == 'alpha_0_0' else v!r}\n"
                                              for k, v in good.items()))
    bad = subprocess.run([*cmd[:5], str(tmp_path / "bad.sol"), *cmd[6:-1],
                          str(tmp_path / "b.json")], capture_output=True, text=True,
                         check=False)
    assert bad.returncode == 1 and "rejected" in bad.stdout and "alpha_0_0" in bad.stdout
    nomap = tmp_path / "lonely.mps"
    nomap.write_text("NAME x\nENDATA\n")
    err = subprocess.run([*cmd[:4], str(nomap), *cmd[5:]], capture_output=True, text=True,
                         check=False)
    assert err.returncode == 2 and "no column map" in err.stderr
    recs, _ = read_records(tmp_path / "res" / "records" / "external.jsonl")
    assert [r["status"] for r in recs][-1] == "rejected" and len(recs) == 2


def test_cli_export_collection(tmp_path: Path) -> None:
    out = subprocess.run([sys.executable, "-m", "bendbench", "export-collection", "--suite",
                          "smoke", "--formulations", "minlp_cubic", "--formats", "lp,nl",
                          "--variants", "default", "--quiet", "-o", str(tmp_path / "c")],
                         capture_output=True, text=True, check=False)
    assert out.returncode == 0, out.stderr
    with open(tmp_path / "c" / "manifest.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert {(r["format"], r["written"]) for r in rows} == {("lp", "False"), ("nl", "True")}
    bad = subprocess.run([sys.executable, "-m", "bendbench", "export-collection", "--suite",
                          "smoke", "--formats", "xls", "-o", str(tmp_path / "d")],
                         capture_output=True, text=True, check=False)
    assert bad.returncode == 2 and "xls" in bad.stderr and not (tmp_path / "d").exists()


@pytest.mark.parametrize("edit", [
    {"options": {"mccormick": "paper", "jump_bounds": "tight", "strokes": "first"}},
    {"options": {"mccormick": "hull", "jump_bounds": "free", "strokes": "first"}},
])
def test_a_map_whose_options_were_edited_is_refused_even_resealed(
        collection: Path, tmp_path: Path, edit: dict) -> None:
    """The map's options are checked against the model file: the model is written again from
    them and compared byte for byte, so a tamperer who edits the options and recomputes the
    map's own hash is still refused (mccormick paper and hull have the same columns)."""
    for fmt in ("lp", "mps", "nl"):
        src = model(collection, MIQP, fmt)
        dst = tmp_path / fmt
        dst.mkdir()
        for f in (src, map_path(src)):
            shutil.copy(f, dst / f.name)
        cm = map_view(dst / src.name)
        assert cm["options"] != edit["options"]
        cm["options"] = edit["options"]
        shutil.copy(collection / "instances" / "arcs-4-s1.json", dst)  # beside the model
        cm["instance_file"] = "arcs-4-s1.json"
        seal(cm, dst / src.name)
        sol = tmp_path / f"{fmt}.sol"
        sol.write_text("")
        with pytest.raises(FormatError, match="is not what miqp_exact with options"):
            import_solution(str(dst / src.name), str(sol), str(tmp_path / "o.json"),
                            record=False)
        assert not (tmp_path / "o.json").exists()


def test_an_accepted_import_keeps_its_point_in_the_results_folder(collection: Path,
                                                                  tmp_path: Path) -> None:
    """The record names a copy inside RESULTS (solutions/external/), so its value is
    re-scored there later; the -o file may move or go."""
    path = model(collection, MILP, "mps")
    _highs_solve(path, tmp_path / "h.sol", 0)
    res = import_solution(str(path), str(tmp_path / "h.sol"), str(tmp_path / "h.json"),
                          "highs", str(tmp_path / "res"))
    rec = res.record
    assert res.written and rec["model_regenerated"] is True
    kept = tmp_path / "res" / rec["solution_file"]
    assert kept.read_bytes() == (tmp_path / "h.json").read_bytes()
    (tmp_path / "h.json").unlink()
    inst = read_instance(collection / "instances" / "arcs-4-s1.json")
    assert (tmp_path / "res" / "instances" / f"{inst.content_sha256}.json.gz").is_file()


def test_export_progress_counts_down_to_nothing_left_and_a_resume_keeps_every_file(
        tmp_path: Path) -> None:
    """One line per model, numbered; the time left is estimated from the models written so
    far (their seconds per pixel, times the pixels left), so the last line says 0 s left; a
    resumed export keeps every file and says so on each line."""
    import re

    lines: list[str] = []
    for resume in (False, True):
        lines.clear()
        export_collection("smoke", tmp_path / "c", ["milp"], ("lp",), which="default",
                          progress=lines.append, resume=resume)
        assert len(lines) == 4  # the smoke suite's four instances, one default variant
        assert [int(re.match(r"\[(\d+)/4\]", ln).group(1)) for ln in lines] == [1, 2, 3, 4]
        assert lines[-1].endswith("about 0 s left)")
        assert all(("kept" in ln) == resume for ln in lines)
