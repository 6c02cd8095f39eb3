"""A column map's named columns, written small: runs of one kind whose pixels or edges follow
from a bit mask of the grid, by the writers' name rule.

The Pyomo writer names every column by what it is: ``KIND_X_Y`` for a pixel's column,
``KIND_EDGE_X_Y`` for an edge's (``EDGE`` ``right`` or ``up``, the edge from pixel (x, y)), and
``KIND_K`` for a numbered column (an epigraph variable). A map lists them as runs, in the
file's column order:

- ``{"kind", ["edge",] "count", "cells"}``: ``count`` columns of that kind, one per set bit
  of ``cells`` (base64 of the grid's W x H bits in row-major order, y then x, little-endian
  bit order within a byte), in that order, named by the rule;
- ``{"kind", "first", "count"}``: the numbered columns ``KIND_first`` ... in turn;
- ``{"column": {...}}``: one column as it is (a name no rule gives, such as HiGHS's
  ``ONE_VAR_CONSTANT``).

:func:`encode` returns runs that :func:`decode` turns back into exactly the columns it was
given (it checks that before it returns), so a map is at most a few bytes per run and grid:
under its model's own size gzipped. For a file whose columns are read by name (.mps, .lp) the
order does not matter, and the columns are sorted into runs first.
"""

from __future__ import annotations

import base64
import binascii
import re
from typing import Any

import numpy as np

from .errors import FormatError
from .jsonio import is_int

#: The edges an edge column lies on.
EDGES = ("right", "up")
_NUMBERED = re.compile(r"([A-Za-z][A-Za-z0-9]*)_(\d{1,9})")
#: The most columns a map's runs may describe (a map is refused past it before it is built).
MAX_COLUMNS = 1 << 25


def name_of(kind: str, x: int, y: int, edge: str | None = None) -> str:
    """The writers' name of a pixel's (``edge`` None) or an edge's column."""
    return f"{kind}_{edge}_{x}_{y}" if edge else f"{kind}_{x}_{y}"


def _cells(bits: np.ndarray) -> str:
    return base64.b64encode(np.packbits(bits.astype(np.uint8), bitorder="little").tobytes()
                            ).decode("ascii")


