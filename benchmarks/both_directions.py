"""Two relaxations that see both directions of a cross, measured by their local minima: a
measurement for issue 43 (a bound for turning fields), before either is made a bound.

Usage: python benchmarks/both_directions.py [--instances arcs-10-s1 ...] [--starts 6]
       [--out FILE.md]

A relaxation's least local minimum found is an upper estimate of its minimum: a bound from
that relaxation (its SDP, its exact branch and bound) can be no higher. Where that estimate
lies below the fold bound, the relaxation is not worth building; where it lies near the
optimum, it is. Each relaxation's value at the instance's best point (results/best-points/)
is checked to lie below the point's E_angle (the inequalities behind it, at that point).

1. **Polyvector with |sigma2| = 1** (benchmarks/polyvector_share.py's sigma1 = w1 + w2,
   sigma2 = w1 w2, w = exp(2i d) of the two lines): every edge term is at least
   max(|d sigma1|^2, |d sigma2|^2) / 8; a stroke term w (d1 - theta)^2 at least
   w |t^2 - sigma1 t + sigma2|^2 / 16 with t = exp(2i theta) (|w1 - t| <= 2 |d1 - theta|,
   |w2 - t| <= 2); w_beta beta^2 at least w_beta |sigma1|^2 / 16 (|sigma1| = 2 |sin 2 beta|).
   Minimised over sigma2 on the unit circle and |sigma1| <= 2 (L-BFGS on the angle of sigma2
   and a smoothed maximum, from the best point and from random starts).
2. **Two folds with coupled parities**: with f1, f2 the folds of the two lines
   (bendbench/algorithms/foldbound.py's fold, 1-Lipschitz on the lines mod pi), A = f1 + f2,
   B = f1 - f2 and s_e = (-1)^p_e, the edge term is at least [(d A)^2 + (B_i - s_e B_j)^2] / 2
   (the lines matched by the jump's parity); and since the residuals r_e = alpha_i - alpha_j
   + pi/2 p_e of a face sum to pi/2 times its index, a face of odd index has sum r_e^2 >=
   pi^2 / 16 over its four edges. Splitting each edge term as lambda times the first bound
   plus (1 - lambda) times 2 r_e^2 (half to each of its faces), every point has
   E_angle >= lambda/2 sum_E [(d A)^2 + (B_i - s_e B_j)^2] + (1 - lambda) pi^2/16 #odd faces
   + sum_S w ((A + B)/2 - fold theta)^2. Minimised by alternating the (A, B) linear system
   with single flips of s_e, from the best point's parities, from all even and at random.
"""

from __future__ import annotations

import argparse
import math
import platform
from pathlib import Path

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from benchkit import publish
from polyvector_share import sigmas
from scipy.optimize import minimize

from bendbench.algorithms.foldbound import fold, fold_bound
from bendbench.algorithms.polish import edge_lists, pixel_index
from bendbench.algorithms.singularities import faces
from bendbench.ground.energy import energy
from bendbench.ground.instance import Instance, read_instance
from bendbench.ground.solution import read_solution

REPO = Path(__file__).resolve().parent.parent
FACE_COST = math.pi ** 2 / 16


def polyvector_objective(z: np.ndarray, inst: Instance, tau: float | None = None) -> float:
    """Relaxation 1 at z = (angle of sigma2 (n,), Re sigma1 (n,), Im sigma1 (n,)); ``tau``
    smooths the maximum (and penalises |sigma1| > 2) for the optimiser, None: exact."""
    n = inst.n_free
    i, j, _ = edge_lists(inst, np.zeros((inst.height, inst.width - 1), int),
                         np.zeros((inst.height - 1, inst.width), int))
    s2, s1 = np.exp(1j * z[:n]), z[n:2 * n] + 1j * z[2 * n:]
    a, b = np.abs(s1[i] - s1[j]) ** 2 / 8, np.abs(s2[i] - s2[j]) ** 2 / 8
    m = np.maximum(a, b)
    if tau is not None:
        m = m + tau * np.log(np.exp((a - m) / tau) + np.exp((b - m) / tau))
    sc = pixel_index(inst)[inst.stroke_y, inst.stroke_x]
    t = np.exp(2j * inst.theta)
    out = m.sum() + (inst.weight * np.abs(t * t - s1[sc] * t + s2[sc]) ** 2 / 16).sum() \
        + inst.w_beta * (np.abs(s1) ** 2).sum() / 16
    if tau is not None:
        out += 1e3 * (np.maximum(0.0, np.abs(s1) ** 2 - 4) ** 2).sum()
    return float(out)


