"""Writing a Pyomo model: its epigraph form for .nl files, the file writer with its column map
(:mod:`bendbench.ground.colmap`), names in files, the formats a formulation refuses, the
model's statistics, and the point that sets every variable at its tight value.

Variable and constraint names in written files are ``NAME_INDEX`` with the index joined by
``_``: ``alpha_3_4``, ``p1_right_3_4``, ``c14_up_0_2``; constraints carry the paper's equation
number.
"""

from __future__ import annotations

import json
import os
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pyomo.environ as pyo
from pyomo.core.expr import PowExpression, ProductExpression, SumExpression
from pyomo.core.expr.visitor import identify_variables

from bendbench.ground import colmap
from bendbench.ground.colmap import CONSTANT_COLUMN, FILE_FORMATS, OBJECTIVE_FORMS
from bendbench.ground.energy import best_stroke_choice
from bendbench.ground.errors import FormatError
from bendbench.ground.gauge import box_to_forest
from bendbench.ground.instance import Instance
from bendbench.ground.jsonio import atomic_write_with

from .common import PI, Formulation, Grid, second_end, stroke_residual
from .handover import add_zero_entries


def _degree(e: Any) -> int | None:
    """The polynomial degree of an expression (0 for a number, None if not a polynomial)."""
    return e.polynomial_degree() if hasattr(e, "polynomial_degree") else 0


def _variable(e: Any) -> bool:
    return hasattr(e, "is_potentially_variable") and e.is_potentially_variable()


def _is_square(e: Any) -> bool:
    return isinstance(e, PowExpression) and not _variable(e.args[1]) \
        and pyo.value(e.args[1]) == 2


def _linear(e: Any) -> bool:
    return _degree(e) in (0, 1)


def _terms(expr: Any, coef: float = 1.0) -> list[tuple[float, Any]]:
    """``expr`` as a sum of (coefficient, term): sums split, a positive constant times a sum
    of squares and linear parts distributed over it (2 [(..)^2 + (..)^2] gives two squares);
    any other product stays one term (the cubic model's edge block, whose bilinear parts
    have either sign, is one term: its whole value is a sum of squares)."""
    if isinstance(expr, SumExpression):
        return [t for a in expr.args for t in _terms(a, coef)]
    if isinstance(expr, ProductExpression):
        k, e = expr.args
        if _variable(k):
            k, e = e, k
        if not _variable(k):
            c = coef * float(pyo.value(k))
            if c > 0 and isinstance(e, SumExpression) and all(
                    _is_square(a) or _linear(a) for a in e.args):
                return _terms(e, c)
            return [(c, e)]
    return [(coef, expr)]


def epigraph_form(m: pyo.ConcreteModel, on: bool) -> None:
    """Switch ``m`` between its own objective and the epigraph form (in place; idempotent).

    The epigraph form is MINLPLib's habit: one variable ``epi_k`` per nonlinear term of the
    objective (each square of (9)'s sum of squares; an edge block of the cubic (9)), a row
    ``epidef_k``: term_k - epi_k <= 0, and the linear objective sum_k c_k epi_k plus the
    objective's linear part. With every c_k > 0 the minimum, and the objective at a point whose
    epi_k equal their terms, are the model's own: the file states the same model, while a
    solver sees small nonlinear rows instead of one dense nonlinear objective (SCIP checks the
    curvature of that one with a dense eigenvalue decomposition; results/scip_input.md). Off,
    the epigraph parts are deactivated and ``obj`` is active again (a model written as .nl
    and then as .lp keeps its quadratic objective in the .lp).
    """
    if not hasattr(m, "epi"):
        if not on:
            return
        terms = _terms(m.obj.expr)
        nonlin = [(c, e) for c, e in terms if not _linear(e)]
        linear = sum(c * e for c, e in terms if _linear(e))
        if any(c <= 0 for c, _ in nonlin):
            raise ValueError("epigraph form needs positive coefficients on nonlinear terms")
        m.EPI = pyo.RangeSet(0, len(nonlin) - 1)
        # epi_k >= 0: every term is nonnegative at the model's feasible points (a square; the
        # cubic's edge block, a sum of two squares once p1 is 0 or 1), and a solver without
        # that bound has none on the epigraph of a nonconvex term (SCIP reported a dual bound
        # of -1e20 on the 2x2 cubic with p2 free)
        m.epi = pyo.Var(m.EPI, bounds=(0, None))
        # the term inline, not a named Expression: those become .nl "common expressions",
        # which SHOT's reader refuses ("unsupported: common expression")
        m.epidef = pyo.Constraint(m.EPI, rule=lambda m, k: nonlin[k][1] - m.epi[k] <= 0)
        m.epi_obj = pyo.Objective(expr=sum(c * m.epi[k] for k, (c, _) in enumerate(nonlin))
                                  + linear)
    for comp in (m.epidef, m.epi_obj):
        comp.activate() if on else comp.deactivate()
    m.obj.deactivate() if on else m.obj.activate()


