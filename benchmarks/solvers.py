"""The seed paper's five solvers and every other one: which ran, on what, and what each proved.

Usage: python benchmarks/solvers.py [--records-from results] [--polish-up-to 4096]
       [--time-limit 10] [--out results/solvers.md]

One row per registered runner and per solver that cannot run here (``bendbench solvers
--elsewhere``): whether the seed paper names it (BARON, Bonmin, CPLEX, Gurobi, Ipopt), its
kind (and the classes it is exact on), whether it runs here or why not, and from the latest
records of ``--records-from`` (``make bench``'s default suite): the formulations it ran, its
cells, those with a verified point, those proven optimal for min E_angle and for its own
objective (the MILP's E_L1), those killed at the limit plus grace, and the instances where it
found the best point of all methods.

Ipopt takes only the polish QP, which needs a start's jumps, so no suite cell runs it. Here it
polishes greedy's jumps on every library instance of the default suite up to
``--polish-up-to`` free pixels, beside HiGHS on the same QP (both through ``bendbench
solve``'s run, verified): how often each proves the QP's optimum and how far their energies
are apart.
"""

from __future__ import annotations

import argparse
import statistics
import sys
from collections import defaultdict
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent))
import benchkit  # noqa: E402

from bendbench.harness.catalog import elsewhere, solvers  # noqa: E402
from bendbench.harness.records import POINTS, VERIFIED, all_records, record_files  # noqa: E402
from bendbench.harness.solve import resolve_method, run, start_point  # noqa: E402
from bendbench.harness.suites import load_suite  # noqa: E402
from bendbench.harness.tables import latest_cells  # noqa: E402

#: The solvers the seed paper (D'Ambrosio, Lee, Liberti, Ovsjanikov 2018) names.
SEED = {"baron": "MINLP", "bonmin": "MINLP", "cplex": "MILP", "gurobi": "MILP",
        "ipopt": "polish QP"}


def _best_by_instance(cells: list[dict[str, Any]]) -> dict[str, float]:
    best: dict[str, float] = {}
    for r in cells:
        e = (r.get("polished") or {}).get("E_angle")
        if r.get("status") in VERIFIED and isinstance(e, (int, float)):
            best[r["instance"]] = min(best.get(r["instance"], float("inf")), float(e))
    return best


def record_rows(cells: list[dict[str, Any]]) -> dict[str, dict[str, Any]]:
    """Per solver: formulations run, cells, verified points, proofs, kills, best-on counts."""
    best = _best_by_instance(cells)
    out: dict[str, dict[str, Any]] = defaultdict(lambda: {
        "formulations": set(), "cells": 0, "points": 0, "proved_angle": 0, "proved_own": 0,
        "killed": 0, "best_on": 0, "skipped": 0, "max_px": 0})
    for r in cells:
        s = out[str(r.get("solver"))]
        if r.get("status") == "skipped":
            s["skipped"] += 1
            continue
        s["cells"] += 1
        s["formulations"].add(r.get("formulation") or "-")
        s["max_px"] = max(s["max_px"], int(r.get("free_pixels") or 0))
        e = (r.get("polished") or {}).get("E_angle")
        if r.get("status") in POINTS and e is not None:
            s["points"] += 1
            if r["instance"] in best and e <= best[r["instance"]] * (1 + 1e-9) + 1e-12:
                s["best_on"] += 1
        if r.get("status") == "optimal" and r.get("bound_of") == "min E_angle":
            s["proved_angle"] += 1
        elif r.get("status") == "optimal" and r.get("bound_of"):
            s["proved_own"] += 1
        s["killed"] += r.get("status") == "time_limit_killed"
    return out


