"""Gaps and tolerances of the best-known values: the relative gap of a value to a reference
(absolute when the reference is 0), its text for tables, when a bound certifies a value, and
how far above a verified point a bound may lie before it is flagged.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

from bendbench.ground.instance import MAX_CELLS
from bendbench.ground.jsonio import is_number

#: Relative gap (to max(|E|, GAP_FLOOR)) within which a bound certifies a point.
CERTIFY_GAP = 1e-4
GAP_FLOOR = 1e-6
#: A point improves on the best known only by more than this (relative to max(1, |E|)): the
#: same field re-scored by another run differs in the last bits and keeps its first finder.
TIE = 1e-12
#: A bound may exceed a verified point by a solver's objective tolerance: absolute, plus this
#: much relative (the verification's own, bendbench.harness.verify).
BOUND_ATOL, BOUND_RTOL = 1e-5, 1e-5


def relative_gap(e: float, b: float) -> float:
    """(e - max(b, 0)) / max(|e|, 1e-6): how far a bound leaves a point from proven optimal."""
    return (e - max(b, 0.0)) / max(abs(e), GAP_FLOOR)


def gap_of(value: float, ref: float, scale: float) -> tuple[float, str]:
    """How far ``value`` lies above ``ref``, as (gap, kind): ``relative``, (value - ref) /
    |scale|, when |scale| >= 1e-6; ``absolute``, value - ref, when the scale is 0 (a best known
    0: a ratio to it means nothing). A difference below 0 (a bound above a point within the
    solver's tolerance) or within rounding (1e-12 of the scale) is 0."""
    d = value - ref
    if abs(scale) < GAP_FLOOR:
        return (d if d > 1e-15 else 0.0), "absolute"
    return (d / abs(scale) if d > 1e-12 * abs(scale) else 0.0), "relative"


def gap_text(g: float | None, kind: str | None = "relative") -> str:
    """A gap for the tables: a percentage with three significant digits (whole percents from
    1000% up, ``0%`` exactly at 0), or ``X (abs)`` for an absolute one; ``-`` when
    missing."""
    if g is None or (isinstance(g, float) and math.isnan(g)):
        return "-"
    if kind == "absolute":
        return "0 (abs)" if g == 0 else f"{g:.3g} (abs)"
    if math.isinf(g):
        return "inf"
    if g == 0:
        return "0%"
    return f"{100 * g:,.0f}%" if abs(g) >= 10 else f"{100 * g:.3g}%"


#: The bound every instance has: E_angle is a sum of squares, so min E_angle >= 0.
TRIVIAL_BOUND_BY = {"method": "E_angle >= 0", "note": "every term of E_angle is a square"}


def max_bound_tolerance(e: float, free_pixels: Any) -> float:
    """The most a bound may lie above a verified E_angle ``e`` on a grid of ``free_pixels``:
    the verification's absolute tolerance with every term counted (2|E| + |S| + |I| <= 6|I|),
    plus BOUND_RTOL relative. Computed here, never read from a file."""
    n = float(free_pixels) if is_number(free_pixels) and 0 < free_pixels <= MAX_CELLS else 1.0
    return BOUND_ATOL + 6e-6 * n + BOUND_RTOL * abs(e)


def bound_tolerance(e: float, rec: Mapping[str, Any] | None = None) -> float:
    """How far above a verified E_angle ``e`` a proven bound may lie before it contradicts the
    point: the record's absolute objective tolerance (per term, as verified) or BOUND_ATOL,
    plus BOUND_RTOL relative, at most :func:`max_bound_tolerance` of the record's grid."""
    rec = rec or {}
    tol = rec.get("tolerances") or {}
    stated = tol.get("objective_abs", BOUND_ATOL) if isinstance(tol, dict) else BOUND_ATOL
    stated = float(stated) if is_number(stated) and stated >= 0 else BOUND_ATOL
    return min(stated + BOUND_RTOL * abs(e), max_bound_tolerance(e, rec.get("free_pixels")))
