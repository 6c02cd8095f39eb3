"""Wall seconds of the collection's export, every variant and format, by builder and number of
worker processes: of one instance (the default), or of a whole suite.

Usage: python benchmarks/export_speed.py [--instance mixed-64-s1 | --suite default]
                                         [--runs arrays:1:3 arrays:2:3 pyomo:2:1]
                                         [--out FILE.md]

Each run ``BUILDER:JOBS:REPEATS`` is ``bendbench export-collection --variants all --gzip
--builder BUILDER --jobs JOBS`` (in process) into a new folder, every formulation and every
format it holds, ``REPEATS`` times; the table gives each run's median wall seconds, and each
run's ratio to the last run with the same number of jobs and another builder (the runs take
turns within each repeat, so a ratio is measured in one run of this script). Each export's
seconds go to stderr as it ends.
"""

from __future__ import annotations

import argparse
import json
import shutil
import statistics
import sys
import tempfile
import time
from pathlib import Path

from benchkit import made_by, publish

from bendbench.harness.collection import export_collection


def one(suite: str, out: Path, builder: str, jobs: int) -> tuple[float, int, int]:
    """Seconds of one export, the models and the files it wrote."""
    t = time.perf_counter()
    s = export_collection(suite, out, None, ("nl", "mps", "lp"), gzip_files=True,
                          which="all", builder=builder, jobs=jobs)
    return time.perf_counter() - t, int(s.rows) // 3, int(s.written)


def main() -> int:
    """Time, then print (and optionally write) the Markdown table."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    what = ap.add_mutually_exclusive_group()
    what.add_argument("--instance", default="mixed-64-s1")
    what.add_argument("--suite")
    ap.add_argument("--runs", nargs="+", default=["arrays:1:3", "arrays:2:3", "pyomo:2:1"])
    ap.add_argument("--out")
    args = ap.parse_args()
    runs = []
    for r in args.runs:
        builder, jobs, repeats = r.split(":")
        runs.append((builder, int(jobs), int(repeats)))
    times: dict[int, list[float]] = {}
    counts: dict[int, tuple[int, int]] = {}
    with tempfile.TemporaryDirectory() as tmp:
        if args.suite:
            suite, label = args.suite, f"the suite `{args.suite}`"
        else:
            suite = str(Path(tmp) / "suite.json")
            Path(suite).write_text(json.dumps({
                "format": "bendbench.suite/1", "name": "speed", "time_limit": 1,
                "instances": [{"library": args.instance}], "methods": [{"solver": "greedy"}]}))
            label = f"the instance {args.instance}"
        for rep in range(max(r[2] for r in runs)):
            for k, (builder, jobs, repeats) in enumerate(runs):
                if rep >= repeats:
                    continue
                out = Path(tmp) / f"c{k}-{rep}"
                sec, models, files = one(suite, out, builder, jobs)
                print(f"{builder} on {jobs} jobs: {sec:.1f} s, {models} models, {files} files",
                      file=sys.stderr, flush=True)
                times.setdefault(k, []).append(sec)
                counts[k] = (models, files)
                shutil.rmtree(out)
    lines = ["# Export speed", "",
             f"{made_by()}: `export-collection --variants all --gzip` of {label}, every "
             "formulation and format, by builder and worker processes (`--jobs`); medians "
             "of the repeats, wall seconds; the ratio is to the run on as many jobs with "
             "the other builder, measured in the same run.", "",
             "| builder | jobs | models | files | repeats | seconds | ratio |",
             "| --- | ---: | ---: | ---: | ---: | ---: | ---: |"]
    med = {k: statistics.median(v) for k, v in times.items()}
    for k, (builder, jobs, repeats) in enumerate(runs):
        other = [j for j, (b, jb, _) in enumerate(runs) if jb == jobs and b != builder]
        ratio = f"{med[k] / med[other[-1]]:.2f}" if other else ""
        models, files = counts[k]
        lines.append(f"| {builder} | {jobs} | {models} | {files} | {repeats} | {med[k]:.1f} | "
                     f"{ratio} |")
    return publish("\n".join(lines) + "\n", args.out)


if __name__ == "__main__":
    sys.exit(main())
