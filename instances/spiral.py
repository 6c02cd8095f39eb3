"""``spiral``: one Archimedean spiral about a point near the centre."""

from __future__ import annotations

import math

import numpy as np

from .geometry import Curve, spiral
from .registry import Family, register, spacing, uniform


def curves(width: int, height: int, rng: np.random.Generator) -> list[Curve]:
    """r = pitch phi / (2 pi), from half a turn out to the farthest grid corner."""
    m = min(width, height)
    cx = width / 2 + m * uniform(rng, -0.1, 0.1)
    cy = height / 2 + m * uniform(rng, -0.1, 0.1)
    pitch = spacing(width, height, rng)
    rot = uniform(rng, 0, 2 * math.pi)
    far = max(math.hypot(cx - x, cy - y) for x in (0, width) for y in (0, height))
    phi1 = 2 * math.pi * far / pitch
    return [spiral(cx, cy, pitch, math.pi, max(phi1, 2 * math.pi), rot)]


FAMILY = register(Family("spiral", "an Archimedean spiral", curves))
