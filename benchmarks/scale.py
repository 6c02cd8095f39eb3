"""Scale: Pyomo against the vectorised builder, and the baselines and polish at real size.

Usage: python benchmarks/scale.py [--sizes 32 64 128 256 512] [--pyomo-up-to 128]
       [--repeats 3] [--greedy-limit 1200] [--no-sketches] [--out FILE.md]

Part 1, for ``mixed`` N x N synthetic instances (seed 1) and ``milp`` (hull, tight jumps): the
wall seconds to build the model and write it as .mps, by Pyomo and by the vectorised builder
(``models/arrays.py``, HiGHS's writer), their ratio measured in the same run, and the file sizes.
Part 2, for the same grids and every real sketch in ``instances/sketches`` at full resolution:
greedy, smooth_complex and the polish of greedy's jumps (GPCG), seconds and E_angle, and the
peak resident memory of a child process running the three (VmHWM). Times are medians
over the repeats (part 2 runs once per instance when the instance has more than 20000 pixels).
Greedy gets ``--greedy-limit`` seconds, as the runner's time limit: past it the remaining edges
are rounded at once ("rushed" in the table). The children run with one BLAS thread, so that two
measurements on a 2-core machine do not fight over cores.
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import os
import resource
import statistics
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from benchkit import made_by, publish

from bendbench.ground.instance import Instance
from bendbench.instances import generate

OPTS = {"mccormick": "hull", "jump_bounds": "tight"}


def _median_time(fn: Any, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return statistics.median(times)


def builders(inst: Instance, repeats: int, pyomo: bool) -> dict[str, Any]:
    """Build + write seconds and file sizes of the MILP by Pyomo and by the array builder."""
    from bendbench.models import get_formulation
    from bendbench.models.arrays import build
    from bendbench.models.common import make, resolve_options
    from bendbench.models.handover import write
    from bendbench.models.writer import dump_meta, write_model

    out: dict[str, Any] = {}
    with tempfile.TemporaryDirectory() as tmp:
        pa = Path(tmp) / "arrays.mps"
        out["arrays_s"] = _median_time(lambda: write(build(inst, "milp", **OPTS), inst, "mps",
                                                     pa), repeats)
        out["arrays_mb"] = pa.stat().st_size / 1e6
        if pyomo:
            f = get_formulation("milp")
            o = resolve_options(f, OPTS)
            pp = Path(tmp) / "pyomo.mps"
            out["pyomo_s"] = _median_time(
                lambda: write_model(make(f, inst, o), f, "mps", pp, dump_meta(inst, f, o)),
                repeats)
            out["pyomo_mb"] = pp.stat().st_size / 1e6
    return out


def peak_mib() -> float:
    """This process's peak resident memory (MiB): VmHWM, which starts afresh at exec (a spawned
    child's ``ru_maxrss`` would carry its parent's peak over the fork)."""
    with open("/proc/self/status") as fh:
        for line in fh:
            if line.startswith("VmHWM:"):
                return int(line.split()[1]) / 1024
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def _baselines_child(inst: Instance, greedy_limit: float, conn: Any) -> None:
    from bendbench.algorithms.complex_field import smooth_complex
    from bendbench.algorithms.greedy import greedy
    from bendbench.algorithms.polish import polish
    from bendbench.ground.energy import energy

    r: dict[str, Any] = {}
    t = time.perf_counter()
    a, b, pr, pu, st = greedy(inst, time_limit=greedy_limit)
    r["greedy_s"] = time.perf_counter() - t
    pol = polish(inst, pr, pu, start=(a, b))
    r["polish_s"], r["polish_it"] = pol.seconds, pol.iterations
    r["polish_converged"] = pol.converged
    r["greedy_E"] = energy(inst, pol.alpha, pol.beta, pr, pu).E_angle
    # the same QP from the default start (alpha = pi/4, beta = 0): the polish's own speed
    # (greedy's faithful mode ends at this QP's optimum, so the warm polish only confirms it)
    cold = polish(inst, pr, pu)
    r["cold_polish_s"], r["cold_polish_it"] = cold.seconds, cold.iterations
    t = time.perf_counter()
    sa, sb, spr, spu = smooth_complex(inst)
    r["smooth_s"] = time.perf_counter() - t
    sp = polish(inst, spr, spu, start=(sa, sb))
    r["smooth_polish_s"], r["smooth_polish_it"] = sp.seconds, sp.iterations
    r["smooth_converged"] = sp.converged
    r["smooth_E"] = energy(inst, sp.alpha, sp.beta, spr, spu).E_angle
    r["rounds"], r["rushed"] = st["rounds"], st["rushed"]
    r["peak_mib"] = peak_mib()
    conn.send(r)
    conn.close()


def baselines(inst: Instance, greedy_limit: float) -> dict[str, Any]:
    """Greedy, its polish and smooth_complex in a fresh child (its peak memory is theirs)."""
    ctx = mp.get_context("spawn")
    parent, child = ctx.Pipe(duplex=False)
    p = ctx.Process(target=_baselines_child, args=(inst, greedy_limit, child))
    p.start()
    child.close()
    out = parent.recv()
    p.join()
    return out


def main() -> int:
    """Run both parts; print (and optionally write) the Markdown tables."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[32, 64, 128, 256, 512])
    ap.add_argument("--pyomo-up-to", type=int, default=128)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--greedy-limit", type=float, default=1200.0,
                    help="seconds greedy may take before it rounds the rest at once")
    ap.add_argument("--no-sketches", action="store_true")
    ap.add_argument("--out")
    args = ap.parse_args()
    for var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ[var] = "1"  # inherited by the spawned children
    insts = [generate("mixed", n, seed=1) for n in args.sizes]
    rows1 = ["| grid | free pixels | Pyomo build+write (s) | arrays build+write (s) | ratio | "
             "Pyomo .mps (MB) | arrays .mps (MB) |", "|---|---:|---:|---:|---:|---:|---:|"]
    for inst in insts:
        b = builders(inst, args.repeats, inst.width <= args.pyomo_up_to)
        ratio = b["pyomo_s"] / b["arrays_s"] if "pyomo_s" in b else None
        py_s = f"{b['pyomo_s']:.2f}" if "pyomo_s" in b else "-"
        py_mb = f"{b['pyomo_mb']:.1f}" if "pyomo_mb" in b else "-"
        rows1.append(f"| {inst.name} | {inst.n_free} | {py_s} | {b['arrays_s']:.3f} | "
                     f"{'-' if ratio is None else f'{ratio:.1f}'} | {py_mb} | "
                     f"{b['arrays_mb']:.1f} |")
        print(rows1[-1], file=sys.stderr, flush=True)
    sk: list[Instance] = []
    if not args.no_sketches:
        from bendbench.instances.sketch import full_size_layers

        sk = full_size_layers()
    rows2 = ["| instance | free pixels | greedy (s) | rounds | polish (s) | polish iterations | "
             "cold polish (s) | greedy E_angle | smooth_complex (s) | its polish (s) | "
             "smooth_complex E_angle | peak MiB |",
             "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for inst in insts + sk:
        reps = 1 if inst.n_free > 20000 else args.repeats
        runs = [baselines(inst, args.greedy_limit) for _ in range(reps)]
        med = {k: statistics.median(r[k] for r in runs) for k in
               ("greedy_s", "polish_s", "cold_polish_s", "smooth_s", "smooth_polish_s",
                "peak_mib")}
        r = runs[0]
        flag = lambda ok: "" if ok else " (not converged)"  # noqa: E731
        rows2.append(f"| {inst.name} | {inst.n_free} | {med['greedy_s']:.2f} | {r['rounds']}"
                     f"{' (rushed)' if r['rushed'] else ''} | {med['polish_s']:.2f} | "
                     f"{r['polish_it']}{flag(r['polish_converged'])} | "
                     f"{med['cold_polish_s']:.2f} | {r['greedy_E']:.6g} | "
                     f"{med['smooth_s']:.2f} | {med['smooth_polish_s']:.2f}"
                     f"{flag(r['smooth_converged'])} | {r['smooth_E']:.6g} | "
                     f"{med['peak_mib']:.0f} |")
        print(rows2[-1], file=sys.stderr, flush=True)
    text = "\n".join([
        "# Scale: model building, baselines and polish at real size", "",
        f"{made_by()}. Part 1: `milp` (hull, tight jumps) built and written as "
        ".mps, median seconds over the repeats; ratio = Pyomo / arrays in the same run; - where "
        "Pyomo was not run (above --pyomo-up-to). Part 2: one child process per run (one BLAS "
        "thread) runs greedy (limit "
        f"{args.greedy_limit:g} s), the polish of its jumps from its angles (GPCG, projected "
        "gradient 1e-8; cold polish: the same QP from alpha = pi/4, beta = 0), smooth_complex "
        "and the polish of its jumps; medians over the repeats "
        "(one run above 20000 pixels); E_angle after the polish; peak MiB is that child's "
        "maximum resident memory, imports included.", "", "## Building and writing the MILP",
        "", *rows1, "",
        "## Baselines and polish", "", *rows2, ""])
    return publish(text, args.out)


if __name__ == "__main__":
    raise SystemExit(main())
