"""Size and build/write time of every formulation in every file format it can be written to.

Usage: python benchmarks/model_sizes.py [--sizes 16 64 128] [--repeats 3] [--out FILE.md]

For each size N it reads the library instance ``mixed-N-s1`` and, for every registered
formulation with its default options (``qp_polish`` with all jumps 0), reports the variables
by type, constraints, constraint nonzeros, the median Pyomo build time, and per format the
median write time (through ``bendbench.models.export``'s writer, column map included) and the
file size. Times are wall seconds, medians over ``--repeats`` runs.
"""

from __future__ import annotations

import argparse
import platform
import statistics
import sys
import tempfile
import time
from pathlib import Path

import pyomo
from benchkit import publish

from bendbench.ground.colmap import FILE_FORMATS
from bendbench.ground.instance import read_instance
from bendbench.instances.library import library_path
from bendbench.models import FORMULATIONS
from bendbench.models.common import make, resolve_options
from bendbench.models.writer import dump_meta, model_stats, refusal, write_model


def main() -> int:
    """Measure and print (and optionally write) the Markdown table."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[16, 64, 128])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--out")
    args = ap.parse_args()
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for n in args.sizes:
            inst = read_instance(library_path(f"mixed-{n}-s1"))
            for f in FORMULATIONS.values():
                opts = resolve_options(f, {})
                builds, model = [], None
                for _ in range(args.repeats):
                    t = time.perf_counter()
                    model = make(f, inst, opts)
                    builds.append(time.perf_counter() - t)
                stats = model_stats(model)
                for fmt in FILE_FORMATS:
                    why = refusal(f, fmt)
                    if why:
                        rows.append((n, inst.n_free, f.name, fmt, stats, statistics.median(builds),
                                     None, None))
                        continue
                    path = Path(tmp) / f"{f.name}-{n}.{fmt}"
                    writes = []
                    for _ in range(args.repeats):
                        t = time.perf_counter()
                        write_model(model, f, fmt, path, dump_meta(inst, f, opts))
                        writes.append(time.perf_counter() - t)
                    rows.append((n, inst.n_free, f.name, fmt, stats, statistics.median(builds),
                                 statistics.median(writes), path.stat().st_size))
                print(f"{n}x{n} {f.name} done", file=sys.stderr, flush=True)
    lines = [
        "# Model sizes and Pyomo build/write times",
        "",
        f"Made by `python benchmarks/model_sizes.py --sizes {' '.join(map(str, args.sizes))} "
        f"--repeats {args.repeats}` on {platform.machine()}, Python "
        f"{platform.python_version()}, Pyomo {pyomo.version.version}. Instances "
        "`mixed-N-s1` of the library, default options (jumps free, paper McCormick except "
        "`miqp_exact`, strokes first); times are wall-second medians over the repeats; "
        "`-` marks a format that cannot hold the model.",
        "",
        "| grid | formulation | format | continuous | binary | integer | constraints | "
        "nonzeros | objective vars | build (s) | write (s) | file (MB) |",
        "| --- | --- | --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |",
    ]
    for n, _free, name, fmt, st, tb, tw, size in rows:
        w = "-" if tw is None else f"{tw:.2f}"
        mb = "-" if size is None else f"{size / 1e6:.2f}"
        lines.append(f"| {n}x{n} | {name} | {fmt} | {st['continuous']} | {st['binary']} | "
                     f"{st['integer']} | {st['constraints']} | {st['nonzeros']} | "
                     f"{st['objective_vars']} | {tb:.2f} | "
                     f"{w} | {mb} |")
    text = "\n".join(lines) + "\n"
    return publish(text, args.out)


if __name__ == "__main__":
    sys.exit(main())
