"""Seconds and bytes of the collection's gzip at each compression level, on the files of one
instance's export (what ``export-collection --gzip`` compresses).

Usage: python benchmarks/gzip_levels.py [--instance mixed-64-s1] [--levels 1 4 6 9]
                                        [--repeats 3] [--out FILE.md]

It exports the instance's default variant of every formulation uncompressed with the
vectorised builder (Pyomo where it has none) into a temporary folder, then compresses every
model file at each level in turn (``zlib`` through Python's ``gzip``, as the export does) and
takes, per format, the median over the repeats of the summed seconds, and the summed bytes.
The ratios are of each level to level 9 (Python's default) in the same run.
"""

from __future__ import annotations

import argparse
import gzip
import json
import statistics
import sys
import tempfile
import time
from pathlib import Path

from benchkit import made_by, publish

from bendbench.harness.collection import export_collection


def main() -> int:
    """Export, compress at each level, print (and optionally write) the Markdown table."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--instance", default="mixed-64-s1")
    ap.add_argument("--levels", type=int, nargs="+", default=[1, 4, 6, 9])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--out")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        suite = Path(tmp) / "suite.json"
        suite.write_text(json.dumps({"format": "bendbench.suite/1", "name": "gzip",
                                     "time_limit": 1, "instances": [{"library": args.instance}],
                                     "methods": [{"solver": "greedy"}]}))
        export_collection(str(suite), Path(tmp) / "c", None, ("nl", "mps", "lp"),
                          which="default", builder="arrays")
        files: dict[str, list[bytes]] = {}
        for p in sorted((Path(tmp) / "c" / "models").glob("*")):
            if p.suffix in (".nl", ".mps", ".lp"):
                files.setdefault(p.suffix[1:], []).append(p.read_bytes())
    secs: dict[tuple[str, int], list[float]] = {}
    size: dict[tuple[str, int], int] = {}
    for _ in range(args.repeats):
        for fmt, blobs in files.items():
            for level in args.levels:
                t = time.perf_counter()
                out = [gzip.compress(b, compresslevel=level, mtime=0) for b in blobs]
                secs.setdefault((fmt, level), []).append(time.perf_counter() - t)
                size[(fmt, level)] = sum(len(o) for o in out)
    ref = max(args.levels)
    lines = ["# Gzip levels of the collection's files", "",
             f"{made_by()}: the default variant of every formulation of {args.instance}, "
             f"compressed at each level; medians of {args.repeats} repeats of the summed "
             f"seconds, the summed bytes, and each level's ratio to level {ref} in the same "
             "run.", "",
             "| format | files | MB | level | seconds | MB gzipped | time ratio | size ratio |",
             "| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: |"]
    for fmt in sorted(files):
        raw = sum(len(b) for b in files[fmt]) / 1e6
        for level in args.levels:
            med, base = (statistics.median(secs[(fmt, lv)]) for lv in (level, ref))
            lines.append(f"| {fmt} | {len(files[fmt])} | {raw:.1f} | {level} | {med:.2f} | "
                         f"{size[(fmt, level)] / 1e6:.2f} | {med / base:.2f} | "
                         f"{size[(fmt, level)] / size[(fmt, ref)]:.3f} |")
    return publish("\n".join(lines) + "\n", args.out)


if __name__ == "__main__":
    sys.exit(main())
