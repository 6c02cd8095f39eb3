"""R_0 on grids where its own search stays open: through coarse grids
(``bendbench.algorithms.coarsen``) at strides 2 and 4, beside blocks of the grid each searched on
its own (their cut edges dropped, combined with the fold: ``foldbound.split_bound``), a
measurement for issue 43.

Usage: python benchmarks/coarse_bounds.py [--instances ellipse-32-s1 ...] [--strides 2 4]
                                          [--goals 1 0.8] [--block 16] [--part-time 30]
                                          [--out FILE.md]

Per instance, against the best known point (results/best-points) and E_angle (best.json):
- coarse S: the ceiling (1/S^2) sum_o E_o at the best point's restrictions (no search of the
  S^2 grids can give more), the coarse grids' fold bounds summed, and the sum of their R_0
  searches, each for at most ``--part-time`` seconds (its bound, open or closed, or its fold
  where larger) against its restriction's energy U_o times min(1, g E / ceiling) for each
  goal g of ``--goals`` (E the best known: at g = 1 against U_o itself; below, the parts that
  close sum to g E, as ``bendbench bound --coarse`` searches them);
- blocks B: each B x B block's R_0 search against the best point's energy there (the same
  limit), at least its fold, and the blocks combined with the fold (``split_bound``).
Every figure is a share of the best known E_angle; the fold bound of the whole grid beside.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np
from benchkit import made_by, publish

from bendbench.algorithms.coarsen import coarse_instance, restrict
from bendbench.algorithms.decompose import tile_blocks
from bendbench.algorithms.foldbound import fold_bound, split_bound
from bendbench.algorithms.liftblocks import sub_instance
from bendbench.algorithms.liftbound import lifted_bound
from bendbench.ground.energy import energy
from bendbench.ground.instance import Instance, read_instance
from bendbench.harness.bounds import start_from

REPO = Path(__file__).resolve().parent.parent
DEFAULT = ["ellipse-32-s1", "spiral-32-s1", "ellipse-64-s1", "spiral-64-s1"]


def search(sub: Instance, U: float, limit: float) -> tuple[float, bool, float]:
    """(max(fold, R_0 search's bound) at most U, closed, the fold bound) of ``sub`` against
    ``U``."""
    fb = fold_bound(sub).bound
    r = lifted_bound(sub, U, node_limit=10**7, time_limit=limit)
    return min(max(fb, r.bound), U), r.complete, fb


def coarse_row(inst: Instance, point: tuple, s: int, limit: float, goal: float
               ) -> tuple[float, ...]:
    """(ceiling, folds, R_0 sum, closed parts, seconds) at stride ``s``, each sum over s^2,
    the parts searched against their share of ``goal`` (an E_angle)."""
    t0 = time.perf_counter()
    subs = [coarse_instance(inst, s, px, py) for py in range(s) for px in range(s)]
    offs = [(px, py) for py in range(s) for px in range(s)]
    ups = [energy(g, *restrict(point, g, s, *o)).E_angle if g.n_strokes else 0.0
           for g, o in zip(subs, offs, strict=True)]
    ceil = sum(ups) / s**2
    share = min(1.0, goal / ceil) if ceil > 0 else 1.0
    folds = r0 = 0.0
    closed = 0
    for sub, U in zip(subs, ups, strict=True):
        if sub.n_strokes == 0:
            closed += 1
            continue
        low, done, fb = search(sub, U * share, limit)
        folds, r0 = folds + fb, r0 + low
        closed += done
    return ceil, folds / s**2, r0 / s**2, closed, time.perf_counter() - t0


def blocks_row(inst: Instance, point: tuple, B: int, limit: float) -> tuple[float, ...]:
    """(blocks' sum, combined with the fold, closed blocks, blocks, seconds) of B x B blocks."""
    t0 = time.perf_counter()
    alpha, beta, pr, pu = point
    block = tile_blocks(inst, (B, B))
    K = int(block.max()) + 1
    L, closed = np.zeros(K), 0
    for k in range(K):
        sub, (ry, rx) = sub_instance(inst, block, k)
        if sub.n_strokes == 0:
            closed += 1
            continue
        sp = (np.where(sub.mask, alpha[ry, rx], 0.0), np.where(sub.mask, beta[ry, rx], 0.0),
              pr[ry, rx.start:rx.stop - 1], pu[ry.start:ry.stop - 1, rx])
        L[k], done, _ = search(sub, energy(sub, *sp).E_angle, limit)
        closed += done
    split = split_bound(inst, block, L).bound
    return float(L.sum()), split, closed, K, time.perf_counter() - t0


def main() -> int:
    """Measure both on each instance; print (and optionally write) the Markdown table."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--instances", nargs="+", default=DEFAULT)
    ap.add_argument("--strides", nargs="+", type=int, default=[2, 4])
    ap.add_argument("--goals", nargs="+", type=float, default=[1.0, 0.8])
    ap.add_argument("--block", type=int, default=16)
    ap.add_argument("--part-time", type=float, default=30.0)
    ap.add_argument("--out")
    args = ap.parse_args()
    best = json.loads((REPO / "results" / "best.json").read_text())["instances"]
    rows = []
    for name in args.instances:
        inst = read_instance(REPO / "instances" / "library" / f"{name}.json")
        point = start_from(inst, None, str(REPO / "results" / "best-points"))
        if point is None:
            raise SystemExit(f"error: no best point of {name} in results/best-points")
        e = float(best[inst.name]["E_angle"])
        fold = fold_bound(inst).bound / e
        for s in args.strides:
            for g in args.goals:
                c, f, r, closed, secs = coarse_row(inst, point, s, args.part_time, g * e)
                rows.append(f"| {name} | {fold:.3f} | coarse {s}, goal {g:g} | {c / e:.3f} | "
                            f"{f / e:.3f} | {r / e:.3f} | {closed}/{s * s} | {secs:.0f} |")
                print(rows[-1], file=sys.stderr, flush=True)
        total, split, closed, K, secs = blocks_row(inst, point, args.block, args.part_time)
        rows.append(f"| {name} | {fold:.3f} | blocks {args.block} | - | {total / e:.3f} | "
                    f"{split / e:.3f} | {closed}/{K} | {secs:.0f} |")
        print(rows[-1], file=sys.stderr, flush=True)
    lines = ["# R_0 through coarse grids, and through blocks", "",
             f"{made_by()}; each search at most {args.part_time:g} s, one process. Shares of "
             "the best known E_angle. `coarse S`: `ceiling` the coarse grids' energies at the "
             "best point's restrictions over S^2 (no search of them gives more), `parts` "
             "their fold bounds over S^2, `R_0` their R_0 searches (each against its "
             "restriction's energy times min(1, goal x best known / ceiling); open ones keep "
             "their bound, or the fold where larger) over S^2: a bound of R_0. `blocks B`: "
             "`parts` the B x B blocks' searches summed (cut edges dropped), `R_0` the "
             "blocks combined with the fold (`split_bound`). "
             "`closed`: searches that closed.", "",
             "| instance | fold | method | ceiling | parts | R_0 | closed | seconds |",
             "| --- | ---: | --- | ---: | ---: | ---: | ---: | ---: |", *rows]
    return publish("\n".join(lines) + "\n", args.out)


if __name__ == "__main__":
    raise SystemExit(main())