def polyvector_minima(inst: Instance, alpha: np.ndarray, beta: np.ndarray, starts: int
                      ) -> tuple[float, float]:
    """(relaxation 1 at the point, its least local minimum found over ``starts`` starts)."""
    n = inst.n_free
    s1, s2 = sigmas(alpha[inst.mask], beta[inst.mask])
    z0 = np.concatenate([np.angle(s2), s1.real, s1.imag])
    rng = np.random.default_rng(0)
    best = math.inf
    for k in range(starts):
        z = z0.copy() if k == 0 else np.concatenate([rng.uniform(-np.pi, np.pi, n),
                                                     rng.normal(0, 0.5, 2 * n)])
        for tau in (1e-2, 1e-3, 1e-4):
            z = minimize(polyvector_objective, z, args=(inst, tau), method="L-BFGS-B",
                         options={"maxiter": 5000}).x
        c = z[n:2 * n] + 1j * z[2 * n:]
        c = np.where(np.abs(c) > 2, 2 * c / np.maximum(np.abs(c), 1e-300), c)
        z = np.concatenate([z[:n], c.real, c.imag])
        best = min(best, polyvector_objective(z, inst))
    return polyvector_objective(z0, inst), best


def two_fold_value(inst: Instance, s: np.ndarray, lam: float, F: np.ndarray
                   ) -> tuple[float, np.ndarray, np.ndarray]:
    """Relaxation 2 minimised over (A, B) for the edge signs ``s`` (m,): (value, A, B)."""
    n = inst.n_free
    i, j, _ = edge_lists(inst, np.zeros((inst.height, inst.width - 1), int),
                         np.zeros((inst.height - 1, inst.width), int))
    m = i.size
    sc = pixel_index(inst)[inst.stroke_y, inst.stroke_x]
    r = np.arange(m)
    c = math.sqrt(lam / 2)
    rows_a = sp.csr_matrix((np.concatenate([np.full(m, c), np.full(m, -c)]),
                            (np.concatenate([r, r]), np.concatenate([i, j]))), shape=(m, 2 * n))
    rows_b = sp.csr_matrix((np.concatenate([np.full(m, c), -c * s]),
                            (np.concatenate([r, r]), np.concatenate([n + i, n + j]))),
                           shape=(m, 2 * n))
    k = np.arange(sc.size)
    sw = np.sqrt(inst.weight) / 2
    rows_s = sp.csr_matrix((np.concatenate([sw, sw]), (np.concatenate([k, k]),
                                                      np.concatenate([sc, n + sc]))),
                           shape=(sc.size, 2 * n))
    M = sp.vstack([rows_a, rows_b, rows_s]).tocsr()
    rhs = np.concatenate([np.zeros(2 * m), np.sqrt(inst.weight) * fold(inst.theta)])
    N = (M.T @ M + 1e-12 * sp.eye(2 * n)).tocsc()
    x = spla.spsolve(N, M.T @ rhs)
    odd = int((np.prod(s[F], axis=1) < 0).sum()) if F.size else 0
    val = float(((M @ x - rhs) ** 2).sum()) + (1 - lam) * FACE_COST * odd
    return val, x[:n], x[n:]


