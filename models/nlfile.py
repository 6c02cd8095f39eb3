"""The vectorised builder's models written as AMPL .nl files (text, format ``g``), straight
from the arrays: the same model as Pyomo's .nl writer states (same columns, rows, bounds,
integrality and objective; ``tests/test_nlfile.py`` reads both in SCIP), at the speed of its
text.

The layout is the one AMPL's "Writing .nl files" (Gay, 2005) requires and Pyomo writes:

- columns: those in a nonlinear term first (continuous, then integer), then the linear ones
  (continuous, binary, integer), each group in the array model's column order;
- rows: the nonlinear rows first, then the linear rows ``lo <= A x <= hi`` in their order;
- segments ``C`` (each row's nonlinear part, ``n0`` for a linear row), ``O`` (the objective's),
  ``r`` (row bounds), ``b`` (column bounds), ``k`` (the Jacobian's cumulative column counts),
  ``J`` (each row's linear part, the columns of its nonlinear part with coefficient 0, as
  Pyomo lists them) and ``G`` (the objective's linear part, likewise).

Two forms, as :func:`bendbench.models.writer.write_model`'s:

- ``objective``: the objective's terms (polynomial blocks, then squares of linear forms
  (R0_k x - r0_k)^2), weighted, + linear'x as one nonlinear expression (``O0``);
- ``epigraph``: MINLPLib's habit, one column e_k >= 0 and one row term_k - e_k <= 0 per term,
  and the linear objective sum_k w_k e_k + linear'x.

A row's products (``ArrayModel.products``) are its nonlinear part. Squares of weight 0 add
nothing and are left out. The epigraph columns are numbered after the model's own (column
N + k for term k); :func:`layout` gives the file's order of all of them and :func:`text` the
file.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from bendbench.ground.errors import FormatError

from .arrays import ArrayModel, block_sums

#: The forms an .nl file states the objective in (as the column map's ``objective_form``).
FORMS = ("objective", "epigraph")
#: AMPL's column groups, in file order: nonlinear in rows and objective, in rows only, in the
#: objective only (each continuous, then integer), then linear continuous, binary, integer.
GROUPS = ("both", "both-int", "rows", "rows-int", "objective", "objective-int", "linear",
          "binary", "integer")


@dataclass
class Layout:
    """Where each column of an array model goes in its .nl file.

    Attributes:
        form: ``objective`` or ``epigraph``.
        R0, r0: the squares written (weight-0 squares dropped): R0 (Ks, N) CSR, r0 (Ks,).
        polys: the polynomial blocks (block, coef, cols) of ``ArrayModel.polys``, or None.
        w: (T,) the weights of the objective's T terms: the B polynomial blocks, then the
            squares.
        pattern: (T, N) CSR, 1 where a term holds a column.
        order: (N + K,) the file's columns as model columns (0..N-1) and epigraph columns
            (N + k), in file order.
        position: (N + K,) the inverse: each model or epigraph column's place in the file.
        nonlinear: (N,) bool, the model columns in a term.
        group: (N + K,) each column's group in AMPL's order (:data:`GROUPS`).
        linear: (N,) the objective's linear coefficients beyond the terms.
        constant: the objective's constant beyond the terms.
    """

    form: str
    R0: sp.csr_matrix
    r0: np.ndarray
    polys: tuple[np.ndarray, np.ndarray, np.ndarray] | None
    w: np.ndarray
    pattern: sp.csr_matrix
    order: np.ndarray
    position: np.ndarray
    nonlinear: np.ndarray
    group: np.ndarray
    linear: np.ndarray
    constant: float

    @property
    def epigraphs(self) -> int:
        """Number of epigraph columns (and rows): one a term in the epigraph form, else 0."""
        return int(self.w.size) if self.form == "epigraph" else 0

    def term_values(self, x: np.ndarray) -> np.ndarray:
        """(T,) each term's value at the model's point x (N,), unweighted: the polynomial
        blocks' sums of monomials, then the squares (R0_k x - r0_k)^2."""
        sq = (self.R0 @ x - self.r0) ** 2
        if self.polys is None:
            return sq
        v = block_sums(*self.polys, self.w.size - self.r0.size, x)
        return np.concatenate([v, sq])

    def runs(self) -> list[list[int]]:
        """``order`` as runs [first, count] of consecutive columns (a column map's
        ``sequence``)."""
        o = self.order
        if o.size == 0:
            return []
        cut = np.flatnonzero(np.diff(o) != 1) + 1
        starts = np.concatenate([[0], cut])
        ends = np.concatenate([cut, [o.size]])
        return [[int(o[a]), int(b - a)] for a, b in zip(starts.tolist(), ends.tolist(),
                                                         strict=True)]


