"""The registry of synthetic sketch families and the generator that turns one into an instance.

A family is one module of this package ending in ``FAMILY = register(Family(...))``; its
``curves(width, height, rng)`` returns the generating curves. ``generate`` adds the mask,
rasterises, applies noise and gaps, and returns a validated :class:`Instance`.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from bendbench.ground.errors import FormatError
from bendbench.ground.instance import MAX_CELLS, MAX_SIDE, W_BETA_DEFAULT, Instance, wrap_theta

from .geometry import MASKS, THETA_DECIMALS, Curve, rasterise

GENERATOR_VERSION = 1


@dataclass(frozen=True)
class Family:
    """A named family of synthetic sketches: ``curves(width, height, rng) -> list[Curve]``."""

    name: str
    summary: str
    curves: Callable[[int, int, np.random.Generator], list[Curve]]


FAMILIES: dict[str, Family] = {}


def register(family: Family) -> Family:
    """Add ``family`` to the registry; a second family of the same name is refused."""
    if family.name in FAMILIES:
        raise ValueError(f"family {family.name!r} is registered twice")
    FAMILIES[family.name] = family
    return family


def instance_name(family: str, width: int, height: int, seed: int, mask: str = "full",
                  noise: float = 0.0, gaps: float = 0.0, w_beta: float = W_BETA_DEFAULT) -> str:
    """The canonical name, e.g. ``mixed-32-blob-n0.1-g0.2-s3`` (size ``WxH`` if not square)."""
    size = f"{width}" if width == height else f"{width}x{height}"
    parts = [family, size]
    if mask != "full":
        parts.append(mask)
    if noise:
        parts.append(f"n{noise:g}")
    if gaps:
        parts.append(f"g{gaps:g}")
    if w_beta != W_BETA_DEFAULT:
        parts.append(f"wb{w_beta:g}")
    parts.append(f"s{seed}")
    return "-".join(parts)


def parse_instance_name(name: str) -> dict[str, Any] | None:
    """The parameters (family, width, height, seed, mask, noise, gaps, w_beta) of a canonical
    :func:`instance_name`, or None for any other name (the result spells ``name`` again)."""
    parts = name.split("-")
    if len(parts) < 3 or parts[0] not in FAMILIES or not parts[-1][1:].isdigit() \
            or not parts[-1].startswith("s"):
        return None
    size = parts[1].split("x")
    if not all(t.isdigit() for t in size) or len(size) > 2:
        return None
    w, h = int(size[0]), int(size[-1])
    kw: dict[str, Any] = {"family": parts[0], "width": w, "height": h, "seed": int(parts[-1][1:])}
    try:
        for t in parts[2:-1]:
            if t.startswith("wb"):
                kw["w_beta"] = float(t[2:])
            elif t.startswith("n") and t[1:2].isdigit():
                kw["noise"] = float(t[1:])
            elif t.startswith("g") and t[1:2].isdigit():
                kw["gaps"] = float(t[1:])
            else:
                kw["mask"] = t
    except ValueError:
        return None
    return kw if instance_name(**kw) == name else None


def check_parameters(family: str, width: int, height: int, seed: int = 0, mask: str = "full",
                     noise: float = 0.0, gaps: float = 0.0,
                     w_beta: float = W_BETA_DEFAULT) -> None:
    """The ranges :func:`generate` takes (checked before anything is allocated): a FormatError
    naming the parameter (``width``, ``height``, ``size``, ``--family``, ``--mask``,
    ``--size``, ``--noise``, ``--gaps``, ``--seed``, ``--w-beta``) otherwise. The suite reader
    checks a suite's generate entries with it too."""
    for key, v in (("width", width), ("height", height)):
        if isinstance(v, bool) or not isinstance(v, int) or not 1 <= v <= MAX_SIDE:
            raise FormatError(f"must be an integer in [1, {MAX_SIDE}], got {v!r}", key)
    if width * height > MAX_CELLS:
        raise FormatError(f"{width} x {height} is more than the {MAX_CELLS} cells an instance "
                          "may have", "size")
    if family not in FAMILIES:
        raise FormatError(f"unknown family {family!r}; known: {', '.join(sorted(FAMILIES))}",
                          "--family")
    if mask not in MASKS:
        raise FormatError(f"unknown mask {mask!r}; known: {', '.join(MASKS)}", "--mask")
    if width < 2 or height < 2:
        raise FormatError(f"grid must be at least 2x2, got {width}x{height}", "--size")
    if not (math.isfinite(noise) and 0 <= noise <= math.pi / 2):
        raise FormatError(f"must be in [0, pi/2], got {noise}", "--noise")
    if not (math.isfinite(gaps) and 0 <= gaps < 1):
        raise FormatError(f"must be in [0, 1), got {gaps}", "--gaps")
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed < 2 ** 63:
        raise FormatError(f"must be an integer in [0, 2^63), got {seed!r}", "--seed")
    if not (math.isfinite(w_beta) and w_beta >= 0):
        raise FormatError(f"must be >= 0, got {w_beta}", "--w-beta")


