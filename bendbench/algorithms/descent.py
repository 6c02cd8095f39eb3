"""Local improvement of a field: the corner start, the gauge-class polish and alternating descent.

*Alternating descent* (the ``alternate`` runner, and a step of ``lns``): for the current angles
take every edge's best jump (:func:`bendbench.ground.energy.best_jumps`: the edge terms
separate, so this is the exact minimum over the jumps), then polish the angles with those jumps
fixed (the polish QP, warm-started; by default over the jumps' gauge class,
:func:`unwrapped_polish`), and repeat while E_angle drops. Each half step is an exact or descent
minimisation of E_angle over one block of variables, so E_angle never increases.

The *corner start* (models/FORMULATIONS.md, "Sheared optima"): every pixel takes its nearest
stroke's angle as alpha + beta with alpha at a corner of its box (0 or pi/2); from there
alternating descent reaches the sheared low-energy region that greedy rounding does not.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from bendbench.algorithms.polish import (
    COARSE_MIN_PIXELS,
    Quadratic,
    coarse_space,
    gpcg,
    polish,
    quadratic,
)
from bendbench.ground.energy import best_jumps, energy
from bendbench.ground.instance import Instance
from bendbench.ground.options import choice

HALF_PI = math.pi / 2
QUARTER_PI = math.pi / 4
#: Relative decrease of E_angle below which a descent step counts as no progress.
DESCENT_RTOL = 1e-9

Point = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]

#: The descent's option (runners corner, alternate and lns declare it).
UNWRAP = choice("unwrap", (True, False), True,
                "descent polishes over the jumps' gauge class (alpha unboxed off the strokes, "
                "then written back in its box); false: the plain polish")


def corner_start(inst: Instance) -> Point:
    """Every free pixel takes the stroke angle theta of its nearest stroke pixel (Euclidean
    distance on the grid) as alpha + beta with alpha at a box corner: alpha = 0, beta = theta
    for theta < pi/4, else alpha = pi/2, beta = theta - pi/2 (theta lies in [-pi/4, 3pi/4),
    so beta is in its box and the stroke term is 0); jumps the best for those angles. Without
    strokes alpha = beta = 0.

    Returns (alpha, beta, p_right, p_up): (H, W) radians (NaN off the mask), (H, W-1) and
    (H-1, W) int jumps.
    """
    H, W = inst.height, inst.width
    t = np.zeros((H, W))
    if inst.n_strokes:
        t = np.full((H, W), np.nan)
        t[inst.stroke_y, inst.stroke_x] = inst.theta
        _, (iy, ix) = ndimage.distance_transform_edt(np.isnan(t), return_indices=True)
        t = t[iy, ix]
    high = t >= QUARTER_PI
    alpha = np.where(inst.mask, np.where(high, HALF_PI, 0.0), np.nan)
    beta = np.where(inst.mask, np.clip(np.where(high, t - HALF_PI, t), -QUARTER_PI,
                                       QUARTER_PI), np.nan)
    pr, pu = best_jumps(inst, alpha, beta)
    return alpha, beta, pr, pu


@dataclass
class Trajectory:
    """(seconds since the start, E_angle) after each accepted step, for plotting."""

    times: list[float]
    energies: list[float]

    def add(self, t: float, e: float) -> None:
        """Append one point."""
        self.times.append(float(t))
        self.energies.append(float(e))


def gauge(inst: Instance, point: Point, k: np.ndarray) -> Point:
    """The same field with pixel i's cross written in branch k_i: alpha_i - (pi/2) k_i, beta_i
    times (-1)^k_i, and every edge's jump p_ij + k_i - k_j (i its first end). Every edge term
    (4) and beta term is unchanged; a stroke term is unchanged where k is 0 (a stroke pixel's
    term names its first direction, alpha + beta, which an odd k swaps for the second).

    ``k``: (H, W) integers (0 off the mask). Returns (alpha, beta, p_right, p_up).
    """
    alpha, beta, pr, pu = point
    k = np.where(inst.mask, k, 0).astype(np.int64)
    a = np.where(inst.mask, alpha - HALF_PI * k, np.nan)
    b = np.where(inst.mask, np.where(k % 2 != 0, -beta, beta), np.nan)
    r = np.where(inst.right_edges, np.asarray(pr) + k[:, :-1] - k[:, 1:], 0).astype(np.int64)
    u = np.where(inst.up_edges, np.asarray(pu) + k[:-1, :] - k[1:, :], 0).astype(np.int64)
    return a, b, r, u


def unwrapped_polish(inst: Instance, point: Point) -> tuple[Point, float]:
    """The polish QP over the jumps' gauge class: minimise E_angle over the angles with the
    jumps fixed, where the box 0 <= alpha_i <= pi/2 is kept at stroke pixels only, then write
    every cross back in its box (:func:`gauge`, k_i = floor(alpha_i / (pi/2))).

    Off the strokes, moving alpha_i past 0 or pi/2 is the same cross in the next branch (alpha
    shifted by pi/2, beta negated, the pixel's jumps shifted by one): E_angle does not change
    (:func:`gauge`). So this QP's optimum is the least E_angle over every field reachable from
    ``point`` by such moves and the polish of each, at most the plain polish's (whose alpha
    box stops a pixel at 0 or pi/2 where the field would rotate on: a local minimum that
    alternating descent cannot leave, since no single edge's jump moves it). The written-back
    point has exactly that E_angle (jumps may leave {-1, 0, 1}; :func:`best_jumps` brings them
    back without raising it).

    Returns the point (alpha, beta, p_right, p_up) and its E_angle.
    """
    alpha, beta, pr, pu = point
    f = quadratic(inst, pr, pu)
    n = inst.n_free
    off = ~inst.stroke_mask[inst.mask]
    lo, hi = f.lo.copy(), f.hi.copy()
    lo[:n][off], hi[:n][off] = -np.inf, np.inf
    g = Quadratic(f.Q, f.c, f.d, lo, hi)
    x0 = np.clip(np.concatenate([np.nan_to_num(alpha[inst.mask]),
                                 np.nan_to_num(beta[inst.mask])]), f.lo, f.hi)
    coarse = coarse_space(inst, pr, pu) if n >= COARSE_MIN_PIXELS else None
    x, _, _ = gpcg(g, x0, 1e-8, 10000, coarse=coarse)  # a descent method: never above x0
    au = np.full(inst.mask.shape, np.nan)
    bu = np.full(inst.mask.shape, np.nan)
    au[inst.mask], bu[inst.mask] = x[:n], x[n:]
    k = np.where(inst.mask, np.floor(np.nan_to_num(au) / HALF_PI), 0).astype(np.int64)
    k = np.where(inst.stroke_mask, 0, k)  # boxed: alpha = pi/2 stays pi/2
    a, b, r, u = gauge(inst, (au, bu, pr, pu), k)
    a = np.where(inst.mask, np.clip(a, 0.0, HALF_PI), np.nan)  # round-off at the box's ends
    out = (a, b, r, u)
    return out, energy(inst, *out).E_angle


def alternate(inst: Instance, point: Point, deadline: float | None = None,
              max_rounds: int = 1000, trajectory: Trajectory | None = None,
              t0: float | None = None, unwrap: bool = True) -> tuple[Point, float, int]:
    """Alternating descent from ``point`` (alpha, beta, p_right, p_up) until E_angle stops
    dropping (relative DESCENT_RTOL), ``max_rounds`` rounds, or ``time.monotonic()`` passes
    ``deadline``. A round: every edge's best jump for the current angles, then the polish of
    the angles with those jumps (with ``unwrap``, :func:`unwrapped_polish`: over the jumps'
    gauge class, then written back in the box). Returns the best point, its E_angle and the
    rounds taken; every accepted point's energy goes into ``trajectory`` (time from ``t0``)."""
    t0 = time.monotonic() if t0 is None else t0
    alpha, beta, pr, pu = point
    best = (alpha, beta, pr, pu)
    e_best = energy(inst, alpha, beta, pr, pu).E_angle
    rounds = 0
    while rounds < max_rounds and (deadline is None or time.monotonic() < deadline):
        rounds += 1
        a, b = best[0], best[1]
        pr, pu = best_jumps(inst, a, b)
        if unwrap:
            cand, e = unwrapped_polish(inst, (a, b, pr, pu))
        else:
            pol = polish(inst, pr, pu, start=(a, b))
            cand = (pol.alpha, pol.beta, pr, pu)
            e = energy(inst, *cand).E_angle
        if not e < e_best - DESCENT_RTOL * max(abs(e_best), 1e-12):
            if e <= e_best:
                best, e_best = cand, e
            break
        best, e_best = cand, e
        if trajectory is not None:
            trajectory.add(time.monotonic() - t0, e_best)
    return best, e_best, rounds
