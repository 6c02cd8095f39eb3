"""The command line's arguments: one function per subcommand, its flags and their help; the
choice lists come from the registries and declarations that own them. ``bendbench.cli``
dispatches on ``args.command``."""

from __future__ import annotations

import argparse
import re
from typing import Any

from bendbench import __version__
from bendbench.algorithms.polish import DEFAULT_POLISH, POLISH_METHODS
from bendbench.ground.colmap import FILE_FORMATS, OBJECTIVE_FORMS
from bendbench.ground.energy import STROKE_MODES
from bendbench.harness import bounds, collection, collection_bench, render
from bendbench.harness.solution_files import SOLUTION_FORMATS
from bendbench.instances import FAMILIES, sketch
from bendbench.instances.geometry import MASKS
from bendbench.models.common import JUMP_BOUNDS, MCCORMICK, STROKES
from bendbench.models.export import BUILDERS
from bendbench.runners.blocks import SOLVERS
from bendbench.runners.model_files import FILE_SOLVERS

#: The formulation options with a flag of their own (export, solve).
FORM_FLAGS = [("--mccormick", MCCORMICK), ("--jump-bounds", JUMP_BOUNDS), ("--strokes", STROKES)]


def _size(text: str) -> tuple[int, int]:
    """``--size``'s value: N (square) or WxH."""
    m = re.fullmatch(r"(\d+)(?:x(\d+))?", text.strip())
    if not m:
        raise argparse.ArgumentTypeError(f"size must be N or WxH, got {text!r}")
    w = int(m.group(1))
    return w, int(m.group(2) or w)


def _positive_int(text: str) -> int:
    """A count given on the command line: a whole number from 1 to 1024."""
    if not text.isdigit() or not 1 <= int(text) <= 1024:
        raise argparse.ArgumentTypeError(f"must be a whole number from 1 to 1024, got {text!r}")
    return int(text)


def _block_size(text: str) -> int | str:
    """``--block``'s value: a side B as an int, WxH as the string (checked by BoundOptions)."""
    return int(text) if text.isdigit() else text


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of every subcommand (``args.command`` names the one given)."""
    p = argparse.ArgumentParser(prog="bendbench", description=(
        "Benchmark formulations and solvers on the sketch cross-field problem."))
    p.add_argument("--version", action="version", version=f"bendbench {__version__}")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")
    _generate(sub)
    _evaluate(sub)
    _render(sub)
    _export(sub)
    _export_collection(sub)
    _bench_collection(sub)
    _import_solution(sub)
    _solve(sub)
    _import_sketch(sub)
    _bench(sub)
    _report(sub)
    _library(sub)
    _bound(sub)
    _solvers(sub)
    return p


def _generate(sub: Any) -> None:
    """``bendbench generate``'s arguments."""
    g = sub.add_parser("generate", help="write a synthetic sketch instance")
    g.add_argument("--family", required=True, choices=sorted(FAMILIES))
    g.add_argument("--size", required=True, type=_size, help="N (square) or WxH")
    g.add_argument("--seed", type=int, default=0)
    g.add_argument("--mask", choices=list(MASKS), default="full")
    g.add_argument("--noise", type=float, default=0.0,
                   help="half-width of uniform angle noise on theta, radians")
    g.add_argument("--gaps", type=float, default=0.0,
                   help="fraction of each stroke's length removed in gaps")
    g.add_argument("--w-beta", type=float, default=1e-6, help="weight of E_beta")
    g.add_argument("--name", help="instance name (default: from the arguments)")
    g.add_argument("-o", "--output", required=True)


def _evaluate(sub: Any) -> None:
    """``bendbench evaluate``'s arguments."""
    e = sub.add_parser("evaluate", help="print the energies of a solution")
    e.add_argument("instance")
    e.add_argument("solution")
    e.add_argument("--json", action="store_true", help="one JSON object on one line")
    e.add_argument("--strokes", choices=list(STROKE_MODES), default=STROKE_MODES[0],
                   help="stroke term: the seed's (first direction) or either direction")


