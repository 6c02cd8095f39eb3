"""The lift of a point without singular faces to real angles (:mod:`bendbench.algorithms.
liftbound`'s module doc): its periods, its energy under either stroke rule, the point it
stands for, and the cut that gives one face an index."""

from __future__ import annotations

import math

import numpy as np

from bendbench.ground.energy import STROKE_MODES, second_theta
from bendbench.ground.gauge import edge_ends
from bendbench.ground.instance import Instance

from .polish import pixel_index

HALF_PI = math.pi / 2
QUARTER_PI = math.pi / 4


def periods(inst: Instance, a: np.ndarray, k: np.ndarray | None = None) -> np.ndarray:
    """(n,) int: each free pixel's period floor(a / (pi/2)) of lifted angles a (n,), but the
    strokes' own periods ``k`` (S,) where given (a stroke's a must lie in its period's
    closed interval: ValueError otherwise)."""
    nper = np.floor(np.asarray(a) / HALF_PI).astype(np.int64)
    if k is not None:
        s = pixel_index(inst)[inst.stroke_y, inst.stroke_x]
        k = np.asarray(k, dtype=np.int64)
        off = a[s] - HALF_PI * k
        if not np.all((off >= -1e-12) & (off <= HALF_PI + 1e-12)):
            raise ValueError("a stroke's lifted angle lies outside its period")
        nper[s] = k
    return nper


def lifted_energy(inst: Instance, a: np.ndarray, b: np.ndarray, k: np.ndarray | None = None,
                  q: np.ndarray | None = None, strokes: str = "first") -> float:
    """The lifted energy of the module doc at a (n,) (radians, any reals) and b (n,) (in
    [-pi/4, pi/4]) over the free pixels (row-major), each stroke in the period k (S,) (by
    default the period of its a: :func:`periods`), each edge with the jump q_e (m,) on top of
    the lift's (0 by default: :func:`cut`), its terms 2 [(a_i - a_j + pi/2 q_e)^2
    + ((-1)^q_e b_i - b_j)^2]; under ``strokes="either"`` each stroke's term is the lesser of
    its two directions' (module doc)."""
    if strokes not in STROKE_MODES:
        raise ValueError(f"strokes must be one of {STROKE_MODES}, got {strokes!r}")
    i, j = edge_ends(inst)
    q = np.zeros(i.size, dtype=np.int64) if q is None else np.asarray(q, dtype=np.int64)
    s = pixel_index(inst)[inst.stroke_y, inst.stroke_x]
    k = periods(inst, a, k)[s]
    sign = 1.0 - 2.0 * np.mod(k, 2)
    r = a[s] - HALF_PI * k + sign * b[s] - inst.theta
    if strokes == "either":
        r2 = a[s] - HALF_PI * (k - 1) - sign * b[s] - second_theta(inst.theta)
        r = np.where(np.abs(r2) < np.abs(r), r2, r)
    sq = 1.0 - 2.0 * np.mod(q, 2)
    return float(2.0 * (((a[i] - a[j] + HALF_PI * q) ** 2).sum()
                        + ((sq * b[i] - b[j]) ** 2).sum())
                 + inst.w_beta * (b ** 2).sum() + (inst.weight * r ** 2).sum())


def unlift(inst: Instance, a: np.ndarray, b: np.ndarray, k: np.ndarray | None = None,
           q: np.ndarray | None = None
           ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The point (alpha, beta (H, W), p_right (H, W-1), p_up (H-1, W)) of lifted angles a, b
    (n,): alpha = a - pi/2 n in [0, pi/2], beta = (-1)^n b, p_e = n_i - n_j, n the periods
    (:func:`periods`, strokes' ``k`` (S,) where given), plus q_e (m,) where given; its
    E_angle is :func:`lifted_energy` (a, b, k, q)."""
    nper = periods(inst, a, k)
    al = np.clip(a - HALF_PI * nper, 0.0, HALF_PI)
    be = np.where(nper % 2 == 0, b, -b)
    alpha = np.zeros(inst.mask.shape)
    beta = np.zeros(inst.mask.shape)
    alpha[inst.mask] = al
    beta[inst.mask] = be
    N = np.zeros(inst.mask.shape, dtype=np.int64)
    N[inst.mask] = nper
    p_right = np.where(inst.right_edges, N[:, :-1] - N[:, 1:], 0)
    p_up = np.where(inst.up_edges, N[:-1, :] - N[1:, :], 0)
    if q is not None:
        ey, ex = np.nonzero(inst.right_edges)
        fy, fx = np.nonzero(inst.up_edges)
        p_right[ey, ex] += np.asarray(q)[:ey.size]
        p_up[fy, fx] += np.asarray(q)[ey.size:]
    return alpha, beta, p_right, p_up


def cut(inst: Instance, face: int, index: int) -> np.ndarray:
    """(m,) int: jumps ``index`` on the right edges below face number ``face``
    (:func:`~bendbench.algorithms.singularities.faces`' order) down to the grid's lower side,
    0 elsewhere: with them on top of a lift's, that face has index ``index`` and every other
    face 0. A grid with a pixel that is not free is a ValueError."""
    if not inst.mask.all():
        raise ValueError("a cut is drawn on a grid whose pixels are all free")
    W = inst.width
    x, y = face % (W - 1), face // (W - 1)
    q = np.zeros(inst.n_edges, dtype=np.int64)
    q[np.arange(y + 1) * (W - 1) + x] = index  # right edges (x, 0..y), row-major first
    return q
