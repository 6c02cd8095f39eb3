"""Raster sketches to instances, the way BendFields did (models/FORMULATIONS.md, "Real sketches").

- The image is composited over white and turned to grey I in [0, 1] (Rec. 601 luma).
- Stroke pixels: I < T inside the mask (T = 0.95, ``--threshold``); weight w = (T - I) / T
  (so 0 < w <= 1); ``--invert`` reads 1 - I (light strokes on a dark background).
- Free pixels: the white region of the mask (grey of its colour channels > 0.5, its alpha
  channel ignored: the masks are opaque black and white with a partly transparent alpha);
  without a mask, every pixel.
- theta: the stroke tangent from a structure tensor of the darkness 1 - I: gradients by
  Gaussian derivatives at scale ``sigma`` (default 1.5 px), their outer products averaged by a
  Gaussian of scale ``rho`` (default 3 px); the tangent is orthogonal to the tensor's dominant
  eigenvector, theta = (1/2) atan2(2 Jxy, Jxx - Jyy) + pi/2, wrapped as the format requires.
  Both scales are in pixels of the (downsampled) grid.
- A JPEG's ringing is read as white (:func:`dering`): the luma's 8 x 8 blocks are quantised
  again with the file's own luma table to recover the decoder's values before they were
  clipped to [0, 1]. Where the original was white, the error of the quantised coefficients
  shows as much above white as below it, so a block's overshoot above white measures its
  ringing; a pixel whose darkness is at most ``RINGING`` (2) times its block's overshoot is set
  to white. Other formats are read as they are, and so is a JPEG with ``dering_jpeg=False``
  (``--no-dering``).
- ``downsample`` K averages K x K blocks of grey (and of the mask, kept where the block is more
  than half inside) before anything else, for smaller instances of the same sketch.
- Image rows run downward, the instance's y upward (instances/FORMATS.md): row r becomes
  y = H - 1 - r.
"""

from __future__ import annotations

import math
import os
import struct
from pathlib import Path

import numpy as np
from PIL import Image, UnidentifiedImageError
from scipy import fft, ndimage

from bendbench.ground.errors import FormatError
from bendbench.ground.instance import MAX_CELLS, MAX_SIDE, Instance, wrap_theta
from bendbench.ground.jsonio import open_regular
from bendbench.ground.names import is_plain

STROKE_GREY = 0.95
SIGMA, RHO = 1.5, 3.0
#: The largest share of the free pixels strokes may cover before an import is refused: the
#: field is extrapolated into the blank space between strokes, and the densest shipped layer
#: (stool/l1) covers 0.356 (benchmarks/sketch_coverage.py); above half, an inverted or
#: low-contrast image is the likely cause.
MAX_COVERAGE = 0.5
#: A JPEG pixel whose darkness is at most this many times its 8 x 8 block's overshoot above
#: white is read as white (:func:`dering`); the factor is set against the stroke counts of
#: benchmarks/sketch_coverage.py (a crisp line drawing and the shipped layers, JPEG at quality
#: 50 to 95, each against its PNG).
RINGING = 2.0
#: The largest Gaussian scale (pixels) of the structure tensor.
MAX_SCALE = 64.0
W_BETA = 1e-6


SKETCHES = Path(__file__).resolve().parent / "sketches"
# The credit the sketches' source asks for wherever they are shown (sketches/README.md).
CREDIT = ("E. Iarussi, D. Bommes, A. Bousseau, \"BendFields: Regularized curvature fields from "
          "rough concept sketches\", ACM Transactions on Graphics 34(3), 2015, "
          "doi:10.1145/2710026")


def sketches_dir() -> Path:
    """The real sketches: ``$BENDBENCH_SKETCHES`` when set (a folder with ``bendfields/`` in
    the layout of ``instances/sketches/README.md``), else the copy shipped in the package,
    ``instances/sketches``."""
    env = os.environ.get("BENDBENCH_SKETCHES")
    if env:
        if not (Path(env) / "bendfields").is_dir():
            raise FormatError(f"{env!r} has no bendfields/ folder of sketches",
                              "BENDBENCH_SKETCHES")
        return Path(env)
    return SKETCHES


def layer_files(root: Path, ref: str) -> tuple[Path, Path]:
    """The stroke and mask images of ``ref`` ("OBJECT/LAYER", e.g. "bag/l1") under ``root``."""
    obj, _, layer = ref.partition("/")
    if not (is_plain(obj) and is_plain(layer)):  # a ref never climbs out of the sketches
        raise FormatError(f"{ref[:80]!r} is not OBJECT/LAYER of plain names", "sketch")
    d = root / "bendfields" / obj
    strokes, mask = d / f"{layer}.png", d / f"{layer}_mask.png"
    if not strokes.exists():
        known = ", ".join(list_layers(root))
        raise FormatError(f"no sketch layer {ref!r}; known: {known}", "sketch")
    return strokes, mask


