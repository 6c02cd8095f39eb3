"""``bendbench bound``: prove a lower bound on min E_angle by decomposition; record it, merge it
into best.json. Its arguments (:func:`arguments`) and what it does (:func:`run`);
:mod:`bendbench.cli` dispatches to it."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from bendbench.commands.common import block_size, command_line, positive_int
from bendbench.ground.errors import FormatError
from bendbench.ground.instance import read_instance
from bendbench.ground.names import guard_outputs
from bendbench.harness import bounds
from bendbench.harness.provenance import new_run_id
from bendbench.harness.records import cell_key, encode, finite
from bendbench.harness.schedulers import open_scheduler
from bendbench.harness.suites import load_suite
from bendbench.runners.blocks import SOLVERS


def arguments(bd: argparse.ArgumentParser) -> None:
    """``bendbench bound``'s arguments."""
    bd.add_argument("instances", nargs="*", help="instance files (or --suite)")
    bd.add_argument("--suite", help="the instances of a suite (smoke, default, ... or a file)")
    bd.add_argument("--block", type=block_size, default=8,
                    help="block side B in pixels (default 8), or WxH: W wide, H high")
    bd.add_argument("--method", choices=list(bounds.METHODS), default="blocks",
                    help="fold: the fold bound alone (a second); blocks (default): the largest "
                    "of it, the plain block bound and the two combined; lagrange: then "
                    "supergradient steps on the copies' multipliers; lift: the fold bound and "
                    "min(B_sing, R_0), the singular faces' bound and the least energy without "
                    "one by branch and bound (no external solver); lift-blocks: that on each "
                    "block of --block, combined with the fold")
    bd.add_argument("--block-solver", choices=list(SOLVERS), default="auto",
                    help="exact solver of the blocks: auto (CPLEX where a block fits its "
                    "edition, else SCIP), cplex, scip")
    bd.add_argument("--block-time", type=float,
                    help="seconds per block solve (default 60; one block: the time limit)")
    bd.add_argument("--iterations", type=int, default=30, help="lagrange: steps at most")
    bd.add_argument("--step", type=float, default=0.1, help="lagrange: Polyak step factor")
    bd.add_argument("--time-limit", type=float, default=3600.0,
                    help="seconds per instance (default 3600)")
    bd.add_argument("--target-ratio", type=float, metavar="R",
                    help="lift: the bound sought, R in (0, 1] times the reference point's "
                    "E_angle: R_0 is searched no higher and the singular classes against it "
                    "(default: as high as the searches reach)")
    bd.add_argument("--start", help="a solution file joining the reference candidates")
    bd.add_argument("--start-dir", metavar="DIR",
                    help="a folder of NAME.best.json.gz points (as results/best-points): each "
                         "instance's, where there, joins its reference candidates")
    bd.add_argument("--min-free-pixels", type=int, help="leave out smaller instances")
    bd.add_argument("--max-free-pixels", type=int, help="leave out larger instances")
    bd.add_argument("--jobs", type=positive_int, default=1,
                    help="block solves at the same time; lift: processes for R_0 and the "
                    "singular classes at once")
    bd.add_argument("--coarse", type=positive_int, default=1, metavar="S",
                    help="lift: R_0 bounded through the S x S coarse grids of every S-th pixel "
                    "(S in [2, 8]; default 1: R_0's own search)")
    bd.add_argument("--coarse-classes", type=positive_int, default=1, metavar="S",
                    help="lift: the singular classes bounded through the S x S coarse grids "
                    "first, before their own searches (S in [2, 8]; default 1: their own "
                    "searches alone)")
    bd.add_argument("--scheduler", default="local", metavar="local|dask|ADDRESS",
                    help="where block solves run (as bench's --scheduler)")
    bd.add_argument("--out", default="results",
                    help="results folder: records/bounds-RUNID.jsonl and best.json")
    bd.add_argument("--resume", action="store_true",
                    help="leave out instances already bounded with these options in --out")
    bd.add_argument("--quiet", action="store_true", help="no progress lines")
    bd.add_argument("--json", action="store_true", help="print each record as JSON")


