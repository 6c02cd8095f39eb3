"""The polish QP as a sparse bounded least-squares problem, and an exact solve of it.

With the jumps p fixed, E_angle is ||A x - b||^2 over x = (alpha, beta) at the free pixels
(in row-major order), with one row per residual:

    sqrt(2) (alpha_i - alpha_j + pi/2 p_ij)        per edge
    sqrt(2) ((-1)^p_ij beta_i - beta_j)            per edge
    sqrt(w_i) (alpha_i + beta_i - theta_i)         per stroke pixel (or the second direction's
                                                   residual where q_i = 1, strokes="either")
    sqrt(w_beta) beta_i                            per free pixel

and the box (1), (2) on x. Everything is built from index arrays, no Python loop over pixels.
"""

from __future__ import annotations

import math

import numpy as np
import scipy.sparse as sp
from scipy.optimize import lsq_linear

from .energy import second_theta, sign_of_parity
from .instance import Instance


def pixel_index(inst: Instance) -> np.ndarray:
    """(H, W) int array: column of each free pixel's alpha (row-major order), -1 elsewhere."""
    idx = np.full(inst.mask.shape, -1, dtype=np.int64)
    idx[inst.mask] = np.arange(inst.n_free)
    return idx


def edge_lists(inst: Instance, p_right: np.ndarray, p_up: np.ndarray
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Flat edge arrays (first-end column i, second-end column j, jump p), right edges first."""
    idx = pixel_index(inst)
    ey, ex = np.nonzero(inst.right_edges)
    fy, fx = np.nonzero(inst.up_edges)
    i = np.concatenate([idx[ey, ex], idx[fy, fx]])
    j = np.concatenate([idx[ey, ex + 1], idx[fy + 1, fx]])
    p = np.concatenate([np.asarray(p_right)[ey, ex], np.asarray(p_up)[fy, fx]]).astype(np.int64)
    return i, j, p


def polish_system(inst: Instance, p_right: np.ndarray, p_up: np.ndarray,
                  q: np.ndarray | None = None) -> tuple[sp.csr_matrix, np.ndarray]:
    """The sparse least-squares system (A, b) of the module doc, A of shape (rows, 2|I|).

    ``q`` (shape (S,), 0/1) selects the second direction for stroke pixels (strokes="either").
    """
    n = inst.n_free
    i, j, p = edge_lists(inst, p_right, p_up)
    m = i.size
    r2 = math.sqrt(2.0)
    sgn = sign_of_parity(p)
    idx = pixel_index(inst)
    sc = idx[inst.stroke_y, inst.stroke_x]
    ns = sc.size
    sw = np.sqrt(inst.weight)
    qq = np.zeros(ns, dtype=np.int64) if q is None else np.asarray(q, dtype=np.int64)
    beta_coef = np.where(qq == 1, -1.0, 1.0)
    target = np.where(qq == 1, second_theta(inst.theta) - math.pi / 2, inst.theta)
    rows = np.concatenate([np.arange(m), np.arange(m), m + np.arange(m), m + np.arange(m),
                           2 * m + np.arange(ns), 2 * m + np.arange(ns),
                           2 * m + ns + np.arange(n)])
    cols = np.concatenate([i, j, n + i, n + j, sc, n + sc, n + np.arange(n)])
    vals = np.concatenate([np.full(m, r2), np.full(m, -r2), r2 * sgn, np.full(m, -r2),
                           sw, sw * beta_coef, np.full(n, math.sqrt(inst.w_beta))])
    A = sp.csr_matrix((vals, (rows, cols)), shape=(2 * m + ns + n, 2 * n))
    b = np.concatenate([-r2 * (math.pi / 2) * p, np.zeros(m), sw * target, np.zeros(n)])
    return A, b


def box_bounds(inst: Instance) -> tuple[np.ndarray, np.ndarray]:
    """Lower and upper bounds of x = (alpha, beta), each of shape (2|I|,), radians."""
    n = inst.n_free
    lo = np.concatenate([np.zeros(n), np.full(n, -math.pi / 4)])
    hi = np.concatenate([np.full(n, math.pi / 2), np.full(n, math.pi / 4)])
    return lo, hi


def unpack(inst: Instance, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """alpha, beta of shape (H, W) (NaN outside the mask) from x of shape (2|I|,)."""
    n = inst.n_free
    alpha = np.full(inst.mask.shape, np.nan)
    beta = np.full(inst.mask.shape, np.nan)
    alpha[inst.mask] = x[:n]
    beta[inst.mask] = x[n:]
    return alpha, beta


def polish_exact(inst: Instance, p_right: np.ndarray, p_up: np.ndarray,
                 q: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, float]:
    """Solve the polish QP to optimality with scipy's bounded least squares (small grids).

    Returns alpha, beta (H, W) and the optimal E_angle. Uses BVLS (an exact active-set method)
    up to 4000 variables, the trust-region reflective method beyond.
    """
    A, b = polish_system(inst, p_right, p_up, q)
    lo, hi = box_bounds(inst)
    method = "bvls" if A.shape[1] <= 4000 else "trf"
    res = lsq_linear(A.toarray() if method == "bvls" else A, b, bounds=(lo, hi),
                     method=method, tol=1e-14, lsmr_tol="auto" if method == "trf" else None)
    x = np.clip(res.x, lo, hi)
    alpha, beta = unpack(inst, x)
    r = A @ x - b
    return alpha, beta, float(r @ r)
