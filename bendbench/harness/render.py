"""Pictures of an instance and, optionally, of a cross field over it (matplotlib, PNG)."""

from __future__ import annotations

import io
import math
import os
from typing import Any

import numpy as np
from PIL import Image

from bendbench.ground.errors import FormatError
from bendbench.ground.instance import MAX_CELLS, Instance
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


def mask_box(inst: Instance, margin: float = 0.02) -> tuple[float, float, float, float]:
    """(x0, x1, y0, y1) in pixel units: the free pixels' bounding box, widened by ``margin``
    times its longer side (clipped to the grid); the whole grid without free pixels."""
    H, W = inst.height, inst.width
    ys, xs = np.nonzero(inst.mask)
    if ys.size == 0:
        return 0.0, float(W), 0.0, float(H)
    pad = margin * max(xs.max() - xs.min() + 1, ys.max() - ys.min() + 1)
    return (max(0.0, xs.min() - pad), min(float(W), xs.max() + 1 + pad),
            max(0.0, ys.min() - pad), min(float(H), ys.max() + 1 + pad))


#: Hatching lines per longer side of the mask's bounding box, by default.
HATCH_LINES = 48


def auto_spacing(inst: Instance) -> float:
    """The default hatching spacing (pixels): the mask box's longer side / HATCH_LINES, at
    least 4, so the picture reads the same at every resolution."""
    x0, x1, y0, y1 = mask_box(inst, 0.0)
    return max(4.0, max(x1 - x0, y1 - y0) / HATCH_LINES)


def least_spacing(inst: Instance) -> float:
    """The smallest hatching spacing (pixels) on ``inst``: its lines' proximity grid of cells
    spacing / 4 wide holds at most MAX_CELLS cells, and no spacing is below a quarter pixel."""
    return max(0.25, 4.0 * math.sqrt(inst.width * inst.height / MAX_CELLS))


def streamlines(inst: Instance, alpha: np.ndarray, beta: np.ndarray,
                spacing: float | None = None, length: float | None = None, step: float = 0.5,
                seed: int = 0) -> list[np.ndarray]:
    """Evenly spaced curvature lines of the cross field (Jobard and Lefer's evenly spaced
    streamlines, 1997), for each of the two direction families, as polylines.

    Seeds are taken first one ``spacing`` (default :func:`auto_spacing`) away from the lines
    already drawn, on either side, then from a jittered grid of cell ``spacing`` over the free
    pixels in random order; a seed closer than 3/4 ``spacing`` to a line of its family is
    skipped. A line is traced both ways from its seed with steps of ``step`` pixels, up to
    ``length`` (default twice the longer side) each way, and stops where it would leave the
    mask or come closer than ``spacing / 2`` to another line of its family (on a grid of
    cells spacing / 4 wide). At every step it follows whichever of the four directions
    +-(alpha + beta), +-(alpha + pi/2 - beta) of its pixel is closest to its heading, so it
    crosses period jumps and keeps to one family; every point lies on a free pixel. Lines
    shorter than ``spacing`` are dropped. Returns a list of (K, 2) arrays of (x, y) points in
    pixel units.
    """
    rng = np.random.default_rng(seed)
    H, W = inst.height, inst.width
    if spacing is None:
        spacing = auto_spacing(inst)
    least = least_spacing(inst)
    if not (math.isfinite(spacing) and spacing >= least):  # sized before it is allocated
        raise FormatError(f"must be a number of pixels >= {least:.3g} on this {W}x{H} grid "
                          f"(the lines' proximity grid has (4 W / spacing) (4 H / spacing) "
                          f"cells, at most {MAX_CELLS}), got {spacing!r}", "--spacing")
    if length is None:
        length = 2.0 * max(W, H)
    mask = inst.mask
    dirs = (np.where(mask, alpha + beta, 0.0), np.where(mask, alpha + math.pi / 2 - beta, 0.0))
    c1 = [(np.cos(d), np.sin(d)) for d in dirs]
    gy, gx = np.mgrid[0:H:spacing, 0:W:spacing]
    lines: list[np.ndarray] = []
    for f in range(2):
        px = (gx + rng.random(gx.shape) * spacing).ravel()
        py = (gy + rng.random(gy.shape) * spacing).ravel()
        ok = (px < W) & (py < H)
        px, py = px[ok], py[ok]
        ok = mask[py.astype(int), px.astype(int)]
        order = rng.permutation(int(ok.sum()))
        px, py = px[ok][order], py[ok][order]
        tracer = _Tracer(mask, c1, f, spacing / 4.0, step, int(length / step))
        queue: list[tuple[float, float]] = []
        grid = iter(zip(px.tolist(), py.tolist(), strict=True))
        while True:
            if queue:
                sx, sy = queue.pop(0)
            else:
                nxt = next(grid, None)
                if nxt is None:
                    break
                sx, sy = nxt
            line = tracer.line(sx, sy)
            if line is not None and line.shape[0] >= 3 and (line.shape[0] - 1) * step >= spacing:
                lines.append(line)
                queue += _side_seeds(line, spacing, step)
    return lines


