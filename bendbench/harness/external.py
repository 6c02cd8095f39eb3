"""Solutions from elsewhere: read a solver's solution file for an exported model, check it
against the model, map it back to the grid, polish it and record it.

Readers (``read_solution_file``):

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

The check (``check_point``) is MIPLIB's solution checker's, in floating point, for every
formulation: the model is rebuilt from its column map (instance, formulation, options), the
values are put on its variables, and every bound, every integrality and every constraint is
evaluated. Tolerances: a bound or a constraint may be violated by at most ``FEAS_TOL`` (1e-6,
absolute, relative beyond |rhs| = 1; MIPLIB's solchecker uses 1e-4 absolute by default), an
integer variable may sit ``INT_TOL`` (1e-5) from an integer. The point then goes through the same
verification and polish as a solver's (:func:`bendbench.harness.verify.verify_and_polish`).
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import re
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pyomo.environ as pyo

from bendbench.ground.colmap import (
    block_entries,
    column_names,
    content_sha256,
    map_path,
    point_from_blocks,
    point_from_columns,
    writer_versions,
)
from bendbench.ground.colmap import read as read_map
from bendbench.ground.errors import FormatError
from bendbench.ground.instance import MAX_CELLS, Instance, read_instance
from bendbench.ground.jsonio import (
    MAX_FILE_BYTES,
    atomic_write_with,
    read_bytes,
    read_text,
    sha256_of,
)
from bendbench.ground.solution import read_solution
from bendbench.ground.stdio import silent_stdout
from bendbench.harness.best import update_best
from bendbench.harness.identity import Digests
from bendbench.harness.provenance import new_run_id
from bendbench.harness.records import (
    RecordFile,
    RunRecord,
    cell_key,
    keep_instance,
    make_record,
    run_record,
)
from bendbench.harness.suites import Method
from bendbench.harness.verify import OBJ_RTOL, objective_atol, verify_and_polish
from bendbench.models.arrays import build
from bendbench.models.arrays import write as write_arrays
from bendbench.models.common import (
    active_objective,
    column_entry,
    epigraph_form,
    get_formulation,
    label,
    make,
    resolve_options,
    write_model,
)
from bendbench.runners.base import RawResult, Status

SOLUTION_FORMATS = ("auto", "miplib", "highs", "ampl")
#: Size caps of a solution file (FORMATS.md): bytes as stored and once gunzipped, and the
#: length of a name or number in it (longer tokens are refused; messages show 60 characters).
MAX_TEXT_BYTES = MAX_FILE_BYTES
MAX_TOKEN = 256
#: Largest violation of a bound or constraint accepted (absolute; relative past |rhs| = 1).
FEAS_TOL = 1e-6
#: Largest distance of an integer variable from an integer.
INT_TOL = 1e-5
#: Columns solvers add to a model they read, left out of the check: SCIP's objective variables
#: for a nonlinear .nl objective and for a quadratic .lp / .mps one.
SOLVER_AUXILIARIES = ("nlobjvar", "quadobjvar")
#: Record file of imported solutions, under the results folder.
EXTERNAL_RECORDS = "records/external.jsonl"
#: What an imported solution's records say the solver is (its claims beyond the point are not
#: checked: no bound is read).
EXTERNAL_KIND = "external"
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
        raise FormatError("no '# Primal solution values' section (HiGHS writes one in styles "
                          "0 and 4)", None, path)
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
            if len(tok) < 3 or not re.fullmatch(r"-?\d+", tok[2]):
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


# ---- the model behind a file ---------------------------------------------------------------
def load_map(model_file: str | os.PathLike[str]) -> dict[str, Any]:
    """The column map (``bendbench.colmap/1``) written beside ``model_file``, checked
    (:func:`bendbench.ground.colmap.read`) and its formulation's options resolved."""
    cm = read_map(model_file)
    try:
        resolve_options(get_formulation(cm["formulation"]), cm["options"])
    except FormatError as exc:
        raise exc.at(str(map_path(model_file))) from None
    return cm


