"""``miqp_gauge`` under strokes "either" without the choice columns: a candidate reformulation,
measured against the collection's model by the same solvers in one run.

Usage: python benchmarks/either_gauge.py [--instances mixed-8-s1 arcs-8-s1 waves-8-s1]
       [--solvers cplex scip] [--seconds 60] [--out FILE.md]

Under the either rule a stroke pixel aligns whichever line fits (models/FORMULATIONS.md): the
residual alpha + beta - theta, or alpha + pi/2 - beta - theta2 with theta2 = theta + pi where
theta < pi/4. The second is the first at the gauge image (alpha + pi/2, -beta) (k = 1 of
bendbench/ground/gauge.py's shift; k = -1 where theta2 = theta + pi), and in ``miqp_gauge``
every stroke pixel is a root of its tree, so shifting a root with its whole tree changes no
edge term. Hence min E_either is the minimum of the first rule's gauge model with each
stroke root's box widened from [0, pi/2] to [0, pi] (theta >= pi/4) or [-pi/2, pi/2]
(theta < pi/4), its children's alpha bounds and the cycle edges' jump bounds derived from
those boxes as ``gauge_bounds`` derives them: no binary q, no y = q beta, no McCormick rows.
This script builds that model (Pyomo's writer) beside the collection's ``miqp_gauge`` with
strokes "either" (the vectorised builder), each in the format the solver reads first (SCIP:
.nl, CPLEX: .lp), and solves both in a child process per solve with each solver
(runners/model_files.solve_file, one thread, the wall-clock cap), from no start.
"""

from __future__ import annotations

import argparse
import math
import tempfile
from pathlib import Path
from unittest import mock

import numpy as np
from benchkit import made_by, publish

import bendbench.models.miqp_gauge as mg
from bendbench.ground.instance import Instance, read_instance
from bendbench.models import gauge_bounds as gbm
from bendbench.models.export import export
from bendbench.runners.model_files import FILE_SOLVERS, FileLimits
from bendbench.runners.run import call_in_child

REPO = Path(__file__).resolve().parent.parent
PI = math.pi


def widened(inst: Instance, upper_bound: object) -> gbm.GaugeBounds:
    """``gauge_bounds`` with every stroke root's box widened as the module doc says."""
    gb = gbm.gauge_bounds(inst, upper_bound)
    f = gb.forest
    idx = np.full(inst.mask.shape, -1)
    idx[inst.mask] = np.arange(inst.n_free)
    sp = idx[inst.stroke_y, inst.stroke_x]
    root_lo, root_hi = np.zeros(inst.n_free), np.full(inst.n_free, PI / 2)
    low = inst.theta < PI / 4
    root_lo[sp] = np.where(low, -PI / 2, 0.0)
    root_hi[sp] = np.where(low, PI / 2, PI)
    root = np.arange(inst.n_free)
    for c in f.order:  # parents before children
        e = f.parent_edge[c]
        if e >= 0:
            root[c] = root[f.i[e] if f.j[e] == c else f.j[e]]
    r = np.minimum(f.depth * gb.s, np.sqrt(f.depth * gb.U / 2))
    lo, hi = root_lo[root] - r, root_hi[root] + r
    a, b = f.i[gb.cycle], f.j[gb.cycle]
    p_lo = np.ceil((-gb.s - (hi[a] - lo[b])) / (PI / 2) - 1e-9).astype(np.int64)
    p_hi = np.floor((gb.s - (lo[a] - hi[b])) / (PI / 2) + 1e-9).astype(np.int64)
    return gbm.GaugeBounds(gb.U, gb.s, f, lo, hi, gb.cycle, p_lo, p_hi)


def write_widened(inst: Instance, path: Path) -> None:
    """The widened model of ``inst`` at ``path`` (.lp or .nl: Pyomo's writer)."""
    with mock.patch.object(mg, "gauge_bounds", widened):
        m = mg.build(inst, {"strokes": "first"})
    m.write(str(path), io_options={"symbolic_solver_labels": True})


def fmt_of(solver: str) -> str:
    """The format a solver reads first among .nl and .lp (SCIP: .nl, the adapters: .lp)."""
    return next(f for f in FILE_SOLVERS[solver].reads if f in ("nl", "lp"))


def main() -> int:
    """Solve both models of each instance by each solver; print (and write) the table."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--instances", nargs="+", default=["mixed-8-s1", "arcs-8-s1", "waves-8-s1"])
    ap.add_argument("--solvers", nargs="+", default=["cplex", "scip"])
    ap.add_argument("--seconds", type=float, default=60.0)
    ap.add_argument("--out")
    args = ap.parse_args()
    lines = ["# miqp_gauge under strokes \"either\": the choice columns against widened boxes",
             "", f"{made_by()}: each model from no start, one thread, a {args.seconds:g} s cap "
             "(the reformulation in the script's doc).", "",
             "| instance | solver | model | status | objective | bound | seconds |",
             "| --- | --- | --- | --- | ---: | ---: | ---: |"]
    limits = FileLimits(10 ** 9, args.seconds)
    with tempfile.TemporaryDirectory() as tmp:
        for name in args.instances:
            inst = read_instance(REPO / "instances" / "library" / f"{name}.json")
            for solver in args.solvers:
                fmt = fmt_of(solver)
                files = {"q columns": Path(tmp) / f"{name}-q.{fmt}",
                         "widened": Path(tmp) / f"{name}-w.{fmt}"}
                export(inst, "miqp_gauge", fmt, files["q columns"], {"strokes": "either"},
                       builder="arrays")
                write_widened(inst, files["widened"])
                for label, path in files.items():
                    ans, wall, why = call_in_child("bendbench.runners.model_files",
                                                   "solve_file",
                                                   (solver, str(path), [], limits),
                                                   args.seconds)
                    if ans is None:
                        lines.append(f"| {name} | {solver} | {label} | {why} | | | "
                                     f"{wall:.1f} |")
                        continue
                    o = "" if ans.objective is None else f"{ans.objective:.6g}"
                    b = "" if ans.bound is None else f"{ans.bound:.6g}"
                    lines.append(f"| {name} | {solver} | {label} | {ans.status} | {o} | {b} | "
                                 f"{ans.seconds:.1f} |")
    return publish("\n".join(lines) + "\n", args.out)


if __name__ == "__main__":
    raise SystemExit(main())
