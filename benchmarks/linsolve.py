"""Sparse SPD backends side by side on the polish systems of the real sketches.

Usage: python benchmarks/linsolve.py [--repeats 3] [--out FILE.md]

For every real sketch at full resolution: the polish QP's Hessian Q (alpha and beta of every
free pixel; the jumps of the corner start), all variables free. Per backend of
``bendbench.algorithms.linsolve``: the first factorisation (CHOLMOD: symbolic analysis and
numeric factorisation), a refactorisation of the same pattern (numeric only) and one solve;
medians over the repeats, one BLAS thread, in this process.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from collections.abc import Callable

import numpy as np
from benchkit import made_by, publish
from threadpoolctl import threadpool_limits

from bendbench.algorithms.descent import corner_start
from bendbench.algorithms.linsolve import Factor, cholmod_available
from bendbench.algorithms.polish import quadratic
from bendbench.instances.sketch import full_size_layers


def _median(fn: Callable[[], object], repeats: int) -> float:
    out = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t)
    return statistics.median(out)


def main() -> int:
    """Time every backend on every sketch; print (and optionally write) a Markdown table."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--out")
    args = ap.parse_args()
    threadpool_limits(1)
    layers = full_size_layers()
    if not layers:
        print("benchmarks/linsolve.py: no sketches", file=sys.stderr)
        return 2
    backends = ["superlu"] + (["cholmod"] if cholmod_available() else [])
    head = " | ".join(f"{b} first (s) | {b} refactor (s) | {b} solve (s)" for b in backends)
    rows = [f"| sketch | free px | unknowns | nonzeros | {head} |",
            "|---|---:|---:|---:|" + "---:|" * (3 * len(backends))]
    for inst in layers:
        _, _, pr, pu = corner_start(inst)
        Q = quadratic(inst, pr, pu).Q
        b = np.ones(Q.shape[0])
        cells = []
        for name in backends:
            first = _median(lambda name=name, Q=Q: Factor(Q, name), args.repeats)
            f = Factor(Q, name)
            again = _median(lambda f=f, Q=Q: f.refactor(Q), args.repeats)
            solve = _median(lambda f=f, b=b: f.solve(b), args.repeats)
            cells.append(f"{first:.3f} | {again:.3f} | {solve:.3f}")
        rows.append(f"| {inst.name} | {inst.n_free} | {Q.shape[0]} | {Q.nnz} | "
                    + " | ".join(cells) + " |")
        print(rows[-1], file=sys.stderr, flush=True)
    text = "\n".join([
        "# Sparse SPD backends on the sketches' polish systems", "",
        f"{made_by()}, one BLAS thread. Medians over {args.repeats} repeats: "
        "first = a new factorisation (CHOLMOD: symbolic + numeric), refactor = the same "
        "pattern again (CHOLMOD: numeric only; SuperLU factors afresh), solve = one right "
        "side.", "", *rows, ""])
    return publish(text, args.out)


if __name__ == "__main__":
    raise SystemExit(main())