def layout(model: ArrayModel, form: str) -> Layout:
    """The .nl layout of ``model`` in ``form`` (module doc)."""
    if form not in FORMS:
        raise FormatError(f"must be one of {', '.join(FORMS)}", "--nl-form")
    N = model.n_cols
    if model.squares is not None:
        R0, r0, w = model.squares
        keep = np.asarray(w) != 0
        R0 = sp.csr_matrix(R0)[np.flatnonzero(keep)]
        R0.eliminate_zeros()
        r0, w = np.asarray(r0)[keep], np.asarray(w)[keep]
        linear = np.zeros(N) if model.linear is None else np.asarray(model.linear, float)
        constant = float(model.linear_offset)
    else:
        R0, r0, w = sp.csr_matrix((0, N)), np.zeros(0), np.zeros(0)
        linear, constant = np.asarray(model.c, float), float(model.offset)
    R0 = sp.csr_matrix(R0)
    R0.sort_indices()
    polys, pw = None, np.zeros(0)
    pattern = sp.csr_matrix(R0, copy=True)
    pattern.data[:] = 1.0
    if model.polys is not None:
        block, coef, cols, pw = model.polys
        polys = (block, coef, cols)
        has = cols >= 0
        P = sp.csr_matrix((np.ones(int(has.sum())), (np.broadcast_to(block[:, None],
                                                                     cols.shape)[has],
                                                     cols[has])), shape=(pw.size, N))
        pattern = sp.vstack([P, pattern]).tocsr()
        pattern.data[:] = 1.0
    pattern.sort_indices()
    w = np.concatenate([np.asarray(pw, float), w])
    nonlinear = np.zeros(N, bool)
    nonlinear[pattern.indices] = True
    in_rows = nonlinear.copy() if form == "epigraph" else np.zeros(N, bool)
    if model.products is not None:
        in_rows[model.products[1]] = in_rows[model.products[2]] = True
    in_objective = nonlinear if form == "objective" else np.zeros(N, bool)
    integer = model.integer
    binary = integer & (model.lb >= 0) & (model.ub <= 1)
    # each model column's group (GROUPS); epigraph columns are linear continuous
    kind = np.where(in_rows & in_objective, 0, np.where(in_rows, 2, 4))
    group = np.where(in_rows | in_objective, kind + integer,
                     np.where(binary, 7, np.where(integer, 8, 6)))
    K = int(w.size) if form == "epigraph" else 0
    group = np.concatenate([group, np.full(K, 6)])
    order = np.argsort(group, kind="stable")
    position = np.empty_like(order)
    position[order] = np.arange(order.size)
    return Layout(form, R0, r0, polys, w, pattern, order, position, nonlinear, group, linear,
                  constant)


def file_blocks(model: ArrayModel, L: Layout) -> dict[str, tuple[int, int]]:
    """The file's column blocks: the model's, and its epigraph columns as block ``epi``
    (numbered after the model's) when it has any."""
    blocks = dict(model.blocks)
    if L.epigraphs:
        blocks["epi"] = (model.n_cols, L.epigraphs)
    return blocks


def _num(v: float) -> str:
    """A number as Pyomo writes it: an integral value without a fraction, else repr."""
    return repr(int(v)) if float(v).is_integer() and abs(v) < 2**53 else repr(float(v))


def _nums(a: np.ndarray) -> list[str]:
    """Each number of ``a`` as :func:`_num` writes it (each distinct value formatted once)."""
    a = np.asarray(a, dtype=float).ravel()
    if a.size == 0:
        return []
    u, inv = np.unique(a, return_inverse=True)
    return np.array([_num(v) for v in u.tolist()], dtype=object)[inv].tolist()


