"""``arcs``: concentric circular arcs about a centre that may lie off the grid."""

from __future__ import annotations

import math

import numpy as np

from .geometry import Curve, ellipse_arc
from .registry import Family, register, spacing, uniform


def curves(width: int, height: int, rng: np.random.Generator) -> list[Curve]:
    """Full circles of radii gap, 2 gap, ... about a centre in [-0.3, 1.3] x the grid."""
    cx = width * uniform(rng, -0.3, 1.3)
    cy = height * uniform(rng, -0.3, 1.3)
    gap = spacing(width, height, rng)
    r0 = gap * uniform(rng, 0.5, 1.5)
    # Farthest grid corner from the centre bounds the radii worth drawing.
    far = max(math.hypot(cx - x, cy - y) for x in (0, width) for y in (0, height))
    out = []
    r = r0
    while r <= far:
        out.append(ellipse_arc(cx, cy, r, r, 0.0, 0.0, 2 * math.pi))
        r += gap
    return out


FAMILY = register(Family("arcs", "concentric circular arcs", curves))
