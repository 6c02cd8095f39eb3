"""Two relaxations of min E_angle on an embedding of the crosses that sees both directions, a
measurement for issue 43 (proven gaps on turning fields), against the fold bound.

Usage: python benchmarks/embedding_bounds.py [--instances spiral-10-s1 ...] [--rank 8]
       [--starts 3] [--out FILE.md]

**The embedding.** With a cross (alpha, beta) in the box,

    Phi(alpha, beta) = (exp(4i alpha) cos(2 beta) / 4, exp(2i alpha) sin(2 beta) / 2)  in C^2

is the same at (alpha, beta) and at its glide (alpha + pi/2, -beta), so it is a function on the
band of crosses, and |dPhi|^2 = d alpha^2 + (cos^2 2beta + sin^2 2beta / 4) d beta^2 <=
d alpha^2 + d beta^2: it is 1-Lipschitz, and an isometry along alpha (a field that turns both
directions together). So every edge term, whatever its jump, is at least 2 |Phi_i - Phi_j|^2
(the fold's tau sees only the first direction: it is an isometry along alpha = beta). At each
instance's best point (results/best-points/) the column ``Phi's share`` is the share of the
edge energy 2 |d Phi|^2 captures (the fold's (d tau)^2 beside it); each edge's inequality is
checked there.

The stroke terms decide what a relaxation on Phi is worth:

1. **Hull.** With K_theta = {Phi(theta - b, b) : |b| <= pi/4} (the crosses whose first
   direction is theta), |Phi(alpha, beta) - Phi(theta - beta, beta)| <= |alpha + beta - theta|
   (a move along alpha), so w (alpha + beta - theta)^2 >= w dist(Phi, conv K_theta)^2, and
   min E_angle >= min over Phi in (C^2)^n of sum_E 2 |d Phi|^2 + sum_S w dist(Phi_s,
   conv K_theta_s)^2, a convex problem. Eliminating the pixels without a stroke (a Schur
   complement T of the Laplacian) and the stroke residuals leaves a convex quadratic over a
   product of hulls, minimised by accelerated projected gradient over weights on K points of
   each curve. ``hull found`` is the value at the point reached (an upper value of the
   relaxation's minimum: no bound from it can be higher); ``hull proven`` that value less its
   Frank-Wolfe gap (the linear minimum over each continuous curve at most the samples' least
   value less |g| sqrt(2) h / 2, h the sample step; the curve's speed is at most sqrt(2)).
2. **Shor (the semidefinite relaxation).** Each stroke term is bounded below by a quadratic
   psi_s in (1, Phi_s), fitted by a linear program (the largest mean over a 121 x 61 grid of
   the box, at most the stroke term at its points and at least 0 on 6000 points of the
   ellipsoid 16 |Phi_1|^2 + 4 |Phi_2|^2 = 1 on which Phi lies; then lowered by twice its
   largest excess over the term on a grid four times finer, and 1e-5), and the w_beta term by
   w_beta |Phi_2|^2 <= w_beta beta^2. The Gram matrix of (1, Phi) over every pixel, with that
   ellipsoid's trace 1 in each pixel's block, is the semidefinite relaxation; ``Shor found`` is
   the least Burer-Monteiro local minimum at rank ``--rank`` from ``--starts`` random starts
   (L-BFGS): an upper value of the relaxation's minimum. A psi_s above its stroke term at the
   best point would be a fit that misses the grid's gaps: that is checked.

Every column but E_angle is a share of E_angle.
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
from scipy.optimize import linprog, minimize

from bendbench.algorithms.foldbound import fold_bound, fold_terms, point_terms
from bendbench.algorithms.polish import pixel_index
from bendbench.ground.energy import edge_energies, energy
from bendbench.ground.gauge import edge_ends
from bendbench.ground.instance import Instance, read_instance
from bendbench.ground.solution import read_solution

REPO = Path(__file__).resolve().parent.parent
#: The ellipsoid 16 |Phi_1|^2 + 4 |Phi_2|^2 = 1 that Phi lies on, per real coordinate.
ELLIPSOID = np.array([16.0, 16.0, 4.0, 4.0])
PAIRS = [(k, m) for k in range(4) for m in range(k, 4)]


def embed(alpha: np.ndarray, beta: np.ndarray) -> np.ndarray:
    """Phi (module doc) of crosses (any shape, radians) as (..., 4) real coordinates."""
    p1 = np.exp(4j * alpha) * np.cos(2 * beta) / 4
    p2 = np.exp(2j * alpha) * np.sin(2 * beta) / 2
    return np.stack([p1.real, p1.imag, p2.real, p2.imag], axis=-1)


def monomials(x: np.ndarray) -> np.ndarray:
    """(..., 15): 1, the four coordinates of x (..., 4) and their ten products (PAIRS)."""
    cols = [np.ones(x.shape[:-1])] + [x[..., k] for k in range(4)]
    cols += [x[..., k] * x[..., m] for k, m in PAIRS]
    return np.stack(cols, axis=-1)


def laplacian(inst: Instance) -> sp.csr_matrix:
    """The grid's Laplacian (n, n), unit conductances."""
    n = inst.n_free
    i, j = edge_ends(inst)
    m = i.size
    return sp.coo_matrix((np.r_[np.ones(2 * m), -np.ones(2 * m)],
                          (np.r_[i, j, i, j], np.r_[i, j, j, i])), shape=(n, n)).tocsr()


