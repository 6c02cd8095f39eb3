"""The check of an external point against the model it claims to solve.

The model behind a file (:func:`load_map`, :func:`check_regenerates`): its column map, checked,
and the file written again from the map's formulation and options and compared byte for byte.

The check (:func:`check_point`) is MIPLIB's solution checker's, in floating point, for every
formulation: the model is rebuilt from its column map (instance, formulation, options), the
values are put on its variables, and every bound, every integrality and every constraint is
evaluated. Tolerances: a bound or a constraint may be violated by at most ``FEAS_TOL`` (1e-6,
absolute, relative beyond |rhs| = 1; MIPLIB's solchecker uses 1e-4 absolute by default), an
integer variable may sit ``INT_TOL`` (1e-5) from an integer.
"""

from __future__ import annotations

import hashlib
import json
import os
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pyomo.environ as pyo

from bendbench.ground.colmap import (
    CONSTANT_COLUMN,
    block_entries,
    column_names,
    content_sha256,
    map_path,
    writer_versions,
)
from bendbench.ground.colmap import read as read_map
from bendbench.ground.errors import FormatError
from bendbench.ground.instance import Instance
from bendbench.ground.jsonio import (
    read_bytes,
)
from bendbench.ground.stdio import silent_stdout
from bendbench.models.arrays import build
from bendbench.models.common import get_formulation, make, resolve_options
from bendbench.models.handover import file_blocks as arrays_file_blocks
from bendbench.models.handover import write as write_arrays
from bendbench.models.nlfile import file_blocks as nl_file_blocks
from bendbench.models.nlfile import layout as nl_layout
from bendbench.models.nlfile import objective as nl_objective
from bendbench.models.nlfile import values as nl_values
from bendbench.models.writer import (
    active_objective,
    column_entry,
    epigraph_form,
    label,
    tighten_epigraphs,
    write_model,
)

#: Largest violation of a bound or constraint accepted (absolute; relative past |rhs| = 1).
FEAS_TOL = 1e-6
#: Largest distance of an integer variable from an integer.
INT_TOL = 1e-5


# ---- the model behind a file ---------------------------------------------------------------
def load_map(model_file: str | os.PathLike[str]) -> dict[str, Any]:
    """The column map (``bendbench.colmap/2``) written beside ``model_file``, checked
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
                write_arrays(build(inst, form, jumps, opts), inst, fmt, out,
                             nl_form=str(colmap.get("objective_form", "epigraph")))
            else:
                write_model(make(f, inst, opts, jumps), f, fmt, out,
                            {"width": inst.width, "height": inst.height},
                            nl_form=str(colmap.get("objective_form", "objective")))
        fresh = hashlib.sha256(read_bytes(out)).hexdigest()
    if fresh != content_sha256(model_file):
        raise FormatError(f"the model file is not what {form} with options "
                          f"{json.dumps(opts, sort_keys=True)[:160]} writes on "
                          f"{inst.name[:60]} (was the map or the file edited?): export the "
                          "model again", "options")
    return None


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
    vectorised builder's files) the grid point alpha, beta, p_right, p_up it read; ``own``:
    the model's own objective at the point when the file states it in the epigraph form (its
    terms at the point, whatever the epigraph columns say), else None: ``objective`` is it."""

    violations: list[Violation]
    objective: float
    variables: int
    constraints: int
    point: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None = None
    own: float | None = None
    tolerances: dict[str, float] = field(default_factory=lambda: {
        "feasibility": FEAS_TOL, "integrality": INT_TOL})

    @property
    def own_objective(self) -> float:
        """The model's own objective at the point (:attr:`own`, else :attr:`objective`)."""
        return self.objective if self.own is None else self.own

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
    # the model's own objective at the same point: an .nl file's epigraph columns left aside
    own = float(pyo.value(m.obj.expr)) if obj is not m.obj else None
    return Check(viol, float(pyo.value(obj.expr)), len(by_label), ncons, own=own)