def _render(sub: Any) -> None:
    """``bendbench render``'s arguments."""
    r = sub.add_parser("render", help="draw an instance and optionally a cross field")
    r.add_argument("instance")
    r.add_argument("solution", nargs="?")
    r.add_argument("-o", "--output", required=True)
    r.add_argument("--stride", type=int, help="draw a cross every STRIDE pixels")
    r.add_argument("--style", choices=list(render.STYLES), default=render.STYLES[0],
                   help="crosses, or curvature lines of both directions (needs a solution)")
    r.add_argument("--spacing", type=float, default=None,
                   help="hatching: pixels between lines of one direction (default: the mask's "
                        "longer side / 48, at least 4)")


def _export(sub: Any) -> None:
    """``bendbench export``'s arguments."""
    x = sub.add_parser("export", help="write a formulation as .nl, .mps or .lp")
    x.add_argument("instance")
    x.add_argument("--formulation", required=True, help="a registered formulation name")
    for flag, opt in FORM_FLAGS:
        x.add_argument(flag, choices=list(opt.choices), help=opt.description)
    x.add_argument("--fully-l1", action="store_true",
                   help="minlp_l1 only: 1-norm strokes and beta terms too, (18)-(25)")
    x.add_argument("--solution", help="a fixed-jump formulation (qp_polish): its jumps")
    x.add_argument("--format", required=True, choices=list(FILE_FORMATS))
    x.add_argument("--builder", choices=list(BUILDERS), default=BUILDERS[0],
                   help="arrays: the vectorised builder (milp, miqp_exact, qp_polish; mps, lp)")
    x.add_argument("--nl-form", choices=list(OBJECTIVE_FORMS), default="epigraph",
                   help=".nl only: epigraph (one variable and row per square, a linear "
                        "objective: MINLPLib's form, what SCIP reads) or objective (the "
                        "model's own nonlinear objective: what Ipopt, Bonmin and SHOT read)")
    x.add_argument("-o", "--output", required=True)
    x.add_argument("--stats", action="store_true",
                   help="print variables, constraints, nonzeros, build and write seconds")


def _export_collection(sub: Any) -> None:
    """``bendbench export-collection``'s arguments."""
    c = sub.add_parser("export-collection",
                       help="every model of a suite, with column maps and manifest.csv")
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
                   help="arrays: the vectorised builder writes the .mps and .lp files of the "
                   "formulations that have it (milp, miqp_exact, qp_polish), Pyomo the rest")
    c.add_argument("--resume", action="store_true",
                   help="keep each model file an earlier export wrote here whose sealed map "
                   "matches and whose file hashes to it")
    c.add_argument("--quiet", action="store_true", help="no line per model")
    c.add_argument("-o", "--output", required=True, help="the collection folder")


def _bench_collection(sub: Any) -> None:
    """``bendbench bench-collection``'s arguments."""
    c = sub.add_parser("bench-collection",
                       help="reference values of a collection: its files solved as they are, "
                       "the points checked and re-scored, collection.solu written again")
    c.add_argument("directory", help="the collection folder (bendbench export-collection)")
    c.add_argument("--solvers", help=f"comma-separated, among {', '.join(FILE_SOLVERS)} "
                   "(default: every one that runs here)")
    c.add_argument("--nodes", type=int, default=collection_bench.DEFAULT_NODES,
                   help="branch-and-bound nodes per solve: the deterministic limit")
    c.add_argument("--seconds", type=float, default=collection_bench.DEFAULT_SECONDS,
                   help="wall-clock cap per solve (a solve it ends is not repeatable)")
    c.add_argument("--max-free-pixels", type=int, help="solve no larger model")
    c.add_argument("--jobs", type=int, default=1, help="solves at a time")
    c.add_argument("--kept-only", action="store_true",
                   help="solve nothing: the reference values from the answers kept (under any "
                   "limits), each checked again")
    c.add_argument("--quiet", action="store_true", help="no line per solve")


def _import_solution(sub: Any) -> None:
    """``bendbench import-solution``'s arguments."""
    i = sub.add_parser("import-solution",
                       help="check, polish and record a solver's solution of an exported model")
    i.add_argument("model", help="the model file (its .map.json beside it)")
    i.add_argument("solution_file", help=".sol (MIPLIB-style), HiGHS solution, AMPL .sol")
    i.add_argument("--solver", default="external", help="who solved it (for the tables)")
    i.add_argument("--instance", help="the instance (default: the map's instance_file)")
    i.add_argument("--sol-format", choices=list(SOLUTION_FORMATS), default="auto")
    i.add_argument("--solve-time", type=float, help="the external solve's wall seconds")
    i.add_argument("--results", default="results",
                   help="results folder: records/external.jsonl and best.json")
    i.add_argument("--no-record", action="store_true", help="check and polish only")
    i.add_argument("--json", action="store_true", help="print the record as JSON")
    i.add_argument("-o", "--output", required=True, help="the polished bendbench.solution/1")


