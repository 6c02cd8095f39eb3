"""Search every best-known value again: the multi-start search, then LNS from its point, on
every instance of results/best.json (``make search-best``; resumable).

Usage: python benchmarks/search_best.py [--results results] [--jobs 2] [--dry-run]
       python benchmarks/search_best.py --table [--results results] [--before REV]
           [--out results/search.md]

One cell per instance: ``lns`` on ``milp`` (HiGHS windows, those of highest energy first)
whose start is the multi-start search (``starts=multistart``: seed 0, the first half of the
cell's limit; the windows get the rest). The limit grows with the instance (:data:`BUDGETS`).
The cells run as the suites ``search-best-LIMIT`` in RESULTS/best-points/run (their files in
its ``suites/`` folder, written again byte for byte on every run, so ``--resume`` continues a
stopped search); ``bendbench report --out RESULTS`` then merges those runs' points and values
into best.json, each point re-scored first, and ships the points (the cells stay out of the
tables, as the reproduction runs of ``benchmarks/best_points.py`` do).

``--table`` writes the search's table from its records: per instance the seconds, the best
known E_angle before (``git show REV:results/best.json``), the search's verified E_angle, the
best known after (RESULTS/best.json) and who holds it.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path
from typing import Any

from benchkit import made_by, publish
from best_points import instance_entry

from bendbench.harness.bench import run_suite
from bendbench.harness.best import load_best
from bendbench.harness.points import POINT_RUNS
from bendbench.harness.records import VERIFIED, all_records, record_files
from bendbench.harness.suites import load_suite

REPO = Path(__file__).resolve().parents[1]
#: (at most this many free pixels, the cell's limit in seconds), smallest first; larger
#: instances get the last limit.
BUDGETS = ((144, 20.0), (1024, 120.0), (4096, 360.0), (None, 1200.0))
#: The method of every cell.
METHOD = {"solver": "lns", "formulation": "milp",
          "options": {"sub_solver": "highs", "order": "energy", "starts": "multistart"}}
#: The search's suites are named so.
PREFIX = "search-best-"


def budget(free_pixels: int) -> float:
    """The cell's limit for an instance of ``free_pixels`` free pixels (:data:`BUDGETS`)."""
    for cap, seconds in BUDGETS:
        if cap is None or free_pixels <= cap:
            return seconds
    raise AssertionError("the last budget has no cap")


def plan(results: Path) -> dict[str, dict[str, Any]]:
    """Suite name -> suite object: every instance of RESULTS/best.json, grouped by limit."""
    best = load_best(results / "best.json", must_exist=True)
    groups: dict[float, list[dict[str, Any]]] = {}
    for key in sorted(best["instances"]):
        e = best["instances"][key]
        entry = instance_entry(key)
        if entry is None or not isinstance(e.get("free_pixels"), int):
            print(f"{key}: cannot tell how to make it", file=sys.stderr)
            continue
        groups.setdefault(budget(e["free_pixels"]), []).append(entry)
    out = {}
    for t, entries in sorted(groups.items()):
        name = f"{PREFIX}{t:g}"
        out[name] = {"format": "bendbench.suite/1", "name": name,
                     "description": f"search the best-known values again: multistart for "
                                    f"half of {t:g} s, then lns (benchmarks/search_best.py)",
                     "time_limit": t, "instances": entries, "methods": [METHOD]}
    return out


def search(results: Path, jobs: int, dry_run: bool) -> int:
    """Run (or continue) every suite of :func:`plan`."""
    runs = results / POINT_RUNS
    for name, obj in plan(results).items():
        n = len(obj["instances"])
        print(f"{name}: {n} instance(s) of {obj['time_limit']:g} s", file=sys.stderr)
        if dry_run:
            continue
        path = runs / "suites" / f"{name}.json"
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(obj, indent=1) + "\n")
        s = run_suite(load_suite(str(path)), runs, jobs=jobs, resume=True, quiet=True)
        print(f"{name}: {s.done} ran, {s.resumed} resumed, {s.failed} failed",
              file=sys.stderr)
    return 0


def _before(rev: str) -> dict[str, Any]:
    text = subprocess.run(["git", "show", f"{rev}:results/best.json"], cwd=REPO, check=True,
                          capture_output=True, text=True).stdout
    return json.loads(text)["instances"]


def table(results: Path, rev: str) -> str:
    """The search's table (module doc)."""
    runs = results / POINT_RUNS
    recs = [r for r in all_records(record_files(runs)) if str(r.get("suite", "")).startswith(
        PREFIX)]
    before, after = _before(rev), load_best(results / "best.json")["instances"]
    lines = ["# The best-known values searched again", "",
             f"{made_by()}, from the records of `python benchmarks/search_best.py` "
             f"(`make search-best`) in `{POINT_RUNS}` and `results/best.json` after `bendbench "
             f"report --out results`; before: `results/best.json` at {rev}.", "",
             "Each instance: one cell of `lns` (milp, HiGHS windows, highest energy first) "
             "whose start is the multistart search for the first half of the limit; the "
             "windows get the rest. Seconds: the cell's wall time. Moved: (before - after) / "
             "before.", "",
             "| instance | free px | limit s | seconds | before | search | after | moved | "
             "held by |", "|---|---|---|---|---|---|---|---|---|"]
    total, moved = 0.0, 0
    latest: dict[str, dict[str, Any]] = {}
    for r in recs:
        latest[str(r["instance"])] = r
    for key in sorted(latest, key=lambda k: (after.get(k, {}).get("free_pixels") or 0, k)):
        r = latest[key]
        b = (before.get(key) or {}).get("E_angle")
        a = (after.get(key) or {}).get("E_angle")
        e = (r.get("polished") or {}).get("E_angle") if r.get("status") in VERIFIED else None
        s = float(r.get("total_s") or 0.0)
        total += s
        mv = (b - a) / b if b and a is not None and b > 0 else 0.0
        moved += mv > 1e-6
        holder = ((after.get(key) or {}).get("found_by") or {}).get("method", "")
        lines.append(f"| {key} | {r.get('free_pixels')} | {r.get('time_limit'):g} | {s:.1f} "
                     f"| {_f(b)} | {_f(e)} | {_f(a)} | {mv:.2%} | {holder} |")
    lines += ["", f"{len(latest)} instances, {total / 3600:.2f} hours of cells; the best known "
              f"value moved (by more than 1e-6 relative) on {moved}.", ""]
    return "\n".join(lines)


def _f(v: float | None) -> str:
    return "-" if v is None else f"{v:.6g}"


def main() -> int:
    """Search, or write the table."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--results", type=Path, default=REPO / "results")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--dry-run", action="store_true")
    ap.add_argument("--table", action="store_true", help="write the table, run nothing")
    ap.add_argument("--before", default="075741f",
                    help="the git revision whose results/best.json is 'before'")
    ap.add_argument("--out", help="where the table goes (with --table)")
    args = ap.parse_args()
    if args.table:
        return publish(table(args.results, args.before), args.out)
    return search(args.results, args.jobs, args.dry_run)


if __name__ == "__main__":
    raise SystemExit(main())