def check_regenerates(inst: Instance, colmap: dict[str, Any], model_file: str | os.PathLike[str],
                      jumps: Any = None) -> str | None:
    """Whether ``model_file`` is what the map's formulation and options write on ``inst``:
    the model is rebuilt and written again (same writer, same form) into a temporary folder
    and its content compared byte for byte with the file's; a FormatError when they differ
    (a map whose options were edited, or a model file replaced by another with the map's
    sha256 edited too). Returns None, or a note when the file was written by other writer
    versions (then no byte comparison means anything, and only the columns are checked)."""
    stated = colmap.get("writer")
    here = writer_versions()
    if stated != here:
        return (f"the model file was not regenerated to compare: it was written by "
                f"{json.dumps(stated)[:120]}, this is {json.dumps(here)}")
    form, opts, fmt = str(colmap["formulation"]), dict(colmap["options"]), colmap["file_format"]
    f = get_formulation(form)
    with tempfile.TemporaryDirectory(prefix="bendbench-regen-") as tmp:
        out = Path(tmp) / f"model.{fmt}"
        with silent_stdout():
            if "blocks" in colmap:
                write_arrays(build(inst, form, jumps, opts), inst, fmt, out)
            else:
                write_model(make(f, inst, opts, jumps), f, fmt, out, {},
                            nl_form=str(colmap.get("objective_form", "objective")))
        fresh = hashlib.sha256(read_bytes(out)).hexdigest()
    if fresh != content_sha256(model_file):
        raise FormatError(f"the model file is not what {form} with options "
                          f"{json.dumps(opts, sort_keys=True)[:160]} writes on "
                          f"{inst.name[:60]} (was the map or the file edited?): export the "
                          "model again", "options")
    return None


