"""How far one round of the faithful greedy moves the relaxed optimum: why a window cannot stand
in for the exact update.

Usage: python benchmarks/greedy_spread.py [--only NAME ...] [--out FILE.md]

Runs the faithful greedy (``bendbench.algorithms.greedy.greedy``, one BLAS thread) on each
instance and records every exact update after a round (``exact_solve`` over the parts the
stitched edges touch): how many pixels it covers, and how many of them move by more than
1e-4, 1e-6 and 1e-8 rad (max of |d alpha| and |d beta| per pixel). faithful's E_angle does
not move when theta is perturbed by 1e-6 rad on 24 of the 25 library instances and the sketches
measured (results/greedy_faithful.md, ``faithful-noise6``), while the window mode's inexact
angles move it by up to 29%: an update that stopped where the change falls below 1e-6 would
still have to cover the share of the touched pixels in the > 1e-6 column. The instances are the
library's (names as in instances/library) and the real sketches (``sketch-...``).
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
from typing import Any

import numpy as np
from benchkit import made_by, publish
from greedy_faithful import instances

LEVELS = (1e-4, 1e-6, 1e-8)


def spread(inst: Any) -> dict[str, Any]:
    """Faithful greedy on ``inst``; per exact update after a round: pixels covered and the
    counts moving above each of LEVELS (radians)."""
    import bendbench.algorithms.greedy as g

    solve = g.exact_solve
    rows: list[tuple[int, ...]] = []

    def recorded(inst_: Any, system: Any, x: np.ndarray, pixels: np.ndarray | None = None,
                 method: str = "reuse") -> np.ndarray:
        out = solve(inst_, system, x, pixels, method)
        if pixels is not None:
            n = system.n
            move = np.maximum(np.abs(out[:n] - x[:n]), np.abs(out[n:] - x[n:]))[pixels]
            rows.append((int(pixels.sum()), *(int((move > t).sum()) for t in LEVELS)))
        return out

    g.exact_solve = recorded  # stitch_greedy looks exact_solve up at call time
    try:
        *_, st = g.greedy(inst, update="faithful")
    finally:
        g.exact_solve = solve
    return {"rounds": st["rounds"], "rows": np.array(rows, dtype=float).reshape(-1, 4)}


def main() -> int:
    """Run every instance named; print (and optionally write) a Markdown table."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", nargs="+", metavar="NAME",
                    default=["mixed-128-s1", "spiral-256-s1", "sketch-bag-l2",
                             "sketch-chair-l1"],
                    help="library names or sketch-... names")
    ap.add_argument("--out")
    args = ap.parse_args()
    for var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ[var] = "1"
    from threadpoolctl import threadpool_limits

    threadpool_limits(1)
    sketches = any(name.startswith("sketch-") for name in args.only)
    chosen = [i for i in instances([32, 64, 128, 256], sketches) if i.name in args.only]
    missing = sorted(set(args.only) - {i.name for i in chosen})
    if missing:
        print(f"greedy_spread: no instance named {', '.join(missing)}", file=sys.stderr)
        return 2
    rows = ["| instance | free px | rounds | updates | median pixels updated | "
            + " | ".join(f"median share moving > {t:g}" for t in LEVELS)
            + " | updates with half or more moving > 1e-6 |",
            "|---|---:|---:|---:|---:|" + "---:|" * (len(LEVELS) + 1)]
    for inst in chosen:
        r = spread(inst)
        a = r["rows"]
        share = a[:, 1:] / np.maximum(a[:, :1], 1)
        med = [statistics.median(share[:, k]) if a.size else float("nan")
               for k in range(len(LEVELS))]
        half = int((share[:, 1] >= 0.5).sum())
        rows.append(f"| {inst.name} | {inst.n_free} | {r['rounds']} | {a.shape[0]} | "
                    f"{statistics.median(a[:, 0]) if a.size else 0:.0f} | "
                    + " | ".join(f"{m:.2f}" for m in med) + f" | {half} |")
        print(rows[-1], file=sys.stderr, flush=True)
    text = "\n".join([
        "# How far a faithful greedy round moves the relaxed optimum", "",
        f"{made_by()}. For every exact update after a round (over the parts "
        "the stitched edges touch): the pixels it covers, and the share of them whose alpha or "
        "beta moves by more than each level (radians); medians over the updates. faithful's "
        "E_angle does not move under a 1e-6 rad perturbation of theta on 24 of the 25 library "
        "instances (results/greedy_faithful.md), so the pixels moving by more than 1e-6 are "
        "the least an update must solve to decide as faithful does.", "", *rows, ""])
    return publish(text, args.out)


if __name__ == "__main__":
    raise SystemExit(main())
