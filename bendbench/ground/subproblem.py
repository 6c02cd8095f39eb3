"""A block subproblem of E_angle: the data a decomposition bound hands to an exact solver, and
its energy (the single source of truth for every block's number, as ``energy`` is for
instances).

A subproblem has n pixels and m edges (local indices). Pixel k carries alpha_k in
[alpha_lo_k, alpha_hi_k] and beta_k in [-pi/4, pi/4] (radians). Its energy at a point
(alpha, beta, p, q), p (m,) integer jumps and q (S,) stroke branches in {0, 1}, is

    E_sub = sum_e w_e [(alpha_i - alpha_j + pi/2 p_e)^2 + ((-1)^p_e beta_i - beta_j)^2]
          + sum_s w_s (a_s + b_s - theta_s)^2 + sum_k wb_k beta_k^2
          + sum_k (t_k^alpha alpha_k + t_k^beta beta_k) + offset,

with p_e in [p_lo_e, p_hi_e] (``p_lo == p_hi``: a fixed jump) and
|alpha_i - alpha_j + pi/2 p_e| <= r_cap_e on every edge with a free jump. A stroke term (5)
names the first direction of the cross in its box representative (a_s, b_s)
(models/FORMULATIONS.md (1), (2)): a
stroke pixel whose alpha range leaves the box [0, pi/2] on one side has a branch q_s, and
(a_s, b_s) = (alpha_s + shift_s q_s, (1 - 2 q_s) beta_s) with shift_s = +pi/2 below the box
(q_s = 1: alpha_s in [alpha_lo, 0]) and -pi/2 above it (q_s = 1: alpha_s in [pi/2, alpha_hi]);
q_s = 0 keeps alpha_s in [0, pi/2]. The box's two ends are the same cross (alpha, beta) ~
(alpha + pi/2, -beta) with different stroke terms, so at alpha_s = 0 (below) or pi/2 (above)
both branches are allowed, as the box allows both ends. Every array is float64 except the
integer indices and jump ranges.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

HALF_PI = math.pi / 2
QUARTER_PI = math.pi / 4
#: How far a point may leave a range or a residual its cap and still count as inside.
TOL = 1e-9


@dataclass(frozen=True, eq=False)
class Subproblem:
    """A block subproblem (module doc).

    Attributes:
        name: what it is a block of, for messages.
        alpha_lo, alpha_hi: (n,) alpha range of every pixel, radians.
        stroke, theta, weight: (S,) stroke pixels (local index), targets (radians, in
            [-pi/4, 3pi/4)) and weights w_s > 0.
        shift: (S,) +pi/2, -pi/2 or 0: the branch shift of each stroke (0: range in the box).
        beta_weight: (n,) wb_k >= 0 (w_beta for the pixels the block owns, 0 for copies).
        tilt: (n, 2) linear coefficients of (alpha_k, beta_k).
        edge_i, edge_j: (m,) ends of every edge (local indices), i the first end.
        edge_weight: (m,) w_e > 0.
        p_lo, p_hi: (m,) int, the jump range of every edge.
        r_cap: (m,) the bound on every edge's alpha residual, radians (pi/2 at most), held on
            the edges with a free jump.
        offset: a constant added to the energy.
    """

    name: str
    alpha_lo: np.ndarray
    alpha_hi: np.ndarray
    stroke: np.ndarray
    theta: np.ndarray
    weight: np.ndarray
    shift: np.ndarray
    beta_weight: np.ndarray
    tilt: np.ndarray
    edge_i: np.ndarray
    edge_j: np.ndarray
    edge_weight: np.ndarray
    p_lo: np.ndarray
    p_hi: np.ndarray
    r_cap: np.ndarray
    offset: float = 0.0

    @property
    def n(self) -> int:
        """Number of pixels."""
        return int(self.alpha_lo.size)

    @property
    def m(self) -> int:
        """Number of edges."""
        return int(self.edge_i.size)

    @property
    def fixed(self) -> np.ndarray:
        """(m,) bool: edges whose jump is fixed (p_lo == p_hi)."""
        return self.p_lo == self.p_hi

    def n_terms(self) -> int:
        """Squared terms of the energy (two per edge, one per stroke and weighted beta)."""
        return 2 * self.m + int(self.stroke.size) + int((self.beta_weight > 0).sum())


@dataclass(frozen=True)
class SubPoint:
    """A point of a subproblem: alpha, beta (n,) radians, jumps p (m,) int, branches q (S,)
    int in {0, 1}."""

    alpha: np.ndarray
    beta: np.ndarray
    p: np.ndarray
    q: np.ndarray


def stroke_box(sub: Subproblem, alpha: np.ndarray, beta: np.ndarray, q: np.ndarray
               ) -> tuple[np.ndarray, np.ndarray]:
    """The box representatives (a_s, b_s), each (S,), of the stroke pixels at branch q."""
    q = np.asarray(q, dtype=float)
    a = alpha[sub.stroke] + sub.shift * q
    b = (1.0 - 2.0 * q) * beta[sub.stroke]
    return a, b


def sub_energy(sub: Subproblem, pt: SubPoint) -> float:
    """E_sub of the module doc at ``pt`` (the constraints are not checked: :func:`violation`)."""
    i, j = sub.edge_i, sub.edge_j
    p = np.asarray(pt.p, dtype=np.int64)
    sgn = 1.0 - 2.0 * np.mod(p, 2)
    ra = pt.alpha[i] - pt.alpha[j] + HALF_PI * p
    rb = sgn * pt.beta[i] - pt.beta[j]
    a, b = stroke_box(sub, pt.alpha, pt.beta, pt.q)
    return float((sub.edge_weight * (ra**2 + rb**2)).sum()
                 + (sub.weight * (a + b - sub.theta) ** 2).sum()
                 + (sub.beta_weight * pt.beta**2).sum()
                 + (sub.tilt[:, 0] * pt.alpha).sum() + (sub.tilt[:, 1] * pt.beta).sum()
                 + sub.offset)


def violation(sub: Subproblem, pt: SubPoint) -> str | None:
    """What makes ``pt`` infeasible for ``sub`` (a range, a jump, a residual cap, a branch),
    or None when it is a point of the subproblem (to :data:`TOL`)."""
    a, b, p, q = pt.alpha, pt.beta, np.asarray(pt.p), np.asarray(pt.q)
    checks = [
        ("alpha below its range", sub.alpha_lo - a),
        ("alpha above its range", a - sub.alpha_hi),
        ("beta outside [-pi/4, pi/4]", np.abs(b) - QUARTER_PI),
        ("a jump below its range", (sub.p_lo - p).astype(float)),
        ("a jump above its range", (p - sub.p_hi).astype(float)),
        ("an alpha residual above its cap",
         np.where(sub.fixed, -1.0,
                  np.abs(a[sub.edge_i] - a[sub.edge_j] + HALF_PI * p) - sub.r_cap)),
    ]
    for what, excess in checks:
        if excess.size and float(excess.max()) > TOL:
            return f"{what} by {float(excess.max()):.3g} (index {int(np.argmax(excess))})"
    if q.size and not np.isin(q, (0, 1)).all():
        return "a stroke branch is not 0 or 1"
    if (q[sub.shift == 0] != 0).any():
        return "a branch set on a stroke whose range is the box"
    s = a[sub.stroke]
    below, above = sub.shift > 0, sub.shift < 0
    inside = (s >= -TOL) & (s <= HALF_PI + TOL)
    bad = ((q == 0) & ~inside) | ((q == 1) & below & (s > TOL)) \
        | ((q == 1) & above & (s < HALF_PI - TOL))
    if bad.any():
        return f"stroke {int(np.argmax(bad))} has alpha {float(s[np.argmax(bad)]):.6g} " \
               "outside its branch"
    return None


def lower_bound_trivial(sub: Subproblem) -> float:
    """A lower bound of min E_sub from its signs alone: every square is >= 0, so the tilt's
    least value over the ranges (plus the offset) bounds it."""
    ta, tb = sub.tilt[:, 0], sub.tilt[:, 1]
    return float(np.minimum(ta * sub.alpha_lo, ta * sub.alpha_hi).sum()
                 - QUARTER_PI * np.abs(tb).sum() + sub.offset)
