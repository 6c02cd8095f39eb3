"""How SCIP's handling of squares changes its time on ``miqp_exact`` files.

Usage: python benchmarks/scip_convexity.py [--repeats 3] [--time-limit 60] [--out FILE.md]

SCIP simplifies (a + b + ...)^2 into an expanded quadratic when the exponent is at most
``expr/pow/expandmaxexponent`` (default 2) and then does not detect that ``miqp_exact``'s
objective is convex, so it branches spatially. This script exports ``miqp_exact`` (tight
jumps) of the 2x2 and 3x2 ``mixed`` instances (seed 1) as .nl, .lp and .mps and solves each
with SCIP to gap 1e-7 with that parameter at 2 (default) and 1, reporting status, objective,
nodes and the median wall time over the repeats.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

from benchkit import publish

from bendbench.instances import generate
from bendbench.models.export import export


def main() -> int:
    """Run the grid of solves and print (and optionally write) the Markdown table."""
    import pyscipopt

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--time-limit", type=float, default=60.0)
    ap.add_argument("--out")
    args = ap.parse_args()
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for w, h in ((2, 2), (3, 2)):
            inst = generate("mixed", w, h, seed=1)
            for fmt in ("nl", "lp", "mps"):
                path = Path(tmp) / f"m{w}{h}.{fmt}"
                export(inst, "miqp_exact", fmt, path, {"jump_bounds": "tight"})
                for expand in (2, 1):
                    times, last = [], None
                    for _ in range(args.repeats):
                        m = pyscipopt.Model()
                        m.hideOutput()
                        m.readProblem(str(path))
                        m.setParam("limits/time", args.time_limit)
                        m.setParam("limits/gap", 1e-7)
                        m.setParam("expr/pow/expandmaxexponent", expand)
                        t = time.perf_counter()
                        m.optimize()
                        times.append(time.perf_counter() - t)
                        last = (m.getStatus(), m.getObjVal() if m.getNSols() else float("nan"),
                                m.getNNodes())
                    assert last is not None
                    rows.append((f"{w}x{h}", fmt, expand, *last, statistics.median(times)))
                    print(rows[-1], file=sys.stderr, flush=True)
    lines = [
        "# SCIP on miqp_exact: expanded squares versus kept squares",
        "",
        f"Made by `python benchmarks/scip_convexity.py --repeats {args.repeats} --time-limit "
        f"{args.time_limit:g}` with pyscipopt {pyscipopt.__version__}; `mixed` instances, seed "
        "1, `--jump-bounds tight`, gap 1e-7; time is the median wall seconds over the repeats.",
        "",
        "| grid | format | expr/pow/expandmaxexponent | status | objective | nodes | time (s) |",
        "| --- | --- | ---: | --- | ---: | ---: | ---: |",
    ]
    for grid, fmt, expand, status, obj, nodes, t in rows:
        lines.append(f"| {grid} | {fmt} | {expand} | {status} | {obj:.7f} | {nodes} | {t:.2f} |")
    text = "\n".join(lines) + "\n"
    return publish(text, args.out)


if __name__ == "__main__":
    sys.exit(main())
