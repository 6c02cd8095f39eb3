"""A bound is believed only with its proof: every bound and every model value of a best-known
store traced to the record that states it (bendbench.harness.proofs), a fold bound computed
again, and what does not hold dropped with a note."""

from __future__ import annotations

import copy
import json
import shutil
from pathlib import Path
from typing import Any

import pytest

from bendbench.cli import main
from bendbench.harness.best import load_best, verify_entries
from bendbench.harness.identity import Digests
from bendbench.harness.records import read_records
from bendbench.harness.rescore import Rescorer, committed_path
from bendbench.instances import generate

RESULTS = committed_path()
pytestmark = pytest.mark.skipif(RESULTS is None, reason="no committed results/best.json")


@pytest.fixture(scope="module")
def committed() -> dict[str, Any]:
    assert RESULTS is not None
    return load_best(RESULTS)


def verified(store: dict[str, Any], folder: Path | None = None,
             records: list[dict[str, Any]] | None = None) -> tuple[dict[str, Any], list[str]]:
    """A copy of ``store`` verified against the records of ``folder`` (default: the committed
    store's; ``records``: those that name its instances, kept in the folder), and the
    notes."""
    assert RESULTS is not None
    store = copy.deepcopy(store)
    digests = Digests(records or [], folders=[folder] if folder else [])
    r = Rescorer(folder or RESULTS.parent, digests.instance_of)
    verify_entries(store, r, "best.json")
    return store, r.notes


def test_every_committed_bound_and_model_value_traces_to_its_record(committed: dict) -> None:
    store, notes = verified(committed)
    assert not [n for n in notes if "bound" in n or "model" in n], notes[:3]
    for key, e in committed["instances"].items():
        assert store["instances"][key].get("bound") == e.get("bound"), key
        assert store["instances"][key]["status"] == e["status"], key
    assert store["models"] == committed["models"]
    assert sum(e["status"] == "certified" for e in store["instances"].values()) >= 10


@pytest.mark.parametrize("prover", ["exact runner", "blocks", "fold"])
def test_a_bound_raised_above_its_record_is_dropped(committed: dict, prover: str) -> None:
    """The issue's tamper: a bound raised to its instance's E_angle (so that it reads
    certified) by a solver's record, a block bound's and a fold bound's."""
    def kind(e: dict) -> str:
        m = e["bound_by"]["method"]
        return "fold" if m == "bound/fold" else "blocks" if m.startswith("bound/") \
            else "exact runner"

    key = next(k for k, e in committed["instances"].items()
               if 0 < e.get("bound", 0) < e["E_angle"] * (1 - 1e-9) and kind(e) == prover)
    store = copy.deepcopy(committed)
    e = store["instances"][key]
    e["bound"] = e["E_angle"]
    e.pop("bound_excess", None)
    after, notes = verified(store)
    assert after["instances"][key]["status"] == "open"
    assert after["instances"][key]["bound"] < e["E_angle"]
    assert any(key in n and "above the bound its record states" in n for n in notes)


@pytest.mark.parametrize("change, why", [
    ({"file": "../../outside.jsonl"}, "outside the store's folder"),
    ({"file": "records/nosuch.jsonl"}, "not there"),
    ({"file": None, "run_id": "20991231T000000Z-0000"}, "no record of its run"),
    ({"run_id": "../x"}, "no run id"),
    ({"cell": "another cell"}, "no record of its run"),
])
def test_a_bound_whose_record_is_not_found_is_dropped(committed: dict, change: dict,
                                                      why: str) -> None:
    key = next(k for k, e in committed["instances"].items()
               if e["status"] == "certified" and e["bound"] > 0 and e["bound_by"].get("file"))
    store = copy.deepcopy(committed)
    store["instances"][key]["bound_by"].update(change)
    after, notes = verified(store)
    assert after["instances"][key]["status"] == "open"
    assert any(key in n and why in n for n in notes), notes


