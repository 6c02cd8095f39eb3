"""R_0's branch and bound (``bendbench.algorithms.liftbound.lifted_bound``) with the split gain
alone and with the joint gain as well (``bendbench.algorithms.liftgains``): nodes, seconds and
bound against a fixed target, on library instances.

Usage: python benchmarks/lift_gains.py [--cases arcs-12-s1:2.71801 spiral-16-s1:6.2 ...]
                                       [--time-limit 600] [--out FILE.md]

Each case ``INSTANCE:TARGET`` runs the search against TARGET (a value at or below the best
known, so that the search must close every node below it) once with each gain rule, in turn,
in this process; a search that closes proves R_0 >= its bound. Nodes do not depend on the
machine; seconds do (the ratio is measured in one run).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from benchkit import made_by, publish

from bendbench.algorithms.liftbound import lifted_bound
from bendbench.ground.instance import read_instance

REPO = Path(__file__).resolve().parent.parent
#: Targets at the best known E_angle (the 10x10 grids and arcs-16 certified), and two that
#: spiral-16's searches reached (its best known is 8.11303).
CASES = ["arcs-10-s1:1.93275", "crossing-10-s1:4.29411", "spiral-10-s1:4.59833",
         "arcs-16-s1:3.04072", "spiral-16-s1:6.2", "spiral-16-s1:6.52"]


def main() -> int:
    """Run every case with each gain rule; print (and optionally write) the Markdown table."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", nargs="+", default=CASES)
    ap.add_argument("--time-limit", type=float, default=600.0)
    ap.add_argument("--out")
    args = ap.parse_args()
    lines = ["# The lift search's node gains", "",
             f"{made_by()}: R_0's branch and bound against each target, with the split gain "
             "alone and with the joint gain as well (the search's default), time limit "
             f"{args.time_limit:g} s each. closed: every node below the target closed (the "
             "bound proven); ratios: joint over split, measured in one run.", "",
             "| instance | target | gains | bound | closed | nodes | seconds | node ratio | "
             "time ratio |", "| --- | ---: | --- | ---: | --- | ---: | ---: | ---: | ---: |"]
    for case in args.cases:
        name, _, target = case.partition(":")
        inst = read_instance(REPO / "instances" / "library" / f"{name}.json")
        got = {}
        for joint in (False, True):
            r = lifted_bound(inst, float(target), node_limit=10**8,
                             time_limit=args.time_limit, joint=joint)
            got[joint] = r
            print(f"{name} {target} joint={joint}: {r.bound:.6g} closed={r.complete} "
                  f"{r.nodes} nodes {r.seconds:.1f} s", file=sys.stderr, flush=True)
        for joint, label in ((False, "split"), (True, "split and joint")):
            r = got[joint]
            ratios = (f"{r.nodes / got[False].nodes:.2f} | {r.seconds / got[False].seconds:.2f}"
                      if joint else " | ")
            lines.append(f"| {name} | {target} | {label} | {r.bound:.6g} | "
                         f"{'yes' if r.complete else 'no'} | {r.nodes} | {r.seconds:.1f} | "
                         f"{ratios} |")
    return publish("\n".join(lines) + "\n", args.out)


if __name__ == "__main__":
    sys.exit(main())
