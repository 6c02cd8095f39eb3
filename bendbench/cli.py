"""The ``bendbench`` command line: parsing and dispatch to the harness.

Every subcommand reports bad input as one line ``bendbench: error: FILE: FIELD: PROBLEM`` on
standard error with exit status 2, and writes its output files atomically. Choice lists come
from the registries and declarations that own them (families, masks, formulation options,
file formats, polish methods, solution readers).
"""

from __future__ import annotations

import argparse
import json
import re
import shlex
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from bendbench import __version__
from bendbench.algorithms.polish import DEFAULT_POLISH, POLISH_METHODS
from bendbench.ground.colmap import map_path
from bendbench.ground.energy import STROKE_MODES, energy
from bendbench.ground.errors import FormatError, SchedulerError
from bendbench.ground.instance import read_instance
from bendbench.ground.names import guard_outputs, guard_trees
from bendbench.ground.options import seconds
from bendbench.ground.solution import read_solution
from bendbench.harness import bounds, catalog, collection, external, render
from bendbench.harness.bench import run_suite
from bendbench.harness.best import committed_path, entry_for, gap_of, gap_text, load_best
from bendbench.harness.provenance import new_run_id
from bendbench.harness.records import cell_key, encode, finite
from bendbench.harness.report import guard_report_outputs, methods_text, report
from bendbench.harness.schedulers import open_scheduler
from bendbench.harness.solution_files import SOLUTION_FORMATS
from bendbench.harness.solve import given_options, resolve_method, solve_and_record
from bendbench.harness.suites import load_suite, suite_path
from bendbench.instances import FAMILIES, generate, library
from bendbench.instances.geometry import MASKS
from bendbench.instances.sketch import import_sketch
from bendbench.models.common import FILE_FORMATS, JUMP_BOUNDS, MCCORMICK, OBJECTIVE_FORMS, STROKES
from bendbench.models.export import BUILDERS, export
from bendbench.runners.blocks import SOLVERS


def _size(text: str) -> tuple[int, int]:
    m = re.fullmatch(r"(\d+)(?:x(\d+))?", text.strip())
    if not m:
        raise argparse.ArgumentTypeError(f"size must be N or WxH, got {text!r}")
    w = int(m.group(1))
    return w, int(m.group(2) or w)


def _command(args: argparse.Namespace) -> str:
    return "bendbench " + " ".join(shlex.quote(a) for a in args.argv)


def _formulation_flags(args: argparse.Namespace) -> dict[str, Any]:
    return {"mccormick": args.mccormick, "jump_bounds": args.jump_bounds,
            "strokes": args.strokes, "fully_l1": True if args.fully_l1 else None}


def cmd_generate(args: argparse.Namespace) -> int:
    """Write one synthetic instance."""
    guard_outputs({"-o": args.output}, {})
    width, height = args.size
    inst = generate(args.family, width, height, seed=args.seed, mask=args.mask,
                    noise=args.noise, gaps=args.gaps, w_beta=args.w_beta, name=args.name)
    inst.write(args.output)
    print(f"{args.output}: {inst.name}, {inst.width}x{inst.height}, {inst.n_free} free pixels, "
          f"{inst.n_strokes} stroke pixels, {inst.n_edges} edges")
    return 0


def cmd_evaluate(args: argparse.Namespace) -> int:
    """Print the energies of a solution."""
    inst = read_instance(args.instance)
    sol = read_solution(args.solution, inst)
    e = energy(inst, sol.alpha, sol.beta, sol.p_right, sol.p_up, strokes=args.strokes)
    if args.json:
        d = e.as_dict()
        print(json.dumps(finite({k: d[k] for k in ("E_angle", "E_smooth", "E_strokes",
                                                   "E_beta", "E_L1")}), allow_nan=False))
    else:
        for k, v in e.as_dict().items():
            print(f"{k:<13} {v:.10g}")
    return 0


