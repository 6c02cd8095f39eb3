"""``bendbench generate``: write one synthetic instance. Its arguments (:func:`arguments`) and
what it does (:func:`run`); :mod:`bendbench.cli` dispatches to it."""

from __future__ import annotations

import argparse

from bendbench.commands.common import size
from bendbench.ground.names import guard_outputs
from bendbench.instances import FAMILIES, generate
from bendbench.instances.geometry import MASKS


def arguments(g: argparse.ArgumentParser) -> None:
    """``bendbench generate``'s arguments."""
    g.add_argument("--family", required=True, choices=sorted(FAMILIES))
    g.add_argument("--size", required=True, type=size, help="N (square) or WxH")
    g.add_argument("--seed", type=int, default=0)
    g.add_argument("--mask", choices=list(MASKS), default="full")
    g.add_argument("--noise", type=float, default=0.0,
                   help="half-width of uniform angle noise on theta, radians")
    g.add_argument("--gaps", type=float, default=0.0,
                   help="fraction of each stroke's length removed in gaps")
    g.add_argument("--w-beta", type=float, default=1e-6, help="weight of E_beta")
    g.add_argument("--name", help="instance name (default: from the arguments)")
    g.add_argument("-o", "--output", required=True)


def run(args: argparse.Namespace) -> int:
    """Write one synthetic instance."""
    guard_outputs({"-o": args.output}, {})
    width, height = args.size
    inst = generate(args.family, width, height, seed=args.seed, mask=args.mask,
                    noise=args.noise, gaps=args.gaps, w_beta=args.w_beta, name=args.name)
    inst.write(args.output)
    print(f"{args.output}: {inst.name}, {inst.width}x{inst.height}, {inst.n_free} free pixels, "
          f"{inst.n_strokes} stroke pixels, {inst.n_edges} edges")
    return 0
