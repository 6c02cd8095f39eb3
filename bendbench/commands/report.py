"""``bendbench report``: tables and plots from the records in a bench output folder. Its arguments
(:func:`arguments`) and what it does (:func:`run`); :mod:`bendbench.cli` dispatches to it."""

from __future__ import annotations

import argparse
from pathlib import Path

from bendbench.commands.common import command_line
from bendbench.harness.report import methods_text, report


def arguments(r: argparse.ArgumentParser) -> None:
    """``bendbench report``'s arguments."""
    r.add_argument("--out", default="results", help="bench output folder (default: results)")
    r.add_argument("--records", nargs="+", help="record files (default: OUT/records/*.jsonl)")
    r.add_argument("--no-plots", action="store_true",
                   help="tables only (the site's pages without pictures)")
    r.add_argument("--no-site", action="store_true", help="no results site (OUT/site/)")
    r.add_argument("--collection", metavar="DIR",
                   help="a model collection (bendbench export-collection) whose model files "
                   "the instance pages link to")


def run(args: argparse.Namespace) -> int:
    """Tables and plots from the records in a bench output folder."""
    files = [Path(f) for f in args.records] if args.records else None
    written = report(args.out, files, command=command_line(args), plots=not args.no_plots,
                     site=not args.no_site, collection=args.collection)
    print(methods_text(args.out))
    print(f"report: {written['summary.md']}")
    return 0