def test_a_record_relabelled_as_another_solver_or_status_proves_nothing(
        committed: dict, tmp_path: Path) -> None:
    """The record itself edited: its solver a heuristic, or its status failed."""
    key, e = next((k, e) for k, e in committed["instances"].items()
                  if e["bound"] > 0 and e["bound_by"].get("file")
                  and e["bound_by"]["solver"] != "bound")
    folder = tmp_path / "results"
    src = RESULTS.parent / e["bound_by"]["file"]
    for edit, why in ((("solver", "greedy"), "proves no bound"),
                      (("status", "failed"), "proves no bound"),
                      (("instance", "lines-4-s1"), "another instance")):
        recs, _ = read_records(src)
        for r in recs:
            if r["cell"] == e["bound_by"]["cell"]:
                r[edit[0]] = edit[1]
        dst = folder / e["bound_by"]["file"]
        dst.parent.mkdir(parents=True, exist_ok=True)
        dst.write_text("".join(json.dumps(r) + "\n" for r in recs))
        store = {"format": committed["format"], "instances": {key: copy.deepcopy(e)},
                 "models": {}}
        store["instances"][key].pop("point", None)  # the value: not what this test is about
        store["instances"][key].pop("E_angle", None)
        after, notes = verified(store, folder)
        assert after["instances"][key]["bound"] == 0.0, edit
        assert any(why in n for n in notes), (edit, notes)


def test_a_fold_record_raised_with_its_fold_part_is_computed_again(committed: dict,
                                                                   tmp_path: Path) -> None:
    key, e = next((k, e) for k, e in committed["instances"].items()
                  if e["bound_by"]["method"] == "bound/fold" and e["bound"] > 0)
    folder = tmp_path / "results"
    recs, _ = read_records(RESULTS.parent / e["bound_by"]["file"])
    for r in recs:
        if r["cell"] == e["bound_by"]["cell"]:
            r["bound"] = r["bound_method"]["fold_bound"] = e["E_angle"]
    dst = folder / e["bound_by"]["file"]
    dst.parent.mkdir(parents=True)
    dst.write_text("".join(json.dumps(r) + "\n" for r in recs))
    store = {"format": committed["format"], "instances": {key: copy.deepcopy(e)},
             "models": {}}
    store["instances"][key]["bound"] = e["E_angle"]
    for k in ("point", "E_angle", "bound_excess"):
        store["instances"][key].pop(k, None)
    after, notes = verified(store, folder)
    assert after["instances"][key]["bound"] == 0.0
    assert any("computed here" in n for n in notes), notes


@pytest.mark.parametrize("edit, why", [
    ({"objective": 0.123456}, "states the objective"),
    ({"status": "opt", "pick": "best"}, "does not prove it optimal"),
    ({"formulation": "milp"}, "another formulation"),
])
def test_a_model_value_its_record_does_not_state_is_dropped(committed: dict, edit: dict,
                                                            why: str) -> None:
    edit = dict(edit)
    pick = edit.pop("pick", "opt")
    mk = next(k for k, m in committed["models"].items() if m["status"] == pick)
    store = copy.deepcopy(committed)
    store["models"][mk].update(edit)
    after, notes = verified(store)
    assert mk not in after["models"]
    assert any(why in n for n in notes), notes


def test_export_writes_no_planted_model_value_into_the_solu(committed: dict,
                                                            tmp_path: Path) -> None:
    """End to end: a models entry planted as ``opt`` at 0.123456 (the issue's tamper) does not
    reach collection.solu (its record states another value: the entry is dropped)."""
    assert RESULTS is not None
    folder = tmp_path / "results"
    shutil.copytree(RESULTS.parent / "best-points", folder / "best-points")
    for f in RESULTS.parent.glob("**/records/*.jsonl"):  # the evidence, as committed
        (folder / f.relative_to(RESULTS.parent)).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy(f, folder / f.relative_to(RESULTS.parent))
    store = copy.deepcopy(committed)
    mk = next(k for k in store["models"] if k.startswith("arcs-4-s1|miqp_exact")
              and '"mccormick": "paper"' in k)
    store["models"][mk].update(objective=0.123456, status="opt")
    (folder / "best.json").write_text(json.dumps(store))
    assert main(["export-collection", "--suite", "smoke", "--formulations", "miqp_exact",
                 "--formats", "lp", "--quiet", "-o", str(tmp_path / "c"),
                 "--best", str(folder / "best.json")]) == 0
    solu = {ln.split()[1]: ln.split() for ln in
            (tmp_path / "c" / "collection.solu").read_text().splitlines()}
    name = "arcs-4-s1_miqp_exact_" + ("jf" if '"free"' in mk else "jt") + "-mcp-sf"
    tag = solu[name]  # the shipped point's value in the model, unproven
    assert tag[0] == "=best=" and float(tag[2]) != 0.123456, tag


