"""The vectorised builder: ``milp``, ``miqp_mccormick``, ``minlp_l1``, ``miqp_exact`` (here),
``qp_polish`` (:mod:`~bendbench.models.arrays_polish`) and ``minlp_cubic``
(:mod:`~bendbench.models.arrays_cubic`) straight from the instance arrays to sparse matrices,
then to highspy (``passModel``) and .nl / .mps / .lp files (``minlp_l1``'s rows hold
products, which :func:`bendbench.models.handover.with_products` adds to HiGHS's .mps and .lp;
``minlp_cubic``'s objective has cubic terms: .nl only).

Same models as the Pyomo modules (same variables, constraints and objective, checked by
``tests/test_arrays.py``), with no Python loop over pixels or edges: large grids build in a
fraction of a second where Pyomo takes minutes. Pyomo stays the reference.

Column layout (blocks, in this order; absent blocks are empty):

    alpha[n] beta[n] p1[m] p2[m] s[m] z[m] t[m] r[m] q[S] y[S] gamma[S] psi[n]

with n free pixels in row-major order (y, then x), m edges (right edges row-major, then up
edges, as :func:`bendbench.algorithms.polish.edge_lists`), S stroke pixels in the instance's
order; ``miqp_gauge`` (:mod:`~bendbench.models.arrays_gauge`) has p1, p2, z on its cycle edges
only (``ArrayModel.jump_edges``). Rows are ``lo <= A x <= hi``; the objective is
``0.5 x'Qx + c'x + offset`` (HiGHS's convention), Q symmetric.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.sparse as sp

from bendbench.algorithms.polish import edge_lists, pixel_index
from bendbench.ground.colmap import point_from_blocks
from bendbench.ground.energy import second_theta
from bendbench.ground.errors import FormatError
from bendbench.ground.instance import Instance
from bendbench.ground.options import Options, resolve
from bendbench.ground.solution import Solution

from .common import FORMULATIONS, get_formulation

PI = math.pi
#: The files it writes (.nl: :mod:`bendbench.models.nlfile`; .mps, .lp: HiGHS's writer).
FILE_FORMATS = ("nl", "mps", "lp")
BLOCK_ORDER = ("alpha", "beta", "p1", "p2", "s", "z", "t", "r", "q", "y", "gamma", "psi")
INTEGER_KINDS = {"p1": "binary", "q": "binary", "p2": "integer"}


@dataclass
class ArrayModel:
    """A model as arrays: columns in blocks, rows lo <= A x <= hi, objective 0.5 x'Qx + c'x +
    offset.

    Attributes:
        formulation, options, instance: what it models.
        blocks: kind -> (first column, count); kinds of BLOCK_ORDER.
        lb, ub: (N,) column bounds (+-inf for free).
        integer: (N,) bool, integrality.
        c: (N,) linear objective; Q: (N, N) symmetric CSR; offset: constant.
        A: (M, N) CSR; lo, hi: (M,) row bounds; row_blocks: constraint name -> (first, count).
        residuals: for the quadratic objectives, (R, r) with R (K, N) CSR and r (K,): the
            objective is sum_k (R_k x - r_k)^2 (weights folded in), one square per term of
            E_angle, plus ``linear``; None for the MILP.
        linear, linear_offset: with ``residuals``, the objective's terms beyond the squares,
            linear'x + linear_offset (``miqp_mccormick``'s 2 (s + t), a block subproblem's
            tilt, ``models/blocks.py``); None and 0 where the objective is the squares alone.
        products: bilinear terms of the rows, (row, a, b, coef) (each (P,)): row ``row``'s
            body is A x plus coef x_a x_b (``minlp_l1``'s p1 beta_i); None for the linear
            rows of every other formulation.
        polys: the objective's polynomial terms, (block, coef, cols, weight): monomial k is
            coef_k times the product of x over the columns cols[k] ((P, 3), -1 for none) and
            belongs to block block_k; block b adds weight_b times its monomials' sum
            (``minlp_cubic``'s edge terms (9), one block an edge); None elsewhere.
        squares: the same squares as ``residuals`` with their weights apart, (R0, r0, w):
            R0 (K, N) CSR, r0 and w (K,), the objective's squares sum_k w_k (R0_k x - r0_k)^2,
            each term of E_angle with its own weight (2 for an edge's, w_i for a stroke's,
            w_beta): what a file states (:mod:`bendbench.models.nlfile`); None with
            ``residuals``.
        jump_edges: (K,) the edges (in edge order) the blocks p1, p2, z are over, where not
            every edge (``miqp_gauge``'s cycle edges); None: every edge.
        gauge_free: alpha is in the forest gauge (``miqp_gauge``): a point maps back into
            the box (:func:`bendbench.ground.gauge.gauge_to_box`).
    """

    formulation: str
    options: dict[str, Any]
    instance: str
    blocks: dict[str, tuple[int, int]]
    lb: np.ndarray
    ub: np.ndarray
    integer: np.ndarray
    c: np.ndarray
    Q: sp.csr_matrix
    offset: float
    A: sp.csr_matrix
    lo: np.ndarray
    hi: np.ndarray
    row_blocks: dict[str, tuple[int, int]] = field(default_factory=dict)
    residuals: tuple[sp.csr_matrix, np.ndarray] | None = None
    linear: np.ndarray | None = None
    linear_offset: float = 0.0
    squares: tuple[sp.csr_matrix, np.ndarray, np.ndarray] | None = None
    products: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None = None
    polys: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None = None
    jump_edges: np.ndarray | None = None
    gauge_free: bool = False

    @property
    def n_cols(self) -> int:
        """Number of columns."""
        return int(self.lb.size)

    def objective(self, x: np.ndarray) -> float:
        """0.5 x'Qx + c'x + offset, plus the polynomial terms, at the (N,) point x."""
        out = float(0.5 * x @ (self.Q @ x) + self.c @ x + self.offset)
        if self.polys is not None:
            block, coef, cols, weight = self.polys
            out += float(weight @ block_sums(block, coef, cols, weight.size, x))
        return out

    def row_values(self, x: np.ndarray) -> np.ndarray:
        """The (M,) rows' bodies at the (N,) point x: A x plus the products."""
        ax = self.A @ x
        if self.products is not None:
            r, a, b, v = self.products
            np.add.at(ax, r, v * x[a] * x[b])
        return ax

    def row_pattern(self) -> sp.csr_matrix:
        """The (M, N) 0/1 pattern of the columns each row holds, products included."""
        A = sp.csr_matrix(self.A, copy=True)
        A.eliminate_zeros()
        r, a, b, _ = self.products if self.products is not None else ([],) * 4
        P = sp.csr_matrix((np.ones(2 * len(r)), (np.r_[r, r], np.r_[a, b])), shape=A.shape)
        return ((A != 0) + (P != 0)).astype(float).tocsr()

    def stats(self) -> dict[str, int]:
        """Counts as :func:`bendbench.models.common.model_stats` gives for the Pyomo model."""
        binary = sum(self.blocks.get(k, (0, 0))[1] for k, v in INTEGER_KINDS.items()
                     if v == "binary")
        integer = self.blocks.get("p2", (0, 0))[1]
        A = self.row_pattern()
        qc = self.Q.tocoo()
        used = np.zeros(self.n_cols, bool)
        used[qc.row[qc.data != 0]] = True
        used[np.flatnonzero(self.c)] = True
        if self.polys is not None:
            cols = self.polys[2]
            used[cols[cols >= 0]] = True
        return {"continuous": self.n_cols - binary - integer, "binary": binary,
                "integer": integer, "constraints": int(A.shape[0]), "nonzeros": int(A.nnz),
                "objective_vars": int(used.sum())}

    def block_over(self) -> dict[str, str]:
        """What a map says the blocks are over where it is not a kind's usual set (the jump
        blocks of a model with ``jump_edges``: the cycle edges)."""
        if self.jump_edges is None:
            return {}
        return {k: "cycle edges" for k in ("p1", "p2", "z") if k in self.blocks}

    def point(self, inst: Instance, x: np.ndarray,
              fixed_jumps: tuple[np.ndarray, np.ndarray] | None = None) -> Any:
        """alpha, beta (H, W, radians) and the unrounded jumps of the (N,) column vector x
        (:func:`bendbench.ground.colmap.point_from_blocks` with this model's jump edges and
        gauge)."""
        return point_from_blocks(inst, self.blocks, x, fixed_jumps, self.jump_edges,
                                 self.gauge_free)

    def map_meta(self, inst: Instance) -> dict[str, Any]:
        """The fields a column map of a file written from this model states about it."""
        return {"instance": inst.name, "formulation": self.formulation,
                "options": dict(self.options), "width": inst.width, "height": inst.height}


def block_sums(block: np.ndarray, coef: np.ndarray, cols: np.ndarray, B: int, x: np.ndarray
               ) -> np.ndarray:
    """(B,) the sums, block by block, of the monomials coef_k prod_j x[cols[k, j]] (each (P,);
    cols (P, 3), -1 for no factor) at the (N,) point x."""
    xe = np.append(np.asarray(x, float), 1.0)  # column -1 reads as the factor 1
    return np.bincount(block, weights=coef * np.prod(xe[cols], axis=1), minlength=B)


class _Layout:
    """Column blocks assigned in BLOCK_ORDER."""

    def __init__(self, sizes: dict[str, int], order: tuple[str, ...] = BLOCK_ORDER) -> None:
        self.blocks: dict[str, tuple[int, int]] = {}
        k = 0
        for kind in order:
            if sizes.get(kind):
                self.blocks[kind] = (k, sizes[kind])
                k += sizes[kind]
        self.N = k

    def col(self, kind: str, idx: np.ndarray | None = None) -> np.ndarray:
        f, n = self.blocks.get(kind, (self.N, 0))  # an empty block (no strokes): no columns
        return f + (np.arange(n) if idx is None else np.asarray(idx))


class _Rows:
    """Rows lo <= sum_k coef_k x[col_k] <= hi, appended a block at a time."""

    def __init__(self, N: int) -> None:
        self.N = N
        self.r: list[np.ndarray] = []
        self.c: list[np.ndarray] = []
        self.v: list[np.ndarray] = []
        self.lo: list[np.ndarray] = []
        self.hi: list[np.ndarray] = []
        self.count = 0
        self.blocks: dict[str, tuple[int, int]] = {}
        self.products: list[tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]] = []

    def add(self, name: str, terms: list[tuple[np.ndarray, np.ndarray | float]],
            lo: np.ndarray | float, hi: np.ndarray | float, k: int) -> None:
        """k rows; each term (columns (k,), coefficients) adds coef * x[col] to its row."""
        rows = self.count + np.arange(k)
        for cols, coef in terms:
            self.r.append(rows)
            self.c.append(np.asarray(cols))
            self.v.append(np.broadcast_to(np.asarray(coef, dtype=float), (k,)))
        self.lo.append(np.broadcast_to(np.asarray(lo, dtype=float), (k,)))
        self.hi.append(np.broadcast_to(np.asarray(hi, dtype=float), (k,)))
        self.blocks[name] = (self.count, k)
        self.count += k

    def extend(self, name: str, which: np.ndarray, cols: np.ndarray,
               coef: np.ndarray | float) -> None:
        """Add coef * x[cols] to the rows ``which`` (positions within block ``name``)."""
        first, _ = self.blocks[name]
        which = np.asarray(which)
        self.r.append(first + which)
        self.c.append(np.asarray(cols))
        self.v.append(np.broadcast_to(np.asarray(coef, dtype=float), which.shape))

    def product(self, name: str, a: np.ndarray, b: np.ndarray, coef: float) -> None:
        """Add coef * x[a] x[b] to each row of block ``name`` (a, b of its length)."""
        first, k = self.blocks[name]
        self.products.append((first + np.arange(k), np.asarray(a), np.asarray(b),
                              np.full(k, float(coef))))

    def bilinear(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None:
        """The products added, (row, a, b, coef), or None."""
        if not self.products:
            return None
        r, a, b, v = (np.concatenate(z) for z in zip(*self.products, strict=True))
        return r, a, b, v

    def matrix(self) -> tuple[sp.csr_matrix, np.ndarray, np.ndarray]:
        if not self.r:
            return sp.csr_matrix((0, self.N)), np.zeros(0), np.zeros(0)
        A = sp.csr_matrix((np.concatenate(self.v), (np.concatenate(self.r),
                                                    np.concatenate(self.c))),
                          shape=(self.count, self.N))
        A.sum_duplicates()
        return A, np.concatenate(self.lo), np.concatenate(self.hi)


def build(inst: Instance, formulation: str, solution: Solution | None = None,
          options: Mapping[str, Any] | None = None, **kw: Any) -> ArrayModel:
    """The array model of ``formulation`` (one whose :class:`~bendbench.models.common.
    Formulation` declares an ``arrays`` builder) on ``inst`` with ``options`` (or the keywords
    ``kw``; resolved here unless they already are); a fixed-jump model takes its jumps from
    ``solution`` (all 0 without one)."""
    f = get_formulation(formulation)
    if f.arrays is None:
        have = [g.name for g in FORMULATIONS.values() if g.arrays is not None]
        raise FormatError(f"the vectorised builder has {', '.join(have)}, not "
                          f"{formulation!r}", "--formulation")
    o = resolve(f.options, options if options is not None else kw,
                f"formulation {formulation}")
    return f.arrays(inst, formulation, solution, o)


def build_milp(inst: Instance, formulation: str, solution: Solution | None, o: Options
               ) -> ArrayModel:
    """``milp``: the 1-norm objective with its epigraph rows."""
    return _mip(inst, formulation, o, l1=True)


def build_miqp(inst: Instance, formulation: str, solution: Solution | None, o: Options
               ) -> ArrayModel:
    """``miqp_exact``: the squares of E_angle's residuals."""
    return _mip(inst, formulation, o, l1=False)


def build_mccormick(inst: Instance, formulation: str, solution: Solution | None, o: Options
                    ) -> ArrayModel:
    """``miqp_mccormick``: the 1-norm smoothness of ``milp`` (s, t with their rows) and the
    squared stroke and beta terms of ``miqp_exact``."""
    return _mip(inst, formulation, o, l1=True, l1_terms=False)


def build_minlp_l1(inst: Instance, formulation: str, solution: Solution | None, o: Options
                   ) -> ArrayModel:
    """``minlp_l1``: the 1-norm smoothness with the products p1 beta_i themselves in (16),
    (17) (no z), the stroke and beta terms squared or, ``fully_l1``, 1-norm."""
    return _mip(inst, formulation, o, l1=True, l1_terms=bool(o["fully_l1"]), bilinear=True)


def _mip(inst: Instance, formulation: str, o: Options, l1: bool, l1_terms: bool = True,
         bilinear: bool = False) -> ArrayModel:
    """``milp`` (``l1``: 1-norm smoothness with its epigraphs s, t; ``l1_terms``: the stroke
    and beta terms too, gamma and psi), ``miqp_mccormick`` (``l1`` without ``l1_terms``),
    ``minlp_l1`` (``bilinear``: p1 beta_i in the rows, no z) or ``miqp_exact`` (squares), the
    module doc's blocks."""
    n, S = inst.n_free, inst.n_strokes
    i, j, _ = edge_lists(inst, np.zeros((inst.height, inst.width - 1), int),
                         np.zeros((inst.height - 1, inst.width), int))
    m = i.size
    either = o["strokes"] == "either"
    L, lb, ub, integer = _mip_columns(n, m, S, o, l1, l1 and l1_terms, not bilinear)
    a_, b_ = L.col("alpha"), L.col("beta")
    p1, p2, z = L.col("p1"), L.col("p2"), L.col("z")
    rows = _Rows(L.N)
    inf = np.inf
    if o["jump_bounds"] == "tight":
        rows.add("jump_tight", [(p1, 1.0), (p2, 1.0)], 0.0, inf, m)
    ai, aj, bi, bj = a_[i], a_[j], b_[i], b_[j]
    # alpha residual r_a = a_i - a_j + pi/2 p1 + pi p2 ; beta residual r_b = b_i - 2 z - b_j
    ra = [(ai, 1.0), (aj, -1.0), (p1, PI / 2), (p2, PI)]
    rb = [(bi, 1.0), (z, -2.0), (bj, -1.0)]
    theta = inst.theta
    rs, sc = stroke_terms(inst, L, lb, ub, integer, either)
    if l1:
        s, t = L.col("s"), L.col("t")
        rows.add("c14", [(s, 1.0)] + [(c, -v) for c, v in ra], 0.0, inf, m)
        rows.add("c15", [(s, 1.0)] + ra, 0.0, inf, m)
    if bilinear:  # t >= +-((1 - 2 p1) beta_i - beta_j): rb without z, plus -+2 p1 beta_i
        rb = [(bi, 1.0), (bj, -1.0)]
    else:
        _mccormick_rows(rows, "mc", z, bi, p1, m, hull=o["mccormick"] == "hull")
    if l1:
        rows.add("c16", [(t, 1.0)] + [(c, -v) for c, v in rb], 0.0, inf, m)
        rows.add("c17", [(t, 1.0)] + rb, 0.0, inf, m)
    if bilinear:
        rows.product("c16", p1, bi, 2.0)
        rows.product("c17", p1, bi, -2.0)
    if either:
        _mccormick_rows(rows, "mq", L.col("y"), b_[sc], L.col("q"), S, hull=True)
    linear = None
    if l1 and l1_terms:
        c, Q, offset, residuals = _l1_objective(inst, L, rows, rs, theta)
    elif l1:  # 2 (s + t) and the squares of the strokes and beta terms
        c, Q, offset, residuals = _squares_objective(inst, L, [], [], rs, theta, 0)
        linear = np.zeros(L.N)
        linear[L.col("s")] = linear[L.col("t")] = 2.0
        c = c + linear
    else:
        c, Q, offset, residuals = _squares_objective(inst, L, ra, rb, rs, theta, m)
    A, lo, hi = rows.matrix()
    return ArrayModel(formulation, o, inst.name, L.blocks, lb, ub, integer, c, Q, offset, A,
                      lo, hi, rows.blocks, residuals[:2] if residuals else None,
                      linear=linear, squares=residuals[2] if residuals else None,
                      products=rows.bilinear())


def stroke_terms(inst: Instance, L: _Layout, lb: np.ndarray, ub: np.ndarray,
                 integer: np.ndarray, either: bool) -> tuple[list[Any], np.ndarray]:
    """The stroke residual's terms (columns, coefficients) alpha + beta, with the stroke
    choice (``either``) + q (pi/2 - (theta' - theta)) - 2 y, q made binary in ``lb``, ``ub``,
    ``integer``; and the stroke pixels' indices among the free pixels (S,)."""
    a_, b_ = L.col("alpha"), L.col("beta")
    sc = pixel_index(inst)[inst.stroke_y, inst.stroke_x]
    rs = [(a_[sc], 1.0), (b_[sc], 1.0)]
    if either:
        q, y = L.col("q"), L.col("y")
        lb[q], ub[q] = 0.0, 1.0
        integer[q] = True
        rs += [(q, PI / 2 - (second_theta(inst.theta) - inst.theta)), (y, -2.0)]
    return rs, sc


def _mip_columns(n: int, m: int, S: int, o: Options, l1: bool, l1_terms: bool,
                 with_z: bool = True) -> tuple[_Layout, np.ndarray, np.ndarray, np.ndarray]:
    """The columns of ``milp`` / ``miqp_mccormick`` / ``minlp_l1`` / ``miqp_exact`` on n free
    pixels, m edges, S stroke pixels (``l1``: s and t; ``l1_terms``: gamma and psi;
    ``with_z``: the products z): the layout, the box (1), (2), the jumps' bounds and
    integrality, and the bounds the McCormick rows imply on the products."""
    either = o["strokes"] == "either"
    L = _Layout({"alpha": n, "beta": n, "p1": m, "p2": m, "s": m if l1 else 0,
                 "z": m if with_z else 0,
                 "t": m if l1 else 0, "q": S if either else 0, "y": S if either else 0,
                 "gamma": S if l1_terms else 0, "psi": n if l1_terms else 0})
    N = L.N
    lb, ub = np.full(N, -np.inf), np.full(N, np.inf)
    integer = np.zeros(N, bool)
    a_, b_ = L.col("alpha"), L.col("beta")
    lb[a_], ub[a_] = 0.0, PI / 2
    lb[b_], ub[b_] = -PI / 4, PI / 4
    p1, p2, z = L.col("p1"), L.col("p2"), L.col("z")
    lb[p1], ub[p1] = 0.0, 1.0
    integer[p1] = integer[p2] = True
    if o["jump_bounds"] == "tight":
        lb[p2], ub[p2] = -1.0, 0.0
    # the products' bounds that their McCormick rows imply (models.common.add_mccormick)
    zq = np.concatenate([z, L.col("y")])
    lb[zq], ub[zq] = -PI / 4, PI / 4
    return L, lb, ub, integer


def _mccormick_rows(rows: _Rows, tag: str, z: np.ndarray, b: np.ndarray, p: np.ndarray,
                    count: int, hull: bool) -> None:
    """McCormick (26)-(29) for the products z = p b (p binary, b in [-pi/4, pi/4]), rows
    ``TAG26`` to ``TAG29``; ``hull``: (26) as the convex-hull facet z >= -(pi/4) p."""
    inf = np.inf
    if hull:
        rows.add(f"{tag}26", [(z, 1.0), (p, PI / 4)], 0.0, inf, count)
    else:
        rows.add(f"{tag}26", [(z, 1.0)], -PI / 4, inf, count)
    rows.add(f"{tag}27", [(z, 1.0), (b, -1.0), (p, PI / 4)], -inf, PI / 4, count)
    rows.add(f"{tag}28", [(z, 1.0), (p, -PI / 4)], -inf, 0.0, count)
    rows.add(f"{tag}29", [(z, 1.0), (b, -1.0), (p, -PI / 4)], -PI / 4, inf, count)


def _l1_objective(inst: Instance, L: _Layout, rows: _Rows, rs: list[Any], theta: np.ndarray
                  ) -> tuple[np.ndarray, sp.csr_matrix, float, None]:
    """The MILP's objective: sum 2 (s + t) + w gamma + w_beta psi, with the stroke and beta
    epigraph rows (22)-(25) added to ``rows``."""
    n, S, N, inf = inst.n_free, inst.n_strokes, L.N, np.inf
    b_, gamma, psi = L.col("beta"), L.col("gamma"), L.col("psi")
    # gamma >= +-(r_s - theta): gamma - r_s >= -theta, gamma + r_s >= theta
    rows.add("c22", [(gamma, 1.0)] + [(cc, -np.asarray(v)) for cc, v in rs], -theta, inf, S)
    rows.add("c23", [(gamma, 1.0)] + rs, theta, inf, S)
    rows.add("c24", [(psi, 1.0), (b_, -1.0)], 0.0, inf, n)
    rows.add("c25", [(psi, 1.0), (b_, 1.0)], 0.0, inf, n)
    c = np.zeros(N)
    c[L.col("s")] = 2.0
    c[L.col("t")] = 2.0
    c[gamma] = inst.weight
    c[psi] = inst.w_beta
    return c, sp.csr_matrix((N, N)), 0.0, None


def _squares_objective(inst: Instance, L: _Layout, ra: list[Any], rb: list[Any],
                       rs: list[Any], theta: np.ndarray, m: int
                       ) -> tuple[np.ndarray, sp.csr_matrix, float, Any]:
    """The MIQP's objective 0.5 x'Qx + c'x + offset = ||R x - r||^2: 2 r_a^2 + 2 r_b^2 per
    edge, w (r_s - theta)^2 per stroke, w_beta b^2; with the residual rows (R, r) and the
    squares apart from their weights (R0, r0, w)."""
    n, S, N = inst.n_free, inst.n_strokes, L.N
    b_ = L.col("beta")
    R = _Rows(N)
    if m:
        R.add("alpha", ra, 0.0, 0.0, m)
        R.add("beta", rb, 0.0, 0.0, m)
    R.add("strokes", rs, theta, theta, S)
    R.add("w_beta", [(b_, 1.0)], 0.0, 0.0, n)
    R0, r0, _ = R.matrix()
    return _weighted(R0, r0, square_weights(inst, m))


def square_weights(inst: Instance, m: int) -> np.ndarray:
    """The weights of E_angle's squares in the builders' row order (2m + S + n,): 2 for each
    of an edge's two, w_i for a stroke's, w_beta for a pixel's beta."""
    return np.concatenate([np.full(2 * m, 2.0), np.broadcast_to(inst.weight, (inst.n_strokes,)),
                           np.full(inst.n_free, float(inst.w_beta))])


def _weighted(R0: sp.csr_matrix, r0: np.ndarray, w: np.ndarray
              ) -> tuple[np.ndarray, sp.csr_matrix, float, Any]:
    """The objective sum_k w_k (R0_k x - r0_k)^2 as 0.5 x'Qx + c'x + offset, with its residual
    rows R = sqrt(w) R0, r = sqrt(w) r0 and the squares (R0, r0, w) themselves."""
    sw = np.sqrt(w)
    Rm = sp.diags(sw) @ R0
    r = sw * r0
    Q = (2.0 * (Rm.T @ Rm)).tocsr()
    c = -2.0 * (Rm.T @ r)
    return c, Q, float(r @ r), (Rm.tocsr(), np.asarray(r), (R0.tocsr(), np.asarray(r0),
                                                             np.asarray(w, dtype=float)))
