"""``bendbench render``: draw an instance, and a solution over it. Its arguments
(:func:`arguments`) and what it does (:func:`run`); :mod:`bendbench.cli` dispatches to it."""

from __future__ import annotations

import argparse

from bendbench.ground.errors import FormatError
from bendbench.ground.instance import read_instance
from bendbench.ground.names import guard_outputs
from bendbench.ground.solution import read_solution
from bendbench.harness import render


def arguments(r: argparse.ArgumentParser) -> None:
    """``bendbench render``'s arguments."""
    r.add_argument("instance")
    r.add_argument("solution", nargs="?")
    r.add_argument("-o", "--output", required=True)
    r.add_argument("--stride", type=int, help="draw a cross every STRIDE pixels")
    r.add_argument("--style", choices=list(render.STYLES), default=render.STYLES[0],
                   help="crosses, or curvature lines of both directions (needs a solution)")
    r.add_argument("--spacing", type=float, default=None,
                   help="hatching: pixels between lines of one direction (default: the mask's "
                        "longer side / 48, at least 4)")


def run(args: argparse.Namespace) -> int:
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
