"""What a singular face costs, and whether a better point than the best known can hold one: a
measurement for issue 43 (a bound from the singularities a turning field must hold).

Usage: python benchmarks/singularities.py [--instances arcs-10-s1 ...] [--out FILE.md]

With r_e = alpha_i - alpha_j + pi/2 p_e the residual of edge e = (i, j), the residuals of a
unit face, taken around it, sum to pi/2 times an integer k_f (the alphas telescope): its index
in quarter turns. A face with k_f != 0 has |sum r_e| >= pi/2 over its four edges, so
sum r_e^2 >= pi^2 / 16 (Cauchy-Schwarz), and since each edge term (4) is at least 2 r_e^2, its
four edge terms sum to at least pi^2 / 8. The fold bound with those four edges left out
(`fold_bound` with edge weights 0 there: bendbench/algorithms/foldbound.py) bounds the rest
of E_angle, so every point with a singular face has

    E_angle >= B_sing = pi^2 / 8 + min over faces f of fold bound without f's edges.

Where B_sing exceeds the best known E_angle, every better point, the optimum included, is free
of singular faces: on a grid without holes its jumps are then a gauge's (p_e = k_i - k_j) and
the field lifts to real angles with every jump 0, a convex problem but for the strokes' term.
The table gives, for each instance, the singular faces of its best point
(results/best-points/), the fold bound and B_sing as shares of the best known E_angle
(results/best.json), and whether B_sing proves the optimum free of singular faces.
"""

from __future__ import annotations

import argparse
import math
import time
from pathlib import Path

import numpy as np
from benchkit import made_by, publish
from both_directions import faces

from bendbench.algorithms.foldbound import fold_bound
from bendbench.algorithms.polish import edge_lists
from bendbench.ground.instance import Instance, read_instance
from bendbench.ground.jsonio import load_json
from bendbench.ground.solution import read_solution

REPO = Path(__file__).resolve().parent.parent
FACE = math.pi ** 2 / 8


def face_indices(inst: Instance, alpha: np.ndarray, p_right: np.ndarray, p_up: np.ndarray
                 ) -> np.ndarray:
    """(F,) the index k_f of every unit face (faces' order) of a point, in quarter turns:
    the residuals around the face over pi/2, an integer up to round-off (checked)."""
    i, j, p = edge_lists(inst, p_right, p_up)
    a = alpha[inst.mask]
    r = a[i] - a[j] + math.pi / 2 * p
    F = faces(inst)  # right (y, x), right (y+1, x), up (y, x), up (y, x+1)
    k = (r[F[:, 0]] + r[F[:, 3]] - r[F[:, 1]] - r[F[:, 2]]) / (math.pi / 2)
    kr = np.rint(k)
    if not np.allclose(k, kr, atol=1e-6):
        raise AssertionError(f"a face's residuals do not sum to a quarter turn: {k}")
    return kr.astype(np.int64)


def singular_bound(inst: Instance) -> float:
    """B_sing of the module doc: the least E_angle of a point with a singular face."""
    low = math.inf
    for f in faces(inst):
        w = np.ones(inst.n_edges)
        w[f] = 0.0
        low = min(low, fold_bound(inst, edge_weight=w).bound)
    return FACE + low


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
             "one fold solve per face.", "",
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