def _linear_forms(L: Layout) -> list[str]:
    """Each square's linear form R0_k x - r0_k as an .nl expression (prefix notation:
    ``o0`` a sum of two, ``o54`` a sum of many, ``o2`` a product, ``v`` a column, ``n`` a
    number)."""
    R0 = L.R0
    cols = L.position[R0.indices].tolist()
    coef = R0.data
    terms = [f"v{c}" if a == 1.0 else f"o2\nn{s}\nv{c}"
             for c, a, s in zip(cols, coef.tolist(), _nums(coef), strict=True)]
    const = _nums(-L.r0)
    out = []
    ptr = R0.indptr.tolist()
    for k in range(R0.shape[0]):
        t = terms[ptr[k]:ptr[k + 1]]
        if L.r0[k] != 0:
            t = [*t, f"n{const[k]}"]
        out.append(_sum(t))
    return out


def _poly_forms(L: Layout) -> list[str]:
    """Each polynomial block's sum of monomials as an .nl expression (a product of two
    factors ``o2``, of three ``o2`` of a factor and a product)."""
    if L.polys is None:
        return []
    block, coef, cols = L.polys
    B = L.w.size - L.r0.size
    pos = np.append(L.position, -1)  # column -1 (no factor) stays -1
    by: list[list[str]] = [[] for _ in range(B)]
    for b, cs, row in zip(block.tolist(), _nums(coef), pos[cols].tolist(), strict=True):
        f = [f"v{c}" for c in row if c >= 0]
        t = f[0] if len(f) == 1 else f"o2\n{f[0]}\n{f[1]}" if len(f) == 2 else \
            f"o2\n{f[0]}\no2\n{f[1]}\n{f[2]}"
        by[b].append(t if cs == "1" else f"o2\nn{cs}\n{t}")
    return [_sum(t) for t in by]


def _sum(terms: list[str]) -> str:
    if not terms:
        return "n0"
    if len(terms) == 1:
        return terms[0]
    if len(terms) == 2:
        return f"o0\n{terms[0]}\n{terms[1]}"
    return f"o54\n{len(terms)}\n" + "\n".join(terms)


def _bounds(lo: np.ndarray, hi: np.ndarray) -> list[str]:
    """The ``r``/``b`` lines of lo <= . <= hi: 0 lo hi, 1 hi, 2 lo, 3 (free), 4 v (equal)."""
    fl, fh = np.isfinite(lo), np.isfinite(hi)
    ls, hs = _nums(np.where(fl, lo, 0.0)), _nums(np.where(fh, hi, 0.0))
    out = []
    for a, b, x, y, e in zip(fl.tolist(), fh.tolist(), ls, hs, (lo == hi).tolist(),
                             strict=True):
        if e and a:
            out.append(f"4 {x}")
        elif a and b:
            out.append(f"0 {x} {y}")
        elif b:
            out.append(f"1 {y}")
        elif a:
            out.append(f"2 {x}")
        else:
            out.append("3")
    return out


def _rows(model: ArrayModel, L: Layout) -> tuple[np.ndarray, np.ndarray, np.ndarray,
                                                 np.ndarray, np.ndarray, np.ndarray]:
    """The file's rows: the epigraph rows, then A's rows with products, then A's other rows
    (AMPL's order: nonlinear rows first). Returns every row's linear part as one list sorted
    by file row, then file column, (rows, columns, coefficients) of its entries (a square's
    or a product's columns listed with 0 where the row has no linear term in them, e_k at
    -1); the rows' bounds lo, hi in file order; and A's rows in file order (``rows_of``)."""
    N, K, pos = model.n_cols, L.epigraphs, L.position
    A = sp.csr_matrix(model.A)
    M = int(A.shape[0])
    nl_row = np.zeros(M, bool)
    if model.products is not None:
        nl_row[model.products[0]] = True
    rows_of = np.concatenate([np.flatnonzero(nl_row), np.flatnonzero(~nl_row)])
    file_row = np.empty(M, np.int64)
    file_row[rows_of] = K + np.arange(M)
    rk = L.pattern if K else sp.csr_matrix((0, N))
    er = np.concatenate([np.repeat(np.arange(K), np.diff(rk.indptr)), np.arange(K)])
    ec = np.concatenate([pos[rk.indices], pos[N + np.arange(K)]])
    ev = np.concatenate([np.zeros(rk.nnz), np.full(K, -1.0)])
    ar = file_row[np.repeat(np.arange(M), np.diff(A.indptr))]
    rows = [er, ar]
    cols = [ec, pos[A.indices]]
    vals = [ev, A.data]
    if model.products is not None:
        r, a, b, _ = model.products
        rows += [file_row[r], file_row[r]]
        cols += [pos[a], pos[b]]
        vals += [np.zeros(r.size), np.zeros(r.size)]
    R, C, V = (np.concatenate(z) for z in (rows, cols, vals))
    key, inv = np.unique(R.astype(np.int64) * (N + K + 1) + C, return_inverse=True)
    val = np.zeros(key.size)
    np.add.at(val, inv, V)
    lo = np.concatenate([np.full(K, -np.inf), model.lo[rows_of]])
    hi = np.concatenate([np.zeros(K), model.hi[rows_of]])
    return key // (N + K + 1), key % (N + K + 1), val, lo, hi, rows_of


