"""Sparse symmetric positive definite solves, and exact face steps of a box QP.

Backends, chosen at run time (:func:`backend`):

- ``cholmod``: SuiteSparse's CHOLMOD (supernodal Cholesky) through ``cvxopt`` (the optional
  extra ``fast``; cvxopt is GPL-3, an optional dependency of this MIT project, not bundled).
  The pattern's symbolic analysis is kept, so a matrix of the same pattern is refactored
  numerically only.
- ``superlu``: scipy's SuperLU in symmetric mode (always present).

``auto`` takes ``cholmod`` when cvxopt imports, else ``superlu`` (``benchmarks/linsolve.py``
times both on the sketches' polish systems).

:class:`FaceFactor` gives GPCG (:func:`bendbench.algorithms.polish.gpcg`) exact Newton steps
on its faces from one symbolic analysis.
"""

from __future__ import annotations

import importlib.util
from typing import Any

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import splu

BACKENDS = ("auto", "cholmod", "superlu")
#: Diagonal shift relative to the largest diagonal entry: a part of the grid without strokes
#: has a free rotation (a singular alpha block); the shift picks the least-norm step there.
SHIFT = 1e-12


def cholmod_available() -> bool:
    """Whether CHOLMOD (through cvxopt) can be imported."""
    return importlib.util.find_spec("cvxopt") is not None


def backend(name: str = "auto") -> str:
    """The backend ``name`` resolves to here (``auto``: cholmod if available, else superlu);
    ValueError for an unknown name or an unavailable backend."""
    if name not in BACKENDS:
        raise ValueError(f"linear solver must be one of {', '.join(BACKENDS)}, got {name!r}")
    if name == "auto":
        return "cholmod" if cholmod_available() else "superlu"
    if name == "cholmod" and not cholmod_available():
        raise ValueError("linear solver cholmod needs cvxopt (pip install 'bendbench[fast]')")
    return name


class Factor:
    """A factorisation of a symmetric positive definite sparse matrix A (N, N), shifted by
    ``shift`` (SHIFT by default; 0: unshifted, an ArithmeticError or RuntimeError if A is not
    positive definite) times its largest diagonal entry; :meth:`refactor` takes a matrix of
    the same pattern, explicit zeros included (numeric refactorisation only, with CHOLMOD)."""

    def __init__(self, A: sp.spmatrix, name: str = "auto", shift: float = SHIFT) -> None:
        self.backend = backend(name)
        self.shift = shift
        self._symbolic: Any = None
        self._numeric: Any = None
        self._plan: tuple[Any, ...] | None = None
        self.refactor(A)

    def _lower_plan(self, A: sp.csr_matrix) -> tuple[Any, ...]:
        """Where A's lower triangle and diagonal go in CHOLMOD's input, and the diagonal
        entries missing from A's pattern (appended): built once per pattern."""
        import cvxopt

        n = A.shape[0]
        rows = np.repeat(np.arange(n, dtype=A.indices.dtype), np.diff(A.indptr))
        low = np.flatnonzero(rows >= A.indices).astype(A.indices.dtype)
        on = rows[low] == A.indices[low]
        has = np.zeros(n, dtype=bool)
        has[rows[low][on]] = True
        missing = np.flatnonzero(~has)
        I = np.concatenate([rows[low], missing])
        J = np.concatenate([A.indices[low], missing])
        order = np.lexsort((I, J))  # CHOLMOD's compressed-column order: M.V is written in it
        M = cvxopt.spmatrix(cvxopt.matrix(np.ones(I.size)), cvxopt.matrix(I[order].astype(int)),
                            cvxopt.matrix(J[order].astype(int)), (n, n))
        del rows, I, J
        order = order.astype(low.dtype)
        return A.indptr.copy(), A.indices.copy(), low, on, missing.size, order, M

    def refactor(self, A: sp.spmatrix) -> None:
        """Factor A (the pattern of the first matrix, explicit zeros included). The whole
        diagonal joins the pattern, shifted: a zero diagonal entry is a variable without any
        term, which the shift gives a zero step."""
        A = sp.csr_matrix(A)
        if not A.has_canonical_format:
            A = A.copy()
            A.sum_duplicates()
        n = A.shape[0]
        if self.backend == "superlu":
            coo = A.tocoo()
            on = coo.row == coo.col
            shift = self.shift * max(float(coo.data[on].max(initial=0.0)), 1.0)
            full = np.arange(n)
            csc = sp.csc_matrix((np.concatenate([coo.data, np.full(n, shift)]),
                                 (np.concatenate([coo.row, full]),
                                  np.concatenate([coo.col, full]))), shape=A.shape)
            self._numeric = splu(csc, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                                 options={"SymmetricMode": True})
            return
        import cvxopt
        import cvxopt.cholmod as cholmod

        plan = self._plan
        if plan is None or not (np.array_equal(plan[0], A.indptr)
                                and np.array_equal(plan[1], A.indices)):
            if self._symbolic is not None:
                raise ValueError("Factor.refactor: the matrix's pattern changed")
            plan = self._plan = self._lower_plan(A)
        _, _, low, on, n_missing, order, M = plan
        data = np.asarray(A.data, dtype=float)[low]
        shift = self.shift * max(float(data[on].max(initial=0.0)), 1.0)
        data[on] += shift
        M.V = cvxopt.matrix(np.concatenate([data, np.full(n_missing, shift)])[order])
        if self._symbolic is None:
            cholmod.options["supernodal"] = 2
            self._symbolic = cholmod.symbolic(M, uplo="L")
        cholmod.numeric(M, self._symbolic)
        self._numeric = self._symbolic

    def solve(self, b: np.ndarray) -> np.ndarray:
        """A^-1 b, shape (N,)."""
        if self.backend == "superlu":
            return self._numeric.solve(np.asarray(b, dtype=float))
        import cvxopt
        import cvxopt.cholmod as cholmod

        B = cvxopt.matrix(np.array(b, dtype=float))
        cholmod.solve(self._numeric, B)
        return np.array(B).ravel()