class _Tracer:
    """Traces the lines of one direction family ``f`` (0: alpha + beta, 1: alpha + pi/2 -
    beta) of :func:`streamlines`, keeping the occupancy grid (cells ``cell`` pixels wide) of
    the lines drawn so far."""

    def __init__(self, mask: np.ndarray, c1: list[tuple[np.ndarray, np.ndarray]], f: int,
                 cell: float, step: float, n_steps: int) -> None:
        H, W = mask.shape
        self.mask, self.c1, self.f, self.cell = mask, c1, f, cell
        self.step, self.n_steps, self.W, self.H = step, n_steps, W, H
        self.occ = np.zeros((int(math.ceil(H / cell)) + 1, int(math.ceil(W / cell)) + 1),
                            dtype=np.int64)  # 0 free, else the line's number
        self.own = 0

    def inside(self, x: float, y: float) -> bool:
        """Whether (x, y) lies on a free pixel."""
        return 0 <= x < self.W and 0 <= y < self.H and bool(self.mask[int(y), int(x)])

    def near(self, x: float, y: float, r: int, own: int) -> bool:
        """Whether a cell within r cells of (x, y) holds another line than ``own``."""
        cy, cx = int(y / self.cell), int(x / self.cell)
        box = self.occ[max(0, cy - r):cy + r + 1, max(0, cx - r):cx + r + 1]
        return bool(((box != 0) & (box != own)).any())

    def line(self, sx: float, sy: float) -> np.ndarray | None:
        """The line through the seed (sx, sy), traced both ways, as (K, 2) points; None when
        the seed is off the mask or too close to a line of the family."""
        if not self.inside(sx, sy) or self.near(sx, sy, 3, -1):
            return None
        self.own += 1
        halves = [self.half(sx, sy, sign) for sign in (1.0, -1.0)]
        self.occ[int(sy / self.cell), int(sx / self.cell)] = self.own
        return np.array(halves[1][::-1][:-1] + halves[0])

    def half(self, x: float, y: float, sign: float) -> list[tuple[float, float]]:
        """The points from (x, y) along the family's direction times ``sign``: each step
        follows whichever of the pixel's four directions is closest to the heading, until it
        would leave the mask or come near another line."""
        c1 = self.c1
        iy, ix = int(y), int(x)
        hx, hy = sign * c1[self.f][0][iy, ix], sign * c1[self.f][1][iy, ix]
        pts = [(x, y)]
        for _ in range(self.n_steps):
            iy, ix = int(y), int(x)
            best, bx, by = -1.0, 0.0, 0.0
            for cx_, cy_ in ((c1[0][0][iy, ix], c1[0][1][iy, ix]),
                             (c1[1][0][iy, ix], c1[1][1][iy, ix])):
                dot = cx_ * hx + cy_ * hy
                if abs(dot) > best:
                    best = abs(dot)
                    sg = 1.0 if dot >= 0 else -1.0
                    bx, by = sg * cx_, sg * cy_
            x1, y1 = x + self.step * bx, y + self.step * by
            if not self.inside(x1, y1) or self.near(x1, y1, 2, self.own):
                break
            self.occ[int(y1 / self.cell), int(x1 / self.cell)] = self.own
            x, y, hx, hy = x1, y1, bx, by
            pts.append((x, y))
        return pts


def _side_seeds(line: np.ndarray, spacing: float, step: float) -> list[tuple[float, float]]:
    """Jobard and Lefer: the next seeds lie one ``spacing`` away on either side of ``line``,
    every ``spacing`` along it."""
    out = []
    every = max(1, int(spacing / step))
    for k in range(0, line.shape[0] - 1, every):
        tx, ty = line[k + 1] - line[k]
        nrm = math.hypot(tx, ty) or 1.0
        for side in (1.0, -1.0):
            out.append((float(line[k, 0] - side * spacing * ty / nrm),
                        float(line[k, 1] + side * spacing * tx / nrm)))
    return out


def draw_hatching(ax: Any, inst: Instance, sol: Solution, spacing: float | None = None,
                  title: str | None = None, seed: int = 0) -> None:
    """Evenly spaced curvature lines (:func:`streamlines`) in black over the faded sketch,
    inside the mask, cropped to the mask's box, in the manner of BendFields' hatching
    images."""
    W, H = inst.width, inst.height
    img = np.where(inst.mask, 1.0, 0.93)
    img[inst.stroke_y, inst.stroke_x] = 1.0 - 0.35 * inst.weight
    ax.imshow(img, cmap="gray", vmin=0, vmax=1, origin="lower", extent=(0, W, 0, H),
              interpolation="nearest")
    lines = streamlines(inst, np.nan_to_num(sol.alpha), np.nan_to_num(sol.beta), spacing,
                        seed=seed)
    ax.add_collection(_lines(lines, colors="black", linewidths=0.7, alpha=0.85))
    x0, x1, y0, y1 = mask_box(inst)
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_aspect("equal")
    ax.set_axis_off()
    ax.set_title(title or inst.name, fontsize=9)


