"""The energies every result is scored with (the single source of truth for every number).

With alpha, beta of shape (H, W) (radians; values outside the mask are ignored) and integer
jumps p_right (H, W-1), p_up (H-1, W) (ignored where the edge does not exist):

    E_smooth  = sum_E 2[(alpha_i - alpha_j + pi/2 p_ij)^2 + ((-1)^p_ij beta_i - beta_j)^2]  (3),(4)
    E_strokes = sum_S w_i (alpha_i + beta_i - theta_i)^2                                      (5)
    E_beta    = sum_I beta_i^2                                                                (6)
    E_angle   = E_smooth + E_strokes + w_beta E_beta          (w_strokes = 1, as in the seed)

and the 1-norm energy, every square replaced by an absolute value, (10), (20), (21):

    E_L1 = sum_E 2[|alpha_i - alpha_j + pi/2 p_ij| + |(-1)^p_ij beta_i - beta_j|]
         + sum_S w_i |alpha_i + beta_i - theta_i| + w_beta sum_I |beta_i|

For edge (i, j), i is the first end: the left pixel of a right edge, the lower of an up edge.
The functions accept any real angles; only files are checked against the box (1), (2).
Everything is vectorised over the grid.

``strokes="either"`` scores the variant of models/FORMULATIONS.md in which each stroke pixel aligns
whichever direction of its cross fits better: the residual is the smaller in magnitude of
r1 = alpha + beta - theta (first direction) and r2 = alpha + pi/2 - beta - theta2 (second),
with theta2 = theta + pi when theta < pi/4, else theta. The shift puts theta2 in [pi/4, 5pi/4),
the range of the second direction over the box; without it a stroke with theta in
[-pi/4, 0) could never be met by an orthogonal cross's second direction.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from bendbench.ground.instance import Instance

HALF_PI = math.pi / 2


@dataclass(frozen=True)
class Energy:
    """The parts of E_angle and E_L1 at one point (all floats, radians squared or radians).

    ``E_mixed = E_L1_smooth + E_strokes + w_beta E_beta`` is the objective of the 1-norm
    formulations (10)-(17) that keep squared stroke and beta terms.
    """

    E_angle: float
    E_smooth: float
    E_strokes: float
    E_beta: float
    E_L1: float
    E_L1_smooth: float
    E_L1_strokes: float
    E_L1_beta: float
    E_mixed: float

    def as_dict(self) -> dict[str, float]:
        """The energies as a plain dict, keys as the attribute names."""
        return asdict(self)


def sign_of_parity(p: np.ndarray) -> np.ndarray:
    """(-1)^p for an integer array p (any shape), as float64 (+1 even, -1 odd)."""
    return 1.0 - 2.0 * np.mod(np.asarray(p, dtype=np.int64), 2)


def edge_residuals(inst: Instance, alpha: np.ndarray, beta: np.ndarray, p_right: np.ndarray,
                   p_up: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The two residuals of every edge term (4).

    Returns ``(ra_right, rb_right, ra_up, rb_up)``: ra = alpha_i - alpha_j + pi/2 p_ij and
    rb = (-1)^p_ij beta_i - beta_j, of shapes (H, W-1) and (H-1, W), zero where no edge.
    """
    a = np.where(inst.mask, alpha, 0.0)
    b = np.where(inst.mask, beta, 0.0)
    er, eu = inst.right_edges, inst.up_edges
    pr = np.where(er, p_right, 0).astype(np.int64)
    pu = np.where(eu, p_up, 0).astype(np.int64)
    ra_r = np.where(er, a[:, :-1] - a[:, 1:] + HALF_PI * pr, 0.0)
    rb_r = np.where(er, sign_of_parity(pr) * b[:, :-1] - b[:, 1:], 0.0)
    ra_u = np.where(eu, a[:-1, :] - a[1:, :] + HALF_PI * pu, 0.0)
    rb_u = np.where(eu, sign_of_parity(pu) * b[:-1, :] - b[1:, :], 0.0)
    return ra_r, rb_r, ra_u, rb_u


