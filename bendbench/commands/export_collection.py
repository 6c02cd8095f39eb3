"""``bendbench export-collection``: write every model of a suite, with column maps and a manifest,
into a folder. Its arguments (:func:`arguments`) and what it does (:func:`run`);
:mod:`bendbench.cli` dispatches to it."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from bendbench.ground.colmap import FILE_FORMATS
from bendbench.ground.errors import FormatError
from bendbench.ground.names import guard_outputs, guard_trees
from bendbench.harness import collection
from bendbench.harness.suites import suite_path
from bendbench.models.export import BUILDERS


def arguments(c: argparse.ArgumentParser) -> None:
    """``bendbench export-collection``'s arguments."""
    c.add_argument("--suite", required=True, help="smoke, default, full, or a suite file")
    c.add_argument("--formulations", nargs="+", help="only these (default: all)")
    c.add_argument("--formats", default=",".join(collection.DEFAULT_FORMATS),
                   help=f"comma-separated: {', '.join(FILE_FORMATS)}")
    c.add_argument("--gzip", action="store_true", help="compress the model files")
    c.add_argument("--variants", choices=list(collection.VARIANTS), default="all",
                   help="every combination of each formulation's options, or the defaults")
    c.add_argument("--best", help="best known values for the manifest and .solu "
                   "(default: the repository's committed results/best.json)")
    c.add_argument("--max-free-pixels", type=int, help="leave out larger instances")
    c.add_argument("--builder", choices=list(BUILDERS), default=BUILDERS[0],
                   help="arrays: the vectorised builder writes the files of the formulations "
                   "that have it (docs/formulations.md), Pyomo the rest")
    c.add_argument("--resume", action="store_true",
                   help="keep each model file an earlier export wrote here whose sealed map "
                   "matches and whose file hashes to it")
    c.add_argument("--jobs", type=int, default=1,
                   help="models written at a time, each in a worker process (the files are "
                   "the same for every number)")
    c.add_argument("--quiet", action="store_true", help="no line per model")
    c.add_argument("-o", "--output", required=True, help="the collection folder")


def run(args: argparse.Namespace) -> int:
    """Write every model of a suite, with column maps and a manifest, into a folder."""
    if not 1 <= args.jobs <= 64:
        raise FormatError("must be between 1 and 64", "--jobs")
    formats = tuple(f.strip() for f in args.formats.split(",") if f.strip())
    inputs = {"--suite": suite_path(args.suite), "--best": args.best}
    o = Path(args.output)
    guard_outputs({f"-o ({n})": str(o / n) for n in collection.FIXED_OUTPUTS}, inputs)
    guard_trees({"-o (models/)": o / "models", "-o (instances/)": o / "instances"}, inputs)
    out = collection.export_collection(
        args.suite, args.output, args.formulations, formats, args.gzip, args.variants,
        args.best, args.max_free_pixels,
        progress=None if args.quiet else (lambda line: print(line, file=sys.stderr)),
        builder=args.builder, resume=args.resume, jobs=args.jobs)
    print(f"{out.directory}/manifest.csv: {out.rows} rows, {out.written} files written, "
          f"{out.refused} not written (the format cannot hold the model)"
          + (f", {out.kept} kept from before" if out.kept else "") + "; "
          f"{out.seconds:.1f} s; reference values from "
          + (out.best_file or "nowhere (no committed results/best.json here: every model "
             "=unkn=)"))
    for note in out.notes:  # values not believed: their points are not here
        print(f"note: {note}", file=sys.stderr)
    return 0