@pytest.fixture(scope="module")
def bound_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """``bendbench bound`` on a 5x5 arcs grid in 2x2 blocks: a record with its blocks'
    evidence, and the store it made."""
    pytest.importorskip("pyscipopt")
    root = tmp_path_factory.mktemp("bound")
    generate("arcs", 5, 5, seed=3).write(root / "arcs5.json")
    out = root / "res"
    assert main(["bound", str(root / "arcs5.json"), "--block", "2", "--time-limit", "60",
                 "--out", str(out), "--quiet"]) == 0
    return out


def _bound_record(out: Path) -> tuple[Path, list[dict[str, Any]]]:
    f = next((out / "records").glob("bounds-*.jsonl"))
    return f, read_records(f)[0]


def _tampered(run: Path, tmp_path: Path, tamper: Any, why: str | None, parts: tuple[str, ...],
              check: Any) -> None:
    """A copy of the bound run ``run`` whose record's ``bound_method`` is ``tamper``ed (its
    bound raised to the largest of ``parts``, the store's entry with it; ``check`` asserts on
    the untouched method first), verified again: untouched (``why`` None) the bound stands,
    else it is dropped with a note naming ``why``."""
    out = tmp_path / "res"
    shutil.copytree(run, out)
    f, recs = _bound_record(out)
    assert len(recs) == 1
    bm = recs[0]["bound_method"]
    check(bm)
    if tamper is not None:
        tamper(bm)
        recs[0]["bound"] = max(bm[k] for k in parts if bm.get(k) is not None)
    f.write_text("".join(json.dumps(r) + "\n" for r in recs))
    store = json.loads((out / "best.json").read_text())
    key = recs[0]["instance"]
    e = store["instances"][key]
    assert e["bound_by"]["run_id"] == recs[0]["run_id"] and e["bound"] > 0
    if tamper is not None:
        e["bound"] = min(recs[0]["bound"], e["E_angle"])  # the entry as the record says
    after, notes = verified({"format": store["format"], "instances": {key: e}, "models": {}},
                            out, recs)
    if why is None:
        assert after["instances"][key]["bound"] == e["bound"] and not notes, notes
    else:
        assert after["instances"][key]["bound"] == 0.0
        assert any(why in n for n in notes), notes


@pytest.mark.parametrize("tamper, why", [
    (None, None),
    (lambda bm: bm.update(block_bound=bm["block_bound"] + 1.0), "not the sum"),
    (lambda bm: bm["block_bounds"].__setitem__(0, bm["block_bounds"][0] + 1.0), "not the sum"),
    (lambda bm: bm.update(split_bound=bm["split_bound"] + 1.0), "split bound is"),
    (lambda bm: bm.update(split_lambda=[2.0] * len(bm["split_lambda"])), "shares do not fit"),
    (lambda bm: bm["block_status_list"].__setitem__(0, "proven"), "status is none of"),
    (lambda bm: bm["block_margins"].__setitem__(0, -1.0), "block margins"),
    (lambda bm: bm["block_margins"].pop(), "block margins"),
])
def test_a_block_bound_is_summed_again_and_its_split_computed_again(
        bound_run: Path, tmp_path: Path, tamper: Any, why: str | None) -> None:
    """The record's blocks' evidence checks: each part raised alone (and the bound with it,
    as the largest part) is caught; untouched, the bound stands."""
    def check(bm: dict[str, Any]) -> None:
        assert bm["blocks"] > 1

    _tampered(bound_run, tmp_path, tamper, why,
              ("fold_bound", "plain_bound", "split_bound", "block_bound"), check)


def test_a_records_file_edited_after_it_was_read_is_read_again(bound_run: Path,
                                                              tmp_path: Path) -> None:
    """This process keeps what it read of a records file by the file's identity: once the
    file holds other bytes (here of the same length, so only its times tell), the next check
    reads it again and drops the bound it no longer states."""
    out = tmp_path / "res"
    shutil.copytree(bound_run, out)
    f, recs = _bound_record(out)
    store = json.loads((out / "best.json").read_text())
    key = recs[0]["instance"]
    entry = store["instances"][key]
    one = {"format": store["format"], "instances": {key: entry}, "models": {}}
    before, notes = verified(copy.deepcopy(one), out, recs)
    assert before["instances"][key]["bound"] == entry["bound"] > 0 and not notes
    text = f.read_text()
    edited = text.replace(f'"run_id": "{recs[0]["run_id"]}"',
                          '"run_id": "' + recs[0]["run_id"][::-1] + '"', 1)
    assert edited != text and len(edited) == len(text)
    f.write_text(edited)
    after, notes = verified(copy.deepcopy(one), out, recs)
    assert after["instances"][key]["bound"] == 0.0 and notes


