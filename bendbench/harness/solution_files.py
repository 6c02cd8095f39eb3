"""Solvers' solution files for an exported model, read into column values.

Readers (:func:`read_solution_file`):

- ``miplib``: MIPLIB-style ``NAME VALUE`` lines, as Gurobi (``# ...`` comments), SCIP
  (``solution status:`` / ``objective value:`` headers, a trailing ``(obj:C)`` per line), CPLEX's
  interactive ``display solution variables -`` (``Variable Name`` header, ``All other variables
  ... are 0.``) write them. ``=obj= V`` gives the objective, ``=infeas=`` says the solver
  found no solution. A column the file leaves out is 0 (SCIP and
  CPLEX list only the nonzeros).
- ``highs``: HiGHS's own solution file (``highs --solution_file``, ``Highs.writeSolution``,
  style 0 "raw" or 4 "sparse": ``Model status`` ... ``# Columns N`` then ``NAME VALUE`` lines
  up to ``# Rows``).
- ``ampl``: AMPL's text ``.sol`` for ``.nl`` models (message, ``Options``, the option and size
  lines, the duals, then one primal value per column in the .nl's column order).

:func:`column_values` puts a file's values on the columns its model's map names.
"""

from __future__ import annotations

import math
import os
import re
from dataclasses import dataclass
from typing import Any

from bendbench.ground.colmap import BY_POSITION, column_names
from bendbench.ground.errors import FormatError
from bendbench.ground.instance import MAX_CELLS
from bendbench.ground.jsonio import (
    MAX_FILE_BYTES,
    read_text,
)

SOLUTION_FORMATS = ("auto", "miplib", "highs", "ampl")
#: Size caps of a solution file (FORMATS.md): bytes as stored and once gunzipped, and the
#: length of a name or number in it (longer tokens are refused; messages show 60 characters).
MAX_TEXT_BYTES = MAX_FILE_BYTES
MAX_TOKEN = 256
#: Columns solvers add to a model they read, left out of the check: SCIP's objective variables
#: for a nonlinear .nl objective and for a quadratic .lp / .mps one.
SOLVER_AUXILIARIES = ("nlobjvar", "quadobjvar")
_FLOAT = re.compile(r"^[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?$|^[-+]?(inf|infinity|nan)$", re.I)


@dataclass
class SolutionFile:
    """What a solution file says.

    Attributes:
        format: the reader that read it (``miplib``, ``highs``, ``ampl``).
        values: column name -> value (named formats), or None.
        by_order: values in the file's column order (``ampl``), or None.
        objective: the objective value the file states, or None.
        claim: ``"no_solution"`` when the file says the solver found none, else None.
        message: the solver's own words in the file (AMPL message, status lines).
    """

    format: str
    values: dict[str, float] | None = None
    by_order: list[float] | None = None
    objective: float | None = None
    claim: str | None = None
    message: str = ""


def _open_text(path: str | os.PathLike[str]) -> str:
    """A solution file's text (:func:`bendbench.ground.jsonio.read_text`: a regular file, at
    most MAX_TEXT_BYTES as stored and once gunzipped, capped while reading); a file that is
    not UTF-8 text is a FormatError that says how to get a text one."""
    try:
        return read_text(path, MAX_TEXT_BYTES)
    except FormatError as exc:
        if "not UTF-8" in str(exc):
            raise FormatError("not a text file (binary AMPL .sol files are not read: ask the "
                              "solver for a text one, e.g. wantsol=1 / -AMPL text)", None,
                              str(path)) from None
        raise


def _short(text: str, limit: int = 300) -> str:
    """A solver's words as records keep them: at most ``limit`` characters."""
    return text if len(text) <= limit else text[:limit] + f"... ({len(text)} characters)"


def _float(tok: str, where: str, path: str) -> float:
    if len(tok) > MAX_TOKEN or not _FLOAT.match(tok):
        raise FormatError(f"expected a number, got {tok[:60]!r}"
                          + (f"... ({len(tok)} characters)" if len(tok) > 60 else ""),
                          where, path)
    v = float(tok)
    if not math.isfinite(v):
        raise FormatError(f"value {tok[:60]!r} is not finite", where, path)
    return v


def detect_format(text: str) -> str:
    """The reader for a solution file's text: ``highs``, ``ampl`` or ``miplib``."""
    lines = [ln.strip() for ln in text.splitlines() if ln.strip()]
    if lines and (lines[0] == "Model status" or "# Primal solution values" in lines):
        return "highs"
    if len(lines) > 1 and lines[0] == "Columns" and lines[1].startswith("Index"):
        return "highs"  # its pretty style (writeSolution(file, 1))
    if "Options" in lines:
        return "ampl"
    return "miplib"


