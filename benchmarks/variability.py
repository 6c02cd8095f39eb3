"""Performance variability of the default suite's exact solvers, as MIPLIB 2017 measures it:
the same cells run k times on one machine, and how often their outcome changes.

Usage: python benchmarks/variability.py [--out results/variability] [--repeats 5]
       [--work-repeats 3] [--jobs 2] [--md results/variability.md]

Two suites over a subset of the default suite's instances (two 8x8 grids and one 16x16; the
default's size caps apply), written into OUT/suites/ and run by ``bench`` into OUT:

- ``variability-wall``: every exact method of the default suite under its wall-clock limit
  (10 s, as the scoreboard runs them), ``--repeats`` times; repeat r > 0 sets seed r where the
  solver takes one (MIPLIB varies the seed; the others vary only by timing);
- ``variability-work``: the solvers that declare a deterministic limit under one
  (:data:`WORK_LIMITS`, the wall limit a safety cap of 60 s), ``--work-repeats`` times with
  the solver's default seed in every repeat (``seed=default``): these should never change.

The table (``--md``) gives per method and grid size: cells, runs, unstable cells (more than
one outcome: status, proof, E_angle to 9 digits), cells whose status changed, whose proof
changed, the median relative E_angle spread (max - min) / max(min, 1e-6), the median
time spread max / min of the counted time and the range of the solver's own seconds. Then
``bendbench report --out OUT`` gives the
summary with the median runs.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
from pathlib import Path
from typing import Any

import benchkit

from bendbench.harness.bench import run_suite
from bendbench.harness.records import read_records, record_files
from bendbench.harness.report import report
from bendbench.harness.suites import load_suite
from bendbench.harness.tables import cell_time, latest_cells, outcome
from bendbench.runners import RUNNERS, Kind

REPO = Path(__file__).resolve().parents[1]
INSTANCES = [{"library": "mixed-8-s1"}, {"library": "crossing-8-s1"},
             {"library": "mixed-16-s1"}]
#: The deterministic limits of the work suite, in each solver's unit (small enough that the
#: runs stop on them within seconds on these grids).
WORK_LIMITS = {"cplex": 2000.0, "gurobi": 2.0, "scip": 5, "highs": 200}


def exact_methods() -> list[dict[str, Any]]:
    """The default suite's methods whose runner is of the exact kind, as the suite gives
    them."""
    suite = json.loads((REPO / "instances" / "suites" / "default.json").read_text())
    return [m for m in suite["methods"]
            if m["solver"] in RUNNERS and RUNNERS[m["solver"]].kind is Kind.EXACT]


def write_suites(out: Path, repeats: int, work_repeats: int) -> list[Path]:
    """The two suites' files under OUT/suites/."""
    d = out / "suites"
    d.mkdir(parents=True, exist_ok=True)
    methods = exact_methods()
    wall = {"format": "bendbench.suite/1", "name": "variability-wall", "time_limit": 10,
            "repeats": repeats, "description": "exact methods of the default suite, repeated",
            "instances": INSTANCES, "methods": methods}
    work = {"format": "bendbench.suite/1", "name": "variability-work", "time_limit": 60,
            "repeats": work_repeats, "work_limits": WORK_LIMITS,
            "description": "the solvers with a deterministic limit, under it, repeated",
            "instances": INSTANCES,
            # the solver's own seed in every repeat: the same run, which should never change
            "methods": [{**m, "options": {**m.get("options", {}), "seed": "default"}}
                        for m in methods if m["solver"] in WORK_LIMITS]}
    paths = []
    for obj in (wall, work):
        p = d / f"{obj['name']}.json"
        p.write_text(json.dumps(obj, indent=1) + "\n")
        paths.append(p)
    return paths


