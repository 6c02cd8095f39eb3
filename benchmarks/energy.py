"""Time the energy evaluation and the solution file round trip on synthetic grids.

Usage: python benchmarks/energy.py [--sizes 64 128 256 512] [--repeats 7] [--out FILE.md]

For each size N it generates the ``mixed`` N x N instance (seed 1, full mask), a random point
in the box with jumps in {-1, 0, 1}, and reports the median over repeats of: one call of
``bendbench.ground.energy.energy``; writing the solution file; reading it back (strict validation).
"""

from __future__ import annotations

import argparse
import platform
import statistics
import sys
import tempfile
import time
from collections.abc import Callable
from functools import partial
from pathlib import Path

import numpy as np
from benchkit import publish

from bendbench.ground.energy import energy
from bendbench.ground.solution import Solution, read_solution
from bendbench.instances import generate


def median_time(fn: Callable[[], object], repeats: int) -> float:
    """Median wall seconds of ``fn()`` over ``repeats`` calls (after one warm-up call)."""
    fn()
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return statistics.median(times)


def main() -> int:
    """Run the timings and print (and optionally write) a Markdown table."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[64, 128, 256, 512])
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--out", help="write the table to this Markdown file")
    args = ap.parse_args()
    rng = np.random.default_rng(0)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for n in args.sizes:
            inst = generate("mixed", n, seed=1)
            H, W = inst.height, inst.width
            alpha = rng.uniform(0, np.pi / 2, (H, W))
            beta = rng.uniform(-np.pi / 4, np.pi / 4, (H, W))
            pr = rng.integers(-1, 2, (H, W - 1))
            pu = rng.integers(-1, 2, (H - 1, W))
            sol = Solution(inst.name, alpha, beta, pr, pu)
            path = Path(tmp) / f"{n}.json"
            few = max(3, args.repeats // 2)
            t_energy = median_time(partial(energy, inst, alpha, beta, pr, pu), args.repeats)
            t_write = median_time(partial(sol.write, path, inst), few)
            t_read = median_time(partial(read_solution, path, inst), few)
            rows.append((n, inst.n_free, inst.n_edges, t_energy, t_write, t_read))
    lines = [
        "# Energy evaluation and solution file timings",
        "",
        f"Made by `python benchmarks/energy.py --sizes {' '.join(map(str, args.sizes))} "
        f"--repeats {args.repeats}` (median of repeats, wall seconds) on "
        f"{platform.machine()}, Python {platform.python_version()}, numpy {np.__version__}.",
        "",
        "| grid | free pixels | edges | energy (s) | write solution (s) | read solution (s) |",
        "| --- | ---: | ---: | ---: | ---: | ---: |",
    ]
    for n, free, edges, te, tw, tr in rows:
        lines.append(f"| {n}x{n} | {free} | {edges} | {te:.4f} | {tw:.3f} | {tr:.3f} |")
    text = "\n".join(lines) + "\n"
    return publish(text, args.out)


if __name__ == "__main__":
    sys.exit(main())