@pytest.fixture(scope="module")
def lift_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """``bendbench bound --method lift`` on a 6x6 spiral grid: a record with B_sing and R_0."""
    root = tmp_path_factory.mktemp("lift")
    generate("spiral", 6, 6, seed=3).write(root / "spiral6.json")
    out = root / "res"
    assert main(["bound", str(root / "spiral6.json"), "--method", "lift", "--time-limit", "120",
                 "--out", str(out), "--quiet"]) == 0
    return out


@pytest.mark.parametrize("tamper, why", [
    (None, None),
    (lambda bm: bm.update(lift_bound=bm["lift_bound"] + 1.0), "above min(B_sing, R_0)"),
    (lambda bm: bm.update(singular_bound=bm["singular_bound"] + 1.0,
                          lift_bound=bm["lift_bound"] + 1.0), "B_sing is"),
    (lambda bm: bm.update(lifted_bound=bm["lift_upper"] + 1.0), "above the upper value"),
    (lambda bm: bm.pop("lift_upper"), "states no R_0"),
    # the fold carries the bound (the lift below it): B_sing need not be computed again
    (lambda bm: bm.update(lift_bound=0.5 * bm["fold_bound"], singular_bound=1e9), None),
])
def test_a_lift_bound_has_its_b_sing_computed_again(lift_run: Path, tmp_path: Path,
                                                    tamper: Any, why: str | None) -> None:
    """Each part of a lift bound raised alone (and the bound with it) is caught; untouched,
    or carried by the fold whatever its lift figures, the bound stands."""
    def check(bm: dict[str, Any]) -> None:
        assert bm["method"] == "lift" and bm["lift_complete"]

    _tampered(lift_run, tmp_path, tamper, why, ("fold_bound", "lift_bound"), check)


@pytest.fixture(scope="module")
def coarse_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """``bendbench bound --method lift --coarse 2`` on an 8x8 spiral grid: R_0 through the
    four coarse grids."""
    root = tmp_path_factory.mktemp("coarse")
    generate("spiral", 8, 8, seed=3).write(root / "spiral8.json")
    out = root / "res"
    assert main(["bound", str(root / "spiral8.json"), "--method", "lift", "--coarse", "2",
                 "--time-limit", "60", "--out", str(out), "--quiet"]) == 0
    return out


def _raise_part(bm: dict[str, Any]) -> None:
    bm["coarse_parts"][0][2] = bm["coarse_parts"][0][3] + 1.0


@pytest.mark.parametrize("tamper, why", [
    (None, None),
    (_raise_part, "above the upper value it was searched against"),
    (lambda bm: bm["coarse_parts"].pop(), "one part for each offset"),
    (lambda bm: bm["coarse_parts"][1].__setitem__(0, 0), "each offset of its stride once"),
    (lambda bm: bm.update(lifted_bound=bm["lifted_bound"] * 0.5), "not the sum"),
])
def test_a_coarse_r0_is_summed_again(coarse_run: Path, tmp_path: Path, tamper: Any,
                                     why: str | None) -> None:
    """The coarse grids' parts of R_0 check: a part above its upper value, a part missing or
    twice, R_0 not their sum are caught; untouched, the bound stands. (On this grid the fold
    carries the bound, so each tamper raises the lift above it too: then the lift's parts are
    what the bound stands on, and they are checked first.)"""
    def check(bm: dict[str, Any]) -> None:
        assert bm["method"] == "lift" and bm["coarse_stride"] == 2
        assert len(bm["coarse_parts"]) == 4

    def carried(bm: dict[str, Any]) -> None:
        tamper(bm)
        bm["lift_bound"] = max(bm["lift_bound"], bm["fold_bound"] + 1e-3)

    _tampered(coarse_run, tmp_path, carried if tamper else None, why,
              ("fold_bound", "lift_bound"), check)