def column_values(colmap: dict[str, Any], sol: SolutionFile, where: str) -> dict[str, float]:
    """Every column's value by name: named files by name (left out = 0, MIPLIB's rule), AMPL
    files by position in the .nl's column order; an .nl model's ``xK``, ``bK``, ``iK`` names
    (SCIP's) are column K."""
    names = column_names(colmap)
    if sol.by_order is not None:
        if colmap["order"] != "file column order":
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
    if colmap["order"] == "file column order" and given and all(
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


@dataclass
class Violation:
    """One failed test of the check: what, by how much."""

    kind: str      # "bound", "integrality", "constraint", "column"
    name: str      # variable or constraint name as in the model file
    amount: float  # how far outside (radians or model units)
    detail: str

    def __str__(self) -> str:
        return f"{self.kind} {self.name}: {self.detail}"


@dataclass
class Check:
    """The check of a point against its model: its violations (bounds and integrality first,
    then constraints, largest first), its objective value, how much was checked, and (for the
    vectorised builder's files) the grid point alpha, beta, p_right, p_up it read."""

    violations: list[Violation]
    objective: float
    variables: int
    constraints: int
    point: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None = None
    tolerances: dict[str, float] = field(default_factory=lambda: {
        "feasibility": FEAS_TOL, "integrality": INT_TOL})

    @property
    def feasible(self) -> bool:
        """No violation."""
        return not self.violations

    def summary(self) -> str:
        """One line: checked counts, and the worst violations."""
        head = (f"checked {self.variables} variables and {self.constraints} constraints "
                f"(tolerances: feasibility {FEAS_TOL:g}, integrality {INT_TOL:g})")
        if self.feasible:
            return head + ": feasible"
        worst = "; ".join(str(v) for v in self.violations[:3])
        more = f" (and {len(self.violations) - 3} more)" if len(self.violations) > 3 else ""
        return f"{head}: {len(self.violations)} violated: {worst}{more}"


def _tol(bound: float) -> float:
    return FEAS_TOL * max(1.0, abs(bound))


def check_point(inst: Instance, colmap: dict[str, Any], values: dict[str, float],
                jumps: Any = None) -> Check:
    """Check column values against the model the map describes (rebuilt here): every bound,
    integrality and constraint. ``jumps`` (a Solution) gives qp_polish its fixed jumps."""
    if "blocks" in colmap:
        return _check_arrays(inst, colmap, values, jumps)
    return _check_pyomo(inst, colmap, values, jumps)


def _check_pyomo(inst: Instance, colmap: dict[str, Any], values: dict[str, float],
                 jumps: Any) -> Check:
    f = get_formulation(str(colmap["formulation"]))
    m = make(f, inst, dict(colmap["options"]), jumps)
    # a map without the key was written before .nl files took the epigraph form
    epigraph_form(m, colmap.get("objective_form", "objective") == "epigraph")
    by_label = {label(v): v for v in m.component_data_objects(pyo.Var, descend_into=True)}
    for c in colmap["columns"]:  # every entry says what the rebuilt model's column is
        v = by_label.get(c["name"])
        if v is not None and column_entry(v) != c:
            raise FormatError(f"column {c['name'][:60]!r} is described as {c}, the model "
                              f"rebuilt from the map has {column_entry(v)} (was the map "
                              "edited?)", "columns")
    viol: list[Violation] = []
    for name, x in values.items():
        if name == "ONE_VAR_CONSTANT":
            if abs(x - 1.0) > FEAS_TOL:
                viol.append(Violation("bound", name, abs(x - 1.0),
                                      f"the objective constant's column is {x!r}, not 1"))
            continue
        v = by_label.get(name)
        if v is None:
            raise FormatError(f"column {name[:60]!r} of the map is not a variable of the model "
                              "rebuilt from it (was the map edited?)", "columns")
        v.set_value(float(x), skip_validation=True)
        lb, ub = v.lb, v.ub
        if lb is not None and x < lb - _tol(lb):
            viol.append(Violation("bound", name, lb - x, f"{x!r} < lower bound {lb!r}"))
        if ub is not None and x > ub + _tol(ub):
            viol.append(Violation("bound", name, x - ub, f"{x!r} > upper bound {ub!r}"))
        if v.is_integer() or v.is_binary():
            off = abs(x - round(x))
            if off > INT_TOL:
                viol.append(Violation("integrality", name, off,
                                      f"{x!r} is {off:.3g} from an integer"))
    missing = [n for n, v in by_label.items() if v.value is None and not v.fixed]
    if missing:
        raise FormatError(f"the model has variables the map does not list: {missing[:3]}",
                          "columns")
    ncons = 0
    for c in m.component_data_objects(pyo.Constraint, active=True, descend_into=True):
        ncons += 1
        body = float(pyo.value(c.body))
        lo = None if c.lower is None else float(pyo.value(c.lower))
        hi = None if c.upper is None else float(pyo.value(c.upper))
        name = label(c)
        if lo is not None and body < lo - _tol(lo):
            viol.append(Violation("constraint", name, lo - body,
                                  f"body {body:.10g} < {lo:.10g} by {lo - body:.3g}"))
        if hi is not None and body > hi + _tol(hi):
            viol.append(Violation("constraint", name, body - hi,
                                  f"body {body:.10g} > {hi:.10g} by {body - hi:.3g}"))
    obj = active_objective(m)
    viol.sort(key=_order)
    return Check(viol, float(pyo.value(obj.expr)), len(by_label), ncons)


def _check_arrays(inst: Instance, colmap: dict[str, Any], values: dict[str, float],
                  jumps: Any) -> Check:
    model = build(inst, str(colmap["formulation"]), jumps, dict(colmap["options"]))
    if colmap["blocks"] != block_entries(model.blocks):
        raise FormatError("the map's column blocks are not the model's rebuilt from it (was "
                          "the map edited?)", "blocks")
    names = column_names(colmap)
    if len(names) != model.n_cols:
        raise FormatError(f"the map lists {len(names)} columns, the rebuilt model has "
                          f"{model.n_cols}", "blocks")
    x = np.array([values[n] for n in names], dtype=float)
    viol: list[Violation] = []
    tol_l = FEAS_TOL * np.maximum(1.0, np.abs(np.nan_to_num(model.lb, posinf=0, neginf=0)))
    tol_u = FEAS_TOL * np.maximum(1.0, np.abs(np.nan_to_num(model.ub, posinf=0, neginf=0)))
    for k in np.flatnonzero(x < model.lb - tol_l):
        viol.append(Violation("bound", names[k], float(model.lb[k] - x[k]),
                              f"{x[k]!r} < lower bound {model.lb[k]!r}"))
    for k in np.flatnonzero(x > model.ub + tol_u):
        viol.append(Violation("bound", names[k], float(x[k] - model.ub[k]),
                              f"{x[k]!r} > upper bound {model.ub[k]!r}"))
    off = np.abs(x - np.round(x))
    for k in np.flatnonzero(model.integer & (off > INT_TOL)):
        viol.append(Violation("integrality", names[k], float(off[k]),
                              f"{x[k]!r} is {off[k]:.3g} from an integer"))
    ax = model.A @ x
    row_name = _row_namer(model.row_blocks)
    lo, hi = model.lo, model.hi
    tl = FEAS_TOL * np.maximum(1.0, np.abs(np.nan_to_num(lo, posinf=0, neginf=0)))
    th = FEAS_TOL * np.maximum(1.0, np.abs(np.nan_to_num(hi, posinf=0, neginf=0)))
    for r in np.flatnonzero(ax < lo - tl):
        viol.append(Violation("constraint", row_name(int(r)), float(lo[r] - ax[r]),
                              f"row value {ax[r]:.10g} < {lo[r]:.10g} by {lo[r] - ax[r]:.3g}"))
    for r in np.flatnonzero(ax > hi + th):
        viol.append(Violation("constraint", row_name(int(r)), float(ax[r] - hi[r]),
                              f"row value {ax[r]:.10g} > {hi[r]:.10g} by {ax[r] - hi[r]:.3g}"))
    viol.sort(key=_order)
    fixed = (jumps.p_right, jumps.p_up) if jumps is not None else None
    return Check(viol, model.objective(x), model.n_cols, int(model.A.shape[0]),
                 point_from_blocks(inst, model.blocks, x, fixed))


def _order(v: Violation) -> tuple[int, float]:
    """Bounds and integrality first (as MIPLIB's checker reports them), then constraints;
    largest violation first within each."""
    return (v.kind == "constraint", -v.amount)


def _row_namer(row_blocks: dict[str, tuple[int, int]]) -> Any:
    spans = sorted((first, count, name) for name, (first, count) in row_blocks.items())

    def name(r: int) -> str:
        for first, count, nm in spans:
            if first <= r < first + count:
                return f"r{r} ({nm} row {r - first})"
        return f"r{r}"
    return name


# ---- importing -----------------------------------------------------------------------------
@dataclass
class Imported:
    """The outcome of an import: the appended record, the check (None if the file could not be
    read) and whether the polished solution was written."""

    record: dict[str, Any]
    check: Check | None
    written: bool


def _find_instance(colmap: dict[str, Any], mp: Path, given: str | None) -> Instance:
    if given is not None:
        inst = read_instance(given)
    elif colmap.get("instance_file"):
        inst = read_instance(mp.parent / str(colmap["instance_file"]))
    else:
        raise FormatError("the column map names no instance_file: pass --instance", None,
                          str(mp))
    if inst.name != colmap["instance"]:
        raise FormatError(f"instance {inst.name} is not the model's {colmap['instance']}",
                          "--instance")
    size = (colmap.get("width", inst.width), colmap.get("height", inst.height))
    if (inst.width, inst.height) != size:
        raise FormatError(f"instance {inst.name} is {inst.width}x{inst.height}, the column map "
                          f"says {size[0]}x{size[1]}", "--instance")
    return inst


def _jumps(colmap: dict[str, Any], mp: Path, inst: Instance) -> Any:
    if not get_formulation(str(colmap["formulation"])).fixed_jumps:
        return None
    if not colmap.get("jumps_file"):
        raise FormatError("qp_polish's map names no jumps_file (the fixed jumps)", None, str(mp))
    return read_solution(mp.parent / str(colmap["jumps_file"]), inst)


def import_solution(model_file: str, solution_file: str, out: str, solver: str = "external",
                    results: str = "results", instance: str | None = None,
                    sol_format: str = "auto", solve_s: float | None = None,
                    record: bool = True) -> Imported:
    """Read, check, map back, polish and record an external solution of ``model_file``.

    Returns the record (also appended to ``RESULTS/records/external.jsonl`` and merged into
    ``RESULTS/best.json`` when ``record``). A solution that fails the check, or a file that
    cannot be read, is recorded with status ``rejected`` or ``unreadable`` and the reason; only
    an accepted point is written (polished, ``bendbench.solution/1``) to ``out``. Bad
    arguments (no map, no instance) raise FormatError and record nothing.
    """
    t0 = time.perf_counter()
    mp = map_path(model_file)
    colmap = load_map(model_file)
    inst = _find_instance(colmap, mp, instance)
    jumps = _jumps(colmap, mp, inst)
    try:  # the map's options are the file's: the model is written again and compared
        regen_note = check_regenerates(inst, colmap, model_file, jumps)
    except FormatError as exc:
        raise exc.at(str(mp)) from None
    form, opts = str(colmap["formulation"]), dict(colmap["options"])
    label = Method(f"ext:{solver}", form, opts).label
    base: dict[str, Any] = {  # the import's own fields, beside the run record's
        "external": True,
        "model_file": str(model_file), "model_sha256": sha256_of(model_file)
        if Path(model_file).exists() else None,
        # whether the file was written again from the map's options and compared byte for byte
        "model_regenerated": regen_note is None, "model_note": regen_note,
        "solution_in": str(solution_file), "solution_in_sha256": sha256_of(solution_file)
        if Path(solution_file).exists() else None,
    }
    check: Check | None = None
    sol_written = False
    try:
        sol = read_solution_file(solution_file, sol_format)
        base["solution_format"] = sol.format
        values = column_values(colmap, sol, str(solution_file)) if sol.claim is None else None
    except FormatError as exc:
        rec = _unsolved(inst, solver, form, opts, Status.UNREADABLE, str(exc), None, base)
    except OSError as exc:
        raise FormatError(f"cannot read: {exc.strerror}", None, str(solution_file)) from None
    else:
        if values is None:
            rec = _unsolved(inst, solver, form, opts, Status.NO_SOLUTION,
                            sol.message or "the file holds no solution", None, base)
        else:
            check = check_point(inst, colmap, values, jumps)
            base["check"] = {"feasible": check.feasible, "violations": len(check.violations),
                             "worst": [str(v) for v in check.violations[:5]],
                             "model_objective": check.objective, **check.tolerances}
            if not check.feasible:
                rec = _unsolved(inst, solver, form, opts, Status.REJECTED, check.summary(),
                                sol.objective, base)
            else:
                rec, sol_written = _accept(inst, colmap, values, jumps, sol, check, solver,
                                           form, opts, solve_s, out, base)
    rec["solve_s"] = solve_s
    rec = make_record(rec, cell=cell_key(inst.name, f"ext:{solver}", form, opts, None),
                      run_id=new_run_id("external-"), suite="external", method=label,
                      instance=inst.name, source=f"external:{model_file}", time_limit=None,
                      inst=inst, import_s=time.perf_counter() - t0,
                      solution_file=None, solution_out=os.path.abspath(out) if sol_written
                      else None)
    if record:
        root = Path(results)
        if sol_written:  # the results folder keeps the point its record names
            kept = root / "solutions" / "external" / f"{rec['run_id']}.json"
            kept.parent.mkdir(parents=True, exist_ok=True)
            data = read_bytes(out)
            atomic_write_with(kept, lambda tmp: Path(tmp).write_bytes(data))
            rec["solution_file"] = os.path.relpath(kept, root)
        keep_instance(root, inst)
        digests = Digests([rec], folders=[root])
        digests.add(inst)
        RecordFile(root / EXTERNAL_RECORDS).append(rec)
        update_best(root / "best.json", [rec], EXTERNAL_RECORDS, digests)
    return Imported(rec, check, sol_written)


def _unsolved(inst: Instance, solver: str, form: str, opts: dict[str, Any], status: Status,
              message: str, objective: float | None, base: dict[str, Any]) -> RunRecord:
    """The run record of an import that gives no point to verify (unreadable, no solution,
    rejected by the check)."""
    return run_record(inst, solver=solver, formulation=form, options=opts, status=status.value,
                      message=message, raw=None, polished=None, objective=objective, **base)


def _accept(inst: Instance, colmap: dict[str, Any], values: dict[str, float], jumps: Any,
            sol: SolutionFile, check: Check, solver: str, form: str, opts: dict[str, Any],
            solve_s: float | None, out: str, base: dict[str, Any]
            ) -> tuple[RunRecord, bool]:
    """A checked point through the harness's verification and polish; write the solution."""
    fixed = (jumps.p_right, jumps.p_up) if jumps is not None else None
    if check.point is not None:  # the vectorised builder's file: its check built the point
        alpha, beta, pr, pu = check.point
    else:
        alpha, beta, pr, pu = point_from_columns(inst, colmap, values, fixed,
                                                 get_formulation(form).gauge_free)
    raw = RawResult(Status.FEASIBLE, objective=sol.objective, alpha=alpha, beta=beta,
                    p_right=pr, p_up=pu, solve_s=float(solve_s or 0.0),
                    solver_version="external",
                    message="; ".join(x for x in (sol.message, check.summary()) if x))
    outcome = verify_and_polish(inst, raw, solver=solver, kind=EXTERNAL_KIND,
                                f=get_formulation(form), options=opts, bound_of=None,
                                time_limit=None, threads=1, wall=float(solve_s or 0.0))
    rec = outcome.record
    rec.update(base)  # the import's own fields
    if sol.objective is not None and check.objective is not None:
        # the file's objective must be the model's objective at the file's own values (a
        # relaxation's objective may lie below the point's energy, never off its own model)
        tol = objective_atol(inst) + OBJ_RTOL * abs(check.objective)
        if not abs(sol.objective - check.objective) <= tol:
            rec["status"] = Status.OBJECTIVE_MISMATCH.value
            rec["message"] = (f"the file's objective {sol.objective!r} is not the model's "
                              f"objective at its values, {check.objective!r} (tolerance "
                              f"{tol:.2e})")
    if outcome.solution is None:
        return rec, False
    outcome.solution.write(out, inst)
    return rec, True