def run(args: argparse.Namespace) -> int:
    """Prove a lower bound on min E_angle by decomposition; record it, merge it into
    best.json."""
    opts = bounds.BoundOptions(block=args.block, method=args.method,
                               block_solver=args.block_solver, block_time=args.block_time,
                               iterations=args.iterations, step=args.step,
                               time_limit=args.time_limit,
                               target_ratio=args.target_ratio,
                               jobs=args.jobs if args.method == "lift" else 1,
                               coarse=args.coarse,
                               coarse_classes=args.coarse_classes).check()
    if bool(args.instances) == bool(args.suite):
        raise FormatError("give instance files or --suite, not both or neither", "instances")
    if args.start and len(args.instances or []) != 1:
        raise FormatError("a start goes with one instance file", "--start")
    if args.start and args.start_dir:
        raise FormatError("give --start or --start-dir, not both", "--start-dir")
    if args.start_dir and not Path(args.start_dir).is_dir():
        raise FormatError(f"{args.start_dir!r} is not a folder", "--start-dir")
    inputs: dict[str, str | None] = {f"instance {k + 1}": p
                                     for k, p in enumerate(args.instances or [])}
    inputs["--start"] = args.start
    guard_outputs({"--out (its best.json)": str(Path(args.out) / "best.json")}, inputs)
    specs: list[tuple[Any, str]] = []
    if args.suite:
        for spec in load_suite(args.suite).instances:
            specs.append((spec.load, spec.source))
    else:
        for path in args.instances:
            specs.append((lambda path=path: read_instance(path), f"file:{path}"))
    run_id = new_run_id()
    done = bounds.done_cells(args.out) if args.resume else set()
    cmd = command_line(args)
    with open_scheduler(args.scheduler, args.jobs) as sched:
        for load, source in specs:
            inst = load()
            if args.min_free_pixels is not None and inst.n_free < args.min_free_pixels:
                continue
            if args.max_free_pixels is not None and inst.n_free > args.max_free_pixels:
                continue
            given = {k: v for k, v in opts.as_dict().items() if k != "time_limit"}
            if cell_key(inst.name, bounds.SOLVER, None, given, opts.time_limit) in done:
                print(f"{inst.name}: already bounded in {args.out} (--resume)")
                continue
            start = bounds.start_from(inst, args.start, args.start_dir)
            progress = None if args.quiet else (lambda line: print(line, file=sys.stderr))
            res = bounds.bound(inst, opts, sched, start, progress)
            rec, sol = bounds.bound_record(inst, res, opts, run_id, source, cmd)
            path = bounds.record_bound(args.out, rec, run_id, sol, inst)
            print(encode(finite(rec)), end="") if args.json else print(
                f"{summary_line(rec)} -> {path}")
    return 0


def summary_line(rec: dict[str, Any]) -> str:
    """One line: instance, bound, E_angle and their ratio, the method, the time."""
    e, b = rec.get("E_angle"), rec.get("bound")
    ratio = "" if not e or b is None else f" ({b / e:.3f} of it)"
    bm = rec.get("bound_method") or {}
    blocks = "" if not bm.get("blocks") else (
        f", combined {bm.get('split_bound'):.6g}, blocks {bm.get('block_bound'):.6g} "
        f"({bm.get('blocks')} blocks, plain "
        f"{bm.get('plain_bound'):.6g}, {bm.get('iterations')} iterations, "
        + json.dumps(bm.get("block_statuses")) + ")")
    if bm.get("method") == "lift" and bm.get("lifted_bound") is not None:
        blocks = (f", B_sing {bm.get('singular_bound'):.6g}, R_0 {bm.get('lifted_bound'):.6g} "
                  f"({bm.get('lift_nodes')} nodes, "
                  f"{'closed' if bm.get('lift_complete') else 'open'})")
    return (f"{rec['instance']}: bound {b:.6g} on min E_angle, E_angle {e:.6g}{ratio}; "
            f"{bm.get('method')}: fold {bm.get('fold_bound'):.6g}{blocks}; "
            f"{rec.get('total_s', 0):.0f} s")
