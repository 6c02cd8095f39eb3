"""Greedy's modes side by side: BendFields' algorithm (faithful), its literal update cascade,
and the fast modes, on the library instances and the real sketches.

Usage: python benchmarks/greedy_faithful.py [--sizes 32 64 128 256] [--no-sketches]
       [--modes faithful cascade local ...] [--only NAME ...] [--time-limit 3600]
       [--out FILE.md]

``faithful-fresh`` is faithful with a new symbolic analysis for every exact solve (the path
before the analysis was kept across rounds: same points, the seconds compare the two);
``faithful-noise9`` / ``faithful-noise6`` run faithful on theta perturbed by 1e-9 / 1e-6 rad
(MODES); ``faithful-b4`` / ``faithful-b16`` stitch edges of energy 4 / 16 per round instead of
BendFields' 1 (fewer rounds).

Each (instance, mode) runs once in a fresh child process with one BLAS thread: the greedy
rounding (``bendbench.algorithms.greedy.greedy`` with the mode's options), then the polish of
its jumps from its angles (the harness's polish). The table gives the rounding's seconds, its
rounds, the raw E_angle of its own field, the polished E_angle, the polish's seconds, and the
ratio of the polished E_angle to the faithful mode's (the first mode named). Greedy is
deterministic: one run per cell. Seconds measured in one run, so ratios of times compare
modes on the same machine state.
"""

from __future__ import annotations

import argparse
import math
import multiprocessing as mp
import os
import statistics
import sys
import time
from typing import Any

from benchkit import made_by, publish

from bendbench.ground.instance import Instance, read_instance
from bendbench.instances.library import LIBRARY, LIBRARY_DIR, spec_name

#: Modes by name: keyword arguments of ``greedy``; ``noise`` (not an argument) runs greedy on
#: the instance with theta + noise * N(0, 1) (radians, a fixed seed) and scores its jumps on
#: the instance itself: how far faithful's own result moves under a perturbation far below
#: any sketch's precision.
MODES: dict[str, dict[str, Any]] = {
    "faithful": {"update": "faithful"},
    "faithful-fresh": {"update": "faithful", "exact": "fresh"},
    "faithful-noise9": {"update": "faithful", "noise": 1e-9},
    "faithful-noise6": {"update": "faithful", "noise": 1e-6},
    "faithful-b4": {"update": "faithful", "budget": 4.0},
    "faithful-b16": {"update": "faithful", "budget": 16.0},
    "cascade": {"update": "cascade"},
    "window": {"update": "window"},
    "window8": {"update": "window", "radius": 8},
    "window32": {"update": "window", "radius": 32},
    "local": {"update": "local"},
    "full": {"update": "full"},
}


def _child(inst: Instance, mode: str, limit: float, conn: Any) -> None:
    from threadpoolctl import threadpool_limits

    threadpool_limits(1)
    from bendbench.algorithms.greedy import greedy
    from bendbench.algorithms.polish import polish
    from bendbench.ground.energy import energy

    opts = dict(MODES[mode])
    noise = float(opts.pop("noise", 0.0))
    run_on = inst
    if noise:
        import dataclasses

        import numpy as np

        rng = np.random.default_rng(1)
        run_on = dataclasses.replace(inst, theta=inst.theta + noise * rng.standard_normal(
            inst.theta.size))
    t = time.perf_counter()
    a, b, pr, pu, st = greedy(run_on, time_limit=limit, **opts)
    out: dict[str, Any] = {"greedy_s": time.perf_counter() - t, "rounds": st["rounds"],
                           "rushed": st["rushed"],
                           "raw_E": energy(inst, a, b, pr, pu).E_angle}
    pol = polish(inst, pr, pu, start=(a, b))
    out["polish_s"] = pol.seconds
    out["E"] = energy(inst, pol.alpha, pol.beta, pr, pu).E_angle
    conn.send(out)
    conn.close()


