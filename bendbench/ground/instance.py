"""The instance: a pixel grid, its free pixels, and the stroke constraints.

Conventions (``instances/FORMATS.md``): pixel (x, y), x to the right, y upward; every
per-pixel array has shape (H, W) and is indexed ``[y, x]``. The right neighbour of (x, y) is
(x+1, y), the upper one (x, y+1); an edge exists when both ends are free. Angles are radians
counter-clockwise from +x; stroke targets theta are wrapped into [-pi/4, 3pi/4), the range
of alpha + beta over the box (1), (2).
"""

from __future__ import annotations

import hashlib
import math
import os
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np

from bendbench.ground.errors import FormatError
from bendbench.ground.jsonio import is_int, is_number, load_json, write_json

INSTANCE_FORMAT = "bendbench.instance/1"
THETA_LO = -math.pi / 4
THETA_HI = 3 * math.pi / 4
W_BETA_DEFAULT = 1e-6
#: Size caps of an instance (FORMATS.md): a grid of at most MAX_CELLS cells, MAX_SIDE a side;
#: stroke weights and w_beta at most MAX_WEIGHT (larger ones overflow the energy's squares).
MAX_SIDE = 1 << 14
MAX_CELLS = 1 << 24
MAX_WEIGHT = 1e6


def wrap_theta(theta: np.ndarray | float) -> np.ndarray:
    """Wrap undirected line angles (radians, defined mod pi) into [-pi/4, 3pi/4).

    Input any shape; output the same shape, float64.
    """
    t = np.asarray(theta, dtype=np.float64)
    w = np.mod(t - THETA_LO, math.pi) + THETA_LO
    # np.mod can return exactly pi for tiny negative inputs; fold that back onto the low end.
    return np.where(w >= THETA_HI, w - math.pi, w)


@dataclass(frozen=True, eq=False)
class Instance:
    """One problem instance.

    Attributes:
        name: identifier, also written into solutions.
        width, height: grid size W, H.
        mask: (H, W) bool, True where the pixel is free (in I).
        stroke_x, stroke_y: (S,) int pixel coordinates of the stroke pixels (the set S_c).
        theta: (S,) float target angles, radians, in [-pi/4, 3pi/4).
        weight: (S,) float stroke weights w_i > 0.
        w_beta: weight of E_beta (the seed uses 1e-6).
        source: free description of how the instance was made.
    """

    name: str
    width: int
    height: int
    mask: np.ndarray
    stroke_x: np.ndarray
    stroke_y: np.ndarray
    theta: np.ndarray
    weight: np.ndarray
    w_beta: float = W_BETA_DEFAULT
    source: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        _check(self)

    # ---- derived structure ---------------------------------------------------------------
    @cached_property
    def right_edges(self) -> np.ndarray:
        """(H, W-1) bool: edge (x, y)-(x+1, y) exists (both pixels free)."""
        return self.mask[:, :-1] & self.mask[:, 1:]

    @cached_property
    def up_edges(self) -> np.ndarray:
        """(H-1, W) bool: edge (x, y)-(x, y+1) exists (both pixels free)."""
        return self.mask[:-1, :] & self.mask[1:, :]

    @cached_property
    def stroke_mask(self) -> np.ndarray:
        """(H, W) bool: the stroke pixels."""
        out = np.zeros(self.mask.shape, dtype=bool)
        out[self.stroke_y, self.stroke_x] = True
        return out

    @property
    def n_free(self) -> int:
        """Number of free pixels |I|."""
        return int(self.mask.sum())

    @property
    def n_strokes(self) -> int:
        """Number of stroke pixels |S_c|."""
        return int(self.stroke_x.size)

    @property
    def n_edges(self) -> int:
        """Number of edges |E| (right plus up)."""
        return int(self.right_edges.sum() + self.up_edges.sum())

    @cached_property
    def content_sha256(self) -> str:
        """Hex sha256 of what defines the problem, not of its name or source: the grid, the
        mask, w_beta and the strokes (x, y, theta, weight) in (y, x) order. Two instances
        with the same digest have the same E_angle at every point (the benchmark's identity
        of an instance: ``best.json`` matches bests by it)."""
        order = np.lexsort((self.stroke_x, self.stroke_y))
        h = hashlib.sha256()
        h.update(f"bendbench.instance-content/1 {self.width} {self.height} "
                 f"{float(self.w_beta).hex()}\n".encode())
        h.update(np.packbits(self.mask.astype(bool), axis=None).tobytes())
        for a, dt in ((self.stroke_x, "<i8"), (self.stroke_y, "<i8"), (self.theta, "<f8"),
                      (self.weight, "<f8")):
            h.update(np.ascontiguousarray(a[order], dtype=dt).tobytes())
        return h.hexdigest()

    # ---- (de)serialisation ---------------------------------------------------------------
    def to_json(self) -> dict[str, Any]:
        """The ``bendbench.instance/1`` object (key order fixed, so output is deterministic)."""
        obj: dict[str, Any] = {
            "format": INSTANCE_FORMAT,
            "name": self.name,
            "width": self.width,
            "height": self.height,
        }
        if not self.mask.all():
            obj["mask"] = ["".join("1" if v else "0" for v in row) for row in self.mask]
        obj["w_beta"] = float(self.w_beta)
        obj["strokes"] = {
            "x": [int(v) for v in self.stroke_x],
            "y": [int(v) for v in self.stroke_y],
            "theta": [float(v) for v in self.theta],
            "weight": [float(v) for v in self.weight],
        }
        obj["source"] = self.source
        return obj

    def write(self, path: str | os.PathLike[str]) -> None:
        """Write the instance atomically to ``path``."""
        write_json(path, self.to_json())


