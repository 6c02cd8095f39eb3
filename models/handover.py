"""The vectorised builder's models handed over: to HiGHS (``passModel`` and ``passHessian``),
to CPLEX and to SCIP in process (one epigraph per square, or the squares as powers), and
written as .mps or .lp by HiGHS's writer, or as .nl (:mod:`bendbench.models.nlfile`), with
their column maps.
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import highspy
import numpy as np
import scipy.sparse as sp

from bendbench.ground import colmap
from bendbench.ground.errors import FormatError
from bendbench.ground.instance import Instance
from bendbench.ground.jsonio import atomic_write_with, gzip_into, write_gzipped, write_text
from bendbench.ground.stdio import silent_stdout

from . import nlfile
from .arrays import FILE_FORMATS, ArrayModel


# ---- to HiGHS, to SCIP and to files ----------------------------------------------------------
def to_highs(model: ArrayModel, linear_rows: bool = False) -> Any:
    """A ``highspy.Highs`` holding the model (passModel, then passHessian for a quadratic
    objective), output off; a model with products in its rows is refused (HiGHS takes
    none), unless ``linear_rows``: then its rows without their products (what :func:`write`
    adds them to)."""
    if linear_rows:
        _no_polys(model, "HiGHS")
    else:
        _no_products(model, "HiGHS")
    with silent_stdout():
        h = highspy.Highs()
    h.setOptionValue("output_flag", False)
    lp = highspy.HighsLp()
    N = model.n_cols
    lp.num_col_ = N
    lp.num_row_ = int(model.A.shape[0])
    lp.col_cost_ = model.c
    lp.col_lower_ = model.lb
    lp.col_upper_ = model.ub
    lp.row_lower_ = model.lo
    lp.row_upper_ = model.hi
    lp.offset_ = model.offset
    Acsc = model.A.tocsc()
    lp.a_matrix_.format_ = highspy.MatrixFormat.kColwise
    lp.a_matrix_.start_ = Acsc.indptr
    lp.a_matrix_.index_ = Acsc.indices
    lp.a_matrix_.value_ = Acsc.data
    if model.integer.any():
        lp.integrality_ = [highspy.HighsVarType.kInteger if v else highspy.HighsVarType.kContinuous
                           for v in model.integer.tolist()]
    if h.passModel(lp) != highspy.HighsStatus.kOk:
        raise FormatError("HiGHS refused the array model", "passModel")
    if model.Q.nnz:
        low = sp.tril(model.Q, format="csc")  # HiGHS: lower triangle, column-wise
        low.sort_indices()
        st = h.passHessian(N, int(low.nnz), highspy.HessianFormat.kTriangular,
                           low.indptr.astype(np.int32), low.indices.astype(np.int32),
                           low.data)
        if st != highspy.HighsStatus.kOk:
            raise FormatError("HiGHS refused the Hessian", "passHessian")
    return h


def to_cplex(model: ArrayModel) -> Any:
    """A ``cplex.Cplex`` holding the model (columns with bounds and types, rows lo <= Ax <= hi
    as CPLEX's equality, one-sided or ranged rows, the objective 0.5 x'Qx + c'x + offset:
    CPLEX's own convention), every output stream off."""
    import cplex

    _no_products(model, "this hand-over to CPLEX")
    c = cplex.Cplex()
    for stream in (c.set_log_stream, c.set_results_stream, c.set_warning_stream,
                   c.set_error_stream):
        stream(None)
    inf = cplex.infinity
    lb = np.where(np.isfinite(model.lb), model.lb, -inf)
    ub = np.where(np.isfinite(model.ub), model.ub, inf)
    binary = model.integer & (model.lb >= 0) & (model.ub <= 1)
    types = "".join("B" if b else "I" if i else "C"
                    for b, i in zip(binary.tolist(), model.integer.tolist(), strict=True))
    c.variables.add(obj=model.c.tolist(), lb=lb.tolist(), ub=ub.tolist(), types=types)
    A = model.A.tocsr()
    lo, hi = model.lo, model.hi
    fin_lo, fin_hi = np.isfinite(lo), np.isfinite(hi)
    senses = np.where(lo == hi, "E", np.where(~fin_hi, "G", np.where(~fin_lo, "L", "R")))
    rhs = np.where(fin_lo, lo, hi)
    rng = np.where(senses == "R", np.where(fin_hi, hi, 0.0) - np.where(fin_lo, lo, 0.0), 0.0)
    rows = [cplex.SparsePair(A.indices[A.indptr[k]:A.indptr[k + 1]].tolist(),
                             A.data[A.indptr[k]:A.indptr[k + 1]].tolist())
            for k in range(A.shape[0])]
    if rows:
        c.linear_constraints.add(lin_expr=rows, senses="".join(senses.tolist()),
                                 rhs=rhs.tolist(), range_values=rng.tolist())
    if model.Q.nnz:
        Qc = model.Q.tocsc()
        c.objective.set_quadratic([
            cplex.SparsePair(Qc.indices[Qc.indptr[k]:Qc.indptr[k + 1]].tolist(),
                             Qc.data[Qc.indptr[k]:Qc.indptr[k + 1]].tolist())
            for k in range(model.n_cols)])
    c.objective.set_offset(float(model.offset))
    return c


def _no_products(model: ArrayModel, who: str) -> None:
    if model.products is not None:
        raise FormatError(f"{who} takes no product in a row ({model.formulation} has them): "
                          "use its .nl file or SCIP", "--formulation")
    _no_polys(model, who)


def _no_polys(model: ArrayModel, who: str) -> None:
    if model.polys is not None:
        raise FormatError(f"{who} takes no cubic objective ({model.formulation} has one): "
                          "use its .nl file", "--formulation")


def epigraph_caps(model: ArrayModel) -> tuple[np.ndarray, np.ndarray]:
    """The upper bounds :func:`to_scip` gives its epigraph columns, one a square of
    ``model.residuals`` (shape (k,)): (R_k x - r_k)^2 <= (sum_j |R_kj| max(|lb_j|, |ub_j|) +
    |r_k|)^2 on the box, infinite where a column is unbounded (with them SCIP's trivial
    heuristic has a point at once: all columns at a bound); and which squares get an epigraph
    (shape (k,), bool: not those of fixed columns only, which are constants)."""
    assert model.residuals is not None
    R, r = model.residuals
    R = sp.csr_matrix(R)
    lb, ub = model.lb, model.ub
    reach = np.maximum(np.abs(lb), np.abs(ub))
    top = abs(R) @ reach + np.abs(r)
    pattern = R.copy()
    pattern.data[:] = 1.0  # an entry stored as 0 still counts, as in the rows SCIP is given
    kept = (pattern @ (lb != ub).astype(float)) > 0
    return top**2, kept


@dataclass
class ScipModel:
    """An array model handed to SCIP (:func:`to_scip`).

    Attributes:
        scip: the ``pyscipopt.Model``.
        columns: its variables in the array model's column order.
        epigraphs: (variable e_k, residual row k) of each square's epigraph.
        source: the array model.
    """

    scip: Any
    columns: list[Any]
    epigraphs: list[tuple[Any, int]]
    source: ArrayModel

    def solution(self, x: np.ndarray) -> Any:
        """A SCIP solution (in the original problem's space, so that it can be made while SCIP
        solves) of the column vector ``x`` (N,) with every epigraph tight:
        e_k = (R_k x - r_k)^2, where its objective is the array model's at ``x``."""
        m = self.scip
        s = m.createOrigSol()
        for k, v in enumerate(self.columns):
            m.setSolVal(s, v, float(x[k]))
        if self.epigraphs:
            R, r = self.source.residuals  # type: ignore[misc]
            res = R @ x - r
            for e, row in self.epigraphs:
                m.setSolVal(s, e, float(res[row] ** 2))
        return s

    def values(self, sol: Any) -> np.ndarray:
        """The column vector of a SCIP solution."""
        return np.array([self.scip.getSolVal(sol, v) for v in self.columns])


def to_scip(model: ArrayModel, x0: np.ndarray | None = None, squares: str = "power"
            ) -> ScipModel:
    """A pyscipopt model of an array model: its columns, rows (with their products) and linear
    objective, and for a sum-of-squares objective one epigraph variable a square
    (e_k >= (R_k x - r_k)^2, minimise c'x + sum e_k): SCIP then checks and cuts each square on
    its own (a single aggregated quadratic has it compute the eigenvalues of one dense Hessian
    of every variable before it solves, ignoring its time limit: results/scip_input.md).
    Squares of fixed columns only are left out (constants). With ``x0`` the point is added as
    a start. ``squares``: ``power`` hands each square over as a power of its linear form,
    ``expanded`` multiplied out."""
    import pyscipopt

    _no_polys(model, "this hand-over to SCIP")
    m = pyscipopt.Model()
    m.hideOutput()
    lb, ub = model.lb, model.ub
    cols = []
    for k in range(model.n_cols):
        integer = bool(model.integer[k])
        kind = "B" if integer and lb[k] >= 0 and ub[k] <= 1 else "I" if integer else "C"
        cols.append(m.addVar(name=f"x{k}", vtype=kind,
                             lb=None if not np.isfinite(lb[k]) else float(lb[k]),
                             ub=None if not np.isfinite(ub[k]) else float(ub[k])))
    A = model.A.tocsr()
    prods: dict[int, list[tuple[int, int, float]]] = {}
    if model.products is not None:
        for r, a, b, v in zip(*(z.tolist() for z in model.products), strict=True):
            prods.setdefault(r, []).append((a, b, v))
    for row in range(A.shape[0]):
        a, b = A.indptr[row], A.indptr[row + 1]
        expr = pyscipopt.quicksum(float(v) * cols[j] for j, v in zip(A.indices[a:b],
                                                                       A.data[a:b], strict=True))
        for ca, cb, v in prods.get(row, ()):
            expr = expr + v * cols[ca] * cols[cb]
        if np.isfinite(model.lo[row]):
            m.addCons(expr >= float(model.lo[row]))
        if np.isfinite(model.hi[row]):
            m.addCons(expr <= float(model.hi[row]))
    epigraphs: list[tuple[Any, int]] = []
    if model.residuals is not None:
        R, r = model.residuals
        R = R.tocsr()
        top, kept = epigraph_caps(model)
        for row in np.flatnonzero(kept):
            a, b = R.indptr[row], R.indptr[row + 1]
            idx, val = R.indices[a:b], R.data[a:b]
            lin = pyscipopt.quicksum(float(v) * cols[j] for j, v in zip(idx, val, strict=True))
            lin = lin - float(r[row])
            e = m.addVar(name=f"e{row}", lb=0.0,
                         ub=float(top[row]) if np.isfinite(top[row]) else None)
            # a power of the sum, not its expansion (``lin * lin`` multiplies out into
            # monomials): SCIP then sees the square of one linear form, as in the .nl file, and
            # proves small grids the expanded rows leave open (results/scip_convexity.md)
            m.addCons((pyscipopt.scip.buildGenExprObj(lin) ** 2 if squares == "power"
                       else lin * lin) <= e)
            epigraphs.append((e, row))
        linear = pyscipopt.quicksum(e for e, _ in epigraphs)
        if model.linear is not None:
            linear = linear + pyscipopt.quicksum(
                float(model.linear[k]) * cols[k] for k in np.flatnonzero(model.linear)) \
                + float(model.linear_offset)
    else:
        linear = pyscipopt.quicksum(float(model.c[k]) * cols[k]
                                    for k in np.flatnonzero(model.c)) + float(model.offset)
    m.setObjective(linear, "minimize")
    out = ScipModel(m, cols, epigraphs, model)
    if x0 is not None:
        m.addSol(out.solution(x0), free=True)
    return out


def write(model: ArrayModel, inst: Instance, fmt: str, path: str | os.PathLike[str],
          meta: dict[str, Any] | None = None, nl_form: str = "epigraph",
          gzip_file: bool = False, highs: Any = None) -> dict[str, Any]:
    """Write the model as .mps or .lp with HiGHS's writer, or as .nl in ``nl_form``
    (:mod:`bendbench.models.nlfile`), atomically, gzipped into ``PATH.gz`` when
    ``gzip_file`` (no plain file left), with its column map (``PATH.map.json``, block form,
    "file column order": an .nl file's order and epigraph columns in its ``sequence`` and
    ``epi`` block; ``meta``'s further fields after the model's own); return the map.
    ``highs``: the model as :func:`to_highs` hands it over with ``linear_rows`` (made here
    when not given; left as it was given)."""
    if fmt not in FILE_FORMATS:
        raise FormatError(f"the vectorised builder writes {', '.join(FILE_FORMATS)}, not "
                          f"{fmt!r}", "--format")
    if fmt != "nl":
        _no_polys(model, f"HiGHS's .{fmt} writer")
    target = Path(path)
    final = target.with_name(target.name + ".gz") if gzip_file else target
    fields = {**model.map_meta(inst), **(meta or {})}
    if gzip_file:
        fields["compression"] = "gzip"
    if fmt == "nl":
        body, lay = nlfile.text(model, nl_form)
        if gzip_file:
            write_gzipped(final, body.encode())
        else:
            write_text(target, body)
        return colmap.in_blocks(final, fmt, fields, nlfile.file_blocks(model, lay), nl_form,
                                lay.runs(), over=model.block_over())
    h = to_highs(model, linear_rows=True) if highs is None else highs
    blocks = file_blocks(model, fmt)
    constant = "constant" in blocks

    def go(tmp: str) -> None:
        # HiGHS chooses the format by the suffix: a gzipped file's text goes through a plain
        # temporary file of its own (named as the writers' temporary files, so a killed
        # export's is removed by the next)
        plain = f"{tmp}.{fmt}" if gzip_file else tmp
        if constant:  # the .lp states it as a column of its own (with_constant_column)
            h.changeObjectiveOffset(0.0)
        try:
            text, changed = _highs_text(h, plain, model, fmt, constant, target.name)
            if gzip_file:
                gzip_into(tmp, text.encode())
            elif changed:
                Path(tmp).write_text(text)
        finally:
            if constant:
                h.changeObjectiveOffset(float(model.offset))
            if gzip_file:
                Path(plain).unlink(missing_ok=True)

    atomic_write_with(final, go)
    return colmap.in_blocks(final, fmt, fields, blocks, over=model.block_over())


def _highs_text(h: Any, tmp: str, model: ArrayModel, fmt: str, constant: bool, name: str
                ) -> tuple[str, bool]:
    """HiGHS's .mps or .lp text of ``h`` (written to ``tmp``) with bendbench's amendments,
    and whether they changed it."""
    # kWarning: no names given, HiGHS writes c0, c1, ... in column order (as the map says)
    # and r0, r1, ... in row order
    if h.writeModel(tmp) == highspy.HighsStatus.kError:
        raise FormatError(f"HiGHS could not write {name}", "--output")
    text = written = Path(tmp).read_text()
    if model.products is not None:
        text = with_products(text, fmt, model.products)
    if fmt == "mps":
        text = declare_columns(text, model.integer, undeclared_columns(h))
    else:
        text = without_empty_semi(text)
        if constant:
            text = with_constant_column(text, model.offset)
    return text, text != written


def file_blocks(model: ArrayModel, fmt: str) -> dict[str, tuple[int, int]]:
    """The column blocks of the model's .mps or .lp file: the model's, and in an .lp file
    whose objective has a constant the block ``constant`` of one column,
    :data:`~bendbench.ground.colmap.CONSTANT_COLUMN`, after them."""
    blocks = dict(model.blocks)
    if fmt == "lp" and model.offset != 0.0:
        blocks["constant"] = (model.n_cols, 1)
    return blocks


def undeclared_columns(h: highspy.Highs) -> np.ndarray:
    """The indices of the columns HiGHS's .mps writer leaves out of the COLUMNS section of the
    model ``h`` holds: those without an entry in its column-wise matrix (after passModel, which
    drops the values it deems too small) and with a linear objective coefficient of 0, (K,)."""
    lp = h.getLp()
    a = lp.a_matrix_
    if a.format_ != highspy.MatrixFormat.kColwise:
        raise FormatError("HiGHS holds the matrix row-wise", "--format")
    empty = np.diff(np.asarray(a.start_)[:lp.num_col_ + 1]) == 0
    return np.flatnonzero(empty & (np.asarray(lp.col_cost_) == 0))


def declare_columns(text: str, integer: np.ndarray, missing: np.ndarray) -> str:
    """HiGHS's .mps ``text`` of a model with columns ``c0 .. c{N-1}`` (``integer``: (N,)
    bool) with every column declared in its COLUMNS section: HiGHS leaves out a column in no
    row and without a linear objective coefficient (a pixel's alpha seen only by the squares),
    which HiGHS and SCIP read, but which Gurobi, CPLEX and COPT refuse at the column's first
    BOUNDS or QUADOBJ entry and Xpress drops. Each missing column (``missing``, the indices
    :func:`undeclared_columns` gives) gets an entry of 0 in the objective row, inside an
    integer marker pair if it is integer; ``text`` itself when none is missing."""
    if not missing.size:
        return text
    head = re.search(r"^COLUMNS[ \t]*$", text, re.M)
    if head is None:
        raise FormatError("HiGHS's .mps has no COLUMNS section", "--format")
    body = head.end() + 1
    obj = re.compile(r"^ +N +(\S+)", re.M).search(text, 0, head.start())
    if obj is None:
        raise FormatError("HiGHS's .mps has no objective row", "--format")
    add = add_zero_entries(["COLUMNS"], 0, obj.group(1),
                           [(f"c{k}", bool(integer[k])) for k in missing.tolist()])
    return text[:head.start()] + add + "\n" + text[body:]


def add_zero_entries(lines: list[str], start: int, obj: str,
                     missing: list[tuple[str, bool]]) -> str:
    """An MPS file's ``lines`` (its COLUMNS header at ``start``, objective row ``obj``) with
    an entry of 0 in the objective for each column of ``missing`` (name, integer), the
    integer ones inside a marker pair, joined back into text."""
    if not missing:
        return "\n".join(lines)
    add = [f"    {n} {obj} 0" for n, i in missing if not i]
    ints = [f"    {n} {obj} 0" for n, i in missing if i]
    if ints:
        add += ["    MARKER 'MARKER' 'INTORG'", *ints, "    MARKER 'MARKER' 'INTEND'"]
    return "\n".join(lines[:start + 1] + add + lines[start + 1:])


def with_constant_column(text: str, offset: float) -> str:
    """HiGHS's .lp ``text`` of a model written without its objective constant, the constant
    ``offset`` added as the objective term ``offset CONSTANT_COLUMN`` of a column fixed at 1
    in the bounds: Gurobi's LP reader takes a bare number in the objective for a column of
    that name (free at 0, so the constant is lost), and writes a constant this way itself;
    HiGHS, CPLEX, Xpress, COPT and SCIP read both."""
    lines = text.split("\n")
    k = next((i for i, ln in enumerate(lines) if ln.startswith(" obj:")), None)
    try:
        b = lines.index("bounds")
    except ValueError:
        b = None
    if k is None or b is None:
        raise FormatError("HiGHS's .lp has no objective or bounds section", "--format")
    name = colmap.CONSTANT_COLUMN
    lines[k] = f" obj: {float(offset):+.17g} {name}" + lines[k][len(" obj:"):]
    lines.insert(b + 1, f" {name} = 1")
    return "\n".join(lines)


def with_products(text: str, fmt: str,
                  products: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]) -> str:
    """HiGHS's .mps or .lp ``text`` of a model's linear rows (columns ``cK``, rows ``rK``) with
    the rows' products (row, a, b, coef; each (P,)) added: in .mps a ``QCMATRIX`` section per
    row before ``ENDATA`` (CPLEX's convention, as SCIP, Gurobi and Pyomo read and write it:
    the symmetric matrix of x'Qx, coef/2 at (a, b) and at (b, a)); in .lp a ``[ coef cA * cB ]``
    part before the row's relation (no halving in a constraint). A row HiGHS did not write
    as expected is a FormatError."""
    r, a, b, v = (np.asarray(z) for z in products)
    order = np.lexsort((b, a, r))
    r, a, b, v = r[order], a[order], b[order], v[order].astype(float)
    starts = np.flatnonzero(np.r_[True, r[1:] != r[:-1]])
    ends = np.r_[starts[1:], r.size]
    if fmt == "mps":
        out = []
        for s0, s1 in zip(starts.tolist(), ends.tolist(), strict=True):
            out.append(f"QCMATRIX   r{int(r[s0])}")
            for k in range(s0, s1):
                ca, cb, half = int(a[k]), int(b[k]), float(v[k]) / 2
                out.append(f"    c{ca} c{cb} {half!r}")
                out.append(f"    c{cb} c{ca} {half!r}")
        head, sep, tail = text.rpartition("ENDATA")
        if not sep:
            raise FormatError("HiGHS's .mps has no ENDATA", "--format")
        return head + "\n".join(out) + "\n" + sep + tail
    if fmt != "lp":
        raise FormatError(f"no products in a .{fmt} file", "--format")
    lines = text.split("\n")
    try:
        first, last = lines.index("st"), lines.index("bounds")
    except ValueError as exc:
        raise FormatError("HiGHS's .lp has no constraints section", "--format") from exc
    where = {ln.split(":", 1)[0].strip(): k for k, ln in enumerate(lines[first + 1:last],
                                                                      start=first + 1)
             if ln.startswith(" r") and ":" in ln}
    for s0, s1 in zip(starts.tolist(), ends.tolist(), strict=True):
        k = where.get(f"r{int(r[s0])}")
        # the row's relation ends its own line (a short row: HiGHS wraps only long ones)
        if k is None or (k + 1 < last and not lines[k + 1].startswith(" r")):
            raise FormatError(f"row r{int(r[s0])} is not one line of HiGHS's .lp", "--format")
        terms = " ".join(f"{float(v[j]):+.17g} c{int(a[j])} * c{int(b[j])}"
                         for j in range(s0, s1))
        body, rel, rhs = _split_relation(lines[k])
        lines[k] = f"{body} + [ {terms} ] {rel} {rhs}"
    return "\n".join(lines)


def without_empty_semi(text: str) -> str:
    """HiGHS's .lp ``text`` of a MIP without the empty ``semi`` section it writes before
    ``end`` (there are no semi-continuous columns): COPT's reader refuses a section without
    columns ("Error at line N, raw input: 'semi'"); every other reader skips it."""
    head, sep, tail = text.rpartition("\nsemi\nend")
    return head + "\nend" + tail if sep else text


def _split_relation(line: str) -> tuple[str, str, str]:
    """A one-sided .lp row ``NAME: TERMS REL RHS`` as (``NAME: TERMS``, REL, RHS)."""
    for rel in (" >= ", " <= ", " = "):
        body, sep, rhs = line.rpartition(rel)
        if sep:
            return body, rel.strip(), rhs
    raise FormatError(f"no relation in the .lp row {line[:40]!r}", "--format")