def spd_solve(A: sp.spmatrix, b: np.ndarray, name: str = "auto") -> np.ndarray:
    """x with A x = b for a symmetric positive (semi)definite A (N, N), b (N,) (one
    factorisation, shifted as :class:`Factor`)."""
    return Factor(A, name).solve(b)


class FaceFactor:
    """Exact face steps Q_FF d = r of a box QP (F the free variables, a boolean mask) from
    one factorisation pattern: the *pinned* matrix (Q with the rows and columns of the fixed
    variables replaced by the identity) has Q's pattern whatever the face, so a new face is
    a numeric refactorisation only (CHOLMOD keeps its symbolic analysis). Q (N, N), CSR: its
    values are copied (later changes to them are not seen, :meth:`set_values` takes new
    ones), its index arrays shared."""

    def __init__(self, Q: sp.spmatrix, name: str = "auto") -> None:
        Q = sp.csr_matrix(Q)
        if not Q.has_sorted_indices:
            Q = Q.copy()
            Q.sort_indices()
        # the values are copied, the index arrays shared (nothing rewrites them in place)
        self.Q = sp.csr_matrix((np.array(Q.data, dtype=float), Q.indices, Q.indptr),
                               shape=Q.shape)
        Q = self.Q
        self.name = backend(name)
        n = Q.shape[0]
        self._rows = np.repeat(np.arange(n, dtype=Q.indices.dtype), np.diff(Q.indptr))
        self._diag = self._rows == Q.indices
        self._factor: Factor | None = None
        self._free: np.ndarray | None = None
        self.factorisations = 0

    def same_pattern(self, Q: sp.csr_matrix) -> bool:
        """Whether Q (CSR, sorted indices) has this factor's pattern, explicit zeros included."""
        return (Q.shape == self.Q.shape and np.array_equal(Q.indptr, self.Q.indptr)
                and np.array_equal(Q.indices, self.Q.indices))

    def set_values(self, Q: sp.csr_matrix) -> None:
        """Take the values of Q, a matrix of this factor's pattern (:meth:`same_pattern`): the
        next face is refactored numerically from them, the symbolic analysis kept."""
        if not self.same_pattern(Q):
            raise ValueError("FaceFactor.set_values: the matrix's pattern changed")
        self.Q = sp.csr_matrix((np.array(Q.data, dtype=float), self.Q.indices, self.Q.indptr),
                               shape=self.Q.shape)
        self._free = None

    def solve(self, free: np.ndarray, rhs: np.ndarray) -> np.ndarray:
        """d_F with Q_FF d_F = rhs (``free`` a boolean mask (N,), ``rhs`` (|F|,))."""
        if self._free is None or not np.array_equal(free, self._free):
            Q = self.Q
            keep = free[self._rows] & free[Q.indices]
            data = np.where(keep, Q.data, np.where(self._diag, 1.0, 0.0))
            pinned = sp.csr_matrix((data, Q.indices, Q.indptr), shape=Q.shape)
            if self._factor is None:
                self._factor = Factor(pinned, self.name)
            else:
                self._factor.refactor(pinned)
            self._free = free.copy()
            self.factorisations += 1
        full = np.zeros(free.size)
        full[free] = rhs
        return self._factor.solve(full)[free]  # type: ignore[union-attr]
