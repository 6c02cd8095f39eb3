"""Greedy rounding: local update against a full re-solve after every round.

Usage: python benchmarks/greedy_update.py [--sizes 32 64] [--radii 8 16 24] [--repeats 3]
       [--out FILE.md]

For every library instance of the given sizes: the greedy rounding with ``update="full"`` and
with ``update="local"`` at each radius; wall seconds (median over the repeats; greedy is
deterministic, so the energies do not vary) and the polished E_angle of its jumps.
"""

from __future__ import annotations

import argparse
import math
import platform
import statistics
import sys
import time

from benchkit import publish

from bendbench.algorithms.greedy import greedy
from bendbench.algorithms.polish import polish
from bendbench.ground.energy import energy
from bendbench.ground.instance import read_instance
from bendbench.instances.library import LIBRARY, LIBRARY_DIR, spec_name


def main() -> int:
    """Run the comparison; print (and optionally write) a Markdown table."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[32, 64])
    ap.add_argument("--radii", type=int, nargs="+", default=[8, 16, 24])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--out")
    args = ap.parse_args()
    variants = [("full", 0)] + [("local", r) for r in args.radii]
    names = [spec_name(s) for s in LIBRARY if s["width"] in args.sizes]
    head = " | ".join(f"{u}{'' if u == 'full' else f' r={r}'} s | E" for u, r in variants)
    rows = [f"| instance | {head} |", "|---|" + "---:|---:|" * len(variants)]
    ratios: dict[tuple[str, int], list[float]] = {v: [] for v in variants[1:]}
    speed: dict[tuple[str, int], list[float]] = {v: [] for v in variants[1:]}
    for name in names:
        inst = read_instance(LIBRARY_DIR / f"{name}.json")
        cells, base = [], None
        for upd, r in variants:
            times = []
            for _ in range(args.repeats):
                t = time.perf_counter()
                a, b, pr, pu, _ = greedy(inst, update=upd, radius=r or 16)
                times.append(time.perf_counter() - t)
            pol = polish(inst, pr, pu, start=(a, b))
            e = energy(inst, pol.alpha, pol.beta, pr, pu).E_angle
            t_med = statistics.median(times)
            if base is None:
                base = (t_med, e)
            elif base[1] > 1e-9:
                ratios[(upd, r)].append(e / base[1])
                speed[(upd, r)].append(base[0] / t_med)
            cells.append(f"{t_med:.2f} | {e:.4f}")
            print(name, upd, r, t_med, e, file=sys.stderr, flush=True)
        rows.append(f"| {name} | " + " | ".join(cells) + " |")

    def gmean(v: list[float]) -> float:
        return math.exp(statistics.fmean(math.log(x) for x in v)) if v else math.nan

    summary = [f"- local r={r}: geometric mean of E_angle(local) / E_angle(full) "
               f"{gmean(ratios[(u, r)]):.3f} (min {min(ratios[(u, r)], default=math.nan):.3f}, "
               f"max {max(ratios[(u, r)], default=math.nan):.3f}); geometric mean speed-up "
               f"{gmean(speed[(u, r)]):.1f}x" for u, r in variants[1:]]
    text = "\n".join([
        "# Greedy rounding: local update against a full re-solve",
        "",
        f"Made by `python benchmarks/greedy_update.py --sizes {' '.join(map(str, args.sizes))} "
        f"--radii {' '.join(map(str, args.radii))} --repeats {args.repeats}` on "
        f"{platform.machine()}, Python {platform.python_version()}. Seconds are medians over "
        "the repeats of the rounding alone; E is the polished E_angle of its jumps. Instances "
        "with E = 0 (parallel lines) are left out of the ratios.",
        "", *summary, "", *rows, ""])
    return publish(text, args.out)


if __name__ == "__main__":
    raise SystemExit(main())
