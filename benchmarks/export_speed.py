"""Wall seconds of the collection's export of one instance, every variant and format, by
formulation and builder.

Usage: python benchmarks/export_speed.py [--instance mixed-64-s1] [--repeats 3]
                                         [--pyomo-repeats N] [--gzip]
                                         [--builders pyomo arrays] [--out FILE.md]

For each formulation and builder it runs ``bendbench export-collection`` (in process) on a
suite of the one library instance with ``--variants all --formulations NAME`` into a new
folder, every format the formulation holds, and takes the median wall time over the repeats
(``--pyomo-repeats`` of them for Pyomo, the slow one); the builders of one formulation run in
turn within each repeat, so their ratio is measured in one run. Each export's seconds go to
stderr as it ends. With ``--builder arrays`` the vectorised builder writes what it covers and
Pyomo the rest (``models/arrays.py``), so a formulation without arrays takes the same time
both ways.
"""

from __future__ import annotations

import argparse
import json
import platform
import shutil
import statistics
import sys
import tempfile
import time
from pathlib import Path

from benchkit import publish

from bendbench.harness.collection import VARIANTS, export_collection
from bendbench.models import FORMULATIONS


def one(suite: Path, out: Path, formulation: str, builder: str, gzip: bool) -> tuple[float, int]:
    """Seconds of one export and the number of files it wrote."""
    t = time.perf_counter()
    s = export_collection(str(suite), out, [formulation], ("nl", "mps", "lp"), gzip_files=gzip,
                          which="all", builder=builder)
    return time.perf_counter() - t, int(s.written)


def main() -> int:
    """Time, then print (and optionally write) the Markdown table."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--instance", default="mixed-64-s1")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--pyomo-repeats", type=int)
    ap.add_argument("--gzip", action="store_true")
    ap.add_argument("--builders", nargs="+", default=["pyomo", "arrays"])
    ap.add_argument("--out")
    args = ap.parse_args()
    assert "all" in VARIANTS
    times: dict[tuple[str, str], list[float]] = {}
    files: dict[tuple[str, str], int] = {}
    with tempfile.TemporaryDirectory() as tmp:
        suite = Path(tmp) / "suite.json"
        suite.write_text(json.dumps({"format": "bendbench.suite/1", "name": "speed",
                                     "time_limit": 1, "instances": [{"library": args.instance}],
                                     "methods": [{"solver": "greedy"}]}))
        k = 0
        pyomo_repeats = args.repeats if args.pyomo_repeats is None else args.pyomo_repeats
        for rep in range(args.repeats):
            for f in FORMULATIONS:
                for b in args.builders:
                    if b == "pyomo" and rep >= pyomo_repeats:
                        continue
                    k += 1
                    sec, n = one(suite, Path(tmp) / f"c{k}", f, b, args.gzip)
                    print(f"{f} {b}: {sec:.2f} s, {n} files", file=sys.stderr, flush=True)
                    times.setdefault((f, b), []).append(sec)
                    files[(f, b)] = n
                    shutil.rmtree(Path(tmp) / f"c{k}")
    head = " | ".join(f"{b} (s)" for b in args.builders)
    lines = ["# Export speed", "",
             f"Made by `python benchmarks/export_speed.py --instance {args.instance} --repeats "
             f"{args.repeats}"
             + (f" --pyomo-repeats {args.pyomo_repeats}" if args.pyomo_repeats is not None
                else "")
             + f"{' --gzip' if args.gzip else ''} --builders "
             f"{' '.join(args.builders)}` on {platform.machine()}, Python "
             f"{platform.python_version()}: `export-collection --variants all` of the one "
             "instance, one formulation at a time, every format it holds; medians of the "
             "repeats, wall seconds.", "",
             f"| formulation | files | {head} |" + (" ratio |" if len(args.builders) == 2
                                                   else ""),
             "| --- | ---: |" + " ---: |" * len(args.builders)
             + (" ---: |" if len(args.builders) == 2 else "")]
    total = {b: 0.0 for b in args.builders}
    for f in FORMULATIONS:
        med = [statistics.median(times[(f, b)]) for b in args.builders]
        for b, m in zip(args.builders, med, strict=True):
            total[b] += m
        row = f"| {f} | {files[(f, args.builders[0])]} | " + " | ".join(f"{m:.2f}" for m in med)
        if len(med) == 2:
            row += f" | {med[1] / med[0]:.2f}"
        lines.append(row + " |")
    lines.append(f"| all | {sum(files[(f, args.builders[0])] for f in FORMULATIONS)} | "
                 + " | ".join(f"{total[b]:.2f}" for b in args.builders)
                 + (f" | {total[args.builders[1]] / total[args.builders[0]]:.2f}"
                    if len(args.builders) == 2 else "") + " |")
    return publish("\n".join(lines) + "\n", args.out)


if __name__ == "__main__":
    sys.exit(main())
