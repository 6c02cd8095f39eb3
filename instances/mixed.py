"""``mixed``: a random mix of smooth curves (cubic Beziers, circular arcs, sine segments)."""

from __future__ import annotations

import math

import numpy as np

from .geometry import Curve, bezier, ellipse_arc, sine_wave
from .registry import Family, register, uniform


def curves(width: int, height: int, rng: np.random.Generator) -> list[Curve]:
    """2 + min(W, H) / 12 curves of kinds chosen uniformly, anchored in the middle 80%."""
    m = min(width, height)

    def px() -> tuple[float, float]:
        return uniform(rng, 0.1, 0.9) * width, uniform(rng, 0.1, 0.9) * height

    count = 2 + m // 12
    out: list[Curve] = []
    for _ in range(count):
        kind = int(3 * rng.random()) % 3
        if kind == 0:
            pts = [px() for _ in range(4)]
            out.append(bezier(pts))
        elif kind == 1:
            r = m * uniform(rng, 0.2, 0.6)
            cx, cy = px()
            t0 = uniform(rng, 0, 2 * math.pi)
            out.append(ellipse_arc(cx, cy, r, r, 0.0, t0, t0 + uniform(rng, 1.0, 3.5)))
        else:
            length = m * uniform(rng, 0.5, 1.0)
            x0, y0 = px()
            out.append(sine_wave(x0, y0, uniform(rng, 0, 2 * math.pi), length,
                                 m * uniform(rng, 0.03, 0.1),
                                 m * uniform(rng, 0.3, 0.7), uniform(rng, 0, 2 * math.pi)))
    return out


FAMILY = register(Family("mixed", "a random mix of smooth curves", curves))