def read_solution_file(path: str | os.PathLike[str], fmt: str = "auto") -> SolutionFile:
    """Read a solution file (plain or gzipped) with reader ``fmt`` (``auto``: by its content).

    Raises FormatError naming the line for anything the reader cannot place.
    """
    if fmt not in SOLUTION_FORMATS:
        raise FormatError(f"unknown solution format {fmt!r}; known: "
                          f"{', '.join(SOLUTION_FORMATS)}", "--sol-format")
    text = _open_text(path)
    fmt = detect_format(text) if fmt == "auto" else fmt
    reader = {"miplib": _read_miplib, "highs": _read_highs, "ampl": _read_ampl}[fmt]
    return reader(text.splitlines(), str(path))


_MIPLIB_HEADERS = (re.compile(r"^solution status:", re.I),      # SCIP
                   re.compile(r"^variable name\s+solution value", re.I),  # CPLEX display
                   re.compile(r"^all other variables", re.I),  # CPLEX display
                   re.compile(r"^incumbent solution", re.I),   # CPLEX display
                   re.compile(r"^(primal|solution) (solution|values?)\b", re.I))


def _read_miplib(lines: list[str], path: str) -> SolutionFile:
    out = SolutionFile("miplib", values={})
    assert out.values is not None
    notes: list[str] = []
    for k, raw in enumerate(lines, start=1):
        line = raw.strip()
        where = f"line {k}"
        if not line or line.startswith("#"):
            m = re.match(r"#\s*objective value\s*=\s*(\S+)", line, re.I)  # Gurobi
            if m:
                out.objective = _float(m.group(1), where, path)
            continue
        low = line.lower()
        if low.startswith("=infeas=") or low in ("no solution available", "no solution"):
            out.claim = "no_solution"
            notes.append(line)
            continue
        m = re.match(r"^(=obj=|objective value:?)\s+(\S+)$", line, re.I)
        if m:
            out.objective = _float(m.group(2), where, path)
            continue
        if any(h.match(line) for h in _MIPLIB_HEADERS):
            notes.append(line)
            continue
        tok = line.split()
        if len(tok) < 2 or not _FLOAT.match(tok[1]):
            raise FormatError(f"expected 'NAME VALUE', got {line[:60]!r}", where, path)
        if len(tok) > 2 and not " ".join(tok[2:]).startswith("(obj:"):
            raise FormatError(f"unexpected text after the value: {' '.join(tok[2:])[:40]!r}",
                              where, path)
        if len(tok[0]) > MAX_TOKEN:
            raise FormatError(f"a column name of {len(tok[0])} characters: "
                              f"{tok[0][:60]!r}...", where, path)
        if tok[0] in out.values:
            raise FormatError(f"column {tok[0][:60]!r} appears twice", where, path)
        out.values[tok[0]] = _float(tok[1], where, path)
    out.message = _short("; ".join(notes))
    if not out.values and out.claim is None:
        raise FormatError("no 'NAME VALUE' line and no =infeas=: not a solution file", None,
                          path)
    return out


def _read_highs(lines: list[str], path: str) -> SolutionFile:
    out = SolutionFile("highs", values={})
    assert out.values is not None
    stripped = [ln.strip() for ln in lines]
    if "# Primal solution values" not in stripped:
        if stripped and stripped[0] == "Columns":  # style 1: a table for reading, not a file
            raise FormatError("HiGHS's pretty style (writeSolution(file, 1)) prints about 6 "
                              "significant digits, too few for the model check (1e-6): write "
                              "style 0 or 4 (writeSolution(file, 0))", None, path)
        raise FormatError("no '# Primal solution values' section (HiGHS writes one in styles "
                          "0 and 4) and no 'Columns' table (style 1)", None, path)
    k = stripped.index("# Primal solution values")
    status = stripped[1] if len(stripped) > 1 and stripped[0] == "Model status" else ""
    out.message = _short(f"model status {status}") if status else ""
    feas = stripped[k + 1] if k + 1 < len(stripped) else ""
    if feas == "None":
        out.claim = "no_solution"
        out.message = (out.message + "; no primal solution").strip("; ")
        return out
    k += 2
    count = None
    while k < len(stripped):
        line = stripped[k]
        where = f"line {k + 1}"
        if line.startswith("Objective "):
            out.objective = _float(line.split()[1], where, path)
        elif line.startswith("# Columns"):
            tok = line.split()
            if len(tok) < 3 or not re.fullmatch(r"-?\d{1,12}", tok[2]):
                raise FormatError(f"expected '# Columns N', got {line[:60]!r}", where, path)
            count = abs(int(tok[2]))
            k += 1
            break
        k += 1
    if count is None:
        raise FormatError("no '# Columns N' line after the primal values", None, path)
    for _ in range(count):
        if k >= len(stripped) or stripped[k].startswith("#"):
            raise FormatError(f"expected {count} column lines, the section ends early",
                              f"line {k + 1}", path)
        tok = stripped[k].split()
        where = f"line {k + 1}"
        if len(tok) not in (2, 3):
            raise FormatError(f"expected 'NAME VALUE', got {stripped[k][:60]!r}", where, path)
        if tok[0] in out.values:
            raise FormatError(f"column {tok[0][:60]!r} appears twice", where, path)
        out.values[tok[0]] = _float(tok[1], where, path)
        k += 1
    return out


