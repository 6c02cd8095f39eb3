"""The multistart baseline over seeds: medians, spread and what its moves find, beside corner.

Usage: python benchmarks/multistart.py [--out results/multistart] [--jobs 2]
       [--md results/multistart.md] [--table-only]

Runs the suite ``multistart-seeds`` (the default suite's instances, 10 s a cell as make bench
gives every method, no limit on the starts, 5 repeats: seeds 0 to 4; corner beside it) into
OUT with ``--resume``, then writes the table: per grid size, how many instances the median
run over the seeds lies below corner's E_angle (by more than 1e-9 relative), equal or above;
per instance, corner, the median, least and greatest E_angle over the seeds, the best known
(results/best.json) and the median's gap to it; over every run, how often each move of the
search was tried and how often it lowered the incumbent.
"""

from __future__ import annotations

import argparse
import statistics
import sys
from pathlib import Path
from typing import Any

import benchkit

from bendbench.harness.bench import run_suite
from bendbench.harness.best import entry_for, load_best
from bendbench.harness.gaps import gap_of, gap_text
from bendbench.harness.records import POINTS, read_records, record_files
from bendbench.harness.suites import load_suite
from bendbench.harness.tables import latest_cells

REPO = Path(__file__).resolve().parents[1]
SUITE = "multistart-seeds"
#: Below corner by more than this (relative) counts as better.
RTOL = 1e-9


def size_of(name: str) -> str:
    """The grid side a library instance's name gives (``spiral-32-s1-wb1``: 32), or
    ``sketch`` for the sketches."""
    if name.startswith("sketch-"):
        return "sketch"
    for part in name.split("-"):
        if part.isdigit():
            return f"{part}x{part}"
    return "?"


def table(records: list[dict[str, Any]], best: dict[str, Any]) -> list[str]:
    """The page's tables (module doc)."""
    runs: dict[str, list[dict[str, Any]]] = {}
    corner: dict[str, float] = {}
    for r in latest_cells(records):
        if r.get("status") not in POINTS or r.get("E_angle") is None:
            continue
        if r.get("solver") == "corner":
            corner[str(r["instance"])] = float(r["E_angle"])
        elif r.get("solver") == "multistart":
            runs.setdefault(str(r["instance"]), []).append(r)
    groups: dict[str, list[int]] = {}
    rows, tried, improved = [], {}, {}
    for name in sorted(runs, key=lambda n: (runs[n][0].get("free_pixels") or 0, n)):
        es = sorted(float(r["E_angle"]) for r in runs[name])
        med = statistics.median(es)
        c = corner.get(name)
        g = groups.setdefault(size_of(name), [0, 0, 0])
        if c is not None:
            g[0 if med < c - RTOL * max(c, 1e-12) else 1 if med <= c + RTOL * max(c, 1e-12)
              else 2] += 1
        _, b = entry_for(best, runs[name][0].get("instance_sha256"))
        bk = b.get("E_angle")
        gap = gap_text(*gap_of(med, bk, bk)) if bk is not None else "-"
        rows.append(f"| {name} | {runs[name][0].get('free_pixels')} | {len(es)} | "
                    f"{_f(c)} | {_f(med)} | {_f(es[0])} | {_f(es[-1])} | {_f(bk)} | {gap} |")
        for r in runs[name]:
            ms = r.get("multistart") or {}
            for k, v in (ms.get("tried") or {}).items():
                tried[k] = tried.get(k, 0) + int(v)
            for k, v in (ms.get("improved") or {}).items():
                improved[k] = improved.get(k, 0) + int(v)
    lines = ["## Against corner, by grid size", "",
             "| grid | instances | median below corner | equal | above |", "|---|---|---|---|---|"]
    for size, (lo, eq, hi) in sorted(groups.items(), key=lambda kv: _side(kv[0])):
        lines.append(f"| {size} | {lo + eq + hi} | {lo} | {eq} | {hi} |")
    lines += ["", "## Per instance", "",
              "| instance | free px | runs | corner | median | least | greatest | best known "
              "| median's gap |", "|---|---|---|---|---|---|---|---|---|", *rows, "",
              "## The moves", "", "Over every run: how often each move was made and how "
              "often it lowered the incumbent.", "", "| move | made | improved |",
              "|---|---|---|"]
    lines += [f"| {k} | {tried[k]} | {improved.get(k, 0)} |" for k in tried]
    return lines


def _side(size: str) -> tuple[int, str]:
    head = size.split("x")[0]
    return (int(head) if head.isdigit() else 10**9, size)


def _f(v: float | None) -> str:
    return "-" if v is None else f"{v:.6g}"


def main(argv: list[str] | None = None) -> int:
    """Run the suite (unless ``--table-only``) and write the page."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(REPO / "results" / "multistart"))
    ap.add_argument("--md", default=str(REPO / "results" / "multistart.md"))
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--table-only", action="store_true", help="tabulate the records in OUT")
    args = ap.parse_args(argv)
    out = Path(args.out)
    if not args.table_only:
        s = run_suite(load_suite(SUITE), out, jobs=args.jobs, resume=True, quiet=True,
                      command=" ".join(sys.argv))
        print(f"{SUITE}: {s.done} ran, {s.resumed} resumed, {s.failed} failed", file=sys.stderr)
    records = [r for p in record_files(out) for r in read_records(p)[0]
               if r.get("suite") == SUITE]
    best = load_best(REPO / "results" / "best.json")
    shown = out.relative_to(REPO) if out.is_relative_to(REPO) else out
    text = "\n".join([
        "# The multistart baseline over seeds", "",
        benchkit.made_by() + f", from {len(records)} records in `{shown}`; best known: "
        "`results/best.json`.", "",
        "Suite `multistart-seeds`: the default suite's instances, 10 s a cell (the budget make "
        "bench gives every method), multistart with no limit on its starts and seeds 0 to 4 "
        "(a suite repeat r > 0 sets seed r), corner beside it. Medians over the seeds; a "
        "median counts as below corner when it is lower by more than 1e-9 relative.", "",
        *table(records, best), ""])
    return benchkit.publish(text, args.md)


if __name__ == "__main__":
    sys.exit(main())
