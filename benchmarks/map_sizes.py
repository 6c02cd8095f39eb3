"""Size of each model's one column map against its model files, gzipped as a collection ships
them.

Usage: python benchmarks/map_sizes.py [--instance mixed-64-s1] [--out FILE.md]

It exports the library instance with every formulation at its default options, in every format
that holds it, gzipped (``bendbench export-collection --variants default --gzip``, Pyomo's
writers), and reports per model the bytes of its map (``NAME.map.json``, one for its formats)
and of each gzipped file, and the map's size as a share of the smallest of them.
"""

from __future__ import annotations

import argparse
import csv
import json
import platform
import sys
import tempfile
from pathlib import Path

from benchkit import publish

from bendbench.harness.collection import export_collection


def main() -> int:
    """Export, measure and print (and optionally write) the Markdown table."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--instance", default="mixed-64-s1")
    ap.add_argument("--out")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        suite = Path(tmp) / "suite.json"
        suite.write_text(json.dumps({"format": "bendbench.suite/1", "name": "maps", "time_limit": 1,
                                     "instances": [{"library": args.instance}],
                                     "methods": [{"solver": "greedy"}]}))
        out = Path(tmp) / "c"
        export_collection(str(suite), out, None, ("mps", "lp", "nl"), gzip_files=True,
                          which="default")
        with open(out / "manifest.csv", newline="") as fh:
            rows = [r for r in csv.DictReader(fh) if r["written"] == "True"]
        models: dict[str, dict[str, int]] = {}
        maps: dict[str, int] = {}
        for r in rows:
            models.setdefault(r["name"], {})[r["format"]] = int(r["bytes"])
            maps[r["name"]] = (out / r["map_file"]).stat().st_size
    lines = ["# Column map sizes", "",
             f"Made by `python benchmarks/map_sizes.py --instance {args.instance}` on "
             f"{platform.machine()}, Python {platform.python_version()}. Every formulation of "
             f"`{args.instance}` at its default options, each format gzipped as "
             "`export-collection --gzip` ships it; the map is the model's one "
             "`NAME.map.json`, uncompressed.", "",
             "| model | map (KB) | .mps.gz (KB) | .lp.gz (KB) | .nl.gz (KB) | map / smallest |",
             "| --- | ---: | ---: | ---: | ---: | ---: |"]
    worst = 0.0
    for name in sorted(models):
        sizes = models[name]
        share = maps[name] / min(sizes.values())
        worst = max(worst, share)
        cells = [f"{sizes[f] / 1024:.1f}" if f in sizes else "-" for f in ("mps", "lp", "nl")]
        lines.append(f"| {name} | {maps[name] / 1024:.1f} | " + " | ".join(cells)
                     + f" | {share:.3f} |")
    lines += ["", f"Largest map / smallest gzipped file: {worst:.3f}."]
    return publish("\n".join(lines) + "\n", args.out)


if __name__ == "__main__":
    sys.exit(main())
