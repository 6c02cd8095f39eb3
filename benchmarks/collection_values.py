"""The collection's reference values in numbers: models by size and .solu status, the 8x8
models by formulation, and the solves by solver and status, from a bench-collection's
``collection.solu``, ``manifest.csv`` and ``answers.csv``.

Usage: python benchmarks/collection_values.py [--dir results/collection] [--out FILE.md]
"""

from __future__ import annotations

import argparse
import csv
import sys
from collections import Counter
from pathlib import Path

from benchkit import made_by, publish

STATUSES = ("=opt=", "=best=", "=unkn=")


def main() -> int:
    """Count, then print (and optionally write) the Markdown tables."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--dir", default="results/collection")
    ap.add_argument("--out")
    args = ap.parse_args()
    root = Path(args.dir)
    status: dict[str, str] = {}
    dual: set[str] = set()
    for line in (root / "collection.solu").read_text().splitlines():
        tok = line.split()
        if tok[0] == "=bestdual=":
            dual.add(tok[1])
        else:
            status[tok[1]] = tok[0]
    models: dict[str, dict[str, str]] = {}
    with open(root / "manifest.csv", newline="") as fh:
        for r in csv.DictReader(fh):
            models.setdefault(r["name"], r)
    by_size: dict[int, Counter[str]] = {}
    by_form: dict[str, Counter[str]] = {}
    for name, r in models.items():
        px = int(r["free_pixels"])
        st = status.get(name, "=unkn=")
        by_size.setdefault(px, Counter())[st] += 1
        by_size[px]["dual"] += name in dual and st != "=opt="
        if px == 64:
            by_form.setdefault(r["formulation"], Counter())[st] += 1
    lines = ["# The collection's reference values", "",
             f"{made_by()}, from `{root}/collection.solu`, `manifest.csv` and `answers.csv`.",
             "", "| free pixels | models | =opt= | =best= | =unkn= | with =bestdual= "
             "| =opt= share |",
             "| ---: | ---: | ---: | ---: | ---: | ---: | ---: |"]
    for px in sorted(by_size):
        c = by_size[px]
        n = sum(c[s] for s in STATUSES)
        lines.append(f"| {px} | {n} | {c['=opt=']} | {c['=best=']} | {c['=unkn=']} | "
                     f"{c['dual']} | {c['=opt='] / n:.2f} |")
    c = Counter()
    for v in by_size.values():
        c.update(v)
    n = sum(c[s] for s in STATUSES)
    lines.append(f"| all | {n} | {c['=opt=']} | {c['=best=']} | {c['=unkn=']} | {c['dual']} | "
                 f"{c['=opt='] / n:.2f} |")
    lines += ["", "The 8x8 models (64 free pixels) by formulation:", "",
              "| formulation | models | =opt= | =best= | =unkn= |",
              "| --- | ---: | ---: | ---: | ---: |"]
    for f in sorted(by_form):
        c = by_form[f]
        lines.append(f"| {f} | {sum(c[s] for s in STATUSES)} | {c['=opt=']} | {c['=best=']} | "
                     f"{c['=unkn=']} |")
    solves: Counter[tuple[str, str, str]] = Counter()
    answers = root / "answers.csv"
    if answers.is_file():
        with open(answers, newline="") as fh:
            for a in csv.DictReader(fh):
                solves[(a["solver"], a["status"], "wall" if a["hit_wall"] == "True" else "")] += 1
    lines += ["", "The solves (`hit_wall`: ended by its run's wall-clock cap, not repeatable):", "",
              "| solver | status | ended by the wall clock | solves |",
              "| --- | --- | --- | ---: |"]
    for (s, st, w), k in sorted(solves.items()):
        lines.append(f"| {s} | {st} | {'yes' if w else 'no'} | {k} |")
    return publish("\n".join(lines) + "\n", args.out)


if __name__ == "__main__":
    sys.exit(main())