def list_layers(root: Path) -> list[str]:
    """Every "OBJECT/LAYER" with a stroke image and a mask under ``root``."""
    out = []
    for m in sorted((root / "bendfields").glob("*/l*_mask.png")):
        out.append(f"{m.parent.name}/{m.name[:-len('_mask.png')]}")
    return out


def layer_name(ref: str, downsample: int = 1) -> str:
    """Instance name of a layer: ``sketch-bag-l1`` (``-d2`` when downsampled by 2)."""
    return "sketch-" + ref.replace("/", "-") + (f"-d{downsample}" if downsample > 1 else "")


def sketch_source(ref: str, downsample: int = 1) -> str:
    """A record's ``source`` for a layer: ``sketch:OBJECT/LAYER`` (`` downsample K``)."""
    return f"sketch:{ref}" + (f" downsample {downsample}" if downsample > 1 else "")


def parse_sketch_source(source: str) -> tuple[str, int] | None:
    """(ref, downsample) of a :func:`sketch_source` string, None for any other source."""
    if not source.startswith("sketch:"):
        return None
    ref, _, k = source[len("sketch:"):].partition(" downsample ")
    return ref, int(k) if k.isdigit() else 1


def reference_hatching(root: Path, ref: str) -> Path | None:
    """BendFields' ``reference_hatching_LAYER.png`` of ``ref`` under ``root``, if it has one
    (None also for a ref that is not OBJECT/LAYER of plain names)."""
    obj, _, layer = ref.partition("/")
    if not (is_plain(obj) and is_plain(layer)):
        return None
    p = root / "bendfields" / obj / f"reference_hatching_{layer}.png"
    return p if p.is_file() else None


def load_grey(path: str | os.PathLike[str], over_white: bool = True) -> np.ndarray:
    """(rows, cols) grey values in [0, 1] of an image, row 0 on top: composited over white, or
    (``over_white=False``, for masks) of the colour channels alone, ignoring transparency."""
    return _load(path, over_white)[0]


def load_strokes(path: str | os.PathLike[str]) -> tuple[np.ndarray, np.ndarray | None]:
    """A stroke image's (rows, cols) grey in [0, 1] (:func:`load_grey`) and, for a JPEG, its
    luma quantisation table ((8, 8), natural order, in units of 1/255 of grey; None for any
    other format or a JPEG without one)."""
    return _load(path, True)


def _load(path: str | os.PathLike[str], over_white: bool
          ) -> tuple[np.ndarray, np.ndarray | None]:
    """:func:`load_strokes` (composited over white or not)."""
    table = None
    try:
        with open_regular(path) as fh, Image.open(fh) as im:
            w, h = im.size  # from the header: checked before anything is decoded
            if w > MAX_SIDE or h > MAX_SIDE or w * h > MAX_CELLS:
                raise FormatError(f"is {w} x {h} pixels, more than the {MAX_SIDE} a side and "
                                  f"{MAX_CELLS} in all an instance may have", str(path))
            rgba = np.asarray(im.convert("RGBA"), dtype=float) / 255.0
            q = getattr(im, "quantization", None) if im.format == "JPEG" else None
            if q and len(q.get(0, ())) == 64:
                table = np.asarray(q[0], dtype=float).reshape(8, 8) / 255.0
    except FormatError:
        raise
    except (OSError, ValueError, SyntaxError, EOFError, struct.error, UnidentifiedImageError,
            Image.DecompressionBombError) as exc:  # Pillow's errors for a broken or bomb file
        # (a text chunk that decompresses past its 1 MB cap is a ValueError; a broken chunk
        # a SyntaxError)
        raise FormatError(f"not a readable image ({type(exc).__name__}: {str(exc)[:100]})",
                          str(path)) from None
    rgb, a = rgba[..., :3], rgba[..., 3:4]
    if over_white:
        rgb = rgb * a + (1.0 - a)
    return rgb @ np.array([0.299, 0.587, 0.114]), table


def _blocks8(x: np.ndarray) -> np.ndarray:
    """The 8 x 8 blocks of x ((8h, 8w)) as an (h, w, 8, 8) array."""
    h, w = x.shape[0] // 8, x.shape[1] // 8
    return x.reshape(h, 8, w, 8).transpose(0, 2, 1, 3)


