"""A solution: the cross angles alpha, beta at every free pixel and the jump p on every edge.

In memory, per-pixel arrays have shape (H, W) (NaN outside the mask) and jump arrays shape
(H, W-1) for right edges and (H-1, W) for up edges (0 where the edge does not exist). On disk,
``bendbench.solution/1`` (``instances/FORMATS.md``) stores them flattened row by row, with
null where a pixel is not free or an edge does not exist.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from bendbench.ground.errors import FormatError
from bendbench.ground.instance import Instance, json_type
from bendbench.ground.jsonio import is_int, is_number, load_json, write_json

SOLUTION_FORMAT = "bendbench.solution/1"
#: The largest jump a solution file may hold (FORMATS.md; the best jump of an edge is -1, 0 or
#: 1, and the gauge moves of a descent shift jumps by a few).
MAX_JUMP = 1 << 20
ALPHA_LO, ALPHA_HI = 0.0, math.pi / 2
BETA_LO, BETA_HI = -math.pi / 4, math.pi / 4
#: Absolute tolerance for the box (1), (2) when a solution file is read.
BOX_TOL = 1e-9


@dataclass(eq=False)
class Solution:
    """A cross field with its period jumps, and how it was obtained.

    Attributes:
        instance: name of the instance it solves.
        alpha, beta: (H, W) float radians; NaN outside the mask.
        p_right: (H, W-1) int jumps of edges (x, y)-(x+1, y); 0 where no edge.
        p_up: (H-1, W) int jumps of edges (x, y)-(x, y+1); 0 where no edge.
        formulation, solver, status: how it was obtained (free strings).
        objective: the solver's objective value, if any.
        bound: the solver's best bound, if any.
        time_s: wall time in seconds, if known.
        extra: further free metadata (options, energies, ...).
    """

    instance: str
    alpha: np.ndarray
    beta: np.ndarray
    p_right: np.ndarray
    p_up: np.ndarray
    formulation: str | None = None
    solver: str | None = None
    status: str | None = None
    objective: float | None = None
    bound: float | None = None
    time_s: float | None = None
    extra: dict[str, Any] = field(default_factory=dict)

    def to_json(self, inst: Instance) -> dict[str, Any]:
        """The ``bendbench.solution/1`` object for this solution on ``inst``."""
        check_solution_arrays(inst, self.alpha, self.beta, self.p_right, self.p_up)

        def px(a: np.ndarray) -> list[float | None]:
            values = np.asarray(a, dtype=np.float64).ravel().tolist()
            return [v if m else None for v, m in zip(values, inst.mask.ravel(), strict=True)]

        def ed(p: np.ndarray, e: np.ndarray) -> list[int | None]:
            values = np.rint(np.nan_to_num(np.asarray(p, dtype=np.float64))).astype(np.int64)
            values = values.ravel().tolist()
            return [v if m else None for v, m in zip(values, e.ravel(), strict=True)]

        def num(v: float | None) -> float | None:
            return None if v is None or not math.isfinite(v) else float(v)

        obj: dict[str, Any] = {
            "format": SOLUTION_FORMAT,
            "instance": self.instance,
            "formulation": self.formulation,
            "solver": self.solver,
            "status": self.status,
            "objective": num(self.objective),
            "bound": num(self.bound),
            "time_s": num(self.time_s),
        }
        if self.extra:
            obj["extra"] = self.extra
        obj["alpha"] = px(self.alpha)
        obj["beta"] = px(self.beta)
        obj["p_right"] = ed(self.p_right, inst.right_edges)
        obj["p_up"] = ed(self.p_up, inst.up_edges)
        return obj

    def write(self, path: str | os.PathLike[str], inst: Instance) -> None:
        """Write the solution atomically to ``path``."""
        write_json(path, self.to_json(inst))


def check_solution_arrays(inst: Instance, alpha: np.ndarray, beta: np.ndarray,
                          p_right: np.ndarray, p_up: np.ndarray, tol: float = BOX_TOL) -> None:
    """Check shapes, finiteness on free pixels, the box (1), (2) within ``tol``, integral jumps.

    Raises :class:`FormatError` naming the field and the first offending pixel or edge.
    """
    W, H = inst.width, inst.height
    for name, a, shape in (("alpha", alpha, (H, W)), ("beta", beta, (H, W)),
                           ("p_right", p_right, (H, W - 1)), ("p_up", p_up, (H - 1, W))):
        if np.shape(a) != shape:
            raise FormatError(f"must have shape {shape}, got {np.shape(a)}", name)
    for name, a, lo, hi, what in (("alpha", alpha, ALPHA_LO, ALPHA_HI, "[0, pi/2]"),
                                  ("beta", beta, BETA_LO, BETA_HI, "[-pi/4, pi/4]")):
        v = np.asarray(a, dtype=np.float64)
        bad = inst.mask & ~np.isfinite(v)
        if bad.any():
            y, x = np.argwhere(bad)[0]
            raise FormatError(f"pixel ({x}, {y}) is not a finite number", name)
        bad = inst.mask & ((v < lo - tol) | (v > hi + tol))
        if bad.any():
            y, x = np.argwhere(bad)[0]
            raise FormatError(f"pixel ({x}, {y}) is {float(v[y, x])!r}, outside {what}", name)
    for name, p, e in (("p_right", p_right, inst.right_edges), ("p_up", p_up, inst.up_edges)):
        v = np.asarray(p)
        if not np.issubdtype(v.dtype, np.integer):
            vf = v.astype(np.float64)
            bad = e & ~(np.isfinite(vf) & (vf == np.round(vf)))
            if bad.any():
                y, x = np.argwhere(bad)[0]
                raise FormatError(f"edge at ({x}, {y}) is {float(vf[y, x])!r}, not an integer",
                                  name)


_SOLUTION_KEYS = {"format", "instance", "alpha", "beta", "p_right", "p_up", "formulation",
                  "solver", "status", "objective", "bound", "time_s", "extra"}


def solution_from_json(obj: Any, inst: Instance) -> Solution:
    """Build a :class:`Solution` of ``inst`` from a parsed ``bendbench.solution/1`` object."""
    if not isinstance(obj, dict):
        raise FormatError("top level must be a JSON object")
    unknown = sorted(set(obj) - _SOLUTION_KEYS)
    if unknown:
        raise FormatError("unknown field", unknown[0])
    for key in ("format", "instance", "alpha", "beta", "p_right", "p_up",
                "formulation", "solver", "status", "objective", "bound", "time_s"):
        if key not in obj:
            raise FormatError("missing", key)
    if obj["format"] != SOLUTION_FORMAT:
        raise FormatError(f"must be {SOLUTION_FORMAT!r}, got {obj['format']!r}", "format")
    if obj["instance"] != inst.name:
        raise FormatError(f"is {obj['instance']!r} but the instance is {inst.name!r}",
                          "instance")
    for key in ("formulation", "solver", "status"):
        if obj[key] is not None and not isinstance(obj[key], str):
            raise FormatError(f"must be a string or null, got {json_type(obj[key])}", key)
    for key in ("objective", "bound", "time_s"):
        if obj[key] is not None and not is_number(obj[key]):
            raise FormatError(f"must be a finite number or null, got {json_type(obj[key])}", key)
    if "extra" in obj and not isinstance(obj["extra"], dict):
        raise FormatError("must be an object", "extra")
    W, H = inst.width, inst.height
    alpha = _pixels(obj["alpha"], "alpha", inst)
    beta = _pixels(obj["beta"], "beta", inst)
    p_right = _edges(obj["p_right"], "p_right", inst.right_edges, W - 1, H)
    p_up = _edges(obj["p_up"], "p_up", inst.up_edges, W, H - 1)
    check_solution_arrays(inst, alpha, beta, p_right, p_up)
    return Solution(instance=obj["instance"], alpha=alpha, beta=beta, p_right=p_right, p_up=p_up,
                    formulation=obj["formulation"], solver=obj["solver"], status=obj["status"],
                    objective=obj["objective"], bound=obj["bound"], time_s=obj["time_s"],
                    extra=obj.get("extra", {}))


def _as_floats(v: list[Any], kinds: frozenset[type]) -> np.ndarray | None:
    """``v`` as floats (None as NaN) when every element's type is one of ``kinds`` exactly,
    else None (the caller's element-wise check then says what is wrong)."""
    if not {type(e) for e in v} <= kinds:
        return None
    try:
        return np.array(v, dtype=float)
    except (OverflowError, ValueError, TypeError):
        return None


_NUMBERS = frozenset({float, int, type(None)})
_INTS = frozenset({int, type(None)})


def _pixels(v: Any, name: str, inst: Instance) -> np.ndarray:
    W, H = inst.width, inst.height
    if not isinstance(v, list):
        raise FormatError(f"must be a list, got {json_type(v)}", name)
    if len(v) != W * H:
        raise FormatError(f"has length {len(v)}, must be width*height = {W * H}", name)
    mask = inst.mask.ravel()
    fast = _as_floats(v, _NUMBERS)  # the usual case at once: numbers inside, null outside
    if fast is not None and np.isfinite(fast[mask]).all() and np.isnan(fast[~mask]).all():
        return fast.reshape(H, W)
    out = np.full(W * H, np.nan)
    for k, (e, m) in enumerate(zip(v, mask, strict=True)):
        if m:
            if not is_number(e):
                raise FormatError(f"pixel ({k % W}, {k // W}) is {json_type(e)}, must be a "
                                  "finite number", name)
            out[k] = e
        elif e is not None:
            raise FormatError(f"pixel ({k % W}, {k // W}) is outside the mask, must be null",
                              name)
    return out.reshape(H, W)


def _edges(v: Any, name: str, exists: np.ndarray, w: int, h: int) -> np.ndarray:
    if not isinstance(v, list):
        raise FormatError(f"must be a list, got {json_type(v)}", name)
    if len(v) != w * h:
        raise FormatError(f"has length {len(v)}, must be {w}*{h} = {w * h}", name)
    there = exists.ravel()
    fast = _as_floats(v, _INTS)
    if fast is not None and (np.abs(fast[there]) <= MAX_JUMP).all() \
            and np.isnan(fast[~there]).all():
        return np.where(there, fast, 0.0).astype(np.int64).reshape(h, w)
    out = np.zeros(w * h, dtype=np.int64)
    for k, (e, m) in enumerate(zip(v, exists.ravel(), strict=True)):
        if m:
            if not is_int(e) or abs(e) > MAX_JUMP:
                raise FormatError(f"edge at ({k % w}, {k // w}) is {json_type(e)}, must be an "
                                  f"integer of at most {MAX_JUMP} in size", name)
            out[k] = e
        elif e is not None:
            raise FormatError(f"edge at ({k % w}, {k // w}) does not exist, must be null", name)
    return out.reshape(h, w)


def read_solution(path: str | os.PathLike[str], inst: Instance, any_name: bool = False
                  ) -> Solution:
    """Read and validate a ``bendbench.solution/1`` file against ``inst`` (``any_name``: the
    file may name the instance otherwise, for a caller that matched it by content)."""
    obj = load_json(path)
    if any_name and isinstance(obj, dict) and isinstance(obj.get("instance"), str):
        obj = dict(obj, instance=inst.name)
    try:
        return solution_from_json(obj, inst)
    except FormatError as exc:
        raise exc.at(str(path)) from None