def _check_arrays(inst: Instance, colmap: dict[str, Any], values: dict[str, float],
                  jumps: Any) -> Check:
    model = build(inst, str(colmap["formulation"]), jumps, dict(colmap["options"]))
    lay = nl_layout(model, str(colmap.get("objective_form", "epigraph"))) \
        if colmap["file_format"] == "nl" else None
    blocks = nl_file_blocks(model, lay) if lay is not None else \
        arrays_file_blocks(model, str(colmap["file_format"]))
    if colmap["blocks"] != block_entries(blocks, model.block_over()):
        raise FormatError("the map's column blocks are not the model's rebuilt from it (was "
                          "the map edited?)", "blocks")
    if lay is not None and colmap.get("sequence") != lay.runs():
        raise FormatError("the map's column order is not the .nl file's of the model rebuilt "
                          "from it (was the map edited?)", "sequence")
    names = column_names(colmap)
    K = lay.epigraphs if lay is not None else 0
    N = model.n_cols
    const = int("constant" in blocks)
    if len(names) != N + K + const:
        raise FormatError(f"the map lists {len(names)} columns, the rebuilt model has "
                          f"{N + K + const}", "blocks")
    xe = np.array([values[f"c{k}"] for k in range(N + K)], dtype=float)
    x = xe[:N]
    viol: list[Violation] = []
    one = float(values.get(CONSTANT_COLUMN, np.nan)) if const else 1.0
    if np.isnan(one) or abs(one - 1.0) > FEAS_TOL:  # missing, or not at 1
        viol.append(Violation("bound", CONSTANT_COLUMN, 1.0 if np.isnan(one) else abs(one - 1.0),
                              f"the objective constant's column is {one!r}, not 1"))
    lb = np.concatenate([model.lb, np.zeros(K)])
    ub = np.concatenate([model.ub, np.full(K, np.inf)])
    tol_l = FEAS_TOL * np.maximum(1.0, np.abs(np.nan_to_num(lb, posinf=0, neginf=0)))
    tol_u = FEAS_TOL * np.maximum(1.0, np.abs(np.nan_to_num(ub, posinf=0, neginf=0)))
    for k in np.flatnonzero(xe < lb - tol_l):
        viol.append(Violation("bound", f"c{k}", float(lb[k] - xe[k]),
                              f"{xe[k]!r} < lower bound {lb[k]!r}"))
    for k in np.flatnonzero(xe > ub + tol_u):
        viol.append(Violation("bound", f"c{k}", float(xe[k] - ub[k]),
                              f"{xe[k]!r} > upper bound {ub[k]!r}"))
    off = np.abs(x - np.round(x))
    for k in np.flatnonzero(model.integer & (off > INT_TOL)):
        viol.append(Violation("integrality", f"c{k}", float(off[k]),
                              f"{x[k]!r} is {off[k]:.3g} from an integer"))
    ax = model.row_values(x)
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
    if K:  # each epigraph row: its term - e_k <= 0
        over = lay.term_values(x) - xe[N:]
        for k in np.flatnonzero(over > FEAS_TOL):
            viol.append(Violation("constraint", f"epi{k}", float(over[k]),
                                  f"term {over[k] + xe[N + k]:.10g} > its epigraph column "
                                  f"{xe[N + k]:.10g} by {over[k]:.3g}"))
    viol.sort(key=_order)
    fixed = (jumps.p_right, jumps.p_up) if jumps is not None else None
    own = model.objective(x)
    return Check(viol, nl_objective(lay, xe, N) if lay is not None else own, N + K + const,
                 int(model.A.shape[0]) + K, model.point(inst, x, fixed),
                 own=own if K else None)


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


def tight_epigraphs(inst: Instance, colmap: dict[str, Any], values: dict[str, float],
                    jumps: Any = None) -> dict[str, float]:
    """``values`` with the epigraph columns of an .nl file in the epigraph form (``epi_k``) at
    their terms' values at the point (the model rebuilt from the map): there the file's
    objective is the model's own. Other files' values come back unchanged."""
    if colmap.get("objective_form") != "epigraph":
        return dict(values)
    if "blocks" in colmap:
        model = build(inst, str(colmap["formulation"]), jumps, dict(colmap["options"]))
        lay = nl_layout(model, "epigraph")
        N = model.n_cols
        x = np.array([values.get(f"c{k}", np.nan) for k in range(N)], dtype=float)
        e = nl_values(model, lay, x)[N:]
        return {n: float(e[int(n[1:]) - N]) if n[1:].isdigit() and int(n[1:]) >= N else v
                for n, v in values.items()}
    m = make(get_formulation(str(colmap["formulation"])), inst, dict(colmap["options"]), jumps)
    epigraph_form(m, True)
    by_label = {label(v): v for v in m.component_data_objects(pyo.Var, descend_into=True)}
    for name, x in values.items():
        if name in by_label:
            by_label[name].set_value(float(x), skip_validation=True)
    tighten_epigraphs(m)
    epi = {label(m.epi[k]) for k in m.EPI}
    return {n: float(by_label[n].value) if n in epi else x for n, x in values.items()}