def polish_rows(up_to: int, limit: float) -> tuple[list[str], dict[str, list[Any]]]:
    """Ipopt and HiGHS on the polish QP of greedy's jumps, per default-suite library instance."""
    suite = load_suite("default")
    rows: list[str] = []
    stats: dict[str, list[Any]] = defaultdict(list)
    for spec in suite.instances:
        if not spec.source.startswith("library"):
            continue
        inst = spec.load()
        if inst.n_free > up_to:
            continue
        start = start_point(inst, "greedy", limit)
        line = [inst.name, str(inst.n_free)]
        energies = {}
        for solver in ("ipopt", "highs"):
            r = run(inst, resolve_method(solver, "qp_polish"), time_limit=limit,
                    start=start).record
            e = (r.get("raw") or {}).get("E_angle")
            energies[solver] = e
            stats[solver].append((r["status"], r.get("wall_s") or 0.0))
            line += [r["status"], "-" if e is None else f"{e:.8g}", f"{r.get('wall_s', 0):.2f}"]
        a, b = energies["ipopt"], energies["highs"]
        rel = abs(a - b) / max(abs(b), 1e-12) if a is not None and b is not None else None
        both = stats["ipopt"][-1][0] == stats["highs"][-1][0] == "optimal"
        # a relative difference means something where both proved the QP and E is not ~0
        stats["rel"].append(rel if both and b is not None and abs(b) > 1e-6 else None)
        line.append("-" if rel is None else f"{rel:.2g}")
        rows.append("| " + " | ".join(line) + " |")
        print(rows[-1], file=sys.stderr, flush=True)
    return rows, stats


def main() -> int:
    """Write the table."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--records-from", default="results")
    ap.add_argument("--polish-up-to", type=int, default=4096)
    ap.add_argument("--time-limit", type=float, default=10.0)
    ap.add_argument("--out", default="results/solvers.md")
    args = ap.parse_args()
    files = record_files(args.records_from)
    cells = [r for r in latest_cells(all_records(files)) if r.get("suite") == "default"]
    by = record_rows(cells)
    lines = ["# Solvers: which ran, on what, and what each proved", "",
             f"{benchkit.made_by()}. From the latest default-suite records of "
             f"`{args.records_from}/records` ({len(cells)} cells: "
             f"{', '.join(p.name for p in files)}). \"proved E_angle\": optimal with a bound on "
             "min E_angle; \"proved own\": optimal for its formulation's objective only (E_L1 "
             "of the MILP, E_angle with the start's jumps for the polish QP); \"best on\": its "
             "verified, polished E_angle the least of all methods on that instance.", "",
             "| solver | seed paper | kind | runs here | formulations | cells | largest (px) | "
             "verified points | proved E_angle | proved own | killed | best on |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in solvers():
        s = by.get(r["name"])
        kind = r["kind"] + (f" (exact on {', '.join(r['exact_on'])})" if r["exact_on"] else "")
        here = "yes" if r["available"] else f"no: {r['reason']}"
        if s is None:
            cols = ["-"] * 8
        else:
            cols = [", ".join(sorted(s["formulations"])), str(s["cells"]), str(s["max_px"]),
                    str(s["points"]), str(s["proved_angle"]), str(s["proved_own"]),
                    str(s["killed"]), str(s["best_on"])]
        lines.append(f"| {r['name']} | {SEED.get(r['name'], '')} | {kind} | {here} | "
                     + " | ".join(cols) + " |")
    for e in elsewhere():
        lines.append(f"| {e['name']} | {SEED.get(e['name'], '')} | - | no: {e['reason']} | "
                     + " | ".join(["-"] * 8) + " |")
    rows, stats = polish_rows(args.polish_up_to, args.time_limit)
    rel = [x for x in stats["rel"] if x is not None]
    summary = []
    for solver in ("ipopt", "highs"):
        st = stats[solver]
        summary.append(f"{solver}: {sum(s == 'optimal' for s, _ in st)}/{len(st)} optimal, "
                       f"median wall {statistics.median(w for _, w in st):.2f} s")
    lines += ["", "## Ipopt on the polish QP", "",
              f"The polish QP of greedy's jumps, {args.time_limit:g} s a run, on the default "
              f"suite's library instances up to {args.polish_up_to} free pixels. "
              + "; ".join(summary) + "; largest relative difference of their raw E_angle "
              "where both proved the optimum and it is above 1e-6: "
              + (f"{max(rel):.2g}." if rel else "-."), "",
              "| instance | free px | ipopt | E_angle | wall (s) | highs | E_angle | wall (s) | "
              "rel. diff |", "|---|---|---|---|---|---|---|---|---|", *rows, ""]
    return benchkit.publish("\n".join(lines), args.out)


if __name__ == "__main__":
    sys.exit(main())