def _check(inst: Instance) -> None:
    """Validate an instance in place (normalising array dtypes); raise FormatError."""
    if not isinstance(inst.name, str) or not inst.name:
        raise FormatError("must be a non-empty string", "name")
    for key in ("width", "height"):
        v = getattr(inst, key)
        if not is_int(v) and not isinstance(v, np.integer):
            raise FormatError(f"must be an integer, got {type(v).__name__}", key)
        if v < 1:
            raise FormatError(f"must be at least 1, got {v}", key)
        if v > MAX_SIDE:
            raise FormatError(f"must be at most {MAX_SIDE}, got {v}", key)
    W, H = int(inst.width), int(inst.height)
    if W * H > MAX_CELLS:
        raise FormatError(f"a {W}x{H} grid has more than the {MAX_CELLS} cells read", "width")
    object.__setattr__(inst, "width", W)
    object.__setattr__(inst, "height", H)
    mask = np.asarray(inst.mask)
    if mask.shape != (H, W):
        raise FormatError(f"must have shape (height, width) = ({H}, {W}), got {mask.shape}",
                          "mask")
    object.__setattr__(inst, "mask", mask.astype(bool))
    arrays = {}
    for key, dtype in (("stroke_x", np.int64), ("stroke_y", np.int64),
                       ("theta", np.float64), ("weight", np.float64)):
        a = np.asarray(getattr(inst, key))
        if a.ndim != 1:
            raise FormatError("must be one-dimensional", f"strokes.{key.removeprefix('stroke_')}")
        arrays[key] = a.astype(dtype)
        object.__setattr__(inst, key, arrays[key])
    n = arrays["stroke_x"].size
    for key in ("stroke_y", "theta", "weight"):
        if arrays[key].size != n:
            raise FormatError(f"has length {arrays[key].size}, strokes.x has {n}",
                              f"strokes.{key.removeprefix('stroke_')}")
    x, y = arrays["stroke_x"], arrays["stroke_y"]
    bad = np.flatnonzero((x < 0) | (x >= W) | (y < 0) | (y >= H))
    if bad.size:
        k = int(bad[0])
        raise FormatError(f"stroke {k} at ({x[k]}, {y[k]}) is outside the {W}x{H} grid",
                          "strokes")
    bad = np.flatnonzero(~inst.mask[y, x])
    if bad.size:
        k = int(bad[0])
        raise FormatError(f"stroke {k} at ({x[k]}, {y[k]}) is outside the mask", "strokes")
    lin = y * W + x
    uniq, counts = np.unique(lin, return_counts=True)
    if (counts > 1).any():
        dup = int(uniq[np.argmax(counts > 1)])
        raise FormatError(f"pixel ({dup % W}, {dup // W}) appears more than once", "strokes")
    th, w = arrays["theta"], arrays["weight"]
    if not np.isfinite(th).all():
        raise FormatError(f"stroke {int(np.flatnonzero(~np.isfinite(th))[0])} is not finite",
                          "strokes.theta")
    bad = np.flatnonzero((th < THETA_LO) | (th >= THETA_HI))
    if bad.size:
        k = int(bad[0])
        raise FormatError(f"stroke {k} has theta {float(th[k])!r}, outside [-pi/4, 3pi/4)",
                          "strokes.theta")
    if not np.isfinite(w).all():
        raise FormatError(f"stroke {int(np.flatnonzero(~np.isfinite(w))[0])} is not finite",
                          "strokes.weight")
    bad = np.flatnonzero((w <= 0) | (w > MAX_WEIGHT))
    if bad.size:
        k = int(bad[0])
        raise FormatError(f"stroke {k} has weight {float(w[k])!r}, must be in (0, "
                          f"{MAX_WEIGHT:g}]", "strokes.weight")
    if not is_number(inst.w_beta) and not isinstance(inst.w_beta, np.floating):
        raise FormatError("must be a finite number", "w_beta")
    if not math.isfinite(inst.w_beta) or not 0 <= inst.w_beta <= MAX_WEIGHT:
        raise FormatError(f"must be in [0, {MAX_WEIGHT:g}], got {inst.w_beta!r}", "w_beta")
    object.__setattr__(inst, "w_beta", float(inst.w_beta))
    if not isinstance(inst.source, dict):
        raise FormatError("must be an object", "source")
    if _depth(inst.source) > MAX_SOURCE_DEPTH:  # it travels to child processes, pickled
        raise FormatError(f"is nested more than {MAX_SOURCE_DEPTH} levels deep", "source")


