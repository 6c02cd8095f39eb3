"""Pictures of an instance and, optionally, of a cross field over it (matplotlib, PNG)."""

from __future__ import annotations

import math
import os
from typing import Any

import numpy as np

from bendbench.ground.errors import FormatError
from bendbench.ground.instance import Instance
from bendbench.ground.jsonio import atomic_write_with
from bendbench.ground.solution import Solution


def pyplot() -> Any:
    """matplotlib's pyplot on the Agg backend (imported when a picture is drawn: it takes about
    a second, which commands that draw nothing do not pay)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _lines(segments: Any, **kw: Any) -> Any:
    from matplotlib.collections import LineCollection

    return LineCollection(segments, **kw)


#: The pictures ``render`` draws: crosses at pixels, or curvature lines (hatching).
STYLES = ("crosses", "hatching")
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


def streamlines(inst: Instance, alpha: np.ndarray, beta: np.ndarray, spacing: float = 6.0,
                length: float | None = None, step: float = 0.5, seed: int = 0
                ) -> list[np.ndarray]:
    """Curvature lines of the cross field: streamlines of both directions, as polylines.

    Seeds are drawn uniformly over the free pixels, about one per ``spacing``^2 pixels for each
    of the two directions; each line is traced both ways from its seed with steps of ``step``
    pixels, for a random length up to ``length`` (default a quarter of the longer side), and
    stops where it leaves the mask. At every step the line follows whichever of the four
    directions +-(alpha + beta), +-(alpha + pi/2 - beta) of the pixel it is on is closest to
    its heading, so it crosses period jumps and keeps to one family; every point lies on a free
    pixel. Returns a list of (K, 2) arrays of (x, y) points in pixel units.
    """
    rng = np.random.default_rng(seed)
    H, W = inst.height, inst.width
    if length is None:
        length = 0.25 * max(W, H)
    d1 = np.where(inst.mask, alpha + beta, 0.0)
    d2 = np.where(inst.mask, alpha + math.pi / 2 - beta, 0.0)
    fy, fx = np.nonzero(inst.mask)
    k = max(1, int(fy.size / spacing**2))
    lines: list[np.ndarray] = []
    for family in (d1, d2):
        pick = rng.integers(0, fy.size, k)
        px = fx[pick] + rng.random(k)
        py = fy[pick] + rng.random(k)
        ang = family[fy[pick], fx[pick]]
        steps = (rng.uniform(0.3, 1.0, k) * length / step).astype(int)
        halves = []
        for sign in (1.0, -1.0):
            hx, hy = sign * np.cos(ang), sign * np.sin(ang)
            x, y = px.copy(), py.copy()
            alive = np.ones(k, bool)
            pts = [np.stack([x, y], 1)]
            for t in range(int(steps.max(initial=0)) // 2):
                ix, iy = np.floor(x).astype(int), np.floor(y).astype(int)
                a1, a2 = d1[iy, ix], d2[iy, ix]
                cand = np.stack([np.cos(a1), np.sin(a1), np.cos(a2), np.sin(a2)], 1)
                dots = np.stack([cand[:, 0] * hx + cand[:, 1] * hy,
                                 cand[:, 2] * hx + cand[:, 3] * hy], 1)
                best = np.argmax(np.abs(dots), axis=1)
                sgn = np.sign(dots[np.arange(k), best])
                sgn[sgn == 0] = 1.0
                nx = np.where(best == 0, cand[:, 0], cand[:, 2]) * sgn
                ny = np.where(best == 0, cand[:, 1], cand[:, 3]) * sgn
                x1, y1 = x + step * nx, y + step * ny
                jx, jy = np.floor(x1).astype(int), np.floor(y1).astype(int)
                inside = (jx >= 0) & (jx < W) & (jy >= 0) & (jy < H)
                inside &= inst.mask[np.clip(jy, 0, H - 1), np.clip(jx, 0, W - 1)]
                alive &= inside & (t < steps // 2)  # a step leaving the mask is not taken
                hx, hy = np.where(alive, nx, hx), np.where(alive, ny, hy)
                x, y = np.where(alive, x1, x), np.where(alive, y1, y)
                pts.append(np.stack([x, y], 1))
                if not alive.any():
                    break
            halves.append(np.stack(pts, 1))  # (k, T, 2)
        for q in range(k):
            back = halves[1][q][::-1]
            fwd = halves[0][q]
            line = np.concatenate([back[:-1], fwd])
            # drop the repeated points of a line that stopped early
            keep = np.concatenate([[True], np.any(np.diff(line, axis=0) != 0, axis=1)])
            line = line[keep]
            if line.shape[0] >= 3:
                lines.append(line)
    return lines


def draw_hatching(ax: Any, inst: Instance, sol: Solution, spacing: float = 6.0,
                  title: str | None = None, seed: int = 0) -> None:
    """Curvature lines (:func:`streamlines`) in black over the faded sketch, inside the mask,
    in the manner of BendFields' hatching images."""
    W, H = inst.width, inst.height
    img = np.where(inst.mask, 1.0, 0.93)
    img[inst.stroke_y, inst.stroke_x] = 1.0 - 0.35 * inst.weight
    ax.imshow(img, cmap="gray", vmin=0, vmax=1, origin="lower", extent=(0, W, 0, H),
              interpolation="nearest")
    lines = streamlines(inst, np.nan_to_num(sol.alpha), np.nan_to_num(sol.beta), spacing,
                        seed=seed)
    lw = 0.5 if max(W, H) > 200 else 0.8
    ax.add_collection(_lines(lines, colors="black", linewidths=lw, alpha=0.8))
    ax.set_xlim(0, W)
    ax.set_ylim(0, H)
    ax.set_aspect("equal")
    ax.set_axis_off()
    ax.set_title(title or inst.name, fontsize=9)