def _dct_blocks(x: np.ndarray) -> np.ndarray:
    """(h, w, 8, 8) orthonormal 2-D DCT-II of the 8 x 8 blocks of x ((8h, 8w)), JPEG's own."""
    return fft.dctn(_blocks8(x), axes=(2, 3), norm="ortho")


def dering(grey: np.ndarray, table: np.ndarray, factor: float = RINGING,
           invert: bool = False) -> np.ndarray:
    """``grey`` ((rows, cols) in [0, 1], as a JPEG decoder gave it; strokes dark on a white
    background, or light on black with ``invert``) with its ringing read as background. Each
    8 x 8 block (the image padded by its edge to whole blocks) is transformed (level 128/255),
    divided by ``table`` (the luma quantisation table, (8, 8), grey units) and rounded: the
    coefficients the file held. Their inverse is the block before clipping, and its largest
    excursion past the background (above 1; below 0 with ``invert``) over the image's own
    pixels is the block's overshoot o. A pixel within ``factor`` * o of the background becomes
    the background."""
    g = np.asarray(grey, dtype=float)
    rows, cols = g.shape
    pr, pc = -rows % 8, -cols % 8
    level = 128.0 / 255.0
    x = np.pad(g, ((0, pr), (0, pc)), mode="edge") - level
    k = np.round(_dct_blocks(x) / table)
    raw = fft.idctn(k * table, axes=(2, 3), norm="ortho") + level  # (h, w, 8, 8)
    if invert:
        raw, g = 1.0 - raw, 1.0 - g
    seen = _blocks8(np.pad(np.ones(g.shape, bool), ((0, pr), (0, pc))))
    over = np.maximum(np.where(seen, raw, -np.inf).max(axis=(2, 3)) - 1.0, 0.0)
    floor = np.repeat(np.repeat(over, 8, axis=0), 8, axis=1)[:rows, :cols] * factor
    out = np.where(1.0 - g <= floor, 1.0, g)
    return 1.0 - out if invert else out


