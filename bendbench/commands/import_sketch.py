"""``bendbench import-sketch``: turn a raster sketch (and its mask) into an instance file. Its
arguments (:func:`arguments`) and what it does (:func:`run`); :mod:`bendbench.cli` dispatches
to it."""

from __future__ import annotations

import argparse

from bendbench.ground.names import guard_outputs
from bendbench.instances import sketch
from bendbench.instances.sketch import import_sketch


def arguments(imp: argparse.ArgumentParser) -> None:
    """``bendbench import-sketch``'s arguments."""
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


def run(args: argparse.Namespace) -> int:
    """Turn a raster sketch (and its mask) into an instance file."""
    guard_outputs({"-o": args.output}, {"strokes": args.strokes, "--mask": args.mask})
    inst = import_sketch(args.strokes, args.mask, args.downsample, args.name, args.sigma,
                         args.rho, args.invert, args.threshold, args.max_coverage,
                         not args.no_dering)
    inst.write(args.output)
    print(f"{args.output}: {inst.width}x{inst.height}, {inst.n_free} free pixels, "
          f"{inst.n_strokes} stroke pixels")
    return 0