def table(records: list[dict[str, Any]]) -> list[str]:
    """The variability table's markdown lines, one row per (suite, method, grid size)."""
    groups: dict[tuple[str, str, int, str], list[dict[str, Any]]] = {}
    for r in latest_cells(records):
        side = int(r.get("width") or 0)
        groups.setdefault((str(r.get("suite")), str(r["method"]), side, str(r["instance"])),
                          []).append(r)
    rows: dict[tuple[str, str, int], dict[str, Any]] = {}
    for (suite, method, side, _), g in sorted(groups.items()):
        row = rows.setdefault((suite, method, side), {"cells": 0, "runs": 0, "unstable": 0,
                                                     "status": 0, "proof": 0, "e": [], "t": [],
                                                     "solve": []})
        outs = {outcome(r) for r in g}
        row["cells"] += 1
        row["runs"] += len(g)
        row["unstable"] += len(outs) > 1
        row["status"] += len({o[0] for o in outs}) > 1
        row["proof"] += len({o[1] for o in outs}) > 1
        es = [o[2] for o in outs if o[2] is not None]
        if es:
            row["e"].append((max(es) - min(es)) / max(min(es), 1e-6))
        ts = [cell_time(r) for r in g]
        row["t"].append(max(ts) / max(min(ts), 1e-3))
        row["solve"] += [float(r["solve_s"]) for r in g if r.get("solve_s") is not None]
    lines = ["| suite | method | grid | cells | runs | unstable cells | status changed | "
             "proof changed | median E_angle spread | median time spread | solve (s), min-max |",
             "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for (suite, method, side), row in rows.items():
        e = f"{statistics.median(row['e']):.3g}" if row["e"] else "-"
        t = f"{statistics.median(row['t']):.3g}"
        s = (f"{min(row['solve']):.3g}-{max(row['solve']):.3g}" if row["solve"] else "-")
        lines.append(f"| {suite} | {method} | {side}x{side} | {row['cells']} | {row['runs']} | "
                     f"{row['unstable']} | {row['status']} | {row['proof']} | {e} | {t} | {s} |")
    return lines


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(REPO / "results" / "variability"))
    ap.add_argument("--md", default=str(REPO / "results" / "variability.md"))
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--work-repeats", type=int, default=3)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--table-only", action="store_true", help="tabulate the records in OUT")
    args = ap.parse_args(argv)
    out = Path(args.out)
    if not args.table_only:
        for p in write_suites(out, args.repeats, args.work_repeats):
            s = run_suite(load_suite(str(p)), out, jobs=args.jobs, resume=True, quiet=True,
                          command=" ".join(sys.argv))
            print(f"{p.stem}: {s.done} verified, {s.failed} failed, {s.skipped} skipped",
                  file=sys.stderr)
    records = [r for p in record_files(out) for r in read_records(p)[0]]
    report(out, plots=False, site=False, command=" ".join(sys.argv))
    shown = out.relative_to(REPO) if out.is_relative_to(REPO) else out
    limits = ", ".join(f"{k} {v:g} {RUNNERS[k].work.unit}" for k, v in WORK_LIMITS.items()
                       if RUNNERS[k].work is not None)
    text = "\n".join([
        "# Performance variability", "",
        benchkit.made_by() + f", from {len(records)} records in `{shown}`.", "",
        "The same cells run several times on one machine (MIPLIB 2017's performance "
        "variability): `variability-wall` runs the default suite's exact methods under their "
        "10 s wall limit, repeat r > 0 with seed r where the solver takes one; "
        f"`variability-work` runs the solvers that declare a deterministic limit under it "
        f"({limits}; the default seed). An unstable cell gave more than one outcome (status, "
        "proof of min E_angle, E_angle to 9 digits); E_angle spread (max - min) / max(min, "
        "1e-6) over a cell's runs; time spread max / min of the counted time. Medians over "
        "the cells; solve: the least and most seconds the solver itself took in any run.",
        "", *table(records), ""])
    return benchkit.publish(text, args.md)


if __name__ == "__main__":
    sys.exit(main())
