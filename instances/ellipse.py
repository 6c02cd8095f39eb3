"""``ellipse``: two to four nested, rotated ellipses about a point near the centre."""

from __future__ import annotations

import math

import numpy as np

from .geometry import Curve, ellipse_arc
from .registry import Family, register, uniform


def curves(width: int, height: int, rng: np.random.Generator) -> list[Curve]:
    """Nested ellipses, semi-axes ratio in [0.45, 0.8], a random rotation."""
    m = min(width, height)
    cx = width / 2 + m * uniform(rng, -0.1, 0.1)
    cy = height / 2 + m * uniform(rng, -0.1, 0.1)
    rot = uniform(rng, 0, math.pi)
    ratio = uniform(rng, 0.45, 0.8)
    count = 2 + int(3 * rng.random()) % 3
    outer = m * uniform(rng, 0.38, 0.46)
    out = []
    for k in range(count):
        a = outer * (1 - k / (count + 0.5))
        out.append(ellipse_arc(cx, cy, a, a * ratio, rot, 0.0, 2 * math.pi))
    return out


FAMILY = register(Family("ellipse", "nested rotated ellipses", curves))