def _solve(sub: Any) -> None:
    """``bendbench solve``'s arguments."""
    v = sub.add_parser("solve", help="run a solver or baseline under limits, verify, polish")
    v.add_argument("instance")
    v.add_argument("--solver", help="a runner (bendbench solvers lists them); without one, "
                   "the command says which to use")
    v.add_argument("--formulation", help="needed for solvers, not for baselines")
    for flag, opt in FORM_FLAGS:
        v.add_argument(flag, choices=list(opt.choices), help=opt.description)
    v.add_argument("--fully-l1", action="store_true")
    v.add_argument("--time-limit", type=float, required=True, help="seconds")
    v.add_argument("--threads", type=_positive_int, default=1)
    v.add_argument("--start", help="a solution file, or a baseline's name (greedy, ...)")
    v.add_argument("--option", action="append", metavar="KEY=VALUE",
                   help="a runner's own option (bendbench solvers lists them), e.g. greedy "
                   "update=full, lns window_time=5, or one of the formulation's options "
                   "without a flag, e.g. miqp_gauge upper_bound=2.5")
    v.add_argument("--sub-solver", dest="sub_solver",
                   help="lns: the windows' solver (its option sub_solver)")
    v.add_argument("--window", help="lns: the windows' side in pixels (its option window)")
    v.add_argument("--polish", default=DEFAULT_POLISH, choices=list(POLISH_METHODS))
    v.add_argument("--record", help="append the result record (one JSON line) to this file")
    v.add_argument("--json", action="store_true", help="print the record as JSON")
    v.add_argument("-o", "--output", required=True)


def _import_sketch(sub: Any) -> None:
    """``bendbench import-sketch``'s arguments."""
    imp = sub.add_parser("import-sketch", help="a raster sketch (and mask) to an instance")
    imp.add_argument("strokes", help="stroke image (dark strokes on white)")
    imp.add_argument("--mask", help="mask image: white where the field is computed "
                     "(default: no mask, every pixel free)")
    imp.add_argument("--invert", action="store_true",
                     help="light strokes on a dark background")
    imp.add_argument("--threshold", type=float, default=sketch.STROKE_GREY,
                     help="grey (0 black, 1 white) below which a pixel is a stroke")
    imp.add_argument("--max-coverage", type=float, default=sketch.MAX_COVERAGE,
                     help="refuse an image whose strokes cover more of the free pixels")
    imp.add_argument("--no-dering", action="store_true",
                     help="read a JPEG as decoded (by default its ringing around sharp "
                     "strokes is read as background)")
    imp.add_argument("--downsample", type=int, default=1, help="average K x K pixel blocks")
    imp.add_argument("--name", help="instance name (default: the stroke file's stem)")
    imp.add_argument("--sigma", type=float, default=1.5,
                     help="gradient scale of the structure tensor, pixels")
    imp.add_argument("--rho", type=float, default=3.0,
                     help="averaging scale of the structure tensor, pixels")
    imp.add_argument("-o", "--output", required=True)


def _bench(sub: Any) -> None:
    """``bendbench bench``'s arguments."""
    b = sub.add_parser("bench", help="run every available cell of a suite, then report")
    b.add_argument("--suite", required=True, help="smoke, default, full, or a suite file")
    b.add_argument("--solvers", nargs="+", help="only these solvers / baselines")
    b.add_argument("--formulations", nargs="+", help="only these formulations")
    b.add_argument("--time-limit", type=float, help="seconds per cell (default: the suite's)")
    b.add_argument("--jobs", type=_positive_int, default=1,
                   help="cells run at the same time (local), or the workers of --scheduler dask")
    b.add_argument("--scheduler", default="local", metavar="local|dask|ADDRESS",
                   help="where cells run: here (default), a new Dask LocalCluster, or the "
                   "Dask scheduler at ADDRESS (tcp://HOST:8786)")
    b.add_argument("--threads", type=_positive_int, default=1,
                   help="solver (and BLAS) threads per cell (default 1)")
    b.add_argument("--out", default="results", help="output folder (default: results)")
    b.add_argument("--resume", action="store_true",
                   help="continue the newest run of the suite in --out: only missing cells")
    b.add_argument("--quiet", action="store_true", help="no progress bar")
    b.add_argument("--no-plots", action="store_true",
                   help="tables only (the site's pages without pictures)")
    b.add_argument("--no-site", action="store_true", help="no results site (OUT/site/)")


