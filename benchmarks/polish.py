"""Time the polish QP methods against each other on synthetic grids.

Usage: python benchmarks/polish.py [--sizes 16 64 256 512] [--repeats 3] [--highs-up-to 64]
       [--lbfgs-up-to 256] [--out FILE.md]

For each size N: the ``mixed`` N x N instance (seed 1), jumps p = 0 on every edge except a
seeded 2% of edges set to +-1 (so the field has singularities). Each method starts from
alpha = pi/4, beta = 0 and stops at a projected-gradient infinity norm of 1e-8 (or its own
cap); reported are the median wall seconds over the repeats, the final E_angle, its excess
over the best E_angle any method reached, and whether the method met the tolerance.
"""

from __future__ import annotations

import argparse
import platform
import statistics
import sys

import numpy as np
from benchkit import publish

from bendbench.algorithms.polish import polish
from bendbench.ground.instance import Instance
from bendbench.instances import generate


def jumps(inst: Instance, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """p = 0 except 2% of the edges at +-1."""
    out = []
    for e in (inst.right_edges, inst.up_edges):
        u = rng.random(e.shape)
        p = np.where(u < 0.01, -1, np.where(u < 0.02, 1, 0))
        out.append(np.where(e, p, 0))
    return out[0], out[1]


def main() -> int:
    """Run the comparison and print (and optionally write) a Markdown table."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[16, 64, 256, 512])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--highs-up-to", type=int, default=64)
    ap.add_argument("--lbfgs-up-to", type=int, default=256)
    ap.add_argument("--out")
    args = ap.parse_args()
    rows = []
    for n in args.sizes:
        inst = generate("mixed", n, seed=1)
        pr, pu = jumps(inst, np.random.default_rng(n))
        methods = ["gpcg"]
        if n <= args.lbfgs_up_to:
            methods += ["nlopt_lbfgs", "scipy_lbfgsb"]
        if n <= args.highs_up_to:
            methods.append("highs")
        results = {}
        for m in methods:
            times, last = [], None
            reps = 1 if m == "highs" else args.repeats
            for _ in range(reps):
                last = polish(inst, pr, pu, method=m, time_limit=120.0, max_iter=20000)
                times.append(last.seconds)
            assert last is not None
            results[m] = (statistics.median(times), last, reps)
            print(n, m, results[m][0], last.energy, file=sys.stderr, flush=True)
        best = min(r[1].energy for r in results.values())
        for m, (t, r, reps) in results.items():
            rows.append((n, inst.n_free, m, t, reps, r.energy, r.energy - best, r.converged))
    lines = [
        "# Polish QP: methods compared",
        "",
        f"Made by `python benchmarks/polish.py --sizes {' '.join(map(str, args.sizes))} "
        f"--repeats {args.repeats} --highs-up-to {args.highs_up_to} --lbfgs-up-to "
        f"{args.lbfgs_up_to}` on {platform.machine()}, Python {platform.python_version()}. "
        "HiGHS runs once per size with a 120 s limit; the others use the median of the "
        "repeats. `excess` is E_angle minus the best E_angle of any method on that grid.",
        "",
        "| grid | free pixels | method | time (s) | runs | E_angle | excess | converged |",
        "| --- | ---: | --- | ---: | ---: | ---: | ---: | --- |",
    ]
    for n, free, m, t, reps, e, ex, ok in rows:
        lines.append(f"| {n}x{n} | {free} | {m} | {t:.3f} | {reps} | {e:.9g} | {ex:.2e} | "
                     f"{'yes' if ok else 'no'} |")
    text = "\n".join(lines) + "\n"
    return publish(text, args.out)


if __name__ == "__main__":
    sys.exit(main())