def _coordinates(cells: Any, W: int, H: int, count: Any, where: str) -> tuple[np.ndarray,
                                                                                np.ndarray]:
    """The (x, y) of a run's set bits in row-major order; its mask and count checked."""
    if not isinstance(cells, str) or len(cells) > 4 * ((W * H + 7) // 8 + 2) // 3 + 4:
        raise FormatError(f"{where}: cells must be the base64 of the grid's bits", "columns")
    try:
        raw = base64.b64decode(cells, validate=True)
    except (binascii.Error, ValueError):
        raise FormatError(f"{where}: cells is not base64", "columns") from None
    if len(raw) != (W * H + 7) // 8:
        raise FormatError(f"{where}: cells is not {W} x {H} bits", "columns")
    bits = np.unpackbits(np.frombuffer(raw, np.uint8), bitorder="little")[:W * H]
    ys, xs = np.divmod(np.flatnonzero(bits), W)
    if not is_int(count) or count != xs.size:
        raise FormatError(f"{where}: count is not the number of its cells", "columns")
    return xs, ys


def _run_of(c: dict[str, Any]) -> tuple[Any, ...] | None:
    """What run column ``c`` can join: (kind, edge) of a grid column named by the rule,
    (kind, number) of a numbered one, None for one that goes as it is."""
    kind, name = c.get("kind"), c.get("name")
    if not isinstance(kind, str) or not isinstance(name, str):
        return None
    if set(c) <= {"name", "kind", "x", "y", "edge"} and is_int(c.get("x")) \
            and is_int(c.get("y")) and c.get("edge", None) in (None, *EDGES) \
            and name == name_of(kind, c["x"], c["y"], c.get("edge")):
        return ("grid", kind, c.get("edge"))
    m = _NUMBERED.fullmatch(name)
    if set(c) == {"name", "kind"} and m and m.group(1) == kind:
        return ("numbered", kind, int(m.group(2)))
    return None


def encode(columns: list[dict[str, Any]], W: int, H: int, by_name: bool) -> list[dict[str, Any]]:
    """The runs of ``columns`` (dicts of name, kind[, edge], x, y, in the file's order) on a
    W x H grid; with ``by_name`` their order is free, and they are grouped into runs first.
    A ValueError if the runs would not give the same columns back (a bug of the writer's
    names: never written)."""
    cols = list(columns)
    if by_name:
        def key(c: dict[str, Any]) -> tuple[Any, ...]:
            r = _run_of(c)
            if r is None:
                return (2, str(c.get("name")), 0, 0)
            if r[0] == "numbered":
                return (1, r[1], r[2], 0)
            return (0, f"{r[1]}|{r[2] or ''}", c["y"], c["x"])
        cols.sort(key=key)
    runs: list[dict[str, Any]] = []
    grid: np.ndarray | None = None
    last = -1
    for c in cols:
        r = _run_of(c)
        run = runs[-1] if runs else None
        if r is not None and r[0] == "grid" and 0 <= c["x"] < W and 0 <= c["y"] < H:
            pos = c["y"] * W + c["x"]
            if run is None or "cells" not in run or (run["kind"], run.get("edge")) != r[1:] \
                    or pos <= last:
                if grid is not None and runs:
                    runs[-1]["cells"] = _cells(grid)
                run = {"kind": r[1], **({"edge": r[2]} if r[2] else {}), "count": 0,
                       "cells": ""}
                runs.append(run)
                grid = np.zeros(W * H, bool)
            assert grid is not None
            grid[pos] = True
            run["count"] += 1
            last = pos
            continue
        if grid is not None and runs and "cells" in runs[-1]:
            runs[-1]["cells"] = _cells(grid)
            grid = None
        if r is not None and r[0] == "numbered" and run is not None and "first" in run \
                and run["kind"] == r[1] and run["first"] + run["count"] == r[2]:
            run["count"] += 1
        elif r is not None and r[0] == "numbered":
            runs.append({"kind": r[1], "first": r[2], "count": 1})
        else:
            runs.append({"column": dict(c)})
    if grid is not None and runs and "cells" in runs[-1]:
        runs[-1]["cells"] = _cells(grid)
    if decode(runs, W, H) != cols:
        raise ValueError("the columns' names do not follow the name rule they claim")
    return runs


def decode(runs: Any, W: int, H: int) -> list[dict[str, Any]]:
    """The columns (dicts of name, kind[, edge], x, y) of a map's runs on a W x H grid, in
    their order; a run that is not one of the module's forms is a FormatError."""
    if not isinstance(runs, list):
        raise FormatError("must be a list of runs", "columns")
    total = 0
    out: list[dict[str, Any]] = []
    for k, run in enumerate(runs):
        where = f"run {k}"
        if not isinstance(run, dict):
            raise FormatError(f"{where} is not an object", "columns")
        if set(run) == {"column"} and isinstance(run["column"], dict):
            out.append(dict(run["column"]))
            total += 1
            continue
        kind = run.get("kind")
        if not isinstance(kind, str) or not re.fullmatch(r"[A-Za-z][A-Za-z0-9]{0,31}", kind):
            raise FormatError(f"{where} has no kind", "columns")
        if "first" in run:
            first, count = run.get("first"), run.get("count")
            if set(run) != {"kind", "first", "count"} or not (
                    is_int(first) and is_int(count) and 0 <= first < 10**9 and 0 <= count
                    and first + count <= 10**9 and total + count <= MAX_COLUMNS):
                raise FormatError(f"{where}: first and count must be whole numbers",
                                  "columns")
            out.extend({"name": f"{kind}_{first + i}", "kind": kind} for i in range(count))
            total += count
            continue
        edge = run.get("edge")
        if set(run) - {"edge"} != {"kind", "count", "cells"} or edge not in (None, *EDGES) \
                or ("edge" in run and edge is None):
            raise FormatError(f"{where} is none of the run forms", "columns")
        xs, ys = _coordinates(run.get("cells"), W, H, run.get("count"), where)
        total += xs.size
        if total > MAX_COLUMNS:
            raise FormatError(f"more than {MAX_COLUMNS} columns", "columns")
        extra = {"edge": edge} if edge else {}
        out.extend({"name": name_of(kind, x, y, edge), "kind": kind, **extra, "x": x, "y": y}
                   for x, y in zip(xs.tolist(), ys.tolist(), strict=True))
    return out
