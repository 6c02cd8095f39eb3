"""What a singular face costs, and whether a better point than the best known can hold one: a
measurement for issue 43 (a bound from the singularities a turning field must hold).

Usage: python benchmarks/singularities.py [--instances arcs-10-s1 ...] [--out FILE.md]

B_sing (``bendbench.algorithms.singularities``, the bound in its doc) is the least E_angle a
point with a singular face can have: pi^2 / 8 for the face's four edges plus the fold bound of
the rest.

Where B_sing exceeds the best known E_angle, every better point, the optimum included, is free
of singular faces: on a grid without holes its jumps are then a gauge's (p_e = k_i - k_j) and
the field lifts to real angles with every jump 0, a convex problem but for the strokes' term
(``bendbench.algorithms.liftbound``, which ``bendbench bound --method lift`` searches).
The table gives, for each instance, the singular faces of its best point
(results/best-points/), the fold bound and B_sing as shares of the best known E_angle
(results/best.json), and whether B_sing proves the optimum free of singular faces.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from benchkit import made_by, publish

from bendbench.algorithms.foldbound import fold_bound
from bendbench.algorithms.singularities import face_indices, singular_bound
from bendbench.ground.instance import read_instance
from bendbench.ground.jsonio import load_json
from bendbench.ground.solution import read_solution

REPO = Path(__file__).resolve().parent.parent


def main() -> int:
    """Compute and print (and optionally write) the Markdown table."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--instances", nargs="+", default=[
        f"{f}-{n}-s1" for n in (10, 12) for f in
        ("arcs", "ellipse", "spiral", "waves", "crossing", "mixed")]
        + [f"{f}-16-s1" for f in ("arcs", "ellipse", "spiral", "waves", "crossing")]
        + ["mixed-16-s1", "arcs-32-s1", "spiral-32-s1", "ellipse-32-s1", "waves-32-s1",
           "mixed-32-s1"])
    ap.add_argument("--out")
    args = ap.parse_args()
    best = load_json(REPO / "results" / "best.json")["instances"]
    lines = ["# What a singular face costs", "",
             f"{made_by()} (the bound in the script's doc). Shares of the best known "
             "E_angle; `singular faces`: those of the best point; `free`: B_sing above the "
             "best known, so that no better point has a singular face; seconds: B_sing's, "
             "one dense inverse of the fold's matrix.", "",
             "| instance | best known E_angle | status | singular faces | fold | B_sing | free "
             "| seconds |", "| --- | ---: | --- | ---: | ---: | ---: | --- | ---: |"]
    for name in args.instances:
        inst = read_instance(REPO / "instances" / "library" / f"{name}.json")
        sol = read_solution(REPO / "results" / "best-points" / f"{name}.best.json.gz", inst)
        e = float(best[name]["E_angle"])
        k = face_indices(inst, sol.alpha, sol.p_right, sol.p_up)
        t = time.perf_counter()
        bs = singular_bound(inst)
        sec = time.perf_counter() - t
        fb = fold_bound(inst).bound
        lines.append(f"| {name} | {e:.5g} | {best[name]['status']} | {int((k != 0).sum())} | "
                     f"{fb / e:.3f} | {bs / e:.3f} | {'yes' if bs > e else 'no'} | "
                     f"{sec:.1f} |")
    return publish("\n".join(lines) + "\n", args.out)


if __name__ == "__main__":
    raise SystemExit(main())
