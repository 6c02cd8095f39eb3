"""SCIP on the cubic MINLP (9) of a 2x3 grid: can it prove the brute-force optimum?

Usage: python benchmarks/scip_cubic.py [--jump-bounds free|tight] [--variant default|priority]
       [--time-limit 900]

The 2x3 instance of ``tests/test_export.py`` (7 edges; brute-force optimum of E_angle 0.10734).
Writes ``minlp_cubic`` as .nl, solves it with SCIP (``expr/pow/expandmaxexponent = 1``, gap
1e-4) and prints status, incumbent, dual bound, nodes and seconds. ``--variant priority`` gives
every integer variable branching priority 1000 (branch on p1, p2 before any spatial branching).
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from bendbench.algorithms.bruteforce import brute_force
from bendbench.ground.instance import Instance
from bendbench.models.export import export


def two_by_three() -> Instance:
    """The 2x3 grid with three strokes of the slow global-optimum test."""
    s = [(0, 0, 0.1, 1.0), (2, 1, 1.9, 1.0), (1, 0, -0.5, 0.5)]
    return Instance(name="2x3", width=3, height=2, mask=np.ones((2, 3), bool),
                    stroke_x=np.array([v[0] for v in s]), stroke_y=np.array([v[1] for v in s]),
                    theta=np.array([v[2] for v in s]), weight=np.array([v[3] for v in s]),
                    w_beta=1e-6)


def main() -> int:
    """Solve once and print one line of figures."""
    import pyscipopt

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--jump-bounds", choices=["free", "tight"], default="free")
    ap.add_argument("--variant", choices=["default", "priority"], default="default")
    ap.add_argument("--time-limit", type=float, default=900.0)
    args = ap.parse_args()
    inst = two_by_three()
    best = brute_force(inst).energy
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "cubic.nl"
        export(inst, "minlp_cubic", "nl", path, {"jump_bounds": args.jump_bounds})
        m = pyscipopt.Model()
        m.hideOutput()
        m.readProblem(str(path))
        m.setParam("limits/time", args.time_limit)
        m.setParam("limits/gap", 1e-4)
        m.setParam("expr/pow/expandmaxexponent", 1)
        if args.variant == "priority":
            for v in m.getVars():
                if v.vtype() in ("BINARY", "INTEGER"):
                    m.chgVarBranchPriority(v, 1000)
        t = time.perf_counter()
        m.optimize()
        secs = time.perf_counter() - t
        inc = m.getObjVal() if m.getNSols() else float("nan")
        print(f"2x3 jumps {args.jump_bounds}, {args.variant}: {m.getStatus()}, incumbent "
              f"{inc:.5f} (brute force {best:.5f}), dual bound {m.getDualbound():.4g}, "
              f"{m.getNNodes()} nodes, {secs:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
