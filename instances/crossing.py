"""``crossing``: two families of parallel lines crossing at 45 to 90 degrees."""

from __future__ import annotations

import math

import numpy as np

from .geometry import Curve
from .lines import parallel_lines
from .registry import Family, register, spacing, uniform


def curves(width: int, height: int, rng: np.random.Generator) -> list[Curve]:
    """Two line families; the second is turned by an angle uniform in [pi/4, pi/2]."""
    a1 = uniform(rng, 0, math.pi)
    a2 = a1 + uniform(rng, math.pi / 4, math.pi / 2)
    g1, g2 = spacing(width, height, rng), spacing(width, height, rng)
    return (parallel_lines(width, height, a1, g1, uniform(rng, 0, 1))
            + parallel_lines(width, height, a2, g2, uniform(rng, 0, 1)))


FAMILY = register(Family("crossing", "two crossing families of lines", curves))