def hull_relaxation(inst: Instance, samples: int = 64, iters: int = 20000
                    ) -> tuple[float, float]:
    """(found, proven) of the hull relaxation (module doc, 1)."""
    s = pixel_index(inst)[inst.stroke_y, inst.stroke_x]
    A = 2.0 * laplacian(inst)
    inner = np.setdiff1d(np.arange(inst.n_free), s)
    S = A[s][:, s].toarray()
    if inner.size:
        X = spla.splu(A[inner][:, inner].tocsc()).solve(A[s][:, inner].T.toarray())
        S = S - A[s][:, inner] @ X
    W = np.diag(inst.weight)
    T = S - S @ np.linalg.solve(S + W, S)  # min over the residuals e of (c+e)'S(c+e) + e'We
    T = 0.5 * (T + T.T)
    b = np.linspace(-math.pi / 4, math.pi / 4, samples)
    P = embed(inst.theta[:, None] - b[None, :], np.broadcast_to(b, (inst.n_strokes, samples)))
    step_h = b[1] - b[0]
    lip = 2 * max(float(np.linalg.eigvalsh(T)[-1]), 1e-12) * float(
        (np.linalg.norm(P, axis=(1, 2)) ** 2).max())
    mu = np.zeros((inst.n_strokes, samples))
    mu[:, samples // 2] = 1.0
    y, tk = mu.copy(), 1.0

    def grad(m: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
        c = np.einsum("sk,skd->sd", m, P)
        tc = T @ c
        return float((c * tc).sum()), c, 2 * tc

    for _ in range(iters):
        _, _, g = grad(y)
        new = _simplex(y - np.einsum("sd,skd->sk", g, P) / lip)
        tn = (1 + math.sqrt(1 + 4 * tk * tk)) / 2
        y, mu, tk = new + (tk - 1) / tn * (new - mu), new, tn
    f, c, g = grad(mu)
    lin = np.einsum("sd,skd->sk", g, P)
    gap = float(((g * c).sum(axis=1) - lin.min(axis=1)
                 + np.linalg.norm(g, axis=1) * math.sqrt(2) * step_h / 2).sum())
    return f, f - gap


def _simplex(V: np.ndarray) -> np.ndarray:
    """Each row of V projected on the unit simplex."""
    U = -np.sort(-V, axis=1)
    css = np.cumsum(U, axis=1) - 1
    ind = np.arange(1, V.shape[1] + 1)
    rho = V.shape[1] - 1 - np.argmax((U - css / ind > 0)[:, ::-1], axis=1)
    th = css[np.arange(V.shape[0]), rho] / (rho + 1)
    return np.maximum(V - th[:, None], 0.0)


def stroke_quadratics(inst: Instance) -> np.ndarray:
    """(S, 15): each stroke's psi (module doc, 2) as coefficients of :func:`monomials`, times
    its weight."""
    ga, gb = np.meshgrid(np.linspace(0, math.pi / 2, 121), np.linspace(-math.pi / 4,
                                                                       math.pi / 4, 61),
                         indexing="ij")
    ga, gb = ga.ravel(), gb.ravel()
    box = monomials(embed(ga, gb))
    u = np.random.default_rng(1).standard_normal((6000, 4))
    u /= np.sqrt((ELLIPSOID * u ** 2).sum(axis=1))[:, None]
    sphere = monomials(u)
    fa, fb = np.meshgrid(np.linspace(0, math.pi / 2, 481), np.linspace(-math.pi / 4,
                                                                       math.pi / 4, 241),
                         indexing="ij")
    fa, fb = fa.ravel(), fb.ravel()
    fine = monomials(embed(fa, fb))
    out = []
    for t in inst.theta:
        res = linprog(-box.mean(axis=0), A_ub=np.vstack([box, -sphere]),
                      b_ub=np.concatenate([(ga + gb - t) ** 2, np.zeros(len(sphere))]),
                      bounds=[(None, None)] * box.shape[1], method="highs")
        c = res.x
        # lowered by twice its largest excess on a grid four times finer, and 1e-5
        c[0] -= 2 * max(float((fine @ c - (fa + fb - t) ** 2).max()), 0.0) + 1e-5
        out.append(c)
    return np.array(out) * inst.weight[:, None]


def shor_relaxation(inst: Instance, C: np.ndarray, rank: int, starts: int) -> float:
    """The least Burer-Monteiro local minimum of the Shor relaxation (module doc, 2)."""
    n = inst.n_free
    i, j = edge_ends(inst)
    st = pixel_index(inst)[inst.stroke_y, inst.stroke_x]

    def objective(z: np.ndarray) -> tuple[float, np.ndarray]:
        Z = z.reshape(1 + 4 * n, rank)
        n0 = np.linalg.norm(Z[0])
        blocks = Z[1:].reshape(n, 4, rank)
        nb = np.sqrt(np.einsum("k,nkr->n", ELLIPSOID, blocks ** 2))
        y0, Y = Z[0] / n0, blocks / nb[:, None, None]
        dY = Y[i] - Y[j]
        f = 2 * float((dY ** 2).sum()) + inst.w_beta * float((Y[:, 2:] ** 2).sum())
        gY = np.zeros_like(Y)
        np.add.at(gY, i, 4 * dY)
        np.add.at(gY, j, -4 * dY)
        gY[:, 2:] += 2 * inst.w_beta * Y[:, 2:]
        Ys = Y[st]
        lin = np.einsum("r,skr->sk", y0, Ys)
        quad = np.stack([np.einsum("sr,sr->s", Ys[:, k], Ys[:, m]) for k, m in PAIRS], -1)
        f += float(C[:, 0].sum() + (C[:, 1:5] * lin).sum() + (C[:, 5:] * quad).sum())
        g0 = np.einsum("sk,skr->r", C[:, 1:5], Ys)
        gs = C[:, 1:5][:, :, None] * y0[None, None, :]
        for q, (k, m) in enumerate(PAIRS):
            c = C[:, 5 + q][:, None]
            if k == m:
                gs[:, k] += 2 * c * Ys[:, k]
            else:
                gs[:, k] += c * Ys[:, m]
                gs[:, m] += c * Ys[:, k]
        np.add.at(gY, st, gs)
        radial = np.einsum("nkr,nkr->n", gY, Y)[:, None, None] * ELLIPSOID[None, :, None]
        gB = (gY - Y * radial) / nb[:, None, None]
        return f, np.concatenate([(g0 - y0 * (g0 @ y0)) / n0, gB.ravel()])

    rng = np.random.default_rng(0)
    return min(minimize(objective, rng.standard_normal((1 + 4 * n) * rank), jac=True,
                        method="L-BFGS-B", options={"maxiter": 20000, "gtol": 1e-9}).fun
               for _ in range(starts))


def main() -> int:
    """Compute and print (and optionally write) the Markdown table."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--instances", nargs="+", default=[
        "spiral-10-s1", "ellipse-10-s1", "arcs-10-s1", "waves-10-s1", "crossing-10-s1"])
    ap.add_argument("--rank", type=int, default=8)
    ap.add_argument("--starts", type=int, default=3)
    ap.add_argument("--out")
    args = ap.parse_args()
    lines = ["# Two relaxations on an embedding of the crosses that sees both directions", "",
             f"Made by `python benchmarks/embedding_bounds.py --instances "
             f"{' '.join(args.instances)} --rank {args.rank} --starts {args.starts}` on "
             f"{platform.machine()}, Python {platform.python_version()} (the embedding and "
             "the relaxations in the script's doc). A value found is an upper value of its "
             "relaxation's minimum: no bound from that relaxation can be higher.", "",
             "| instance | E_angle | fold's share of the edges | Phi's share | fold | "
             "hull found | hull proven | Shor found |", "|" + " --- |" * 8]
    for name in args.instances:
        inst = read_instance(REPO / "instances" / "library" / f"{name}.json")
        sol = read_solution(REPO / "results" / "best-points" / f"{name}.best.json.gz", inst)
        en = energy(inst, sol.alpha, sol.beta, sol.p_right, sol.p_up)
        E = en.E_angle
        right, up = edge_energies(inst, sol.alpha, sol.beta, sol.p_right, sol.p_up)
        terms = np.concatenate([right[inst.right_edges], up[inst.up_edges]])  # edge_ends' order
        phi = embed(sol.alpha[inst.mask], sol.beta[inst.mask])
        i, j = edge_ends(inst)
        phi_edges = 2 * ((phi[i] - phi[j]) ** 2).sum(axis=1)
        assert (phi_edges <= terms * (1 + 1e-9) + 1e-12).all(), name
        fold_edges, _ = fold_terms(inst, point_terms(inst, sol.alpha, sol.beta))
        C = stroke_quadratics(inst)
        st = pixel_index(inst)[inst.stroke_y, inst.stroke_x]
        psi = (monomials(phi[st]) * C).sum(axis=1)
        a, b = sol.alpha[inst.mask][st], sol.beta[inst.mask][st]
        assert (psi <= inst.weight * (a + b - inst.theta) ** 2 + 1e-9).all(), name
        found, proven = hull_relaxation(inst)
        shor = shor_relaxation(inst, C, args.rank, args.starts)
        lines.append(f"| {name} | {E:.4f} | {fold_edges.sum() / terms.sum():.3f} | "
                     f"{phi_edges.sum() / terms.sum():.3f} | {fold_bound(inst).bound / E:.3f} | "
                     f"{found / E:.3f} | {proven / E:.3f} | {shor / E:.3f} |")
    lines += ["", "Where Phi keeps more of the edge energy than the fold and both relaxations "
              "still lie below it, what they lose is in the strokes: a stroke term bounded in "
              "Phi alone (by its hull's distance, or by a quadratic below it on the box and "
              "at least 0 on the ellipsoid) holds a stroke's point far less than the fold's "
              "w (tau - fold theta)^2 does."]
    return publish("\n".join(lines) + "\n", args.out)


if __name__ == "__main__":
    raise SystemExit(main())