def render(inst: Instance, path: str | os.PathLike[str], sol: Solution | None = None,
           stride: int | None = None, title: str | None = None, style: str = "crosses",
           spacing: float | None = None) -> None:
    """Draw the strokes of ``inst`` (and the cross field of ``sol``) to a PNG at ``path``.

    Free pixels are white, pixels outside the mask grey, stroke pixels dark with a tick along
    theta; each drawn cross shows its first direction in red and its second in blue. ``stride``
    (default: about 32 crosses across the longer side) sets how many crosses are drawn.
    ``style="hatching"`` draws evenly spaced curvature lines ``spacing`` pixels apart (default
    :func:`auto_spacing`), cropped to the mask's box.
    """
    if stride is not None and stride < 1:
        raise FormatError(f"must be at least 1, got {stride}", "--stride")
    if spacing is not None and not (math.isfinite(spacing) and spacing > 0):
        raise FormatError(f"must be a number > 0, got {spacing}", "--spacing")
    W, H = inst.width, inst.height
    if style == "hatching":
        x0, x1, y0, y1 = mask_box(inst)
        W, H = max(1, round(x1 - x0)), max(1, round(y1 - y0))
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


def save_png(fig: Any, path: str | os.PathLike[str], dpi: float = 100,
             colours: int | None = None) -> None:
    """Save ``fig`` as a PNG at ``path`` (atomically), cropped to what is drawn so that no
    title or label is cut off; with ``colours``, reduced to a palette of that many colours
    (Pillow), which makes line drawings several times smaller."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi, bbox_inches="tight", pad_inches=0.05)
    pyplot().close(fig)
    buf.seek(0)
    img = Image.open(buf)
    if colours is not None:
        img = img.convert("RGB").quantize(colors=colours, method=Image.Quantize.MEDIANCUT)
    atomic_write_with(path, lambda tmp: img.save(tmp, format="PNG", optimize=True))


def draw_instance(ax: Any, inst: Instance, title: str | None = None) -> Any:
    """The instance alone: free pixels white, the rest grey, each stroke pixel coloured by its
    direction theta modulo pi (radians, cyclic colour map). Returns the image for a colour
    bar."""
    W, H = inst.width, inst.height
    base = np.where(inst.mask, 1.0, 0.82)
    ax.imshow(base, cmap="gray", vmin=0, vmax=1, origin="lower", extent=(0, W, 0, H),
              interpolation="nearest")
    th = np.full((H, W), np.nan)
    th[inst.stroke_y, inst.stroke_x] = np.mod(inst.theta, math.pi)
    im = ax.imshow(np.ma.masked_invalid(th), cmap="twilight", vmin=0.0, vmax=math.pi,
                   origin="lower", extent=(0, W, 0, H), interpolation="nearest")
    x0, x1, y0, y1 = mask_box(inst)
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_aspect("equal")
    ax.tick_params(labelsize=7)
    ax.set_title(title or inst.name, fontsize=9)
    return im


def draw_shear(ax: Any, inst: Instance, sol: Solution, title: str | None = None) -> Any:
    """The shear |beta_i| of a field at each free pixel (radians, 0 to pi/4: 0 is an orthogonal
    cross, pi/4 a degenerate one); pixels outside the mask are left blank. Returns the image
    for a colour bar."""
    W, H = inst.width, inst.height
    sh = np.where(inst.mask, np.abs(np.nan_to_num(sol.beta)), np.nan)
    im = ax.imshow(np.ma.masked_invalid(sh), cmap="viridis", vmin=0.0, vmax=math.pi / 4,
                   origin="lower", extent=(0, W, 0, H), interpolation="nearest")
    x0, x1, y0, y1 = mask_box(inst)
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_aspect("equal")
    ax.tick_params(labelsize=7)
    ax.set_title(title or "shear |beta|", fontsize=9)
    return im


def draw_reference(ax: Any, grey: np.ndarray, title: str) -> None:
    """A reference picture (a grey image, 0 black to 1 white, e.g. BendFields'
    ``reference_hatching``), cropped to what it draws (pixels darker than 0.9) with a margin of
    3% of its longer side, as :func:`draw_hatching` crops to the mask."""
    ys, xs = np.nonzero(grey < 0.9)
    if ys.size:
        pad = int(0.03 * max(np.ptp(ys), np.ptp(xs)))
        grey = grey[max(0, ys.min() - pad):ys.max() + pad + 1,
                    max(0, xs.min() - pad):xs.max() + pad + 1]
    ax.imshow(grey, cmap="gray", vmin=0, vmax=1)
    ax.set_axis_off()
    ax.set_title(title, fontsize=9)
