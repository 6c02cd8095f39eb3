"""``bendbench import-solution``: check, polish and record a solution file written by a solver
elsewhere. Its arguments (:func:`arguments`) and what it does (:func:`run`);
:mod:`bendbench.cli` dispatches to it."""

from __future__ import annotations

import argparse
import json

from bendbench.ground.colmap import map_path
from bendbench.ground.names import guard_outputs
from bendbench.harness import external
from bendbench.harness.solution_files import SOLUTION_FORMATS


def arguments(i: argparse.ArgumentParser) -> None:
    """``bendbench import-solution``'s arguments."""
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


def run(args: argparse.Namespace) -> int:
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
