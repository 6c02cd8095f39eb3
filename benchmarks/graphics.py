"""What a graphics user gets on a real sketch: BendFields' own hatching beside greedy's and
the corner start's curvature lines, each with its E_angle and time.

Usage: python benchmarks/graphics.py [--sketches chair/l1 coffee/l2 stool/l1]
       [--out-dir results/graphics]

For every named layer of ``instances/sketches`` that has BendFields' ``reference_hatching``
image: the layer at full resolution (``import-sketch``'s reading), then ``bendbench solve``'s
runners ``greedy`` (BendFields' algorithm, the default faithful mode) and ``corner`` (the
corner start with the gauge-class descent), each in a child process with one BLAS thread and
verified and polished like every solve. One PNG per layer, OUT/SKETCH.png: the reference,
greedy's field and corner's field as hatching (``render --style hatching``), and
OUT/README.md with the table of E_angle and seconds.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

from benchkit import made_by

from bendbench.ground.jsonio import write_text
from bendbench.ground.solution import read_solution
from bendbench.harness.render import draw_hatching, draw_reference, pyplot, save_png
from bendbench.instances.sketch import (
    import_sketch,
    layer_files,
    layer_name,
    load_grey,
    reference_hatching,
    sketches_dir,
)

METHODS = ("greedy", "corner")


def main() -> int:
    """Solve, render and tabulate every named layer."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sketches", nargs="+", default=["chair/l1", "coffee/l2", "stool/l1"])
    ap.add_argument("--time-limit", type=float, default=3600.0)
    ap.add_argument("--out-dir", default="results/graphics")
    args = ap.parse_args()
    root = sketches_dir()
    out = Path(args.out_dir)
    out.mkdir(parents=True, exist_ok=True)
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1")
    bendbench = Path(sys.executable).with_name("bendbench")
    rows = ["| sketch | free px | method | E_angle | seconds (build + solve + polish) |",
            "|---|---:|---|---:|---:|"]
    plt = pyplot()
    for ref in args.sketches:
        reference = reference_hatching(root, ref)
        inst = import_sketch(*layer_files(root, ref), 1, layer_name(ref))
        fields = {}
        with tempfile.TemporaryDirectory() as tmp:
            ipath = Path(tmp) / "instance.json"
            inst.write(ipath)
            for m in METHODS:
                spath, rpath = Path(tmp) / f"{m}.json", Path(tmp) / f"{m}.jsonl"
                subprocess.run([str(bendbench), "solve", str(ipath), "--solver", m,
                                "--time-limit", str(args.time_limit), "--record", str(rpath),
                                "-o", str(spath)], check=True, env=env)
                rec = json.loads(rpath.read_text().splitlines()[-1])
                fields[m] = (read_solution(spath, inst), rec["E_angle"], rec["total_s"])
                rows.append(f"| {inst.name} | {inst.n_free} | {m} | {rec['E_angle']:.5g} | "
                            f"{rec['total_s']:.1f} |")
                print(rows[-1], file=sys.stderr, flush=True)
        panels = 1 + len(METHODS)
        fig, axes = plt.subplots(1, panels, figsize=(5.2 * panels, 5.6))
        if reference is not None:
            draw_reference(axes[0], load_grey(reference), "BendFields' reference hatching")
        else:
            axes[0].set_axis_off()
        for ax, m in zip(axes[1:], METHODS, strict=True):
            sol, e, t = fields[m]
            draw_hatching(ax, inst, sol, title=f"{m}: E_angle {e:.4g}, {t:.1f} s")
        fig.tight_layout()
        save_png(fig, out / f"{inst.name}.png", dpi=110, colours=64)
    text = "\n".join([
        "# Real sketches: BendFields' hatching, greedy and corner", "",
        f"{made_by()}; one BLAS thread per solve. E_angle is the verified, "
        "polished energy of `bendbench solve`'s record; the pictures are `render --style "
        "hatching` of each field beside BendFields' `reference_hatching` image.", "", *rows,
        "", *[f"![{layer_name(r)}]({layer_name(r)}.png)" for r in args.sketches], ""])
    write_text(out / "README.md", text)
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
