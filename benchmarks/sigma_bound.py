"""A relaxation tried for issue 43 (proven gaps on turning fields), against the fold bound:
the symmetric functions of the cross's two lines.

Usage: python benchmarks/sigma_bound.py [--instances arcs-10-s1 ...] [--out FILE.md]

With the cross's lines d1 = alpha + beta and d2 = alpha - beta + pi/2 as unit complex numbers
w_k = exp(2i d_k) (a line is its direction mod pi), sigma1 = w1 + w2 and sigma2 = w1 w2 do not
depend on which line is first nor on the jumps. The edge term is the squared distance of the
two crosses in the flat quotient of (d1, d2) by pi-shifts and the swap, and (sigma1, sigma2) / 4
is 1-Lipschitz there (its stretch squared, 4 (3 + cos 2(d1 - d2)) / 16, is at most 1), so
edge term >= (|d sigma1|^2 + |d sigma2|^2) / 16. A stroke term w (d1 - theta)^2 is
>= w |t - w1|^2 / 4 >= w |sigma2 - t sigma1 + t^2|^2 / 16 with t = exp(2i theta), since
|t^2 - sigma1 t + sigma2| = |t - w1| |t - w2| <= 2 |t - w1|. The minimum of the resulting
complex least-squares problem (one sparse solve) bounds min E_angle.

It reports that minimum next to the fold bound, and at each instance's best known point the
share of the edge energy that (|d sigma1|^2 + |d sigma2|^2) / 16 captures (the fold's share
is in the issue: 0.60-0.68 on arcs, ellipse and spiral).
"""

from __future__ import annotations

import argparse
import platform
import sys
from pathlib import Path

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spl
from benchkit import publish

from bendbench.algorithms.foldbound import fold_bound
from bendbench.algorithms.polish import pixel_index
from bendbench.ground.energy import energy
from bendbench.ground.gauge import edge_ends
from bendbench.ground.instance import Instance, read_instance
from bendbench.ground.solution import read_solution

REPO = Path(__file__).resolve().parents[1]


def sigma_bound(inst: Instance) -> float:
    """min over sigma in C^(2n) of sum_E (|d sigma1|^2 + |d sigma2|^2) / 16 + sum_S w_s
    |sigma2 - t sigma1 + t^2|^2 / 16 (module doc), by LSQR on the stacked residuals."""
    n = inst.n_free
    i, j = edge_ends(inst)
    s = pixel_index(inst)[inst.stroke_y, inst.stroke_x]
    t = np.exp(2j * inst.theta)
    m, S = i.size, s.size
    rows = np.r_[np.arange(m), np.arange(m)]
    ones = np.r_[np.ones(m), -np.ones(m)]
    e1 = sp.coo_matrix((ones, (rows, np.r_[i, j])), shape=(m, 2 * n))
    e2 = sp.coo_matrix((ones, (rows, np.r_[i + n, j + n])), shape=(m, 2 * n))
    sw = np.sqrt(inst.weight)
    st = sp.coo_matrix((np.r_[-t * sw, sw], (np.r_[np.arange(S), np.arange(S)], np.r_[s, s + n])),
                       shape=(S, 2 * n))
    A = sp.vstack([e1, e2, st]).tocsr().astype(complex)
    b = np.r_[np.zeros(2 * m), -(t**2) * sw]
    x = spl.lsqr(A, b, atol=1e-14, btol=1e-14, iter_lim=200000)[0]
    r = A @ x - b
    return float(np.vdot(r, r).real) / 16


def share_at(inst: Instance, alpha: np.ndarray, beta: np.ndarray, e_smooth: float) -> float:
    """(|d sigma1|^2 + |d sigma2|^2) / 16 summed over the edges at a point, over its E_smooth."""
    w1 = np.exp(2j * (alpha + beta)[inst.mask])
    w2 = np.exp(2j * (alpha - beta + np.pi / 2)[inst.mask])
    s1, s2 = w1 + w2, w1 * w2
    i, j = edge_ends(inst)
    return float((np.abs(s1[i] - s1[j])**2 + np.abs(s2[i] - s2[j])**2).sum() / 16 / e_smooth)


def main() -> int:
    """Compute and print (and optionally write) the Markdown table."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--instances", nargs="+", default=[
        "arcs-10-s1", "ellipse-10-s1", "spiral-10-s1", "waves-10-s1", "crossing-10-s1",
        "mixed-10-s1"])
    ap.add_argument("--out")
    args = ap.parse_args()
    lines = ["# The symmetric-function relaxation against the fold bound", "",
             f"Made by `python benchmarks/sigma_bound.py --instances {' '.join(args.instances)}`"
             f" on {platform.machine()}, Python {platform.python_version()}: the relaxation of "
             "the script's doc (a valid lower bound of min E_angle) next to the fold bound, "
             "and the share of the edge energy its edge terms capture at the best known point "
             "(`results/best-points/`).", "",
             "| instance | best E_angle | fold bound | sigma bound | sigma's edge share |",
             "| --- | ---: | ---: | ---: | ---: |"]
    above = 0
    for name in args.instances:
        inst = read_instance(REPO / "instances" / "library" / f"{name}.json")
        sol = read_solution(REPO / "results" / "best-points" / f"{name}.best.json.gz", inst)
        e = energy(inst, sol.alpha, sol.beta, sol.p_right, sol.p_up)
        share = share_at(inst, sol.alpha, sol.beta, e.E_smooth) if e.E_smooth > 0 else 0.0
        fold, sigma = fold_bound(inst).bound, sigma_bound(inst)
        above += sigma > fold
        lines.append(f"| {name} | {e.E_angle:.4f} | {fold:.4f} | {sigma:.4f} | {share:.3f} |")
    lines += ["", f"Above the fold bound on {above} of {len(args.instances)} instances. Its "
              "edge terms see half of a field that turns both lines together (the stretch "
              "bound is tight only where the two lines coincide), and a stroke pins sigma to "
              "a line of C^2, not a point."]
    return publish("\n".join(lines) + "\n", args.out)


if __name__ == "__main__":
    sys.exit(main())
