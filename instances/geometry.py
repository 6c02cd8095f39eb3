"""Curves, masks and rasterisation for the synthetic sketch families.

Determinism: the same arguments must give byte-identical instance files on any machine, so
every transcendental function here goes through Python's ``math`` module (the C library)
rather than numpy's SIMD kernels, whose last bit differs between processors; random numbers
are drawn only as uniforms (``Generator.random``), whose stream numpy keeps stable; theta is
rounded to 12 decimals before it is written.

Coordinates are continuous pixel units: pixel (x, y) covers [x, x+1) x [y, y+1), x to the
right, y upward. Every curve is a map t in [0, 1] -> (x, y) with its exact tangent.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from bendbench.ground.errors import FormatError
from bendbench.ground.instance import wrap_theta

#: Samples per pixel of arc length: dense enough that consecutive samples fall in the same or
#: an adjacent pixel (steps of at most 1/4 pixel), so a rasterised stroke has no holes.
SAMPLES_PER_PIXEL = 4
#: The most curve samples one instance is drawn from (memory: about 80 bytes a sample).
MAX_SAMPLES = 2**23
THETA_DECIMALS = 12


def _map(f: Callable[[float], float], a: np.ndarray) -> np.ndarray:
    return np.array([f(v) for v in np.asarray(a, dtype=np.float64).ravel().tolist()],
                    dtype=np.float64).reshape(np.shape(a))


def msin(a: np.ndarray) -> np.ndarray:
    """Elementwise sine via the C library (bit-reproducible), any shape, radians."""
    return _map(math.sin, a)


def mcos(a: np.ndarray) -> np.ndarray:
    """Elementwise cosine via the C library (bit-reproducible), any shape, radians."""
    return _map(math.cos, a)


def matan2(y: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Elementwise atan2(y, x) via the C library, radians in (-pi, pi]."""
    yy = np.asarray(y, dtype=np.float64).ravel().tolist()
    xx = np.asarray(x, dtype=np.float64).ravel().tolist()
    return np.array([math.atan2(a, b) for a, b in zip(yy, xx, strict=True)]).reshape(np.shape(y))


@dataclass(frozen=True)
class Curve:
    """A smooth plane curve: ``at(t)`` gives points and tangents for t in [0, 1].

    ``at`` returns (x, y, dx, dy), each the shape of t; (dx, dy) is the derivative, the exact
    tangent direction of the generating curve. ``length`` is an upper estimate of arc length
    in pixels, used only to choose how densely to sample.
    """

    at: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]]
    length: float


