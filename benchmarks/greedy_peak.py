"""Peak resident memory and seconds of one greedy run on a generated ``mixed`` grid, in a fresh
process (one BLAS thread): what greedy alone needs, without the other baselines that
``benchmarks/scale.py`` runs in the same child.

Usage: python benchmarks/greedy_peak.py [--size 512] [--time-limit 60] [--exact reuse|fresh]

With a time limit greedy stops after the rounds that fit and rounds the rest at once, but it
still makes its largest exact solves (the label map's whole system first, the whole system
last), so a short limit measures the peak of a full run's largest factorisations.
"""

from __future__ import annotations

import argparse
import resource
import time

from threadpoolctl import threadpool_limits


def main() -> int:
    """Run greedy once; print seconds, rounds and the process's peak resident MiB."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", type=int, default=512)
    ap.add_argument("--time-limit", type=float, default=60.0)
    ap.add_argument("--exact", default="reuse", choices=["reuse", "fresh"])
    args = ap.parse_args()
    threadpool_limits(1)
    from bendbench.algorithms.greedy import greedy
    from bendbench.instances import generate

    inst = generate("mixed", args.size, seed=1)
    t = time.perf_counter()
    _, _, _, _, st = greedy(inst, update="faithful", exact=args.exact,
                            time_limit=args.time_limit)
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(f"{inst.name}: {inst.n_free} free pixels, faithful greedy ({args.exact}) "
          f"{time.perf_counter() - t:.1f} s, {st['rounds']} rounds"
          f"{' (rushed)' if st['rushed'] else ''}, peak {peak:.0f} MiB")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
