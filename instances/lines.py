"""``lines``: parallel straight lines at one random angle, evenly spaced."""

from __future__ import annotations

import math

import numpy as np

from .geometry import Curve, segment
from .registry import Family, register, spacing, uniform


def parallel_lines(width: int, height: int, angle: float, gap: float,
                   offset: float) -> list[Curve]:
    """Lines of direction ``angle`` (radians), ``gap`` pixels apart, covering the grid."""
    cx, cy = width / 2, height / 2
    half = math.hypot(width, height) / 2 + 1
    ux, uy = math.cos(angle), math.sin(angle)
    nx, ny = -uy, ux
    out = []
    k_max = int(half / gap) + 1
    for k in range(-k_max, k_max + 1):
        d = (k + offset) * gap
        px, py = cx + d * nx, cy + d * ny
        out.append(segment(px - half * ux, py - half * uy, px + half * ux, py + half * uy))
    return out


def curves(width: int, height: int, rng: np.random.Generator) -> list[Curve]:
    """Parallel lines at an angle uniform in [0, pi)."""
    angle = uniform(rng, 0, math.pi)
    return parallel_lines(width, height, angle, spacing(width, height, rng), uniform(rng, 0, 1))


FAMILY = register(Family("lines", "parallel straight lines", curves))