def tighten_epigraphs(m: pyo.ConcreteModel) -> None:
    """Set every epigraph variable of ``m`` (if it has any) to its term's value at the current
    point: the tight value, at which the epigraph objective equals the model's own."""
    if hasattr(m, "epi"):
        for k in m.EPI:  # epidef's body is term_k - epi_k
            m.epi[k].set_value(0.0, skip_validation=True)
            m.epi[k].set_value(float(pyo.value(m.epidef[k].body)), skip_validation=True)


def active_objective(m: pyo.ConcreteModel) -> Any:
    """The objective ``m`` has active (``obj``, or ``epi_obj`` in the epigraph form)."""
    return next(iter(m.component_data_objects(pyo.Objective, active=True)))


# ---- writing ------------------------------------------------------------------------------------
def label(obj: Any) -> str:
    """File name of a variable or constraint: component name, then its index joined by ``_``."""
    name = obj.parent_component().local_name
    idx = obj.index()
    if idx is None:
        return name
    parts = idx if isinstance(idx, tuple) else (idx,)
    return "_".join([name, *map(str, parts)])


def column_entry(var: Any) -> dict[str, Any]:
    """A column map's entry for a variable: name, kind and its edge and pixel."""
    kind = var.parent_component().local_name
    if kind == CONSTANT_COLUMN:
        return {"name": kind, "kind": "constant"}
    idx = var.index()
    entry: dict[str, Any] = {"name": label(var), "kind": kind}
    if isinstance(idx, tuple) and len(idx) == 3:
        entry.update(edge=idx[0], x=idx[1], y=idx[2])
    elif isinstance(idx, tuple) and len(idx) == 2:
        entry.update(x=idx[0], y=idx[1])
    return entry


def refusal(f: Formulation, fmt: str) -> str | None:
    """Why format ``fmt`` cannot hold formulation ``f`` (None when it can)."""
    if fmt not in FILE_FORMATS:
        return f"unknown format {fmt!r}; known: {', '.join(FILE_FORMATS)}"
    return f.refuses.get(fmt)


