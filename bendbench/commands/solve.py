"""``bendbench solve``: run one solver (or baseline) under limits, verify, polish, write the
solution. Its arguments (:func:`arguments`) and what it does (:func:`run`);
:mod:`bendbench.cli` dispatches to it."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from bendbench.algorithms.polish import DEFAULT_POLISH, POLISH_METHODS
from bendbench.commands.common import command_line, positive_int
from bendbench.commands.formulation import FORM_FLAGS, formulation_flags
from bendbench.ground.errors import FormatError
from bendbench.ground.instance import read_instance
from bendbench.ground.names import guard_outputs
from bendbench.ground.options import seconds
from bendbench.harness.best import entry_for, load_best
from bendbench.harness.gaps import gap_of, gap_text
from bendbench.harness.records import encode, finite
from bendbench.harness.rescore import committed_path
from bendbench.harness.solve import given_options, resolve_method, solve_and_record


def arguments(v: argparse.ArgumentParser) -> None:
    """``bendbench solve``'s arguments."""
    v.add_argument("instance")
    v.add_argument("--solver", help="a runner (bendbench solvers lists them); without one, "
                   "the command says which to use")
    v.add_argument("--formulation", help="needed for solvers, not for baselines")
    for flag, opt in FORM_FLAGS:
        v.add_argument(flag, choices=list(opt.choices), help=opt.description)
    v.add_argument("--fully-l1", action="store_true")
    v.add_argument("--time-limit", type=float, required=True, help="seconds")
    v.add_argument("--threads", type=positive_int, default=1)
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


#: What ``solve`` says without ``--solver``: the methods a graphics user starts from
#: (results/multistart.md measures both on the suite's grids and sketches).
NO_SOLVER = ("say which method: --solver corner gives a field in seconds on a grid or a "
             "sketch; --solver multistart searches further in the time given (results/"
             "multistart.md: below corner on 20 of the 33 grids from 16x16 up, equal on the "
             "sketches at 10 s); a global solver also needs --formulation (bendbench solvers "
             "lists every method)")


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


def run(args: argparse.Namespace) -> int:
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
    given = given_options(args.solver, formulation_flags(args), words, args.formulation)
    method = resolve_method(args.solver, args.formulation, given)
    out = solve_and_record(inst, method, given, time_limit=time_limit, output=args.output,
                           threads=args.threads, start=args.start, polish_method=args.polish,
                           record=args.record, source=f"file:{args.instance}",
                           command=command_line(args))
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
