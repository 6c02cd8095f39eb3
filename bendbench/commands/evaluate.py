"""``bendbench evaluate``: print the energies of a solution. Its arguments (:func:`arguments`) and
what it does (:func:`run`); :mod:`bendbench.cli` dispatches to it."""

from __future__ import annotations

import argparse
import json

from bendbench.ground.energy import STROKE_MODES, energy
from bendbench.ground.instance import read_instance
from bendbench.ground.solution import read_solution
from bendbench.harness.records import finite


def arguments(e: argparse.ArgumentParser) -> None:
    """``bendbench evaluate``'s arguments."""
    e.add_argument("instance")
    e.add_argument("solution")
    e.add_argument("--json", action="store_true", help="one JSON object on one line")
    e.add_argument("--strokes", choices=list(STROKE_MODES), default=STROKE_MODES[0],
                   help="stroke term: the seed's (first direction) or either direction")


def run(args: argparse.Namespace) -> int:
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
