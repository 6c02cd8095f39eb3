"""The globally-optimal-direction-field baseline (Knoeppel et al. 2013): a complex 4-RoSy solve.

An orthogonal cross at angle alpha is the complex number u = exp(4 i alpha) (a 4-direction
field). Minimise the quadratic

    sum_E 2 |u_i - u_j|^2 + sum_S w_i |u_i - exp(4 i theta_i)|^2 + eps sum_I |u_i|^2

(a sparse linear system (2 L + W + eps I) u = W g with L the graph Laplacian of the free
pixels; its matrix is real, symmetric and positive definite, so one real Cholesky
factorisation, :class:`bendbench.algorithms.linsolve.Factor`, solves for the real and the
imaginary part), read alpha = arg(u) / 4 wrapped into [0, pi/2), set beta = 0, and pick every
jump as the best one in {-1, 0, 1} for those angles. eps = 1e-9 only makes components without
strokes solvable (their u is 0 and alpha is 0 there).
"""

from __future__ import annotations

import math

import numpy as np
import scipy.sparse as sp

from bendbench.algorithms.linsolve import Factor
from bendbench.algorithms.polish import edge_lists, pixel_index
from bendbench.ground.energy import best_jumps
from bendbench.ground.instance import Instance

EPS = 1e-9

Point = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]


def complex_field(inst: Instance) -> np.ndarray:
    """The minimiser u of the module doc, shape (|I|,) complex, in row-major pixel order."""
    n = inst.n_free
    H, W = inst.height, inst.width
    i, j, _ = edge_lists(inst, np.zeros((H, W - 1), int), np.zeros((H - 1, W), int))
    ones = np.ones(i.size)
    adj = sp.coo_matrix((ones, (i, j)), shape=(n, n))
    adj = (adj + adj.T).tocsr()
    deg = np.asarray(adj.sum(axis=1)).ravel()
    lap = sp.diags(deg) - adj
    sc = pixel_index(inst)[inst.stroke_y, inst.stroke_x]
    wdiag = np.zeros(n)
    np.add.at(wdiag, sc, inst.weight)
    rhs = np.zeros(n, dtype=complex)
    np.add.at(rhs, sc, inst.weight * np.exp(4j * inst.theta))
    factor = Factor((2.0 * lap + sp.diags(wdiag + EPS)).tocsr())
    return factor.solve(rhs.real) + 1j * factor.solve(rhs.imag)


def smooth_complex(inst: Instance) -> Point:
    """The complex field's cross as a point: alpha = arg(u) / 4 in [0, pi/2), beta = 0, every
    jump the best for those angles. Returns (alpha, beta) (H, W) radians (NaN off the mask),
    p_right (H, W-1) and p_up (H-1, W) integers."""
    u = complex_field(inst)
    alpha = np.full(inst.mask.shape, np.nan)
    alpha[inst.mask] = np.mod(np.angle(u) / 4.0, math.pi / 2)
    beta = np.where(inst.mask, 0.0, np.nan)
    pr, pu = best_jumps(inst, alpha, beta)
    return alpha, beta, pr, pu
