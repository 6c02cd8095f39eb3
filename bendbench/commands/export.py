"""``bendbench export``: write a formulation of an instance to a model file and its column map.
Its arguments (:func:`arguments`) and what it does (:func:`run`); :mod:`bendbench.cli`
dispatches to it."""

from __future__ import annotations

import argparse
from typing import Any

from bendbench.commands.formulation import FORM_FLAGS, formulation_flags
from bendbench.ground.colmap import FILE_FORMATS, OBJECTIVE_FORMS, map_path
from bendbench.ground.instance import read_instance
from bendbench.ground.names import guard_outputs
from bendbench.ground.solution import read_solution
from bendbench.models.export import BUILDERS, export


def arguments(x: argparse.ArgumentParser) -> None:
    """``bendbench export``'s arguments."""
    x.add_argument("instance")
    x.add_argument("--formulation", required=True, help="a registered formulation name")
    for flag, opt in FORM_FLAGS:
        x.add_argument(flag, choices=list(opt.choices), help=opt.description)
    x.add_argument("--fully-l1", action="store_true",
                   help="minlp_l1 only: 1-norm strokes and beta terms too, (18)-(25)")
    x.add_argument("--solution", help="a fixed-jump formulation (qp_polish): its jumps")
    x.add_argument("--format", required=True, choices=list(FILE_FORMATS))
    x.add_argument("--builder", choices=list(BUILDERS), default=BUILDERS[0],
                   help="arrays: the vectorised builder, for the formulations that have "
                   "one (docs/formulations.md)")
    x.add_argument("--nl-form", choices=list(OBJECTIVE_FORMS), default="epigraph",
                   help=".nl only: epigraph (one variable and row per square, a linear "
                        "objective: MINLPLib's form, what SCIP reads) or objective (the "
                        "model's own nonlinear objective: what Ipopt, Bonmin and SHOT read)")
    x.add_argument("-o", "--output", required=True)
    x.add_argument("--stats", action="store_true",
                   help="print variables, constraints, nonzeros, build and write seconds")


def _print_stats(st: dict[str, Any]) -> None:
    """The ``--stats`` lines of ``export``: counts, then build and write seconds."""
    print(f"variables    {st['continuous'] + st['binary'] + st['integer']} "
          f"(continuous {st['continuous']}, binary {st['binary']}, integer {st['integer']})")
    print(f"constraints  {st['constraints']}")
    print(f"nonzeros     {st['nonzeros']} (objective: {st['objective_vars']} variables)")
    print(f"build_s      {st['build_s']:.3f}")
    print(f"write_s      {st['write_s']:.3f}")


def run(args: argparse.Namespace) -> int:
    """Write a formulation of an instance to a model file and its column map."""
    guard_outputs({"-o": args.output, "-o (its map)": str(map_path(args.output))},
                  {"instance": args.instance, "--solution": args.solution})
    inst = read_instance(args.instance)
    sol = read_solution(args.solution, inst) if args.solution else None
    out = export(inst, args.formulation, args.format, args.output,
                 {k: v for k, v in formulation_flags(args).items() if v is not None}, sol,
                 stats=args.stats, builder=args.builder, nl_form=args.nl_form)
    how = " (vectorised builder)" if out["builder"] == "arrays" else ""
    print(f"{args.output}: {out['formulation']} {dict(out['options'])} as .{out['format']}"
          f"{how}, {out['columns']} columns; map in {map_path(args.output)}")
    if args.stats:
        _print_stats(out)
    return 0