def _blocks(a: np.ndarray, k: int) -> np.ndarray:
    """Mean over k x k blocks (the ragged last row and column of blocks dropped)."""
    h, w = (a.shape[0] // k) * k, (a.shape[1] // k) * k
    return a[:h, :w].reshape(h // k, k, w // k, k).mean(axis=(1, 3))


_ATAN2 = np.frompyfunc(math.atan2, 2, 1)


def _atan2(y: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Elementwise ``math.atan2(y, x)`` (radians) of two arrays of one shape, as float."""
    return np.asarray(_ATAN2(y, x), dtype=float)


def structure_tensor_theta(dark: np.ndarray, sigma: float = SIGMA, rho: float = RHO
                           ) -> np.ndarray:
    """Tangent angles (radians, counter-clockwise from +x, in [0, pi)) of an image whose axis 0
    is y upward: orthogonal to the dominant eigenvector of the structure tensor.

    The angle is the C library's ``atan2`` (correctly rounded in glibc), not NumPy's: NumPy
    picks a SIMD ``arctan2`` by the processor (AVX-512 has its own, a last bit apart), so the
    same sketch would make an instance of another digest on another machine."""
    gy = ndimage.gaussian_filter(dark, sigma, order=(1, 0))
    gx = ndimage.gaussian_filter(dark, sigma, order=(0, 1))
    jxx = ndimage.gaussian_filter(gx * gx, rho)
    jyy = ndimage.gaussian_filter(gy * gy, rho)
    jxy = ndimage.gaussian_filter(gx * gy, rho)
    normal = 0.5 * _atan2(2.0 * jxy, jxx - jyy)
    return np.mod(normal + math.pi / 2, math.pi)


def instance_from_grey(grey: np.ndarray, mask: np.ndarray | None, name: str,
                       sigma: float = SIGMA, rho: float = RHO, w_beta: float = W_BETA,
                       threshold: float = STROKE_GREY) -> Instance:
    """An instance from a grey image (rows downward, values in [0, 1]) and a boolean mask of
    the same shape (None: all free): stroke pixels grey < ``threshold``, weight
    (threshold - grey) / threshold."""
    g = np.flipud(np.asarray(grey, dtype=float))
    m = np.ones(g.shape, bool) if mask is None else np.flipud(np.asarray(mask, bool))
    if m.shape != g.shape:
        raise FormatError(f"mask is {m.shape[1]}x{m.shape[0]} but the strokes are "
                          f"{g.shape[1]}x{g.shape[0]}", "--mask")
    if not m.any():
        raise FormatError("the mask has no white (free) pixel", "--mask")
    theta = structure_tensor_theta(1.0 - g, sigma, rho)
    stroke = (g < threshold) & m
    ys, xs = np.nonzero(stroke)
    # the default's own expression, so that every sketch imported before keeps its digest
    floor, span = (0.05, 0.95) if threshold == STROKE_GREY else (1.0 - threshold, threshold)
    weight = ((1.0 - g[ys, xs]) - floor) / span
    H, W = g.shape
    return Instance(name=name, width=W, height=H, mask=m, stroke_x=xs.astype(np.int64),
                    stroke_y=ys.astype(np.int64), theta=wrap_theta(theta[ys, xs]),
                    weight=weight, w_beta=w_beta)


def import_sketch(strokes: str | os.PathLike[str], mask: str | os.PathLike[str] | None = None,
                  downsample: int = 1, name: str | None = None, sigma: float = SIGMA,
                  rho: float = RHO, invert: bool = False, threshold: float = STROKE_GREY,
                  max_coverage: float = MAX_COVERAGE, dering_jpeg: bool = True) -> Instance:
    """The instance of a raster sketch (stroke image, optional mask image: without one every
    pixel is free), downsampled by an integer factor; see the module docstring for every
    step. ``invert`` reads light strokes on a dark background; ``threshold`` is the grey
    below which a pixel is a stroke; ``dering_jpeg`` reads a JPEG's ringing as background
    (:func:`dering`). A mostly dark image (median grey inside the mask below
    0.5, not inverted) and strokes over ``max_coverage`` of the free pixels are FormatErrors
    naming the flags that fix them (:func:`check_plausible`)."""
    if not isinstance(downsample, int) or downsample < 1:
        raise FormatError(f"must be an integer >= 1, got {downsample!r}", "--downsample")
    for key, v in (("--sigma", sigma), ("--rho", rho)):
        if isinstance(v, bool) or not isinstance(v, int | float) or not 0 < v <= MAX_SCALE:
            raise FormatError(f"must be a number in (0, {MAX_SCALE:g}] pixels, got {v!r}", key)
    for key, v in (("--threshold", threshold), ("--max-coverage", max_coverage)):
        if isinstance(v, bool) or not isinstance(v, int | float) or not 0 < v <= 1:
            raise FormatError(f"must be a number in (0, 1], got {v!r}", key)
    grey, table = load_strokes(strokes)
    if table is not None and dering_jpeg:
        grey = dering(grey, table, invert=invert)
    if invert:
        grey = 1.0 - grey
    m = None if mask is None else load_grey(mask, over_white=False) > 0.5
    if m is not None and m.shape != grey.shape:
        raise FormatError(f"mask is {m.shape[1]}x{m.shape[0]} but the strokes are "
                          f"{grey.shape[1]}x{grey.shape[0]}", "--mask")
    if downsample > 1:
        grey = _blocks(grey, downsample)
        m = None if m is None else _blocks(m.astype(float), downsample) > 0.5
    check_plausible(grey, m, invert, threshold, max_coverage)
    return instance_from_grey(grey, m, name or Path(strokes).stem, sigma, rho,
                              threshold=threshold)


def check_plausible(grey: np.ndarray, mask: np.ndarray | None, invert: bool,
                    threshold: float, max_coverage: float) -> None:
    """Refuse (FormatError naming ``--invert``, ``--threshold`` and ``--max-coverage``) an
    image whose strokes (grey < ``threshold``) cover over ``max_coverage`` of the free
    pixels; when its median grey inside the mask is below 0.5 the message says it looks
    inverted (a sketch's background is most of its pixels)."""
    m = np.ones(grey.shape, bool) if mask is None else mask
    inside = grey[m] if m.shape == grey.shape and m.any() else grey.ravel()
    cover = float(np.mean(inside < threshold))
    if cover <= max_coverage:
        return
    med = float(np.median(inside))
    why = (f"the image looks inverted (median grey {med:.2f}: strokes are read dark on "
           f"light); {'leave out' if invert else 'pass'} --invert" if med < 0.5 else
           "a lower --threshold reads fewer pixels as strokes")
    raise FormatError(f"strokes cover {cover:.0%} of the free pixels (grey below --threshold "
                      f"{threshold:g}), over --max-coverage {max_coverage:g}: {why}", "strokes")


def full_size_layers(root: Path | None = None) -> list[Instance]:
    """Every layer of the real sketches (``root``, default :func:`sketches_dir`) imported at
    full resolution, named :func:`layer_name`."""
    root = sketches_dir() if root is None else root
    return [import_sketch(*layer_files(root, ref), 1, layer_name(ref)) for ref in list_layers(root)]
