"""The tables' columns and number formatting, declared once for the report (summary.md) and the
results site: each column's header, the field it shows, its digits on the site, how its text
is made when it is not a number, and where it appears."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from bendbench.harness.gaps import gap_text

#: Significant digits of every number in summary.md's tables (the site states its own per
#: column, :attr:`Column.digits`).
SUMMARY_DIGITS = 4
SUMMARY, SITE = "summary", "site"


def num(v: Any) -> float | None:
    """``v`` as a float, or None (missing, not a number, NaN)."""
    if v is None:
        return None
    try:
        f = float(v)
    except (TypeError, ValueError):
        return None
    return None if math.isnan(f) else f


def fmt(v: Any, digits: int = SUMMARY_DIGITS) -> str:
    """The text of a table value: ``-`` when missing, ``yes``/``no`` for a bool, a string as
    it is, an integral number below 1e7 as an integer, else ``digits`` significant digits."""
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, str):
        return v
    f = num(v)
    if f is None:
        return "-"
    if f.is_integer() and abs(f) < 1e7:
        return str(int(f))
    return f"{f:.{digits}g}"


def sort_key(v: Any) -> str:
    """The key the site's sort script orders a value by: a string as it is, a number as its
    repr, empty when missing (or a bool)."""
    if isinstance(v, str):
        return v
    f = None if isinstance(v, bool) else num(v)
    return "" if f is None else repr(f)


@dataclass(frozen=True)
class Column:
    """One column of a table.

    Attributes:
        header: its header (``short`` on the site when given).
        field: the row's field it shows.
        digits: significant digits on the site.
        text: the cell's text from the row, when it is not the field's value.
        sort: the site's sort value from the row (a number or a string), when it is not the
            field's value.
        on: where the column appears (``summary``, ``site``).
    """

    header: str
    field: str
    digits: int = SUMMARY_DIGITS
    text: Callable[[Any], str] | None = None
    sort: Callable[[Any], Any] | None = None
    on: tuple[str, ...] = (SUMMARY, SITE)
    short: str | None = None

    def render(self, row: Any, digits: int | None = None) -> str:
        """The cell's text in ``row`` (numbers with ``digits``, the column's by default)."""
        if self.text is not None:
            return self.text(row)
        return fmt(row[self.field], self.digits if digits is None else digits)

    def sort_key(self, row: Any) -> str:
        """The key the site's sort script orders the column by (:func:`sort_key`)."""
        return sort_key(self.sort(row) if self.sort is not None else row[self.field])


def _message(r: Any) -> str | None:
    return str(r["message"])[:160] if isinstance(r["message"], str) else None


def where(columns: list[Column], place: str) -> list[Column]:
    """The columns that appear in ``place``."""
    return [c for c in columns if place in c.on]


def best_on_text(r: Any) -> str:
    """``k / n``: best on k of the n instances where the method and another had a point."""
    return f"{int(r['best_on'])} / {int(r['compared_on'])}"


#: The methods table (summary.md's "Methods" and the site's leaderboard).
METHOD_COLUMNS = [
    Column("method", "method"), Column("kind", "kind"), Column("cells", "cells"),
    Column("ran", "ran"), Column("skipped", "skipped", on=(SUMMARY,)),
    Column("with a point", "verified"),
    Column("proven optimal: E_angle", "optimal_E_angle"),
    Column("proven optimal: own objective only", "optimal_own"),
    Column("objective mismatch", "mismatch"), Column("killed", "killed"),
    Column("failed", "failed"),
    Column("best on", "best_on", text=best_on_text,
           sort=lambda r: r["best_on"] / max(int(r["compared_on"]), 1)),
    Column("solved (gap <= 1e-4)", "solved", short="solved"),
    Column("SGM time (s)", "sgm_time_s", 3),
    Column("median gap", "median_gap_to_best",
           text=lambda r: gap_text(num(r["median_gap_to_best"]))),
]
#: Columns the methods table gains in summary.md when cells ran more than once.
REPEAT_COLUMNS = [
    Column("repeats", "repeats", on=(SUMMARY,)),
    Column("unstable cells", "unstable", on=(SUMMARY,)),
    Column("E_angle spread (median)", "E_angle_spread", on=(SUMMARY,),
           text=lambda r: gap_text(r["E_angle_spread"])),
    Column("time spread (median, max/min)", "time_spread", on=(SUMMARY,)),
]
#: The cells of one instance (summary.md's instance sections and the site's instance pages).
RECORD_COLUMNS = [
    Column("method", "method"), Column("status", "status"), Column("E_angle", "E_angle", 8),
    Column("gap to best", "gap_to_best",
           text=lambda r: gap_text(num(r["gap_to_best"]), r["gap_kind"])),
    Column("energy", "energy", on=(SITE,)), Column("raw E_angle", "E_angle_raw", 6),
    Column("shear", "shear", 3), Column("bound on E_angle", "bound_E_angle", 8),
    Column("bound on E_L1", "bound_E_L1", 6), Column("other bound", "bound_other", 6),
    Column("time (s)", "total_s", 3), Column("solve (s)", "solve_s", 3),
    Column("nodes", "nodes", 6), Column("solver version", "solver_version", on=(SITE,)),
    Column("message", "message", on=(SITE,),
           text=lambda r: fmt(_message(r)), sort=lambda r: _message(r)),
]


def markdown_table(df: Any, columns: list[Column]) -> list[str]:
    """A Markdown table of the rows of ``df`` (a DataFrame), numbers with SUMMARY_DIGITS."""
    out = ["| " + " | ".join(c.header for c in columns) + " |", "|" + "---|" * len(columns)]
    for _, r in df.iterrows():
        out.append("| " + " | ".join(c.render(r, SUMMARY_DIGITS) for c in columns) + " |")
    return out