#: How deeply an instance's free ``source`` description may nest.
MAX_SOURCE_DEPTH = 32


def _depth(v: Any, limit: int = MAX_SOURCE_DEPTH + 1) -> int:
    """The nesting depth of ``v`` (objects and lists), counted up to ``limit``."""
    if limit <= 0 or not isinstance(v, dict | list):
        return 0
    items = v.values() if isinstance(v, dict) else v
    return 1 + max((_depth(x, limit - 1) for x in items), default=0)


_INSTANCE_KEYS = {"format", "name", "width", "height", "mask", "strokes", "w_beta", "source"}


def instance_from_json(obj: Any) -> Instance:
    """Build an :class:`Instance` from a parsed ``bendbench.instance/1`` object, strictly."""
    if not isinstance(obj, dict):
        raise FormatError("top level must be a JSON object")
    unknown = sorted(set(obj) - _INSTANCE_KEYS)
    if unknown:
        raise FormatError("unknown field", unknown[0])
    for key in ("format", "name", "width", "height", "strokes"):
        if key not in obj:
            raise FormatError("missing", key)
    if obj["format"] != INSTANCE_FORMAT:
        raise FormatError(f"must be {INSTANCE_FORMAT!r}, got {obj['format']!r}", "format")
    W, H = obj["width"], obj["height"]
    for key, v in (("width", W), ("height", H)):
        if not is_int(v):
            raise FormatError(f"must be an integer, got {json_type(v)}", key)
        if v < 1:
            raise FormatError(f"must be at least 1, got {v}", key)
        if v > MAX_SIDE:
            raise FormatError(f"must be at most {MAX_SIDE}, got {v}", key)
    if W * H > MAX_CELLS:
        raise FormatError(f"a {W}x{H} grid has more than the {MAX_CELLS} cells read", "width")
    if "mask" in obj:
        rows = obj["mask"]
        if not isinstance(rows, list) or not all(isinstance(r, str) for r in rows):
            raise FormatError("must be a list of strings", "mask")
        if len(rows) != H:
            raise FormatError(f"has {len(rows)} rows, height is {H}", "mask")
        for yy, r in enumerate(rows):
            if len(r) != W or set(r) - {"0", "1"}:
                raise FormatError(f"row {yy} must be {W} characters 0/1", "mask")
        flat = np.frombuffer("".join(rows).encode("ascii"), dtype=np.uint8)
        mask = (flat == ord("1")).reshape(H, W)
    else:
        mask = np.ones((H, W), dtype=bool)
    strokes = obj["strokes"]
    if not isinstance(strokes, dict):
        raise FormatError("must be an object with x, y, theta, weight", "strokes")
    unknown = sorted(set(strokes) - {"x", "y", "theta", "weight"})
    if unknown:
        raise FormatError("unknown field", f"strokes.{unknown[0]}")
    cols = {}
    for key, check, what in (("x", is_int, "integers"), ("y", is_int, "integers"),
                             ("theta", is_number, "finite numbers"),
                             ("weight", is_number, "finite numbers")):
        if key not in strokes:
            raise FormatError("missing", f"strokes.{key}")
        v = strokes[key]
        if not isinstance(v, list):
            raise FormatError(f"must be a list of {what}", f"strokes.{key}")
        for k, e in enumerate(v):
            if not check(e):
                raise FormatError(f"entry {k} is {json_type(e)}, must be {what}",
                                  f"strokes.{key}")
        cols[key] = v
    w_beta = obj.get("w_beta", W_BETA_DEFAULT)
    if not is_number(w_beta):
        raise FormatError(f"must be a finite number, got {json_type(w_beta)}", "w_beta")
    source = obj.get("source", {})
    if not isinstance(obj["name"], str):
        raise FormatError(f"must be a string, got {json_type(obj['name'])}", "name")
    return Instance(
        name=obj["name"], width=W, height=H, mask=mask,
        stroke_x=np.array(cols["x"], dtype=np.int64),
        stroke_y=np.array(cols["y"], dtype=np.int64),
        theta=np.array(cols["theta"], dtype=np.float64),
        weight=np.array(cols["weight"], dtype=np.float64),
        w_beta=float(w_beta), source=source,
    )


def read_instance(path: str | os.PathLike[str]) -> Instance:
    """Read and validate a ``bendbench.instance/1`` file; errors name the file and field."""
    obj = load_json(path)
    try:
        return instance_from_json(obj)
    except FormatError as exc:
        raise exc.at(str(path)) from None


def json_type(v: Any) -> str:
    """A short description of a JSON value's type, for error messages."""
    if v is None:
        return "null"
    if isinstance(v, bool):
        return "a boolean"
    if isinstance(v, int):
        return f"the integer {v}"
    if isinstance(v, float):
        return f"the number {v!r}"
    if isinstance(v, str):
        return "a string"
    if isinstance(v, list):
        return "a list"
    return "an object"