def cmd_render(args: argparse.Namespace) -> int:
    """Draw an instance, and a solution over it."""
    guard_outputs({"-o": args.output}, {"instance": args.instance, "solution": args.solution})
    inst = read_instance(args.instance)
    sol = read_solution(args.solution, inst) if args.solution else None
    if not args.output.lower().endswith(".png"):
        raise FormatError("output must be a .png file", "-o", args.output)
    render.render(inst, args.output, sol, stride=args.stride, style=args.style,
                  spacing=args.spacing)
    print(args.output)
    return 0


def cmd_library(args: argparse.Namespace) -> int:
    """Rebuild the instance library, or check it against its manifest."""
    if args.check:
        problems = library.check()
        for p in problems:
            print(p)
        print(f"{len(library.LIBRARY) - len(problems)} of {len(library.LIBRARY)} instances "
              "regenerate byte-identically" if not problems else f"{len(problems)} problems")
        return 1 if problems else 0
    rows = library.build()
    print(f"wrote {len(rows)} instances and manifest.csv to {library.LIBRARY_DIR}")
    return 0


def _print_stats(st: dict[str, Any]) -> None:
    """The ``--stats`` lines of ``export``: counts, then build and write seconds."""
    print(f"variables    {st['continuous'] + st['binary'] + st['integer']} "
          f"(continuous {st['continuous']}, binary {st['binary']}, integer {st['integer']})")
    print(f"constraints  {st['constraints']}")
    print(f"nonzeros     {st['nonzeros']} (objective: {st['objective_vars']} variables)")
    print(f"build_s      {st['build_s']:.3f}")
    print(f"write_s      {st['write_s']:.3f}")


def cmd_export(args: argparse.Namespace) -> int:
    """Write a formulation of an instance to a model file and its column map."""
    guard_outputs({"-o": args.output, "-o (its map)": str(map_path(args.output))},
                  {"instance": args.instance, "--solution": args.solution})
    inst = read_instance(args.instance)
    sol = read_solution(args.solution, inst) if args.solution else None
    out = export(inst, args.formulation, args.format, args.output,
                 {k: v for k, v in _formulation_flags(args).items() if v is not None}, sol,
                 stats=args.stats, builder=args.builder, nl_form=args.nl_form)
    how = " (vectorised builder)" if out["builder"] == "arrays" else ""
    print(f"{args.output}: {out['formulation']} {dict(out['options'])} as .{out['format']}"
          f"{how}, {out['columns']} columns; map in {map_path(args.output)}")
    if args.stats:
        _print_stats(out)
    return 0


def cmd_export_collection(args: argparse.Namespace) -> int:
    """Write every model of a suite, with column maps and a manifest, into a folder."""
    formats = tuple(f.strip() for f in args.formats.split(",") if f.strip())
    inputs = {"--suite": suite_path(args.suite), "--best": args.best}
    o = Path(args.output)
    guard_outputs({f"-o ({n})": str(o / n) for n in collection.FIXED_OUTPUTS}, inputs)
    guard_trees({"-o (models/)": o / "models", "-o (instances/)": o / "instances"}, inputs)
    out = collection.export_collection(
        args.suite, args.output, args.formulations, formats, args.gzip, args.variants,
        args.best, args.max_free_pixels,
        progress=None if args.quiet else (lambda line: print(line, file=sys.stderr)))
    print(f"{out.directory}/manifest.csv: {out.rows} rows, {out.written} files written, "
          f"{out.refused} not written (the format cannot hold the model); "
          f"{out.seconds:.1f} s; reference values from "
          + (out.best_file or "nowhere (no committed results/best.json here: every model "
             "=unkn=)"))
    for note in out.notes:  # values not believed: their points are not here
        print(f"note: {note}", file=sys.stderr)
    return 0


def cmd_import_solution(args: argparse.Namespace) -> int:
    """Check, polish and record a solution file written by a solver elsewhere."""
    guard_outputs({"-o": args.output}, {"model": args.model, "solution file":
                                        args.solution_file, "--instance": args.instance,
                                        "model's map": map_path(args.model)})
    res = external.import_solution(args.model, args.solution_file, args.output, args.solver,
                                   args.results, args.instance, args.sol_format,
                                   args.solve_time, record=not args.no_record)
    rec = res.record
    if args.json:
        print(json.dumps(rec, allow_nan=False))
    else:
        print(f"{args.solution_file}: {rec['status']}: {rec.get('message') or ''}".rstrip(": "))
        if res.written:
            print(f"{args.output}: E_angle {rec['E_angle_raw']:.10g} as read, "
                  f"{rec['E_angle']:.10g} polished")
        if not args.no_record:
            print(f"recorded in {args.results}/records/external.jsonl as {rec['method']}")
    return 0 if res.written else 1