def _product_rows(model: ArrayModel, L: Layout, rows_of: np.ndarray) -> list[str]:
    """The nonlinear part of each of A's rows with products, in file order: the sum of its
    coef x_a x_b."""
    if model.products is None:
        return []
    r, a, b, v = model.products
    pos = L.position
    by_row: dict[int, list[str]] = {}
    for rr, ca, cb, vs in zip(r.tolist(), pos[a].tolist(), pos[b].tolist(), _nums(v),
                              strict=True):
        t = f"o2\nv{ca}\nv{cb}"
        by_row.setdefault(rr, []).append(t if vs == "1" else f"o2\nn{vs}\n{t}")
    return [_sum(by_row[rr]) for rr in rows_of.tolist() if rr in by_row]


def _objective(model: ArrayModel, L: Layout, sq: list[str]) -> tuple[str, np.ndarray,
                                                                      np.ndarray]:
    """The objective's nonlinear part (an .nl expression) and its linear part (file columns in
    order, coefficients): in the epigraph form sum_k w_k e_k + linear'x + constant; in the
    objective form the weighted squares (their columns listed at 0) + linear'x + constant."""
    N, K, pos = model.n_cols, L.epigraphs, L.position
    if L.form == "epigraph":
        ocols = np.concatenate([pos[N + np.arange(K)], pos[np.flatnonzero(L.linear)]])
        ocoef = np.concatenate([L.w, L.linear[L.linear != 0]])
        onl = f"n{_num(L.constant)}"
    else:
        in_obj = L.nonlinear | (L.linear != 0)
        ocols = pos[np.flatnonzero(in_obj)]
        ocoef = L.linear[in_obj]
        terms = [s if w == 1.0 else f"o2\nn{ws}\n{s}"
                 for s, w, ws in zip(sq, L.w.tolist(), _nums(L.w), strict=True)]
        if L.constant != 0:
            terms.append(f"n{_num(L.constant)}")
        onl = _sum(terms)
    srt = np.argsort(ocols, kind="stable")
    return onl, ocols[srt], ocoef[srt]