def two_fold_minima(inst: Instance, alpha: np.ndarray, beta: np.ndarray, p_right: np.ndarray,
                    p_up: np.ndarray, lam: float, starts: int) -> tuple[float, float, float]:
    """(relaxation 2 at the point with its own A, B and parities, minimised over (A, B) at
    the point's parities, its least local minimum over ``starts`` starts)."""
    i, j, p = edge_lists(inst, p_right, p_up)
    F = faces(inst)
    s0 = np.where(p % 2 == 0, 1.0, -1.0)
    d1 = (alpha + beta)[inst.mask]
    d2 = (alpha - beta)[inst.mask] + math.pi / 2
    f1, f2 = fold(np.mod(d1 + math.pi / 4, math.pi) - math.pi / 4), \
        fold(np.mod(d2 + math.pi / 4, math.pi) - math.pi / 4)
    A, B = f1 + f2, f1 - f2
    sc = pixel_index(inst)[inst.stroke_y, inst.stroke_x]
    at_point = (lam / 2 * ((A[i] - A[j]) ** 2 + (B[i] - s0 * B[j]) ** 2).sum()
                + (1 - lam) * FACE_COST * int((np.prod(s0[F], axis=1) < 0).sum())
                + (inst.weight * ((A[sc] + B[sc]) / 2 - fold(inst.theta)) ** 2).sum())
    own = two_fold_value(inst, s0, lam, F)[0]
    rng = np.random.default_rng(1)
    best = math.inf
    for k in range(starts):
        s = s0.copy() if k == 0 else np.ones_like(s0) if k == 1 else \
            np.where(rng.random(s0.size) < 0.5, 1.0, -1.0)
        val, A, B = two_fold_value(inst, s, lam, F)
        for _ in range(50):
            improved = False
            for e in rng.permutation(s.size):  # a flip's change at fixed (A, B)
                t = s.copy()
                t[e] = -t[e]
                d = lam / 2 * ((B[i[e]] - t[e] * B[j[e]]) ** 2 - (B[i[e]] - s[e] * B[j[e]]) ** 2)
                fe = F[(F == e).any(axis=1)]
                d += (1 - lam) * FACE_COST * (int((np.prod(t[fe], axis=1) < 0).sum())
                                              - int((np.prod(s[fe], axis=1) < 0).sum()))
                if d < -1e-12:
                    s, improved = t, True
            new, A, B = two_fold_value(inst, s, lam, F)
            if not improved or new >= val - 1e-12:
                val = min(val, new)
                break
            val = new
        best = min(best, val)
    return float(at_point), own, best


def main() -> int:
    """Compute and print (and optionally write) the Markdown table."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--instances", nargs="+", default=[
        "arcs-10-s1", "ellipse-10-s1", "spiral-10-s1", "waves-10-s1", "crossing-10-s1"])
    ap.add_argument("--starts", type=int, default=6)
    ap.add_argument("--lam", type=float, nargs="+", default=[0.5, 0.8])
    ap.add_argument("--out")
    args = ap.parse_args()
    head = ("| instance | E_angle | fold | poly at point | poly min found | "
            + " | ".join(f"2-fold l={x:g} at point / own parities / min found" for x in args.lam)
            + " |")
    lines = ["# Two relaxations that see both directions: their local minima", "",
             f"Made by `python benchmarks/both_directions.py --instances "
             f"{' '.join(args.instances)} --starts {args.starts} --lam "
             f"{' '.join(f'{x:g}' for x in args.lam)}` on {platform.machine()}, Python "
             f"{platform.python_version()} (the relaxations in the script's doc). A minimum "
             "found is an upper estimate of the relaxation's minimum: no bound from it can be "
             "higher.", "", head, "|" + " --- |" * (5 + len(args.lam))]
    for name in args.instances:
        inst = read_instance(REPO / "instances" / "library" / f"{name}.json")
        sol = read_solution(REPO / "results" / "best-points" / f"{name}.best.json.gz", inst)
        E = energy(inst, sol.alpha, sol.beta, sol.p_right, sol.p_up).E_angle
        fb = fold_bound(inst).bound
        pv_at, pv_min = polyvector_minima(inst, sol.alpha, sol.beta, args.starts)
        assert pv_at <= E * (1 + 1e-9), (name, pv_at, E)
        cells = []
        for lam in args.lam:
            at, own, low = two_fold_minima(inst, sol.alpha, sol.beta, sol.p_right, sol.p_up,
                                           lam, args.starts)
            assert at <= E * (1 + 1e-9), (name, lam, at, E)
            cells.append(f"{at / E:.3f} / {own / E:.3f} / {low / E:.3f}")
        lines.append(f"| {name} | {E:.4f} | {fb / E:.3f} | {pv_at / E:.3f} | {pv_min / E:.3f} | "
                     + " | ".join(cells) + " |")
    lines += ["", "Every column but E_angle is a share of E_angle."]
    return publish("\n".join(lines) + "\n", args.out)


if __name__ == "__main__":
    raise SystemExit(main())
