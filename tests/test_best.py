"""The best-known store's identity and labels: entries by instance content, the seed's stroke
rule only, the committed bests as every store's starting point, 0 as every instance's bound,
gaps that mean something when the best is 0."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from bendbench.cli import main
from bendbench.harness.best import (
    empty_store,
    entry_for,
    load_best,
    merge,
    merge_stores,
    open_store,
)
from bendbench.harness.gaps import TRIVIAL_BOUND_BY, gap_of, gap_text
from bendbench.harness.identity import Digests
from bendbench.harness.model_values import model_reference
from bendbench.harness.rescore import committed_path
from bendbench.instances.library import LIBRARY_DIR
from conftest import tiny


def _rec(name: str, sha: str, e: float, **kw: object) -> dict:
    base = {"cell": f"{name}|m", "instance": name, "instance_sha256": sha, "method": "m",
            "solver": "greedy", "status": "feasible", "E_angle": e, "free_pixels": 16,
            "bound": None, "bound_of": None}
    return {**base, **kw}


SHA_A, SHA_B = "a" * 64, "b" * 64


def test_one_content_is_one_entry_whatever_its_names() -> None:
    best = merge(empty_store(), [_rec("x", SHA_A, 2.0), _rec("x-wb1e-06", SHA_A, 1.5)])
    assert list(best["instances"]) == ["x"]
    entry = best["instances"]["x"]
    assert entry["E_angle"] == 1.5 and entry["aliases"] == ["x-wb1e-06"]
    assert entry_for(best, SHA_A) == ("x", entry)


def test_one_name_for_two_contents_is_two_entries() -> None:
    best = merge(empty_store(), [_rec("x", SHA_A, 2.0), _rec("x", SHA_B, 0.5)])
    assert entry_for(best, SHA_A)[1]["E_angle"] == 2.0  # the other content never lowers it
    key, other = entry_for(best, SHA_B)
    assert key == f"x@{SHA_B[:8]}" and other["E_angle"] == 0.5


def test_a_point_of_another_stroke_rule_never_becomes_the_best() -> None:
    """SCIP's E_angle under strokes=either lies below the seed's optimum: it keeps its own
    model's value and leaves the instance's point and certificate alone."""
    seed = _rec("x", SHA_A, 0.5, status="optimal", solver="scip", bound=0.5,
                bound_of="min E_angle", formulation="miqp_exact", objective=0.5,
                options={"mccormick": "hull", "strokes": "first"})
    either = _rec("x", SHA_A, 0.39, status="optimal", solver="scip", bound=0.39,
                  bound_of="min E_angle", formulation="miqp_exact", objective=0.39,
                  options={"mccormick": "hull", "strokes": "either"}, stroke_rule="either")
    best = merge(empty_store(), [seed, either])
    entry = best["instances"]["x"]
    assert (entry["E_angle"], entry["bound"], entry["status"]) == (0.5, 0.5, "certified")
    assert model_reference(best, SHA_A, "miqp_exact", {"mccormick": "hull"}) == (0.5, "opt")
    assert model_reference(best, SHA_A, "miqp_exact",
                           {"mccormick": "hull", "strokes": "either"}) == (0.39, "opt")
    assert model_reference(best, SHA_B, "miqp_exact", {}) == (None, "unknown")


def test_zero_is_every_instance_s_bound_and_zero_energy_is_certified() -> None:
    best = merge(empty_store(), [_rec("flat", SHA_A, 0.0), _rec("x", SHA_B, 3.0)])
    flat, x = best["instances"]["flat"], best["instances"]["x"]
    assert flat["status"] == "certified" and flat["bound"] == 0.0
    assert flat["bound_by"] == TRIVIAL_BOUND_BY and flat["gap_kind"] == "absolute"
    assert x["status"] == "open" and x["bound"] == 0.0 and x["gap"] == pytest.approx(1.0)


def test_gaps_to_a_zero_best_are_absolute_and_noise_is_zero() -> None:
    assert gap_of(0.0066, 0.0, 0.0) == (pytest.approx(0.0066), "absolute")
    assert gap_of(1.0 + 1.5e-16, 1.0, 1.0) == (0.0, "relative")
    assert gap_of(0.9999, 1.0, 1.0) == (0.0, "relative")  # a bound above within tolerance
    assert gap_of(1.5, 1.0, 1.0) == (pytest.approx(0.5), "relative")
    assert gap_text(0.5) == "50%" and gap_text(0.0) == "0%" and gap_text(1.234e-3) == "0.123%"
    assert gap_text(0.0066, "absolute") == "0.0066 (abs)" and gap_text(None) == "-"
    assert gap_text(math.inf) == "inf" and gap_text(15.87) == "1,587%"


def test_a_store_elsewhere_starts_from_the_committed_bests(tmp_path: Path) -> None:
    ref = committed_path()
    if ref is None:
        pytest.skip("no committed results/best.json")
    committed = load_best(ref)
    best, used = open_store(tmp_path / "best.json")
    assert used == [f"{ref} (the committed bests)"]
    for key, e in committed["instances"].items():
        if e.get("E_angle") is not None:
            assert entry_for(best, e["sha256"])[1]["E_angle"] == e["E_angle"], key
    # a worse point does not replace a committed one; the committed ref says where it came from
    name, entry = next((k, e) for k, e in committed["instances"].items()
                       if e["status"] == "certified" and e["E_angle"] > 0)
    merge(best, [_rec(name, entry["sha256"], entry["E_angle"] * 1.1)])
    kept = entry_for(best, entry["sha256"])[1]
    assert kept["E_angle"] == entry["E_angle"] and kept["status"] == "certified"
    assert kept["found_by"]["best_file"] == str(ref)
    again = merge_stores(json.loads(json.dumps(best)), committed, str(ref))
    assert again["instances"] == best["instances"]  # merging it twice changes nothing


def test_every_committed_entry_carries_the_digest_of_its_instance() -> None:
    """Nothing read back is believed: each committed entry's sha256 is recomputed from the
    instance its name resolves to (the shipped suites and library)."""
    ref = committed_path()
    if ref is None:
        pytest.skip("no committed results/best.json")
    best = load_best(ref)
    d = Digests([])
    for name, entry in best["instances"].items():
        assert entry.get("sha256") == d.of_name(name), name
        assert entry.get("stroke_rule") == "first" and entry.get("bound") is not None, name


def test_content_digest_ignores_name_and_stroke_order() -> None:
    a = tiny(3, 3, [(0, 0, 0.1, 1.0), (2, 1, 0.7, 0.5)], name="one")
    b = tiny(3, 3, [(2, 1, 0.7, 0.5), (0, 0, 0.1, 1.0)], name="two")
    c = tiny(3, 3, [(0, 0, 0.1, 1.0), (2, 1, 0.7, 0.5)], name="one", w_beta=1e-2)
    d = tiny(3, 3, [(0, 0, 0.1, 1.0), (2, 1, 0.70000001, 0.5)], name="one")
    assert a.content_sha256 == b.content_sha256
    assert len({a.content_sha256, c.content_sha256, d.content_sha256}) == 3


def test_an_explicit_best_file_that_is_missing_is_an_error(tmp_path: Path, capsys) -> None:
    code = main(["export-collection", "--suite", "smoke", "--best", str(tmp_path / "no.json"),
                 "--max-free-pixels", "16", "-o", str(tmp_path / "c")])
    assert code == 2 and "no such best-known file" in capsys.readouterr().err
    assert not (tmp_path / "c" / "manifest.csv").exists()


def test_the_collection_takes_its_references_from_the_committed_bests(tmp_path: Path,
                                                                       monkeypatch) -> None:
    """Run from a folder outside the checkout, with no --best: a certified instance's exact
    model is =opt= at its certified E_angle."""
    ref = committed_path()
    if ref is None:
        pytest.skip("no committed results/best.json")
    from bendbench.ground.instance import read_instance

    inst = read_instance(LIBRARY_DIR / "arcs-8-s1.json")
    _, entry = entry_for(load_best(ref), inst.content_sha256)
    assert entry.get("status") == "certified"
    suite = tmp_path / "one.json"
    suite.write_text(json.dumps({"format": "bendbench.suite/1", "name": "one",
                                 "description": "arcs-8-s1", "time_limit": 5,
                                 "instances": [{"library": "arcs-8-s1"}],
                                 "methods": [{"solver": "greedy"}]}))
    monkeypatch.chdir(tmp_path)
    assert main(["export-collection", "--suite", str(suite), "--formulations", "miqp_exact",
                 "--variants", "default", "--formats", "lp", "--quiet", "-o", "c"]) == 0
    solu = (tmp_path / "c" / "collection.solu").read_text().split()
    assert solu[0] == "=opt=" and float(solu[2]) == pytest.approx(entry["E_angle"], rel=1e-12)


@pytest.mark.parametrize("builder", [pytest.param("pyomo", marks=pytest.mark.slow), "arrays"])
def test_a_shipped_sol_imports_to_its_solu_value_and_e_angle(tmp_path: Path,
                                                             builder: str) -> None:
    """MIPLIB's promise: the .sol shipped with a model, read back by import-solution, has the
    objective it states and the instance's best E_angle as its energy, and the model's .solu
    value is at most that objective, proven where the model's objective is the seed's E_angle
    (the smallest certified instance with a committed point, every formulation
    with free jumps, every variant and format; with ``builder="arrays"`` the .lp and .mps of
    milp and miqp_exact come from the vectorised builder)."""
    from bendbench.harness.collection import export_collection
    from bendbench.harness.external import import_solution
    from bendbench.harness.manifest import SOLU_FILE, read_manifest
    from bendbench.harness.model_values import scores_seed_energy
    from bendbench.models.common import FORMULATIONS

    ref = committed_path()
    if ref is None:
        pytest.skip("no committed results/best.json")
    best = load_best(ref)
    cands = sorted((e["free_pixels"], k) for k, e in best["instances"].items()
                   if e["status"] == "certified" and e.get("point") and e["E_angle"] > 0)
    assert cands, "the committed best.json ships no certified point"
    key = cands[0][1]
    entry = best["instances"][key]
    inst = Digests([]).instance(key)
    assert inst is not None and inst.content_sha256 == entry["sha256"]
    inst.write(tmp_path / f"{key}.json")
    suite = tmp_path / "one.json"
    suite.write_text(json.dumps({"format": "bendbench.suite/1", "name": "one",
                                 "description": key, "time_limit": 5,
                                 "instances": [{"file": f"{key}.json"}],
                                 "methods": [{"solver": "greedy"}]}))
    free = [n for n, f in FORMULATIONS.items() if not f.fixed_jumps]
    export_collection(str(suite), tmp_path / "c", free, ("lp", "mps", "nl"), which="all",
                      builder=builder)
    solu = {ln.split()[1]: ln.split() for ln in (tmp_path / "c" / SOLU_FILE).read_text()
            .splitlines()}
    every = read_manifest(tmp_path / "c" / "manifest.csv")
    rows = [r for r in every if r["sol_file"]]
    assert {r["name"] for r in rows} == {r["name"] for r in every if r["written"] == "True"}
    assert {r["format"] for r in rows} == {"lp", "mps", "nl"}
    for r in rows:
        tag = solu[r["name"]]
        stated = float((tmp_path / "c" / r["sol_file"]).read_text().split()[1])
        exact = scores_seed_energy(FORMULATIONS[r["formulation"]], json.loads(r["options"]))
        assert tag[0] == "=opt=" if exact else tag[0] in ("=opt=", "=best="), r["name"]
        assert float(tag[2]) <= stated * (1 + 1e-12) + 1e-12, r["name"]
        whole = json.loads((tmp_path / "c" / r["map_file"]).read_text())
        blocks = "blocks" in whole["files"][r["format"]]
        f = FORMULATIONS[r["formulation"]]
        assert blocks == (builder == "arrays" and f.arrays is not None
                          and r["format"] in f.arrays_formats), r["file"]
        res = import_solution(str(tmp_path / "c" / r["file"]), str(tmp_path / "c" /
                                                                   r["sol_file"]),
                              str(tmp_path / "p.json"), "shipped", str(tmp_path / "res"),
                              record=False)
        assert res.record["status"] in ("feasible", "optimal"), (r["file"], res.record)
        assert res.check is not None and res.check.objective == pytest.approx(
            stated, rel=1e-7, abs=1e-9), r["file"]
        assert res.record["E_angle"] == pytest.approx(entry["E_angle"], rel=1e-9, abs=1e-12)


@pytest.fixture(scope="module")
def small_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """arcs-4-s2 under greedy and corner, reported (its best point shipped)."""
    root = tmp_path_factory.mktemp("run")
    suite = root / "s.json"
    suite.write_text(json.dumps({"format": "bendbench.suite/1", "name": "s",
                                 "description": "tamper", "time_limit": 10,
                                 "instances": [{"generate": {"family": "arcs", "size": 4,
                                                             "seed": 2}}],
                                 "methods": [{"solver": "greedy"}, {"solver": "corner"}]}))
    assert main(["bench", "--suite", str(suite), "--out", str(root / "out"), "--quiet",
                 "--no-plots", "--no-site"]) == 0
    return root / "out"


def _copy(src: Path, dst: Path) -> Path:
    import shutil

    shutil.copytree(src, dst)
    return dst


def _records(out: Path) -> Path:
    return next((out / "records").glob("*.jsonl"))


def test_a_record_with_a_negative_energy_is_refused(small_run: Path, tmp_path: Path,
                                                    capsys) -> None:
    out = _copy(small_run, tmp_path / "o")
    f = _records(out)
    recs = [json.loads(x) for x in f.read_text().splitlines()]
    recs[0]["E_angle"] = -1.0
    f.write_text("".join(json.dumps(r) + "\n" for r in recs))
    assert main(["report", "--out", str(out), "--no-plots", "--no-site"]) == 2
    err = capsys.readouterr().err
    assert "below 0" in err and recs[0]["cell"][:20] in err


def test_every_cell_is_re_scored_from_its_point_before_a_table_shows_it(
        small_run: Path, tmp_path: Path, capsys) -> None:
    """A record's E_angle edited upwards (it becomes no best, so merging never looks at it) is
    caught when the tables are made: its point is here and scores another value; a record whose
    point is gone is shown as its record states, marked unchecked in cells.csv."""
    import pandas as pd

    out = _copy(small_run, tmp_path / "o")
    f = _records(out)
    recs = [json.loads(x) for x in f.read_text().splitlines()]
    worst = max((r for r in recs if r.get("solution_file")), key=lambda r: r["E_angle"])
    worst["E_angle"] *= 1.5
    f.write_text("".join(json.dumps(r) + "\n" for r in recs))
    assert main(["report", "--out", str(out), "--no-plots", "--no-site"]) == 2
    err = capsys.readouterr().err
    assert "its point scores E_angle" in err and worst["cell"][:20] in err
    (out / worst["solution_file"]).unlink()  # its point gone: shown unchecked
    assert main(["report", "--out", str(out), "--no-plots", "--no-site"]) == 0
    cells = pd.read_csv(out / "cells.csv")
    row = cells[(cells["instance"] == worst["instance"]) & (cells["method"] == worst["method"])]
    assert len(row) == 1 and not row["point_checked"].iloc[0]
    others = cells.drop(row.index)
    assert others["point_checked"][others["status"].isin(["optimal", "feasible"])].all()


def test_a_baseline_record_claiming_a_proof_certifies_nothing(small_run: Path,
                                                              tmp_path: Path) -> None:
    out = _copy(small_run, tmp_path / "o")
    f = _records(out)
    recs = [json.loads(x) for x in f.read_text().splitlines()]
    corner = next(r for r in recs if r["solver"] == "corner")
    corner.update(status="optimal", bound=corner["E_angle"], bound_of="min E_angle")
    f.write_text("".join(json.dumps(r) + "\n" for r in recs))
    (out / "best.json").unlink()
    assert main(["report", "--out", str(out), "--no-plots", "--no-site"]) == 0
    best = load_best(out / "best.json")
    _, entry = entry_for(best, corner["instance_sha256"])
    assert (entry["bound_by"] or {}).get("solver") != "corner"


@pytest.mark.parametrize("edit, what", [
    (lambda e: e.update(E_angle=-5.0, bound=-5.0), "below 0"),
    (lambda e: e.update(bound=0.1, bound_by={"method": "oracle", "solver": "oracle"}),
     "proves no bound"),
    (lambda e: e.update(bound=0.1, bound_by={"method": "scip", "solver": "scip"},
                        bound_tolerance=1e300), "bound_tolerance"),
    (lambda e: e.update(E_angle=e["E_angle"] * 0.5), "its point scores"),
])
def test_a_tampered_store_is_refused_by_report_and_export(edit, what: str, small_run: Path,
                                                          tmp_path: Path, capsys) -> None:
    out = _copy(small_run, tmp_path / "o")
    raw = json.loads((out / "best.json").read_text())
    key = next(k for k, e in raw["instances"].items() if e.get("point")
               and "best_file" not in e["point"])
    edit(raw["instances"][key])
    (out / "best.json").write_text(json.dumps(raw))
    assert main(["report", "--out", str(out), "--no-plots", "--no-site"]) == 2
    err = capsys.readouterr().err
    assert what in err and key in err and err.count("\n") == 1
    # an export of that instance reads its entry the same way (re-scored before it is
    # believed)
    suite = tmp_path / "s.json"
    suite.write_text(json.dumps({"format": "bendbench.suite/1", "name": "s", "time_limit": 1,
                                 "instances": [{"generate": {"family": "arcs", "size": 4,
                                                             "seed": 2}}],
                                 "methods": [{"solver": "greedy"}]}))
    assert main(["export-collection", "--suite", str(suite), "--best", str(out / "best.json"),
                 "--formulations", "milp", "-o", str(tmp_path / "c")]) == 2
    assert what in capsys.readouterr().err
    assert not (tmp_path / "c" / "manifest.csv").exists()


# ---- nothing read back is believed: values re-scored from their points ---------------------
def test_a_record_edited_below_its_point_is_refused(small_run: Path, tmp_path: Path,
                                                    capsys) -> None:
    """A record's E_angle lowered (still >= 0) would become the best: its solution file is
    re-scored first, disagrees, and report refuses naming the record."""
    out = _copy(small_run, tmp_path / "o")
    f = _records(out)
    recs = [json.loads(x) for x in f.read_text().splitlines()]
    r = min((r for r in recs if r.get("E_angle") is not None), key=lambda r: r["E_angle"])
    r["E_angle"] *= 0.5
    f.write_text("".join(json.dumps(x) + "\n" for x in recs))
    assert main(["report", "--out", str(out), "--no-plots", "--no-site"]) == 2
    err = capsys.readouterr().err
    assert "its point scores" in err and r["cell"][:20] in err and err.count("\n") == 1


def test_a_value_with_no_point_behind_it_is_dropped_with_a_note(small_run: Path,
                                                                tmp_path: Path) -> None:
    """A stored E_angle whose point is not in the folder (no shipped point, no solution file
    of its record) is dropped with a note; the records that have points give the value
    again."""
    out = _copy(small_run, tmp_path / "o")
    raw = json.loads((out / "best.json").read_text())
    key = next(k for k, e in raw["instances"].items() if e.get("point")
               and "best_file" not in e["point"])
    true_e = raw["instances"][key]["E_angle"]
    raw["instances"][key]["E_angle"] = true_e * 0.25
    raw["instances"][key].pop("point")
    raw["instances"][key]["found_by"] = {"method": "greedy", "solver": "greedy"}
    (out / "best.json").write_text(json.dumps(raw))
    assert main(["report", "--out", str(out), "--no-plots", "--no-site"]) == 0
    entry = load_best(out / "best.json")["instances"][key]
    assert entry["E_angle"] == true_e  # the records' re-scored best, not the planted value
    summary = (out / "summary.md").read_text()
    assert "Not counted in the best known values: 1 value" in summary and key in summary


def test_records_without_their_points_give_no_best(small_run: Path, tmp_path: Path) -> None:
    """Solution files gone (records copied without them): the records' values do not enter
    best.json, and the report says why."""
    import shutil

    out = _copy(small_run, tmp_path / "o")
    shutil.rmtree(out / "solutions")
    shutil.rmtree(out / "best-points")
    (out / "best.json").unlink()
    assert main(["report", "--out", str(out), "--no-plots", "--no-site"]) == 0
    recs = [json.loads(x) for x in _records(out).read_text().splitlines()]
    sha = recs[0]["instance_sha256"]
    _, entry = entry_for(load_best(out / "best.json"), sha)
    _, committed = entry_for(load_best(committed_path()), sha)
    assert entry.get("E_angle") == committed.get("E_angle")  # the committed point's, or none
    assert "cannot be re-scored here" in (out / "summary.md").read_text()


def test_a_suite_of_the_user_s_own_instances_keeps_them_to_rescore_on(tmp_path: Path) -> None:
    """An instance file beside a suite (no shipped source rebuilds it): bench keeps it by
    digest under OUT/instances/, so its value survives every later update and report."""
    from bendbench.instances import generate

    inst = generate("waves", 4, seed=7)
    import dataclasses

    inst = dataclasses.replace(inst, name="my-own")
    inst.write(tmp_path / "my-own.json")
    suite = tmp_path / "s.json"
    suite.write_text(json.dumps({"format": "bendbench.suite/1", "name": "mine",
                                 "time_limit": 10, "instances": [{"file": "my-own.json"}],
                                 "methods": [{"solver": "greedy"}, {"solver": "corner"}]}))
    out = tmp_path / "out"
    assert main(["bench", "--suite", str(suite), "--out", str(out), "--quiet", "--no-plots",
                 "--no-site"]) == 0
    assert (out / "instances" / f"{inst.content_sha256}.json.gz").is_file()
    recs = [json.loads(x) for x in _records(out).read_text().splitlines()]
    best_e = min(r["E_angle"] for r in recs if r.get("E_angle") is not None)
    for _ in range(2):  # a report, and a report of the report's store
        assert main(["report", "--out", str(out), "--no-plots", "--no-site"]) == 0
        _, entry = entry_for(load_best(out / "best.json"), inst.content_sha256)
        assert entry["E_angle"] == best_e


def test_a_point_file_that_is_not_the_one_the_entry_names_is_not_believed(
        small_run: Path, tmp_path: Path) -> None:
    """The entry's point.sha256 set to zeros (or the file replaced by another point, as a
    newer best shipped over a store's committed point): the value is dropped with a note, and
    the records' re-scored best comes back; nothing is believed from the file's name alone."""
    out = _copy(small_run, tmp_path / "o")
    raw = json.loads((out / "best.json").read_text())
    key = next(k for k, e in raw["instances"].items() if e.get("point")
               and "best_file" not in e["point"])
    true_e = raw["instances"][key]["E_angle"]
    raw["instances"][key]["point"]["sha256"] = "0" * 64
    (out / "best.json").write_text(json.dumps(raw))
    assert main(["report", "--out", str(out), "--no-plots", "--no-site"]) == 0
    entry = load_best(out / "best.json")["instances"][key]
    assert entry["E_angle"] == true_e and entry["point"]["sha256"] != "0" * 64
    summary = (out / "summary.md").read_text()
    assert "not the one the entry names" in summary and key in summary


def test_a_bound_above_the_point_within_its_tolerance_is_cut_with_its_excess_kept() -> None:
    """A prover's bound a hair above the best point (its feasibility tolerance) is shown at the
    point, never above it; the excess stays on record, survives a merge, and a bound beyond the
    tolerance is flagged instead."""
    recs = [_rec("x", SHA_A, 0.0, solver="corner"),
            _rec("x", SHA_A, 0.0, solver="scip", status="optimal", bound=3e-6,
                 bound_of="min E_angle", method="scip/miqp_exact")]
    best = merge(empty_store(), recs)
    entry = best["instances"]["x"]
    assert entry["bound"] == 0.0 == entry["E_angle"] and entry["status"] == "certified"
    assert entry["bound_excess"] == pytest.approx(3e-6, rel=1e-12)
    again = merge_stores(empty_store(), json.loads(json.dumps(best)), "committed")
    _settle_all(again)
    assert again["instances"]["x"]["bound"] == 0.0
    assert again["instances"]["x"]["bound_excess"] == pytest.approx(3e-6, rel=1e-12)
    far = merge(empty_store(), [recs[0], dict(recs[1], bound=0.5)])
    assert far["instances"]["x"]["bound"] == 0.0 and "bound_excess" not in far["instances"]["x"]
    assert far["instances"]["x"]["flags"][0]["kind"] == "bound above a point"


def _settle_all(store: dict) -> None:
    from bendbench.harness.best import _settle

    for e in store["instances"].values():
        _settle(e)