def cmd_solve(args: argparse.Namespace) -> int:
    """Run one solver (or baseline) under limits, verify, polish, write the solution."""
    start_file = args.start if args.start and Path(args.start).exists() else None
    guard_outputs({"-o": args.output, "--record": args.record},
                  {"instance": args.instance, "--start": start_file})
    guard_outputs({"-o": args.output}, {"--record": args.record})
    time_limit = seconds(args.time_limit, "--time-limit")
    inst = read_instance(args.instance)
    words = list(args.option or [])
    words += [f"{k}={getattr(args, k)}" for k in ("sub_solver", "window")
              if getattr(args, k) is not None]
    given = given_options(args.solver, _formulation_flags(args), words, args.formulation)
    method = resolve_method(args.solver, args.formulation, given)
    out = solve_and_record(inst, method, given, time_limit=time_limit, output=args.output,
                           threads=args.threads, start=args.start, polish_method=args.polish,
                           record=args.record, source=f"file:{args.instance}",
                           command=_command(args))
    rec = out.record
    if args.json:
        print(encode(finite(rec)), end="")
    else:
        pol = rec.get("polished") or {}
        raw = rec.get("raw") or {}
        what = " ".join(filter(None, [rec["solver"], rec.get("formulation")]))
        print(f"{what} on {inst.name}: {rec['status']}"
              + (f", E_angle {raw.get('E_angle'):.6g} raw, {pol.get('E_angle'):.6g} polished"
                 if pol else "")
              + (f", bound {rec['bound']:.6g} on {rec['bound_of']}" if rec.get("bound_of")
                 else "")
              + (f" -> {args.output}" if out.solution is not None else ""))
        if rec.get("message") and rec["status"] not in ("optimal", "feasible"):
            print(f"  {rec['message']}")
        _print_reference(inst, pol.get("E_angle"), rec.get("stroke_rule", "first"))
    return 0 if out.solution is not None and rec["status"] in ("optimal", "feasible") else 1


def _print_reference(inst: Any, e: float | None, rule: str) -> None:
    """One line: the committed best known E_angle of ``inst`` (matched by its content) and
    the gap of ``e`` to it, when there is one and ``e`` scores the same energy."""
    ref = committed_path()
    if ref is None or e is None or rule != "first":
        return
    _, b = entry_for(load_best(ref), inst.content_sha256)
    if b.get("E_angle") is None:
        return
    g, kind = gap_of(float(e), float(b["E_angle"]), float(b["E_angle"]))
    print(f"  best known E_angle {b['E_angle']:.6g} ({b['status']}; {ref}); this point's gap "
          f"to it: {gap_text(g, kind)}")


def cmd_import_sketch(args: argparse.Namespace) -> int:
    """Turn a raster sketch (and its mask) into an instance file."""
    guard_outputs({"-o": args.output}, {"strokes": args.strokes, "--mask": args.mask})
    inst = import_sketch(args.strokes, args.mask, args.downsample, args.name, args.sigma,
                         args.rho)
    inst.write(args.output)
    print(f"{args.output}: {inst.width}x{inst.height}, {inst.n_free} free pixels, "
          f"{inst.n_strokes} stroke pixels")
    return 0


def cmd_bench(args: argparse.Namespace) -> int:
    """Run a suite's missing cells, then write the report."""
    suite = load_suite(args.suite)
    guard_report_outputs(args.out, {"--suite": suite_path(args.suite)})
    cmd = _command(args)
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


