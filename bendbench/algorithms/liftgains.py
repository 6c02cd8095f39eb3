"""What a node's unfixed strokes add at least to its QP in the lift search
(:mod:`bendbench.algorithms.liftbound`): for every x in the node's box, f(x) >= f(x*) - gap +
(x - x*)'H(x - x*), and an unfixed stroke t in option k adds w_t (e_k'x - c_k)^2; with r its
residual at x*, A = w r^2 and B = w e_k' H^-1 e_k (:func:`~bendbench.algorithms.liftbound.
_deltas`), that stroke alone adds at least A / (1 + B). Two ways to add the strokes up:

- :func:`split_gain`: shares mu_t >= 0 of the quadratic summing to at most 1, each stroke
  then alone with its share (at least the largest single gain);
- :func:`joint_gain`: H^-1 at the strokes' a and b below Lam times its diagonal, so the
  quadratic is at least a sum of one term per coordinate, and each stroke adds its own
  share whatever the others' periods (strong where the strokes' H^-1 are weakly coupled).

Both are lower bounds of the least completion; the node takes the larger.
"""

from __future__ import annotations

import numpy as np

#: The error allowed in each entry of a node's H^-1 block, relative to its largest entry
#: (measured errors, updated or solved: about 2e-11 of it).
BLOCK_RTOL = 1e-9

#: The shares mu tried by :func:`split_gain`: 0 and a geometric grid from 1 down.
MU_GRID = np.concatenate([[0.0], 0.75 ** np.arange(40)])


def split_gain(A: np.ndarray, B: np.ndarray, valid: np.ndarray) -> float:
    """max over shares mu >= 0 with sum mu <= 1 (searched on MU_GRID by a Lagrangian
    bisection) of sum_t phi_t(mu_t), phi_t(mu) = min over valid k of A mu / (mu + B) (A, B,
    valid (T, K) as :func:`~bendbench.algorithms.liftbound._deltas`): a lower bound of what
    the unfixed strokes add to a node's QP, since f(x) >= f(x*) - gap + sum_t mu_t (x - x*)'
    H(x - x*). At least the largest phi_t(1) (each stroke alone)."""
    g = MU_GRID[None, :, None]
    with np.errstate(invalid="ignore", divide="ignore"):
        val = np.where(valid[:, None, :], A[:, None, :] * g / (g + B[:, None, :]), np.inf)
    val = np.where(g > 0, val, 0.0)
    phi = val.min(axis=2)  # (T, G)
    best = float(phi[:, 1].max(initial=0.0))
    lo, hi = 0.0, float(np.nanmax(np.where(MU_GRID > 0, phi / np.maximum(MU_GRID, 1e-300), 0)))
    rows = np.arange(phi.shape[0])
    for _ in range(50):
        lam = 0.5 * (lo + hi)
        pick = np.argmax(phi - lam * MU_GRID[None, :], axis=1)
        used = float(MU_GRID[pick].sum())
        if used <= 1.0:
            best = max(best, float(phi[rows, pick].sum()))
            hi = lam
        else:
            lo = lam
    return best


def joint_gain(A: np.ndarray, w: np.ndarray, M: np.ndarray | None, free: np.ndarray,
               valid: np.ndarray, need: float = 0.0) -> float:
    """sum_t min over valid k of A_tk / (1 + w_t Lam (D_a,t + D_b,t)) over the unfixed
    strokes ``free`` (T,) (A, valid (T, K) as
    :func:`~bendbench.algorithms.liftbound._deltas`; w (T,) their weights; M the
    node's H^-1 block (2S, 2S), a then b at every stroke; None: 0): a lower bound of what
    they add together to the node's QP. D is M's diagonal at the free strokes' a and b, Lam
    the largest eigenvalue of D^-1/2 M D^-1/2 there (computed, raised by M's round-off of
    BLOCK_RTOL of its largest entry per entry), so H^-1 <= Lam D at those coordinates z. The
    quadratic minimised over the other coordinates is z'(H^-1_zz)^-1 z >= sum_j z_j^2 /
    (Lam D_j), and min over (z_a, z_b) of z_a^2 / p + z_b^2 / q + w (z_a +- z_b + r)^2 is
    w r^2 / (1 + w (p + q)): each stroke adds at least its own share, whatever the others'
    options (the node's box relaxed). 0 when even Lam = 1 would give less than ``need``
    (the eigenvalue is not computed: the caller prunes nothing with it)."""
    if M is None or free.size == 0:
        return 0.0
    S = M.shape[0] // 2
    idx = np.concatenate([free, S + free])
    Mf = M[np.ix_(idx, idx)]
    d = np.diag(Mf).copy()
    eps = BLOCK_RTOL * float(np.abs(M).max(initial=0.0))
    if not (d > eps).all():
        return 0.0
    T = free.size

    def gain(lam: float) -> float:
        with np.errstate(invalid="ignore"):
            den = 1.0 + w * lam * (d[:T] + d[T:])
            return float(np.where(valid, A / den[:, None], np.inf).min(axis=1).sum())

    if gain(1.0) < need:  # Lam >= 1: the joint gain could not reach it
        return 0.0
    r = 1.0 / np.sqrt(d)
    nu = float(np.linalg.eigvalsh(Mf * r[:, None] * r[None, :])[-1])
    return gain(nu * (1.0 + 1e-9) + idx.size * eps / float(d.min()))
