"""``bendbench bench``: run a suite's missing cells, then write the report. Its arguments
(:func:`arguments`) and what it does (:func:`run`); :mod:`bendbench.cli` dispatches to it."""

from __future__ import annotations

import argparse

from bendbench.commands.common import command_line, positive_int
from bendbench.ground.options import seconds
from bendbench.harness.bench import run_suite
from bendbench.harness.report import guard_report_outputs, methods_text, report
from bendbench.harness.suites import load_suite


def arguments(b: argparse.ArgumentParser) -> None:
    """``bendbench bench``'s arguments."""
    b.add_argument("--suite", required=True, help="smoke, default, full, or a suite file")
    b.add_argument("--solvers", nargs="+", help="only these solvers / baselines")
    b.add_argument("--formulations", nargs="+", help="only these formulations")
    b.add_argument("--time-limit", type=float, help="seconds per cell (default: the suite's)")
    b.add_argument("--jobs", type=positive_int, default=1,
                   help="cells run at the same time (local), or the workers of --scheduler dask")
    b.add_argument("--scheduler", default="local", metavar="local|dask|ADDRESS",
                   help="where cells run: here (default), a new Dask LocalCluster, or the "
                   "Dask scheduler at ADDRESS (tcp://HOST:8786)")
    b.add_argument("--threads", type=positive_int, default=1,
                   help="solver (and BLAS) threads per cell (default 1)")
    b.add_argument("--out", default="results", help="output folder (default: results)")
    b.add_argument("--resume", action="store_true",
                   help="continue the newest run of the suite in --out: only missing cells")
    b.add_argument("--quiet", action="store_true", help="no progress bar")
    b.add_argument("--no-plots", action="store_true",
                   help="tables only (the site's pages without pictures)")
    b.add_argument("--no-site", action="store_true", help="no results site (OUT/site/)")


def run(args: argparse.Namespace) -> int:
    """Run a suite's missing cells, then write the report."""
    suite = load_suite(args.suite)
    guard_report_outputs(args.out, dict(suite.inputs()))
    cmd = command_line(args)
    limit = None if args.time_limit is None else seconds(args.time_limit, "--time-limit")
    s = run_suite(suite, args.out, jobs=args.jobs, solvers=args.solvers,
                  formulations=args.formulations, time_limit=limit,
                  resume=args.resume, quiet=args.quiet, command=cmd,
                  scheduler=args.scheduler, threads=args.threads)
    print(f"{suite.name}: {s.to_run} cell(s) run ({s.done} verified, {s.skipped} skipped, "
          f"{s.failed} failed) on {s.scheduler}, {s.resumed} already done; records "
          f"{s.records_path}")
    written = report(args.out, command=cmd, plots=not args.no_plots, site=not args.no_site)
    print(methods_text(args.out))
    print(f"report: {written['summary.md']}")
    return 0