def edge_energies(inst: Instance, alpha: np.ndarray, beta: np.ndarray, p_right: np.ndarray,
                  p_up: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """E_smooth^ij (4) of every edge: arrays (H, W-1) for right and (H-1, W) for up edges."""
    ra_r, rb_r, ra_u, rb_u = edge_residuals(inst, alpha, beta, p_right, p_up)
    return 2.0 * (ra_r**2 + rb_r**2), 2.0 * (ra_u**2 + rb_u**2)


STROKE_MODES = ("first", "either")


def second_theta(theta: np.ndarray) -> np.ndarray:
    """theta2: the target of the second direction, theta + pi where theta < pi/4, shape (S,)."""
    return np.where(theta < math.pi / 4, theta + math.pi, theta)


def stroke_residuals(inst: Instance, alpha: np.ndarray, beta: np.ndarray,
                     strokes: str = "first") -> np.ndarray:
    """The stroke residual at every stroke pixel, shape (S,), radians.

    ``"first"``: alpha_i + beta_i - theta_i (5). ``"either"``: of that and
    alpha_i + pi/2 - beta_i - theta2_i, the one of smaller magnitude (module doc).
    """
    x, y = inst.stroke_x, inst.stroke_y
    r1 = alpha[y, x] + beta[y, x] - inst.theta
    if strokes == "first":
        return r1
    if strokes != "either":
        raise ValueError(f"strokes must be one of {STROKE_MODES}, got {strokes!r}")
    r2 = alpha[y, x] + HALF_PI - beta[y, x] - second_theta(inst.theta)
    return np.where(np.abs(r2) < np.abs(r1), r2, r1)


def best_stroke_choice(inst: Instance, alpha: np.ndarray, beta: np.ndarray) -> np.ndarray:
    """q_i in {0, 1} per stroke pixel, shape (S,): 1 where the second direction fits better."""
    x, y = inst.stroke_x, inst.stroke_y
    r1 = alpha[y, x] + beta[y, x] - inst.theta
    r2 = alpha[y, x] + HALF_PI - beta[y, x] - second_theta(inst.theta)
    return (np.abs(r2) < np.abs(r1)).astype(np.int64)


def energy(inst: Instance, alpha: np.ndarray, beta: np.ndarray, p_right: np.ndarray,
           p_up: np.ndarray, strokes: str = "first") -> Energy:
    """Evaluate E_angle and E_L1 with their parts at (alpha, beta, p); see the module doc.

    ``strokes`` selects the stroke term: the seed's ``"first"`` or the ``"either"`` variant.
    """
    ra_r, rb_r, ra_u, rb_u = edge_residuals(inst, alpha, beta, p_right, p_up)
    r_s = stroke_residuals(inst, alpha, beta, strokes)
    b = np.where(inst.mask, beta, 0.0)
    e_smooth = 2.0 * float((ra_r**2).sum() + (rb_r**2).sum() + (ra_u**2).sum() + (rb_u**2).sum())
    e_strokes = float((inst.weight * r_s**2).sum())
    e_beta = float((b**2).sum())
    l1_smooth = 2.0 * float(np.abs(ra_r).sum() + np.abs(rb_r).sum()
                            + np.abs(ra_u).sum() + np.abs(rb_u).sum())
    l1_strokes = float((inst.weight * np.abs(r_s)).sum())
    l1_beta = float(np.abs(b).sum())
    return Energy(
        E_angle=e_smooth + e_strokes + inst.w_beta * e_beta,
        E_smooth=e_smooth, E_strokes=e_strokes, E_beta=e_beta,
        E_L1=l1_smooth + l1_strokes + inst.w_beta * l1_beta,
        E_L1_smooth=l1_smooth, E_L1_strokes=l1_strokes, E_L1_beta=l1_beta,
        E_mixed=l1_smooth + e_strokes + inst.w_beta * e_beta,
    )


def best_jumps(inst: Instance, alpha: np.ndarray, beta: np.ndarray
               ) -> tuple[np.ndarray, np.ndarray]:
    """For fixed angles, the jump in {-1, 0, 1} minimising each edge's term (4).

    Returns p_right (H, W-1) and p_up (H-1, W), int64, 0 where no edge; ties go to the jump of
    smallest magnitude. By the bounded-jumps fact of models/FORMULATIONS.md no other integer does
    better when alpha lies in [0, pi/2].
    """
    H, W = inst.height, inst.width
    best_r, best_u = np.zeros((H, W - 1), np.int64), np.zeros((H - 1, W), np.int64)
    cost_r = cost_u = None
    for p in (0, 1, -1):
        pr = np.full((H, W - 1), p, np.int64)
        pu = np.full((H - 1, W), p, np.int64)
        er, eu = edge_energies(inst, alpha, beta, pr, pu)
        if cost_r is None:
            cost_r, cost_u = er, eu
            continue
        better_r, better_u = er < cost_r - 1e-15, eu < cost_u - 1e-15
        best_r[better_r], best_u[better_u] = p, p
        cost_r, cost_u = np.minimum(cost_r, er), np.minimum(cost_u, eu)
    return (np.where(inst.right_edges, best_r, 0), np.where(inst.up_edges, best_u, 0))
