"""How much of a sketch its strokes cover, and what a JPEG does to the stroke count.

Usage: python benchmarks/sketch_coverage.py [--out results/sketch_coverage.md]

For every shipped layer (instances/sketches) at full resolution: free pixels, stroke pixels
and their share (what ``import-sketch --max-coverage`` is set against), and the stroke count of
the same layer composited over white and saved as JPEG at quality 50, 75, 90 and 95 (Pillow),
relative to the PNG's: as imported (ringing read as white, ``instances.sketch.dering``) and as
decoded (``--no-dering``); what ``instances.sketch.RINGING`` is set against. The same for a
synthetic line drawing (six black arcs of 1 px and a line of 2 px on 256 x 256 white, not
antialiased), the case of a clean sketch: JPEG's ringing around sharp edges reads as faint
strokes.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

from PIL import Image, ImageDraw

from bendbench.instances.sketch import (
    MAX_COVERAGE,
    STROKE_GREY,
    import_sketch,
    layer_files,
    list_layers,
    sketches_dir,
)

QUALITIES = (50, 75, 90, 95)


def line_drawing(path: Path) -> None:
    """The synthetic clean sketch (see the module doc) as a PNG."""
    im = Image.new("RGB", (256, 256), "white")
    d = ImageDraw.Draw(im)
    for j in range(6):
        d.arc([20 + 10 * j, 30 + 8 * j, 230 - 6 * j, 220 - 9 * j], 10 + 20 * j, 200 + 15 * j,
              fill="black", width=1)
    d.line([10, 240, 250, 20], fill="black", width=2)
    im.save(path)


def row(name: str, png: Path, mask: Path | None, tmp: Path) -> str:
    """One table row: the PNG's counts and each JPEG quality's stroke count against it."""
    inst = import_sketch(png, mask, max_coverage=1.0)
    im = Image.open(png).convert("RGBA")
    bg = Image.new("RGBA", im.size, "white")
    bg.alpha_composite(im)
    cells = []
    for q in QUALITIES:
        jpg = tmp / f"q{q}.jpg"
        bg.convert("RGB").save(jpg, quality=q)
        n = import_sketch(jpg, mask, max_coverage=1.0).n_strokes
        raw = import_sketch(jpg, mask, max_coverage=1.0, dering_jpeg=False).n_strokes
        cells.append(f"{n / inst.n_strokes - 1:+.1%} ({raw / inst.n_strokes - 1:+.1%})")
    return (f"| {name} | {inst.n_free} | {inst.n_strokes} | "
            f"{inst.n_strokes / inst.n_free:.3f} | " + " | ".join(cells) + " |")


def main(argv: list[str] | None = None) -> int:
    """Write the table."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="results/sketch_coverage.md")
    args = ap.parse_args(argv)
    root = sketches_dir()
    lines = ["# Stroke coverage of the sketches, and JPEG", "",
             "Made by `python benchmarks/sketch_coverage.py` (its docstring says how). Stroke "
             f"pixels: grey below {STROKE_GREY:g}; `import-sketch` refuses a coverage over "
             f"{MAX_COVERAGE:g} (`--max-coverage`).", "",
             "JPEG columns: stroke pixels of the JPEG against the PNG's, as imported (and in "
             "brackets as decoded, `--no-dering`).", "",
             "| layer | free pixels | stroke pixels | coverage | "
             + " | ".join(f"JPEG q{q}" for q in QUALITIES) + " |",
             "| --- | --- | --- | --- | " + " | ".join("---" for _ in QUALITIES) + " |"]
    with tempfile.TemporaryDirectory() as t:
        tmp = Path(t)
        for ref in list_layers(root):
            lines.append(row(ref, *layer_files(root, ref), tmp))
        line_drawing(tmp / "lines.png")
        lines.append(row("synthetic line drawing", tmp / "lines.png", None, tmp))
    Path(args.out).write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