def render(inst: Instance, path: str | os.PathLike[str], sol: Solution | None = None,
           stride: int | None = None, title: str | None = None, style: str = "crosses",
           spacing: float = 6.0) -> None:
    """Draw the strokes of ``inst`` (and the cross field of ``sol``) to a PNG at ``path``.

    Free pixels are white, pixels outside the mask grey, stroke pixels dark with a tick along
    theta; each drawn cross shows its first direction in red and its second in blue. ``stride``
    (default: about 32 crosses across the longer side) sets how many crosses are drawn.
    """
    if stride is not None and stride < 1:
        raise FormatError(f"must be at least 1, got {stride}", "--stride")
    if not (math.isfinite(spacing) and spacing > 0):
        raise FormatError(f"must be a number > 0, got {spacing}", "--spacing")
    W, H = inst.width, inst.height
    side = min(12.0, max(6.0, 0.12 * max(W, H)))  # inches for the longer side, at 100 dpi
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(side * W / max(W, H) + 0.6, side * H / max(W, H) + 0.8),
                           dpi=100)
    if style == "hatching":
        if sol is None:
            raise FormatError("hatching needs a solution to draw", "--style")
        draw_hatching(ax, inst, sol, spacing, title)
    elif style == "crosses":
        draw(ax, inst, sol, stride, title)
    else:
        raise FormatError(f"style must be crosses or hatching, got {style!r}", "--style")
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
        ax.add_collection(_lines(ticks, colors="#ff9900", linewidths=1.2, zorder=3))
    if sol is not None:
        d1, d2 = cross_segments(inst, sol.alpha, sol.beta, stride)
        lw = 1.0 if max(W, H) > 64 else 1.8
        ax.add_collection(_lines(d1, colors=DIR1_COLOUR, linewidths=lw, zorder=2))
        ax.add_collection(_lines(d2, colors=DIR2_COLOUR, linewidths=lw, zorder=2))
    ax.set_xlim(0, W)
    ax.set_ylim(0, H)
    ax.set_aspect("equal")
    ax.set_title(title or inst.name, fontsize=9)
    ax.tick_params(labelsize=7)