def _bounded_count(token: str, most: int) -> int:
    """An AMPL header count: an integer in [0, most], else ValueError (a malformed block)."""
    if len(token) > 20:
        raise ValueError(token[:20])
    n = int(token)
    if not 0 <= n <= most:
        raise ValueError(token)
    return n


def _read_ampl(lines: list[str], path: str) -> SolutionFile:
    stripped = [ln.strip() for ln in lines]
    if "Options" not in stripped:
        raise FormatError("no 'Options' line: not an AMPL text .sol", None, path)
    k = stripped.index("Options")
    msg = " ".join(ln for ln in stripped[:k] if ln)
    j = k + 1
    try:
        nopts = _bounded_count(stripped[j], 64)
        j += 1
        vbtol = nopts > 4  # AMPL's writer: two extra entries and a float tolerance
        if vbtol:
            nopts -= 2
        ints = [_bounded_count(stripped[j + i], 8 * MAX_CELLS) for i in range(nopts + 4)]
        j += nopts + 4
        if vbtol:
            float(stripped[j])
            j += 1
    except (ValueError, IndexError):
        raise FormatError("malformed Options block", f"line {j + 1}", path) from None
    n_duals, n_vars = ints[nopts + 1], ints[nopts + 3]
    body = stripped[j:]
    if len(body) < n_duals + n_vars:
        raise FormatError(f"expected {n_duals} dual and {n_vars} primal values, found "
                          f"{len(body)} lines", None, path)
    nums = body[n_duals:n_duals + n_vars]
    values = [_float(v, f"line {j + n_duals + i + 1}", path) for i, v in enumerate(nums)]
    msg = _short(msg)
    out = SolutionFile("ampl", by_order=values, message=msg)
    for ln in body[n_duals + n_vars:]:
        m = re.match(r"^objno\s+(-?\d+)\s+(-?\d+)", ln)
        if m:
            code = int(m.group(2))
            out.message = (msg + f"; solve_result_num {code}").strip("; ")
            if 200 <= code < 400 and not values:
                out.claim = "no_solution"
    if n_vars == 0:
        out.claim = "no_solution"
    return out


def column_values(colmap: dict[str, Any], sol: SolutionFile, where: str) -> dict[str, float]:
    """Every column's value by name: named files by name (left out = 0, MIPLIB's rule), AMPL
    files by position in the .nl's column order; an .nl model's ``xK``, ``bK``, ``iK`` names
    (SCIP's) are column K."""
    names = column_names(colmap)
    if sol.by_order is not None:
        if colmap["order"] != BY_POSITION:
            raise FormatError("an AMPL .sol gives values by column order, which only .nl "
                              "models (and the vectorised builder's files) fix", None, where)
        if len(sol.by_order) != len(names):
            raise FormatError(f"{len(sol.by_order)} primal values for a model of "
                              f"{len(names)} columns", None, where)
        return dict(zip(names, sol.by_order, strict=True))
    assert sol.values is not None
    known = set(names)
    given = dict(sol.values)
    for aux in SOLVER_AUXILIARIES:
        given.pop(aux, None)
    if colmap["order"] == BY_POSITION and given and all(
            n not in known and re.fullmatch(r"[xbi]\d+", n) for n in given):
        # An .nl file has no names: SCIP calls column K "xK" (continuous), "bK" (binary) or
        # "iK" (integer).
        idx = {n: int(n[1:]) for n in given}
        bad = [n for n, k in idx.items() if k >= len(names)]
        if bad:
            raise FormatError(f"column {bad[0]} past the model's {len(names)} columns", None,
                              where)
        given = {names[k]: given[n] for n, k in idx.items()}
    unknown = [n for n in given if n not in known]
    if unknown:
        more = f" and {len(unknown) - 3} more" if len(unknown) > 3 else ""
        raise FormatError(f"columns not in the model: {', '.join(u[:60] for u in unknown[:3])}"
                          f"{more}", None,
                          where)
    return {n: float(given.get(n, 0.0)) for n in names}
