"""A cheap bound of a lone singular face from an exact window around it
(``bendbench.algorithms.windows``, the lift search's cheap bound beside the rings'), against
the rings' (``bendbench.algorithms.faceindex.single_face_bounds``), a measurement for issue 43.

Usage: python benchmarks/window_bounds.py [--instance spiral-16-s1] [--ratio 0.9] [--radius 3]
                                          [--faces 1000] [--time-limit 20] [--out FILE.md]

The class (f, s) holds the points whose one singular face is f, of index s = +-1. Its energy
splits into the terms of a window (the pixels within ``--radius`` of f's four, their edges,
strokes and w_beta terms) and the rest (every other edge and stroke). At a point of the class
the window's own faces have indices 0 but f's, so the window's terms are at least the least
energy of that class of the window as an instance of its own: the lift search with the cut
below f (``lifted_bound`` with ``cut``; its bound holds whether or not it closes), searched
against T less the rest. The rest is at least the fold bound with the window's edges and
strokes given weight 0. So each class's energy is at least rest + window; where that reaches
T = ``--ratio`` times the best known E_angle (results/best.json), the class needs no search of
the whole grid. A window without a stroke counts 0 (a valid bound; its singular cost is left
out). The ``--faces`` faces of least ring bound are measured, each class once.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np
from benchkit import made_by, publish

from bendbench.algorithms.faceindex import single_face_bounds
from bendbench.algorithms.singularities import FoldDrops, face_folds
from bendbench.algorithms.windows import window_parts
from bendbench.ground.instance import read_instance

REPO = Path(__file__).resolve().parent.parent


def main() -> int:
    """Measure the window bound on the faces of least ring bound; print (and optionally
    write) the Markdown table."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--instance", default="spiral-16-s1")
    ap.add_argument("--ratio", type=float, default=0.9)
    ap.add_argument("--radius", type=int, default=3)
    ap.add_argument("--faces", type=int, default=1000)
    ap.add_argument("--time-limit", type=float, default=20.0)
    ap.add_argument("--out")
    args = ap.parse_args()
    inst = read_instance(REPO / "instances" / "library" / f"{args.instance}.json")
    best = json.loads((REPO / "results" / "best.json").read_text())["instances"][inst.name]
    T = args.ratio * float(best["E_angle"])
    drops = FoldDrops(inst)
    rings = single_face_bounds(inst, np.maximum(face_folds(inst, drops), 0.0), drops)
    rows, reach, raised, t0 = [], 0, 0, time.perf_counter()
    for f in np.argsort(rings, kind="stable")[:args.faces]:
        rest, parts = window_parts(inst, int(f), T, args.time_limit, r=args.radius)
        cells = []
        for w in parts.values():
            total = min(rest + w, T)
            reach += total >= T * (1 - 1e-12)
            raised += total > rings[f]
            cells.append(f"{w:.4f} | {total:.4f}")
        rows.append(f"| {int(f)} | {rings[f]:.4f} | {rest:.4f} | {' | '.join(cells)} |")
        print(rows[-1], file=sys.stderr, flush=True)
    secs = time.perf_counter() - t0
    n = 2 * len(rows)
    lines = ["# A lone singular face's bound from an exact window", "",
             f"{made_by()}: `python benchmarks/window_bounds.py --instance {args.instance} "
             f"--ratio {args.ratio:g} --radius {args.radius} --faces {args.faces} --time-limit "
             f"{args.time_limit:g}`. T = {args.ratio:g} x the best known E_angle "
             f"{float(best['E_angle']):.6g} = {T:.6g}. The {len(rows)} faces of least ring bound "
             f"(`single_face_bounds`), each class (face, index +-1): the window of radius "
             f"{args.radius} searched against T less the rest (its bound holds open or "
             "closed), the rest the fold bound without the window's edges and strokes; "
             "`bound` = min(rest + window, T).", "",
             f"**{reach} of {n} classes reach T without a search of the whole grid; {raised} of "
             f"{n} lie above their ring bound** ({secs:.0f} s in all, one process).", "",
             "| face | ring bound | fold rest | window +1 | bound +1 | window -1 | bound -1 |",
             "| ---: | ---: | ---: | ---: | ---: | ---: | ---: |", *rows]
    return publish("\n".join(lines) + "\n", args.out)


if __name__ == "__main__":
    raise SystemExit(main())
