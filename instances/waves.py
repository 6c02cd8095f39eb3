"""``waves``: parallel sine waves along a random direction."""

from __future__ import annotations

import math

import numpy as np

from .geometry import Curve, sine_wave
from .registry import Family, register, spacing, uniform


def curves(width: int, height: int, rng: np.random.Generator) -> list[Curve]:
    """Copies of one sine wave, offset normal to its direction by the family spacing."""
    m = min(width, height)
    direction = uniform(rng, 0, math.pi)
    amp = m * uniform(rng, 0.05, 0.12)
    wavelength = m * uniform(rng, 0.4, 0.8)
    phase = uniform(rng, 0, 2 * math.pi)
    gap = spacing(width, height, rng) + 2 * amp
    half = math.hypot(width, height) / 2 + 1
    ux, uy = math.cos(direction), math.sin(direction)
    nx, ny = -uy, ux
    cx, cy = width / 2, height / 2
    offset = uniform(rng, 0, 1)
    out = []
    k_max = int((half + amp) / gap) + 1
    for k in range(-k_max, k_max + 1):
        d = (k + offset) * gap
        out.append(sine_wave(cx + d * nx - half * ux, cy + d * ny - half * uy, direction,
                             2 * half, amp, wavelength, phase))
    return out


FAMILY = register(Family("waves", "parallel sine waves", curves))