def run(inst: Instance, mode: str, limit: float) -> dict[str, Any]:
    """One greedy run and its polish in a fresh spawned child."""
    ctx = mp.get_context("spawn")
    parent, child = ctx.Pipe(duplex=False)
    p = ctx.Process(target=_child, args=(inst, mode, limit, child))
    p.start()
    child.close()
    out = parent.recv()
    p.join()
    return out


def instances(sizes: list[int], sketches: bool) -> list[Instance]:
    """The library instances of the given widths, then every real sketch at full size."""
    insts = [read_instance(LIBRARY_DIR / f"{spec_name(s)}.json") for s in LIBRARY
             if s["width"] in sizes]
    if sketches:
        from bendbench.instances.sketch import full_size_layers

        insts += full_size_layers()
    return insts


def main() -> int:
    """Run every mode on every instance; print (and optionally write) a Markdown table."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[32, 64, 128, 256])
    ap.add_argument("--no-sketches", action="store_true")
    ap.add_argument("--only", nargs="+", metavar="NAME",
                    help="run only the instances of these names (library names or sketch-...)")
    ap.add_argument("--modes", nargs="+", default=["faithful", "window", "local", "cascade"],
                    choices=sorted(MODES))
    ap.add_argument("--time-limit", type=float, default=3600.0,
                    help="seconds a greedy run may take before it rounds the rest at once")
    ap.add_argument("--out")
    args = ap.parse_args()
    for var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ[var] = "1"
    modes = args.modes
    head = " | ".join(f"{m} s | {m} rounds | {m} raw E | {m} E | {m} polish s"
                      + ("" if k == 0 else f" | {m} / {modes[0]}")
                      for k, m in enumerate(modes))
    rows = [f"| instance | free px | {head} |",
            "|---|---:|" + "|".join(["---:"] * (5 * len(modes) + len(modes) - 1)) + "|"]
    ratios: dict[str, list[float]] = {m: [] for m in modes[1:]}
    speed: dict[str, list[float]] = {m: [] for m in modes[1:]}
    for inst in instances(args.sizes, not args.no_sketches):
        if args.only and inst.name not in args.only:
            continue
        res = {m: run(inst, m, args.time_limit) for m in modes}
        base = res[modes[0]]
        cells = []
        for k, m in enumerate(modes):
            r = res[m]
            cell = (f"{r['greedy_s']:.1f} | {r['rounds']}{' (rushed)' if r['rushed'] else ''}"
                    f" | {r['raw_E']:.5g} | {r['E']:.5g} | {r['polish_s']:.2f}")
            if k:
                ok = base["E"] > 1e-9
                ratio = r["E"] / base["E"] if ok else math.nan
                if ok:
                    ratios[m].append(ratio)
                    speed[m].append(base["greedy_s"] / r["greedy_s"])
                cell += f" | {ratio:.3f}" if ok else " | -"
            cells.append(cell)
        rows.append(f"| {inst.name} | {inst.n_free} | " + " | ".join(cells) + " |")
        print(rows[-1], file=sys.stderr, flush=True)

    def gmean(v: list[float]) -> float:
        return math.exp(statistics.fmean(math.log(x) for x in v)) if v else math.nan

    summary = [f"- {m}: polished E_angle / {modes[0]}'s: geometric mean {gmean(ratios[m]):.3f}"
               f", max {max(ratios[m], default=math.nan):.3f}; {modes[0]}'s seconds / {m}'s: "
               f"geometric mean {gmean(speed[m]):.2f}" for m in modes[1:]]
    text = "\n".join([
        "# Greedy: BendFields' algorithm and the fast modes", "",
        f"{made_by()}. One run per cell in a fresh child (one BLAS thread); "
        "s = seconds of the rounding alone; raw E = E_angle of greedy's own field; E = "
        "E_angle after the polish of its jumps (polish s its seconds); the ratio is the "
        f"polished E_angle over {modes[0]}'s (left out where that is below 1e-9).",
        "", *summary, "", *rows, ""])
    return publish(text, args.out)


if __name__ == "__main__":
    raise SystemExit(main())
