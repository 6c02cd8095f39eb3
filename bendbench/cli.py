"""The ``bendbench`` command line: parsing and dispatch to the harness.

Every subcommand reports bad input as one line ``bendbench: error: FILE: FIELD: PROBLEM`` on
standard error with exit status 2, and writes its output files atomically. Choice lists come
from the registries and declarations that own them (families, masks, formulation options,
file formats, polish methods, solution readers).
"""

from __future__ import annotations

import argparse
import json
import shlex
import signal
import sys
import threading
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from bendbench.arguments import build_parser
from bendbench.ground.colmap import map_path
from bendbench.ground.energy import energy
from bendbench.ground.errors import FormatError, SchedulerError
from bendbench.ground.instance import read_instance
from bendbench.ground.names import guard_outputs, guard_trees
from bendbench.ground.options import seconds
from bendbench.ground.solution import read_solution
from bendbench.harness import bounds, catalog, collection, collection_bench, external, render
from bendbench.harness.bench import run_suite
from bendbench.harness.best import entry_for, load_best
from bendbench.harness.gaps import gap_of, gap_text
from bendbench.harness.provenance import new_run_id
from bendbench.harness.records import cell_key, encode, finite
from bendbench.harness.report import guard_report_outputs, methods_text, report
from bendbench.harness.rescore import committed_path
from bendbench.harness.schedulers import open_scheduler
from bendbench.harness.solve import given_options, resolve_method, solve_and_record
from bendbench.harness.suites import load_suite, suite_path
from bendbench.instances import generate, library
from bendbench.instances.sketch import import_sketch
from bendbench.models.export import export
from bendbench.runners.model_files import FileLimits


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
        progress=None if args.quiet else (lambda line: print(line, file=sys.stderr)),
        builder=args.builder, resume=args.resume)
    print(f"{out.directory}/manifest.csv: {out.rows} rows, {out.written} files written, "
          f"{out.refused} not written (the format cannot hold the model)"
          + (f", {out.kept} kept from before" if out.kept else "") + "; "
          f"{out.seconds:.1f} s; reference values from "
          + (out.best_file or "nowhere (no committed results/best.json here: every model "
             "=unkn=)"))
    for note in out.notes:  # values not believed: their points are not here
        print(f"note: {note}", file=sys.stderr)
    return 0


def cmd_bench_collection(args: argparse.Namespace) -> int:
    """Solve a collection's files, check and re-score the points, write its reference values."""
    if args.nodes < 1 or not 0 < args.seconds <= 86400 or args.jobs < 1:
        raise FormatError("--nodes and --jobs must be at least 1, --seconds in (0, 86400]",
                          "bench-collection")
    solvers = [s.strip() for s in args.solvers.split(",") if s.strip()] if args.solvers \
        else None
    out = collection_bench.bench_collection(
        args.directory, solvers, FileLimits(args.nodes, args.seconds), args.max_free_pixels,
        args.jobs, None if args.quiet else (lambda line: print(line, file=sys.stderr)),
        solve=not args.kept_only)
    counts = ", ".join(f"{n} {k}" for k, n in sorted(out.statuses.items()))
    print(f"{args.directory}/collection.solu: {counts} models; {out.ran} solves run, "
          f"{out.kept} kept from before" + (f", {out.unsolved} not run" if out.unsolved else "")
          + f"; {out.seconds:.1f} s")
    for c in out.contradictions:
        print(f"note: not used: {c}", file=sys.stderr)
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


#: What ``solve`` says without ``--solver``: the methods a graphics user starts from
#: (results/multistart.md measures both on the suite's grids and sketches).
NO_SOLVER = ("say which method: --solver corner gives a field in seconds on a grid or a "
             "sketch; --solver multistart searches further in the time given (results/"
             "multistart.md: below corner on 20 of the 33 grids from 16x16 up, equal on the "
             "sketches at 10 s); a global solver also needs --formulation (bendbench solvers "
             "lists every method)")


def cmd_solve(args: argparse.Namespace) -> int:
    """Run one solver (or baseline) under limits, verify, polish, write the solution."""
    if args.solver is None:
        raise FormatError(NO_SOLVER, "--solver")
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
    best = float(b["E_angle"])
    g, kind = gap_of(float(e), best, best)
    if float(e) < best and gap_of(best, float(e), best)[0] > 0:  # a new best: say by how much
        below = gap_text(*gap_of(best, float(e), best))
        print(f"  best known E_angle {best:.6g} ({b['status']}; {ref}); this point is "
              f"{below} below it")
        return
    print(f"  best known E_angle {best:.6g} ({b['status']}; {ref}); this point's gap "
          f"to it: {gap_text(g, kind)}")


def cmd_import_sketch(args: argparse.Namespace) -> int:
    """Turn a raster sketch (and its mask) into an instance file."""
    guard_outputs({"-o": args.output}, {"strokes": args.strokes, "--mask": args.mask})
    inst = import_sketch(args.strokes, args.mask, args.downsample, args.name, args.sigma,
                         args.rho, args.invert, args.threshold, args.max_coverage,
                         not args.no_dering)
    inst.write(args.output)
    print(f"{args.output}: {inst.width}x{inst.height}, {inst.n_free} free pixels, "
          f"{inst.n_strokes} stroke pixels")
    return 0


def cmd_bench(args: argparse.Namespace) -> int:
    """Run a suite's missing cells, then write the report."""
    suite = load_suite(args.suite)
    guard_report_outputs(args.out, dict(suite.inputs()))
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


#: The function of each subcommand (:func:`bendbench.arguments.build_parser` names them).
COMMANDS: dict[str, Callable[[argparse.Namespace], int]] = {
    "generate": cmd_generate, "evaluate": cmd_evaluate, "render": cmd_render,
    "export": cmd_export, "export-collection": cmd_export_collection,
    "bench-collection": cmd_bench_collection,
    "import-solution": cmd_import_solution, "solve": cmd_solve,
    "import-sketch": cmd_import_sketch, "bench": cmd_bench, "report": cmd_report,
    "library": cmd_library, "bound": cmd_bound, "solvers": cmd_solvers,
}


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; return the exit status (2 for bad input)."""
    argv = list(sys.argv[1:] if argv is None else argv)
    args = build_parser().parse_args(argv)
    args.argv = argv
    main_thread = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGTERM, _interrupt) if main_thread else None
    try:
        for name, flag in (("out", "--out"), ("output", "-o"), ("record", "--record")):
            if isinstance(getattr(args, name, None), str) and not getattr(args, name).strip():
                raise FormatError("is empty: name a file or folder", flag)
        return int(COMMANDS[args.command](args))
    except KeyboardInterrupt:  # Ctrl-C or SIGTERM: children killed on the way out
        print(f"bendbench: {args.command} interrupted; what was written before is kept",
              file=sys.stderr)
        return 130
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
    except RuntimeError as exc:  # pathlib's loop of links, wherever a path was resolved
        if "Symlink loop" not in str(exc):
            raise
        print(f"bendbench: error: {str(exc)[:300]}", file=sys.stderr)
        return 2
    except BrokenPipeError:
        return 1
    finally:
        if main_thread:
            signal.signal(signal.SIGTERM, previous)


def _interrupt(signum: int, frame: Any) -> None:
    """SIGTERM ends a command as Ctrl-C does (:func:`main`)."""
    raise KeyboardInterrupt


if __name__ == "__main__":
    sys.exit(main())
