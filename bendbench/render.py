"""Pictures of an instance and, optionally, of a cross field over it (matplotlib, PNG)."""

from __future__ import annotations

import math
import os
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.collections import LineCollection  # noqa: E402

from .instance import Instance  # noqa: E402
from .jsonio import atomic_write_with  # noqa: E402
from .solution import Solution  # noqa: E402

#: Colours of the two directions of a cross: alpha + beta, and alpha + pi/2 - beta.
DIR1_COLOUR = "#d62728"
DIR2_COLOUR = "#1f77b4"


def cross_segments(inst: Instance, alpha: np.ndarray, beta: np.ndarray,
                   stride: int) -> tuple[np.ndarray, np.ndarray]:
    """Segments for drawing the crosses at every ``stride``-th free pixel.

    Returns two (K, 2, 2) arrays of segment end points (pixel units) for the first direction
    alpha + beta and the second alpha + pi/2 - beta, each centred on its pixel, of length
    0.8 * stride.
    """
    ys, xs = np.mgrid[0:inst.height:stride, 0:inst.width:stride]
    keep = inst.mask[ys, xs]
    xs, ys = xs[keep], ys[keep]
    a, b = alpha[ys, xs], beta[ys, xs]
    half = 0.4 * stride
    out = []
    for ang in (a + b, a + math.pi / 2 - b):
        dx, dy = half * np.cos(ang), half * np.sin(ang)
        cx, cy = xs + 0.5, ys + 0.5
        out.append(np.stack([np.stack([cx - dx, cy - dy], -1),
                             np.stack([cx + dx, cy + dy], -1)], 1))
    return out[0], out[1]


def render(inst: Instance, path: str | os.PathLike[str], sol: Solution | None = None,
           stride: int | None = None, title: str | None = None) -> None:
    """Draw the strokes of ``inst`` (and the cross field of ``sol``) to a PNG at ``path``.

    Free pixels are white, pixels outside the mask grey, stroke pixels dark with a tick along
    theta; each drawn cross shows its first direction in red and its second in blue. ``stride``
    (default: about 32 crosses across the longer side) sets how many crosses are drawn.
    """
    W, H = inst.width, inst.height
    side = min(12.0, max(6.0, 0.12 * max(W, H)))  # inches for the longer side, at 100 dpi
    fig, ax = plt.subplots(figsize=(side * W / max(W, H) + 0.6, side * H / max(W, H) + 0.8),
                           dpi=100)
    draw(ax, inst, sol, stride, title)
    fig.tight_layout()
    atomic_write_with(path, lambda tmp: fig.savefig(tmp, format="png"))
    plt.close(fig)


def draw(ax: Any, inst: Instance, sol: Solution | None = None, stride: int | None = None,
         title: str | None = None) -> None:
    """Draw the strokes of ``inst`` (and the cross field of ``sol``) on matplotlib axes
    ``ax`` (what :func:`render` puts in its figure)."""
    W, H = inst.width, inst.height
    if stride is None:
        stride = max(1, math.ceil(max(W, H) / 32))
    img = np.where(inst.mask, 1.0, 0.82)
    img[inst.stroke_y, inst.stroke_x] = 0.35
    ax.imshow(img, cmap="gray", vmin=0, vmax=1, origin="lower", extent=(0, W, 0, H),
              interpolation="nearest")
    if sol is None or max(W, H) <= 48:
        step = max(1, inst.n_strokes // 400)
        sx, sy, th = (inst.stroke_x[::step] + 0.5, inst.stroke_y[::step] + 0.5,
                      inst.theta[::step])
        h = 0.45 * max(1.0, step ** 0.5)
        ticks = np.stack([np.stack([sx - h * np.cos(th), sy - h * np.sin(th)], -1),
                          np.stack([sx + h * np.cos(th), sy + h * np.sin(th)], -1)], 1)
        ax.add_collection(LineCollection(ticks, colors="#ff9900", linewidths=1.2, zorder=3))
    if sol is not None:
        d1, d2 = cross_segments(inst, sol.alpha, sol.beta, stride)
        lw = 1.0 if max(W, H) > 64 else 1.8
        ax.add_collection(LineCollection(d1, colors=DIR1_COLOUR, linewidths=lw, zorder=2))
        ax.add_collection(LineCollection(d2, colors=DIR2_COLOUR, linewidths=lw, zorder=2))
    ax.set_xlim(0, W)
    ax.set_ylim(0, H)
    ax.set_aspect("equal")
    ax.set_title(title or inst.name, fontsize=9)
    ax.tick_params(labelsize=7)
