"""``bendbench bench-collection``: solve a collection's files, check and re-score the points,
write its reference values. Its arguments (:func:`arguments`) and what it does (:func:`run`);
:mod:`bendbench.cli` dispatches to it."""

from __future__ import annotations

import argparse
import sys

from bendbench.ground.errors import FormatError
from bendbench.harness import collection_bench
from bendbench.models import FORMULATIONS
from bendbench.runners.model_files import FILE_SOLVERS, FileLimits


def arguments(c: argparse.ArgumentParser) -> None:
    """``bendbench bench-collection``'s arguments."""
    c.add_argument("directory", help="the collection folder (bendbench export-collection)")
    c.add_argument("--solvers", help=f"comma-separated, among {', '.join(FILE_SOLVERS)} "
                   "(default: every one that runs here but the project's own lift, "
                   "which runs when named, with limits of its own)")
    c.add_argument("--nodes", type=int, default=collection_bench.DEFAULT_NODES,
                   help="branch-and-bound nodes per solve: the deterministic limit")
    c.add_argument("--seconds", type=float, default=collection_bench.DEFAULT_SECONDS,
                   help="wall-clock cap per solve (a solve it ends is not repeatable)")
    c.add_argument("--max-free-pixels", type=int, help="solve no larger model")
    c.add_argument("--formulations", nargs="+", metavar="NAME",
                   help="solve the models of these formulations only")
    c.add_argument("--models", nargs="+", metavar="PATTERN",
                   help="solve the models whose name matches one of these shell patterns only "
                   "(quote them: 'arcs-8-*_milp_*')")
    c.add_argument("--open-only", action="store_true",
                   help="solve only the models the manifest does not hold proven (not =opt=)")
    c.add_argument("--jobs", type=int, default=1, help="solves at a time")
    c.add_argument("--kept-only", action="store_true",
                   help="solve nothing: the reference values from the answers kept (under any "
                   "limits), each checked again")
    c.add_argument("--quiet", action="store_true", help="no line per solve")


def run(args: argparse.Namespace) -> int:
    """Solve a collection's files, check and re-score the points, write its reference values."""
    if args.nodes < 1 or not 0 < args.seconds <= 86400 or args.jobs < 1:
        raise FormatError("--nodes and --jobs must be at least 1, --seconds in (0, 86400]",
                          "bench-collection")
    if args.formulations:
        bad = [f for f in args.formulations if f not in FORMULATIONS]
        if bad:
            raise FormatError(f"unknown formulation {bad[0]!r}; known: "
                              f"{', '.join(FORMULATIONS)}", "--formulations")
    solvers = [s.strip() for s in args.solvers.split(",") if s.strip()] if args.solvers \
        else None
    out = collection_bench.bench_collection(
        args.directory, solvers, FileLimits(args.nodes, args.seconds), args.max_free_pixels,
        args.jobs, None if args.quiet else (lambda line: print(line, file=sys.stderr)),
        solve=not args.kept_only, formulations=args.formulations, models=args.models,
        open_only=args.open_only)
    counts = ", ".join(f"{n} {k}" for k, n in sorted(out.statuses.items()))
    print(f"{args.directory}/collection.solu: {counts} models; {out.ran} solves run, "
          f"{out.kept} kept from before" + (f", {out.unsolved} not run" if out.unsolved else "")
          + (f", {out.over_limits} over a free edition's size limit" if out.over_limits
             else "")
          + (f", {out.shared} valued by a sibling model's point" if out.shared else "")
          + (f", {out.twins} by a twin model's" if out.twins else "")
          + f"; {out.seconds:.1f} s")
    for c in out.contradictions:
        print(f"note: not used: {c}", file=sys.stderr)
    return 0