def write_model(m: pyo.ConcreteModel, f: Formulation, fmt: str, path: str | os.PathLike[str],
                meta: dict[str, Any], nl_form: str = "epigraph") -> dict[str, Any]:
    """Write ``m`` as ``fmt`` to ``path`` and its column map to ``path + '.map.json'``.

    Refuses (FormatError, nothing written) a format that cannot hold the formulation. Both
    files are written atomically. An .nl file states the model in its epigraph form
    (:func:`epigraph_form`, switched on in ``m``; the map says ``objective_form``), or with
    ``nl_form="objective"`` in the model's own form (one nonlinear objective: what an NLP
    solver such as Ipopt is fastest on). LP files
    spell squares ``x^2`` (SCIP's LP reader rejects Pyomo's ``x ^ 2``; HiGHS reads both).
    Returns the column map.
    """
    why = refusal(f, fmt)
    if why:
        raise FormatError(f"formulation {f.name} cannot be written as .{fmt}: {why}", "--format")
    target = Path(path)
    columns: list[dict[str, Any]] = []
    if nl_form not in OBJECTIVE_FORMS:
        raise FormatError(f"must be one of {', '.join(OBJECTIVE_FORMS)}", "--nl-form")
    form = nl_form if fmt == "nl" else "objective"
    epigraph_form(m, form == "epigraph")

    def write(tmp: str) -> None:
        if fmt == "nl":
            # No symbolic labels: they put comments in the file, which readers other than
            # AMPL's (casadi's import_nl) reject; the symbol map names column K "vK". Presolve
            # off so every variable of the model is a column of the file.
            _, smap_id = m.write(tmp, io_options={"symbolic_solver_labels": False,
                                                  "linear_presolve": False})
            smap = m.solutions.symbol_map[smap_id]
            cols = {int(sym[1:]): obj for sym, obj in smap.bySymbol.items()
                    if sym[:1] == "v" and sym[1:].isdigit()}
            if sorted(cols) != list(range(len(cols))):
                raise FormatError("Pyomo's .nl symbol map does not number the columns 0..n-1",
                                  "--format")
            columns.extend(column_entry(cols[k]) for k in range(len(cols)))
        else:
            # The format follows from the suffix (Pyomo warns when both are given).
            _, smap_id = m.write(tmp, io_options={"labeler": label})
            smap = m.solutions.symbol_map[smap_id]
            for obj in smap.bySymbol.values():
                if getattr(obj, "is_variable_type", lambda: False)():
                    columns.append(column_entry(obj))
            text = Path(tmp).read_text()
            # Pyomo writes an objective constant as a column fixed at 1.
            if CONSTANT_COLUMN in text and not any(c["name"] == CONSTANT_COLUMN
                                                   for c in columns):
                columns.append({"name": CONSTANT_COLUMN, "kind": "constant"})
            if fmt == "lp":
                Path(tmp).write_text(text.replace(" ^ 2", "^2"))
            elif fmt == "mps":
                fixed = declare_every_column(text, smap)
                if fixed is not text:
                    Path(tmp).write_text(fixed)

    atomic_write_with(target, write)
    return colmap.named(target, fmt, meta, form, columns)


def declare_every_column(text: str, smap: Any) -> str:
    """An MPS file's ``text`` with every column of its symbol map ``smap`` declared in its
    COLUMNS section: Pyomo's MPS writer leaves out a column that is in no row and has no
    linear objective coefficient (a pixel's alpha seen only by the quadratic objective), which
    HiGHS and SCIP accept but which the MPS format does not (Gurobi refuses the file at the
    column's first QUADOBJ entry). Each missing column gets an entry of 0 in the objective row,
    inside an integer marker pair if it is integer; ``text`` itself when none is missing."""
    lines = text.split("\n")
    try:
        start, end = lines.index("COLUMNS"), lines.index("RHS")
    except ValueError:
        return text
    obj = next((ln.split()[1] for ln in lines[:start] if ln.split()[:1] == ["N"]), None)
    if obj is None:
        return text
    have = {ln.split()[0] for ln in lines[start + 1:end] if ln.strip()}
    missing = [(name, v) for name, v in smap.bySymbol.items()
               if getattr(v, "is_variable_type", lambda: False)() and name not in have]
    if not missing:
        return text
    return add_zero_entries(lines, start, obj, [(n, bool(v.is_integer())) for n, v in missing])


def model_stats(m: pyo.ConcreteModel) -> dict[str, int]:
    """Counts of a built model: variables by type, constraints, constraint nonzeros (distinct
    variables per constraint, summed) and the distinct variables of the objective."""
    cont = binary = integer = 0
    for v in m.component_data_objects(pyo.Var, descend_into=True):
        if v.is_binary():
            binary += 1
        elif v.is_integer():
            integer += 1
        else:
            cont += 1
    cons = nnz = 0
    for c in m.component_data_objects(pyo.Constraint, active=True, descend_into=True):
        cons += 1
        nnz += len({id(v) for v in identify_variables(c.body, include_fixed=False)})
    obj_vars = 0
    for o in m.component_data_objects(pyo.Objective, active=True, descend_into=True):
        obj_vars += len({id(v) for v in identify_variables(o.expr, include_fixed=False)})
    return {"continuous": cont, "binary": binary, "integer": integer, "constraints": cons,
            "nonzeros": nnz, "objective_vars": obj_vars}


