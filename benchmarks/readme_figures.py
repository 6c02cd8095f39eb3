"""The figures README's "Results" quotes from the committed run, read from its tables.

Usage: python benchmarks/readme_figures.py [--results results]

Per method (``RESULTS/methods.csv``): cells, points, proofs of E_angle and of the model's own
objective, best on k / n, solved, shifted geometric mean of time and median gap; from
``RESULTS/cells.csv``: the geometric mean (and least) ratio of the best known E_angle to
greedy's over the instances where greedy's is above 1e-9, the longest cell (build, solve and
polish) of each method, and on the 32x32 and 64x64 grids how many instances corner and
multistart are best on.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import pandas as pd

from bendbench.harness.gaps import gap_text


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--results", default=str(Path(__file__).resolve().parents[1] / "results"))
    args = ap.parse_args(argv)
    methods = pd.read_csv(Path(args.results) / "methods.csv").set_index("method")
    cells = pd.read_csv(Path(args.results) / "cells.csv")
    longest = cells.groupby("method")["total_s"].max()
    for name, r in methods.iterrows():
        gap = None if r.median_gap_to_best != r.median_gap_to_best else r.median_gap_to_best
        print(f"{name}: cells {r.cells}, points {r.verified}, proven E_angle "
              f"{r.optimal_E_angle}, own objective {r.optimal_own}, mismatch {r.mismatch}, failed "
              f"{r.failed}, best on "
              f"{r.best_on} / {r.compared_on}, solved {r.solved}, SGM {r.sgm_time_s:.3g} s, "
              f"median gap {gap_text(gap)}, longest cell {longest.get(name, math.nan):.3g} s")
    for side in (32, 64):  # best on, per grid size, for the baselines that descend
        at = cells[cells.instance.str.contains(f"-{side}-", regex=False)]
        counts = {m: int(at[at.solver == m].best_on.sum()) for m in ("corner", "multistart")
                  if (at.solver == m).any()}
        n = at.instance.nunique()
        print(f"{side}x{side} ({n} instances): best on " + ", ".join(
            f"{m} {k}" for m, k in counts.items()))
    g = cells[(cells.method == "greedy") & cells.E_angle.notna() & (cells.energy == "E_angle")]
    ratios = [b / e for e, b in zip(g.E_angle, g.best_known, strict=True) if e > 1e-9 and b == b]
    if ratios:
        geo = math.exp(sum(map(math.log, ratios)) / len(ratios))
        print(f"best known / greedy: geometric mean {geo:.3f} over {len(ratios)} instances, "
              f"least {min(ratios):.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