def _report(sub: Any) -> None:
    """``bendbench report``'s arguments."""
    r = sub.add_parser("report", help="tables and plots from the records of bench runs")
    r.add_argument("--out", default="results", help="bench output folder (default: results)")
    r.add_argument("--records", nargs="+", help="record files (default: OUT/records/*.jsonl)")
    r.add_argument("--no-plots", action="store_true",
                   help="tables only (the site's pages without pictures)")
    r.add_argument("--no-site", action="store_true", help="no results site (OUT/site/)")
    r.add_argument("--collection", metavar="DIR",
                   help="a model collection (bendbench export-collection) whose model files "
                   "the instance pages link to")


def _library(sub: Any) -> None:
    """``bendbench library``'s arguments."""
    lib = sub.add_parser("library", help="rebuild instances/library, or --check it")
    lib.add_argument("--check", action="store_true",
                     help="regenerate in memory and compare with the manifest's sha256")


def _bound(sub: Any) -> None:
    """``bendbench bound``'s arguments."""
    bd = sub.add_parser("bound", help="prove a lower bound on min E_angle by decomposition "
                        "into blocks (exact block solves, Lagrange multipliers)")
    bd.add_argument("instances", nargs="*", help="instance files (or --suite)")
    bd.add_argument("--suite", help="the instances of a suite (smoke, default, ... or a file)")
    bd.add_argument("--block", type=_block_size, default=8,
                    help="block side B in pixels (default 8), or WxH: W wide, H high")
    bd.add_argument("--method", choices=list(bounds.METHODS), default="blocks",
                    help="fold: the fold bound alone (a second); blocks (default): the largest "
                    "of it, the plain block bound and the two combined; lagrange: then "
                    "supergradient steps on the copies' multipliers")
    bd.add_argument("--block-solver", choices=list(SOLVERS), default="auto",
                    help="exact solver of the blocks: auto (CPLEX where a block fits its "
                    "edition, else SCIP), cplex, scip")
    bd.add_argument("--block-time", type=float,
                    help="seconds per block solve (default 60; one block: the time limit)")
    bd.add_argument("--iterations", type=int, default=30, help="lagrange: steps at most")
    bd.add_argument("--step", type=float, default=0.1, help="lagrange: Polyak step factor")
    bd.add_argument("--time-limit", type=float, default=3600.0,
                    help="seconds per instance (default 3600)")
    bd.add_argument("--start", help="a solution file joining the reference candidates")
    bd.add_argument("--min-free-pixels", type=int, help="leave out smaller instances")
    bd.add_argument("--max-free-pixels", type=int, help="leave out larger instances")
    bd.add_argument("--jobs", type=_positive_int, default=1,
                    help="block solves at the same time")
    bd.add_argument("--scheduler", default="local", metavar="local|dask|ADDRESS",
                    help="where block solves run (as bench's --scheduler)")
    bd.add_argument("--out", default="results",
                    help="results folder: records/bounds-RUNID.jsonl and best.json")
    bd.add_argument("--resume", action="store_true",
                    help="leave out instances already bounded with these options in --out")
    bd.add_argument("--quiet", action="store_true", help="no progress lines")
    bd.add_argument("--json", action="store_true", help="print each record as JSON")


def _solvers(sub: Any) -> None:
    """``bendbench solvers``'s arguments."""
    s = sub.add_parser("solvers", help="every runner: availability here, model classes, limits")
    s.add_argument("--json", action="store_true", help="one JSON list")
    s.add_argument("--elsewhere", action="store_true",
                   help="the solvers not runnable here instead: why, and how to use the "
                        "exported files with them")