def epigraph_counts(m: pyo.ConcreteModel) -> dict[str, int]:
    """What the epigraph form (:func:`epigraph_form`) adds to :func:`model_stats`' counts of
    the model's own form: a continuous column and a row per epigraph, and each row's
    nonzeros (its term's variables and its epigraph column). Zeros without the form."""
    if not hasattr(m, "epi"):
        return {"continuous": 0, "constraints": 0, "nonzeros": 0}
    nnz = sum(len({id(v) for v in identify_variables(m.epidef[k].body, include_fixed=False)})
              for k in m.EPI)
    return {"continuous": len(m.EPI), "constraints": len(m.EPI), "nonzeros": nnz}


def timed(fn: Callable[[], Any]) -> tuple[Any, float]:
    """Run ``fn()``; return its value and the wall seconds it took."""
    t = time.perf_counter()
    out = fn()
    return out, time.perf_counter() - t


def set_point(m: pyo.ConcreteModel, inst: Instance, alpha: np.ndarray, beta: np.ndarray,
              p_right: np.ndarray, p_up: np.ndarray) -> None:
    """Set every variable of ``m`` to the point (alpha, beta, p) with tight auxiliaries.

    Sets p1, p2 from p (p1 = p mod 2), z = p1 beta_i, s, t at the absolute values, q at the
    better stroke direction with y = q beta, gamma, psi at the absolute values: the point at
    which every formulation's objective equals its energy.
    """
    if getattr(m, "gauge_forest", False):  # the model's gauge: every tree edge's jump 0
        alpha, beta, p_right, p_up = box_to_forest(inst, alpha, beta, p_right, p_up)
    g = Grid.of(inst)
    for i in g.pixels:
        if hasattr(m, "alpha") and i in m.alpha:
            m.alpha[i].set_value(float(alpha[i[1], i[0]]), skip_validation=True)
            m.beta[i].set_value(float(beta[i[1], i[0]]), skip_validation=True)
    for e in g.edges:
        d, x, y = e
        p = int(p_right[y, x] if d == "right" else p_up[y, x])
        p1 = p % 2
        if hasattr(m, "p1") and e in m.p1:
            m.p1[e].set_value(p1, skip_validation=True)
            m.p2[e].set_value((p - p1) // 2, skip_validation=True)
        i, j = (x, y), second_end(e)
        bi, bj = float(beta[y, x]), float(beta[j[1], j[0]])
        if hasattr(m, "z") and e in m.z:
            m.z[e].set_value(p1 * bi, skip_validation=True)
        ai, aj = float(alpha[y, x]), float(alpha[j[1], j[0]])
        if hasattr(m, "s"):
            m.s[e].set_value(abs(ai - aj + PI / 2 * p), skip_validation=True)
        if hasattr(m, "r"):  # miqp_gauge's residual variable
            m.r[e].set_value(ai - aj + PI / 2 * p, skip_validation=True)
        if hasattr(m, "t"):
            m.t[e].set_value(abs((1 - 2 * p1) * bi - bj), skip_validation=True)
    if hasattr(m, "q"):
        q = best_stroke_choice(inst, alpha, beta)
        qmap = dict(zip(zip(inst.stroke_x.tolist(), inst.stroke_y.tolist(), strict=True),
                        q.tolist(), strict=True))
        for s in g.strokes:
            m.q[s].set_value(qmap[s], skip_validation=True)
            m.y[s].set_value(qmap[s] * float(beta[s[1], s[0]]), skip_validation=True)
    strokes = "either" if hasattr(m, "q") else "first"
    if hasattr(m, "gamma"):
        for s in g.strokes:
            m.gamma[s].set_value(abs(pyo.value(stroke_residual(m, g, s, strokes))),
                                 skip_validation=True)
    if hasattr(m, "psi"):
        for i in g.pixels:
            m.psi[i].set_value(abs(float(beta[i[1], i[0]])), skip_validation=True)
    tighten_epigraphs(m)


def dump_meta(inst: Instance, f: Formulation, options: dict[str, Any]) -> dict[str, Any]:
    """The metadata written into a column map."""
    return {"instance": inst.name, "formulation": f.name,
            "options": json.loads(json.dumps(dict(options))), "width": inst.width,
            "height": inst.height}