def segment(x0: float, y0: float, x1: float, y1: float) -> Curve:
    """The straight segment from (x0, y0) to (x1, y1)."""
    def at(t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        one = np.ones_like(t)
        return x0 + (x1 - x0) * t, y0 + (y1 - y0) * t, (x1 - x0) * one, (y1 - y0) * one
    return Curve(at, math.hypot(x1 - x0, y1 - y0))


def ellipse_arc(cx: float, cy: float, a: float, b: float, rot: float, t0: float,
                t1: float) -> Curve:
    """Arc of the ellipse with centre (cx, cy), semi-axes a, b, rotated by ``rot``.

    Its parameter angle runs from t0 to t1 (radians); a = b gives a circular arc.
    """
    cr, sr = math.cos(rot), math.sin(rot)

    def at(t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        phi = t0 + (t1 - t0) * t
        c, s = mcos(phi), msin(phi)
        ex, ey = a * c, b * s
        dex, dey = -a * s * (t1 - t0), b * c * (t1 - t0)
        return (cx + cr * ex - sr * ey, cy + sr * ex + cr * ey,
                cr * dex - sr * dey, sr * dex + cr * dey)
    return Curve(at, max(a, b) * abs(t1 - t0))


def sine_wave(x0: float, y0: float, direction: float, length: float, amplitude: float,
              wavelength: float, phase: float) -> Curve:
    """A sine wave starting at (x0, y0), travelling ``length`` pixels along ``direction``.

    Offset ``amplitude * sin(2 pi s / wavelength + phase)`` normal to the direction.
    """
    ux, uy = math.cos(direction), math.sin(direction)
    k = 2 * math.pi / wavelength

    def at(t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        s = length * t
        arg = k * s + phase
        off = amplitude * msin(arg)
        doff = amplitude * k * mcos(arg) * length
        return (x0 + ux * s - uy * off, y0 + uy * s + ux * off,
                ux * length - uy * doff, uy * length + ux * doff)
    return Curve(at, length * math.sqrt(1 + (amplitude * k) ** 2))


def spiral(cx: float, cy: float, pitch: float, phi0: float, phi1: float, rot: float) -> Curve:
    """Archimedean spiral r = pitch * phi / (2 pi) about (cx, cy), phi from phi0 to phi1."""
    g = pitch / (2 * math.pi)

    def at(t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        phi = phi0 + (phi1 - phi0) * t
        c, s = mcos(phi + rot), msin(phi + rot)
        r = g * phi
        d = phi1 - phi0
        return cx + r * c, cy + r * s, (g * c - r * s) * d, (g * s + r * c) * d
    return Curve(at, g * max(abs(phi0), abs(phi1)) * abs(phi1 - phi0) + pitch)


def bezier(p: list[tuple[float, float]]) -> Curve:
    """The cubic Bezier curve with control points p[0..3]."""
    (x0, y0), (x1, y1), (x2, y2), (x3, y3) = p

    def at(t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        u = 1 - t
        bx = u**3 * x0 + 3 * u**2 * t * x1 + 3 * u * t**2 * x2 + t**3 * x3
        by = u**3 * y0 + 3 * u**2 * t * y1 + 3 * u * t**2 * y2 + t**3 * y3
        dx = 3 * u**2 * (x1 - x0) + 6 * u * t * (x2 - x1) + 3 * t**2 * (x3 - x2)
        dy = 3 * u**2 * (y1 - y0) + 6 * u * t * (y2 - y1) + 3 * t**2 * (y3 - y2)
        return bx, by, dx, dy
    hull = (math.hypot(x1 - x0, y1 - y0) + math.hypot(x2 - x1, y2 - y1)
            + math.hypot(x3 - x2, y3 - y2))
    return Curve(at, hull)


# ---- masks ------------------------------------------------------------------------------------
def _pixel_centres(width: int, height: int) -> tuple[np.ndarray, np.ndarray]:
    y, x = np.mgrid[0:height, 0:width]
    return x + 0.5, y + 0.5


def mask_full(width: int, height: int, rng: np.random.Generator) -> np.ndarray:
    """Every pixel free: (H, W) bool all True."""
    return np.ones((height, width), dtype=bool)


def mask_disc(width: int, height: int, rng: np.random.Generator) -> np.ndarray:
    """The centred disc of radius 0.45 min(W, H): (H, W) bool, True inside."""
    x, y = _pixel_centres(width, height)
    r = 0.45 * min(width, height)
    return (x - width / 2) ** 2 + (y - height / 2) ** 2 <= r * r


def mask_blob(width: int, height: int, rng: np.random.Generator) -> np.ndarray:
    """An irregular star-shaped blob (so connected): (H, W) bool, True inside.

    Boundary r(phi) = R (1 + sum_{k=2..5} a_k cos(k phi + c_k)), R = 0.36 min(W, H),
    a_k uniform in [0, 0.3 / k], c_k uniform in [0, 2 pi).
    """
    amps = [0.3 / k * rng.random() for k in range(2, 6)]
    phases = [2 * math.pi * rng.random() for _ in range(2, 6)]
    x, y = _pixel_centres(width, height)
    dx, dy = x - width / 2, y - height / 2
    phi = matan2(dy, dx)
    radius = np.ones_like(phi)
    for k, (a, c) in enumerate(zip(amps, phases, strict=True), start=2):
        radius = radius + a * mcos(k * phi + c)
    radius = 0.36 * min(width, height) * radius
    return dx * dx + dy * dy <= radius * radius


MASKS: dict[str, Callable[[int, int, np.random.Generator], np.ndarray]] = {
    "full": mask_full, "disc": mask_disc, "blob": mask_blob,
}


# ---- rasterisation ----------------------------------------------------------------------------
@dataclass(frozen=True)
class Strokes:
    """Rasterised strokes: (S,) arrays, sorted by pixel index y * W + x."""

    x: np.ndarray
    y: np.ndarray
    theta: np.ndarray


def rasterise(curves: list[Curve], width: int, height: int, mask: np.ndarray,
              gaps: float = 0.0, rng: np.random.Generator | None = None) -> Strokes:
    """Rasterise ``curves`` on the W x H grid, keeping only free pixels of ``mask``.

    Each curve is sampled every 1/SAMPLES_PER_PIXEL pixel of arc length (at most), so its
    pixels form an 8-connected chain without holes. A pixel hit by several samples takes the
    tangent of the sample nearest its centre (earlier curves win exact ties); theta is the
    exact tangent angle of the curve there, wrapped into [-pi/4, 3pi/4) and rounded to
    THETA_DECIMALS decimals. With ``gaps`` > 0 each curve loses that fraction of its length
    in up to three gaps drawn from ``rng``.
    """
    total = sum(max(2, int(math.ceil(c.length * SAMPLES_PER_PIXEL)) + 1) for c in curves)
    if total > MAX_SAMPLES:  # sized before anything is allocated for it
        raise FormatError(f"its curves need {total} samples on a {width}x{height} grid, more "
                          f"than {MAX_SAMPLES}: a grid this large or this long and thin is not "
                          "one this family draws", "size")
    xs, ys, txs, tys, order, seqs = [], [], [], [], [], []
    start = 0
    for k, curve in enumerate(curves):
        n = max(2, int(math.ceil(curve.length * SAMPLES_PER_PIXEL)) + 1)
        t = np.arange(n, dtype=np.float64) / (n - 1)
        keep = np.ones(n, dtype=bool)
        if gaps > 0:
            assert rng is not None, "gaps need a random generator"
            n_gaps = 1 + int(3 * rng.random()) % 3
            for _ in range(n_gaps):
                centre = rng.random()
                keep &= np.abs(t - centre) > gaps / (2 * n_gaps)
        x, y, dx, dy = curve.at(t)
        # only the samples on a free pixel of the grid are kept (each curve's own, at once)
        ix, iy = np.floor(x), np.floor(y)
        keep &= (ix >= 0) & (ix < width) & (iy >= 0) & (iy < height) & ((dx != 0) | (dy != 0))
        sel = np.flatnonzero(keep)
        sel = sel[mask[iy[sel].astype(np.int64), ix[sel].astype(np.int64)]]
        xs.append(x[sel])
        ys.append(y[sel])
        txs.append(dx[sel])
        tys.append(dy[sel])
        order.append(np.full(sel.size, k))
        seqs.append(start + sel)  # the sample's place among every curve's: ties keep it
        start += n
    x, y = np.concatenate(xs), np.concatenate(ys)
    tx, ty, ordr = np.concatenate(txs), np.concatenate(tys), np.concatenate(order)
    seq = np.concatenate(seqs)
    ix, iy = np.floor(x).astype(np.int64), np.floor(y).astype(np.int64)
    lin = iy * width + ix
    dist = (x - ix - 0.5) ** 2 + (y - iy - 0.5) ** 2
    idx = np.lexsort((seq, ordr, dist, lin))
    lin_sorted = lin[idx]
    first = np.ones(lin_sorted.size, dtype=bool)
    first[1:] = lin_sorted[1:] != lin_sorted[:-1]
    pick = idx[first]
    theta = wrap_theta(matan2(ty[pick], tx[pick]))
    theta = np.array([round(v, THETA_DECIMALS) for v in theta.tolist()])
    theta = wrap_theta(theta)  # rounding may land exactly on 3pi/4
    return Strokes(ix[pick], iy[pick], theta)