def cmd_report(args: argparse.Namespace) -> int:
    """Tables and plots from the records in a bench output folder."""
    files = [Path(f) for f in args.records] if args.records else None
    written = report(args.out, files, command=_command(args), plots=not args.no_plots,
                     site=not args.no_site, collection=args.collection)
    print(methods_text(args.out))
    print(f"report: {written['summary.md']}")
    return 0


def _positive_int(text: str) -> int:
    """A count given on the command line: a whole number from 1 to 1024."""
    if not text.isdigit() or not 1 <= int(text) <= 1024:
        raise argparse.ArgumentTypeError(f"must be a whole number from 1 to 1024, got {text!r}")
    return int(text)


def _block_size(text: str) -> int | str:
    """``--block``'s value: a side B as an int, WxH as the string (checked by BoundOptions)."""
    return int(text) if text.isdigit() else text


def cmd_bound(args: argparse.Namespace) -> int:
    """Prove a lower bound on min E_angle by decomposition; record it, merge it into
    best.json."""
    opts = bounds.BoundOptions(block=args.block, method=args.method,
                               block_solver=args.block_solver, block_time=args.block_time,
                               iterations=args.iterations, step=args.step,
                               time_limit=args.time_limit).check()
    if bool(args.instances) == bool(args.suite):
        raise FormatError("give instance files or --suite, not both or neither", "instances")
    if args.start and len(args.instances or []) != 1:
        raise FormatError("a start goes with one instance file", "--start")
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
    cmd = _command(args)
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
            start = bounds.start_from(inst, args.start)
            progress = None if args.quiet else (lambda line: print(line, file=sys.stderr))
            res = bounds.bound(inst, opts, sched, start, progress)
            rec, sol = bounds.bound_record(inst, res, opts, run_id, source, cmd)
            path = bounds.record_bound(args.out, rec, run_id, sol, inst)
            print(encode(finite(rec)), end="") if args.json else print(
                f"{bounds.summary_line(rec)} -> {path}")
    return 0