def generate(family: str, width: int, height: int | None = None, seed: int = 0,
             mask: str = "full", noise: float = 0.0, gaps: float = 0.0,
             w_beta: float = W_BETA_DEFAULT, name: str | None = None) -> Instance:
    """Generate a synthetic sketch instance; a pure function of its arguments.

    Args:
        family: a registered family name (``FAMILIES``).
        width: grid width W in pixels.
        height: grid height H in pixels (defaults to width).
        seed: seed of the uniform stream every random choice is drawn from.
        mask: ``full``, ``disc`` or ``blob``.
        noise: half-width (radians) of the uniform noise added to theta.
        gaps: fraction of each curve's length removed, in one to three gaps.
        w_beta: the weight of E_beta.
        name: instance name (default: :func:`instance_name`).
    """
    height = width if height is None else height
    check_parameters(family, width, height, seed, mask, noise, gaps, w_beta)
    # Independent streams per stage, so that e.g. adding gaps leaves the curves unchanged.
    seq = np.random.SeedSequence([seed, GENERATOR_VERSION])
    rng_curves, rng_mask, rng_gaps, rng_noise = (np.random.Generator(np.random.PCG64(s))
                                                 for s in seq.spawn(4))
    free = MASKS[mask](width, height, rng_mask)
    curves = FAMILIES[family].curves(width, height, rng_curves)
    strokes = rasterise(curves, width, height, free, gaps=gaps, rng=rng_gaps)
    theta = strokes.theta
    if noise > 0 and theta.size:
        u = rng_noise.random(theta.size)
        theta = wrap_theta(theta + noise * (2 * u - 1))
        theta = wrap_theta(np.array([round(v, THETA_DECIMALS) for v in theta.tolist()]))
    source = {"generator": "bendbench.generate", "generator_version": GENERATOR_VERSION,
              "family": family, "width": width, "height": height, "seed": seed, "mask": mask,
              "noise": noise, "gaps": gaps}
    return Instance(
        name=name or instance_name(family, width, height, seed, mask, noise, gaps, w_beta),
        width=width, height=height, mask=free, stroke_x=strokes.x, stroke_y=strokes.y,
        theta=theta, weight=np.ones(theta.size), w_beta=w_beta, source=source,
    )


def uniform(rng: np.random.Generator, lo: float, hi: float) -> float:
    """One uniform draw in [lo, hi) (families draw only uniforms, see geometry's doc)."""
    return lo + (hi - lo) * float(rng.random())


def spacing(width: int, height: int, rng: np.random.Generator) -> float:
    """Distance between neighbouring strokes of a family: about a fifth of the grid, >= 3 px."""
    return max(3.0, min(width, height) / 5) * uniform(rng, 0.8, 1.2)