def _header(model: ArrayModel, L: Layout, n_rows: int, n_nl_rows: int, nzc: int, nzo: int
            ) -> list[str]:
    """The ten header lines (Pyomo's, with its comments)."""
    K = L.epigraphs
    NF = model.n_cols + K
    fl, fh = np.isfinite(model.lo), np.isfinite(model.hi)
    n_eq = int(np.sum(fl & (model.lo == model.hi)))
    n_range = int(np.sum(fl & fh & (model.lo != model.hi)))
    n = np.bincount(L.group, minlength=len(GROUPS))  # columns in each of GROUPS
    nl_obj = 1 if L.form == "objective" and L.w.size else 0
    n_both, n_con, n_obj = n[0] + n[1], n[0] + n[1] + n[2] + n[3], n[0] + n[1] + n[4] + n[5]
    # Pyomo's (and ASL's) count: with objective-only columns, nlvo runs to their end
    nlvc, nlvo = n_con, n_con + n_obj - n_both
    if nlvo == nlvc:
        nlvo = n_both
    lin_bin, lin_int, nlvbi, nlvci, nlvoi = n[7], n[8], n[1], n[3], n[5]
    name = re.sub(r"[^A-Za-z0-9._:-]", "_", f"{model.formulation}:{model.instance}"[:200])
    return [f"g3 1 1 0\t# problem '{name}'",
            f" {NF} {n_rows} 1 {n_range} {n_eq} \t# vars, constraints, objectives, ranges, "
            "eqns",
            f" {n_nl_rows} {nl_obj} 0 0 0 0\t# nonlinear constrs, objs; ccons: lin, nonlin, nd, "
            "nzlb",
            " 0 0\t# network constraints: nonlinear, linear",
            f" {nlvc} {nlvo} {n_both} \t# nonlinear vars in constraints, objectives, both",
            " 0 0 0 1\t# linear network variables; functions; arith, flags",
            f" {lin_bin} {lin_int} {nlvbi} {nlvci} {nlvoi} \t# discrete variables: binary, "
            "integer, "
            "nonlinear (b,c,o)",
            f" {nzc} {nzo} \t# nonzeros in Jacobian, obj. gradient",
            " 0 0\t# max name lengths: constraints, variables",
            " 0 0 0 0 0\t# common exprs: b,c,o,c1,o1"]


def text(model: ArrayModel, form: str) -> tuple[str, Layout]:
    """The .nl file of ``model`` in ``form`` (module doc), and its layout."""
    L = layout(model, form)
    K, NF = L.epigraphs, model.n_cols + L.epigraphs
    sq = _poly_forms(L) + [f"o5\n{f}\nn2" for f in _linear_forms(L)]
    rows, cols, vals, lo, hi, rows_of = _rows(model, L)
    n_rows = lo.size
    prod = _product_rows(model, L, rows_of)
    onl, ocols, ocoef = _objective(model, L, sq)
    counts = np.bincount(cols, minlength=NF)
    out = _header(model, L, n_rows, K + len(prod), int(cols.size), int(ocols.size))
    out.extend(f"C{k}\n{sq[k]}" for k in range(K))
    out.extend(f"C{K + k}\n{e}" for k, e in enumerate(prod))
    out.extend(f"C{r}\nn0" for r in range(K + len(prod), n_rows))
    out += [f"O0 0\n{onl}", "x0", "r", *_bounds(lo, hi), "b"]
    out.extend(_bounds(np.concatenate([model.lb, np.zeros(K)])[L.order],
                       np.concatenate([model.ub, np.full(K, np.inf)])[L.order]))
    out.append(f"k{NF - 1}")
    out.extend(map(str, np.cumsum(counts)[:-1].tolist()))
    names = list(map(str, range(NF)))
    entries = [f"{names[c]} {v}" for c, v in zip(cols.tolist(), _nums(vals), strict=True)]
    per_row = np.bincount(rows, minlength=n_rows).tolist()
    at = 0
    for r, n in enumerate(per_row):
        if n:
            out.append(f"J{r} {n}")
            out.extend(entries[at:at + n])
            at += n
    if ocols.size:
        out.append(f"G0 {ocols.size}")
        out.extend(f"{names[c]} {v}" for c, v in zip(ocols.tolist(), _nums(ocoef),
                                                     strict=True))
    return "\n".join(out) + "\n", L


def values(model: ArrayModel, L: Layout, x: np.ndarray) -> np.ndarray:
    """The (N + K,) values of a file's columns, model columns then epigraph columns, at the
    model's point ``x`` (N,): each epigraph at its term (tight), e_k = (R0_k x - r0_k)^2 for
    a square."""
    e = L.term_values(x) if L.epigraphs else np.zeros(0)
    return np.concatenate([np.asarray(x, float), e])


def objective(L: Layout, xe: np.ndarray, N: int) -> float:
    """The file's objective at its columns' values ``xe`` (N + K,): sum_k w_k e_k + linear'x +
    constant in the epigraph form, the terms themselves in the objective form."""
    x = xe[:N]
    lin = float(L.linear @ x + L.constant)
    if L.epigraphs:
        return float(L.w @ xe[N:]) + lin
    return float(L.w @ L.term_values(x)) + lin
