"""How much of the edge energy each symmetric function of a cross sees at the best known
points, one at a time: a measurement for issue 43 (a bound that sees both directions).

Usage: python benchmarks/polyvector_share.py [--instances arcs-10-s1 ...] [--out FILE.md]

With the cross's lines d1 = alpha + beta, d2 = alpha - beta + pi/2 as w_k = exp(2i d_k),
sigma1 = w1 + w2 = 2i sin(2 beta) exp(2i alpha) and sigma2 = w1 w2 = -exp(4i alpha) do not
depend on the order of the lines nor on the jumps. For either matching of the lines,
|d sigma1| <= |d w1| + |d w2| and |d sigma2| <= |d w1| + |d w2| (|w| = 1), and
|d w| = 2 |sin d d| <= 2 |d d| (chord <= arc, d d taken mod pi), so the edge term
(d d1)^2 + (d d2)^2 is at least |d sigma1|^2 / 8 and at least |d sigma2|^2 / 8, each alone
(their sum over 8 is not: it reaches twice the edge term where the two lines coincide).
benchmarks/sigma_bound.py used the sum over 16. The table gives, at each instance's best point
(results/best-points/), the share of the edge energy E_smooth that sum(|d sigma2|^2) / 8,
sum(|d sigma1|^2) / 8, their per-edge maximum over 8 and the sum over 16 capture, and the
largest ratio of the per-edge maximum to the edge term over random pairs of crosses (at most 1
where the inequality holds).
"""

from __future__ import annotations

import argparse
import platform
import sys
from pathlib import Path

import numpy as np
from benchkit import publish

from bendbench.ground.energy import energy
from bendbench.ground.gauge import edge_ends
from bendbench.ground.instance import Instance, read_instance
from bendbench.ground.solution import read_solution

REPO = Path(__file__).resolve().parent.parent


def sigmas(alpha: np.ndarray, beta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(sigma1, sigma2) of crosses (alpha, beta, radians; any equal shapes), complex."""
    return 2j * np.sin(2 * beta) * np.exp(2j * alpha), -np.exp(4j * alpha)


def edge_terms(inst: Instance, alpha: np.ndarray, beta: np.ndarray
               ) -> tuple[np.ndarray, np.ndarray]:
    """|d sigma1|^2 / 8 and |d sigma2|^2 / 8 on every edge (right edges, then up), (m,)."""
    s1, s2 = sigmas(alpha[inst.mask], beta[inst.mask])
    i, j = edge_ends(inst)
    return np.abs(s1[i] - s1[j]) ** 2 / 8, np.abs(s2[i] - s2[j]) ** 2 / 8


def worst_ratio(n: int = 1_000_000, seed: int = 0) -> float:
    """The largest max(|d sigma1|^2, |d sigma2|^2) / 8 / edge term over ``n`` random pairs of
    crosses (half of them close), the edge term at its best jump in -3..3."""
    rng = np.random.default_rng(seed)
    a1, a2 = rng.uniform(0, np.pi / 2, n), rng.uniform(0, np.pi / 2, n)
    b1, b2 = rng.uniform(-np.pi / 4, np.pi / 4, n), rng.uniform(-np.pi / 4, np.pi / 4, n)
    h = n // 2
    a2[:h] = a1[:h] + rng.normal(0, 0.1, h)
    b2[:h] = np.clip(b1[:h] + rng.normal(0, 0.1, h), -np.pi / 4, np.pi / 4)
    term = np.full(n, np.inf)
    for p in range(-3, 4):
        term = np.minimum(term, 2 * ((a1 - a2 + np.pi / 2 * p) ** 2
                                     + ((1 - 2 * (p % 2)) * b1 - b2) ** 2))
    (x1, x2), (y1, y2) = sigmas(a1, b1), sigmas(a2, b2)
    low = np.maximum(np.abs(x1 - y1) ** 2, np.abs(x2 - y2) ** 2) / 8
    return float((low / np.maximum(term, 1e-300)).max())


def main() -> int:
    """Compute and print (and optionally write) the Markdown table."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--instances", nargs="+", default=[
        "arcs-10-s1", "ellipse-10-s1", "spiral-10-s1", "waves-10-s1", "crossing-10-s1",
        "mixed-10-s1", "arcs-12-s1", "spiral-12-s1", "crossing-12-s1"])
    ap.add_argument("--out")
    args = ap.parse_args()
    lines = ["# What each symmetric function of a cross sees of the edge energy", "",
             f"Made by `python benchmarks/polyvector_share.py --instances "
             f"{' '.join(args.instances)}` on {platform.machine()}, Python "
             f"{platform.python_version()} (the inequalities in the script's doc).", "",
             "| instance | E_smooth | sigma2 / 8 | sigma1 / 8 | max / 8 | sum / 16 |",
             "| --- | ---: | ---: | ---: | ---: | ---: |"]
    for name in args.instances:
        inst = read_instance(REPO / "instances" / "library" / f"{name}.json")
        sol = read_solution(REPO / "results" / "best-points" / f"{name}.best.json.gz", inst)
        es = energy(inst, sol.alpha, sol.beta, sol.p_right, sol.p_up).E_smooth
        t1, t2 = edge_terms(inst, sol.alpha, sol.beta)
        sh = [float(x.sum()) / es for x in (t2, t1, np.maximum(t1, t2), (t1 + t2) / 2)]
        lines.append(f"| {name} | {es:.4f} | " + " | ".join(f"{s:.3f}" for s in sh) + " |")
    lines += ["", f"Largest max / 8 over the edge term on 10^6 random pairs of crosses: "
              f"{worst_ratio():.6f}."]
    return publish("\n".join(lines) + "\n", args.out)


if __name__ == "__main__":
    sys.exit(main())