def cmd_solvers(args: argparse.Namespace) -> int:
    """List every runner: kind, availability here (or why not), model classes, limits."""
    if args.elsewhere:
        rows = catalog.elsewhere()
        if args.json:
            print(json.dumps(rows, allow_nan=False))
            return 0
        for e in rows:
            print(f"{e['name']:<15} {e['summary']}\n{'':<15} why: {e['reason']}\n"
                  f"{'':<15} use: {e['use']}")
        return 0
    rows = catalog.solvers()
    if args.json:
        print(json.dumps(rows, allow_nan=False))
        return 0
    for r in rows:
        state = "available" if r["available"] else f"unavailable: {r['reason']}"
        takes = ", ".join(r["model_classes"]) or "no formulation (its own algorithm)"
        print(f"{r['name']:<15} {r['kind']:<9} {state}")
        print(f"{'':<15} {r['summary']}")
        print(f"{'':<15} takes: {takes}" + (f"; reads {r['reads'][0]}" if r["reads"] else "")
              + ("; takes a start" if r["accepts_start"] else ""))
        if r["options"]:
            print(f"{'':<15} options: " + ", ".join(
                f"{k}={o['default']} ({o['domain']})" for k, o in r["options"].items()))
        if r["relaxes"]:
            print(f"{'':<15} relaxes: {', '.join(r['relaxes'])} (a bound, no point)")
        if r["exact_on"] is not None:
            print(f"{'':<15} exact on: {', '.join(r['exact_on'])}; a heuristic on the others")
        if r["edition"]:
            print(f"{'':<15} free edition: {catalog.limits_text(r['edition'])}")
    print("\nNot runnable here (bendbench solvers --elsewhere):")
    for e in catalog.elsewhere():
        print(f"{e['name']:<15} {e['reason']}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of every subcommand."""
    p = argparse.ArgumentParser(prog="bendbench", description=(
        "Benchmark formulations and solvers on the sketch cross-field problem."))
    p.add_argument("--version", action="version", version=f"bendbench {__version__}")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")
    form_flags = [("--mccormick", MCCORMICK), ("--jump-bounds", JUMP_BOUNDS),
                  ("--strokes", STROKES)]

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
    g.set_defaults(func=cmd_generate)

    e = sub.add_parser("evaluate", help="print the energies of a solution")
    e.add_argument("instance")
    e.add_argument("solution")
    e.add_argument("--json", action="store_true", help="one JSON object on one line")
    e.add_argument("--strokes", choices=list(STROKE_MODES), default=STROKE_MODES[0],
                   help="stroke term: the seed's (first direction) or either direction")
    e.set_defaults(func=cmd_evaluate)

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
    r.set_defaults(func=cmd_render)

    x = sub.add_parser("export", help="write a formulation as .nl, .mps or .lp")
    x.add_argument("instance")
    x.add_argument("--formulation", required=True, help="a registered formulation name")
    for flag, opt in form_flags:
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
    x.set_defaults(func=cmd_export)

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
    c.add_argument("--quiet", action="store_true", help="no line per file")
    c.add_argument("-o", "--output", required=True, help="the collection folder")
    c.set_defaults(func=cmd_export_collection)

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
    i.set_defaults(func=cmd_import_solution)

    v = sub.add_parser("solve", help="run a solver or baseline under limits, verify, polish")
    v.add_argument("instance")
    v.add_argument("--solver", required=True, help="a runner (bendbench solvers lists them)")
    v.add_argument("--formulation", help="needed for solvers, not for baselines")
    for flag, opt in form_flags:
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
    v.set_defaults(func=cmd_solve)

    imp = sub.add_parser("import-sketch", help="a raster sketch (and mask) to an instance")
    imp.add_argument("strokes", help="stroke image (dark strokes on white)")
    imp.add_argument("--mask", help="mask image: white where the field is computed")
    imp.add_argument("--downsample", type=int, default=1, help="average K x K pixel blocks")
    imp.add_argument("--name", help="instance name (default: the stroke file's stem)")
    imp.add_argument("--sigma", type=float, default=1.5,
                     help="gradient scale of the structure tensor, pixels")
    imp.add_argument("--rho", type=float, default=3.0,
                     help="averaging scale of the structure tensor, pixels")
    imp.add_argument("-o", "--output", required=True)
    imp.set_defaults(func=cmd_import_sketch)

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
    b.set_defaults(func=cmd_bench)

    r = sub.add_parser("report", help="tables and plots from the records of bench runs")
    r.add_argument("--out", default="results", help="bench output folder (default: results)")
    r.add_argument("--records", nargs="+", help="record files (default: OUT/records/*.jsonl)")
    r.add_argument("--no-plots", action="store_true",
                   help="tables only (the site's pages without pictures)")
    r.add_argument("--no-site", action="store_true", help="no results site (OUT/site/)")
    r.add_argument("--collection", metavar="DIR",
                   help="a model collection (bendbench export-collection) whose model files "
                   "the instance pages link to")
    r.set_defaults(func=cmd_report)

    lib = sub.add_parser("library", help="rebuild instances/library, or --check it")
    lib.add_argument("--check", action="store_true",
                     help="regenerate in memory and compare with the manifest's sha256")
    lib.set_defaults(func=cmd_library)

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
    bd.set_defaults(func=cmd_bound)

    s = sub.add_parser("solvers", help="every runner: availability here, model classes, limits")
    s.add_argument("--json", action="store_true", help="one JSON list")
    s.add_argument("--elsewhere", action="store_true",
                   help="the solvers not runnable here instead: why, and how to use the "
                        "exported files with them")
    s.set_defaults(func=cmd_solvers)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; return the exit status (2 for bad input)."""
    argv = list(sys.argv[1:] if argv is None else argv)
    args = build_parser().parse_args(argv)
    args.argv = argv
    try:
        return int(args.func(args))
    except FormatError as exc:
        print(f"bendbench: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:  # a file that cannot be written: a folder not writable, a full disk
        where = f"{exc.filename}: " if getattr(exc, "filename", None) else ""
        print(f"bendbench: error: {where}{exc.strerror or exc}", file=sys.stderr)
        return 2
    except SchedulerError as exc:
        print(f"bendbench: error: {exc}", file=sys.stderr)
        return 1
    except BrokenPipeError:
        return 1


if __name__ == "__main__":
    sys.exit(main())
