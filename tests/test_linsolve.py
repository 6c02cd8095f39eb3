"""The sparse SPD solves behind the polish and greedy's exact solves: every backend agrees
with a dense solve, refactors a new matrix of the same pattern, and handles a variable
without terms and a singular (free-rotation) block."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp

from bendbench.algorithms import linsolve as ls

BACKENDS = ["superlu", pytest.param("cholmod", marks=pytest.mark.skipif(
    not ls.cholmod_available(), reason="cvxopt (CHOLMOD) is not installed"))]


def _laplacian(n: int, anchor: float) -> sp.csr_matrix:
    """A path Laplacian plus ``anchor`` on the first diagonal entry."""
    main = np.full(n, 2.0)
    main[[0, -1]] = 1.0
    L = sp.diags([main, -np.ones(n - 1), -np.ones(n - 1)], [0, 1, -1]).tolil()
    L[0, 0] += anchor
    return L.tocsr()


@pytest.mark.parametrize("name", BACKENDS)
def test_factor_matches_a_dense_solve_and_refactors(name: str) -> None:
    rng = np.random.default_rng(0)
    A = _laplacian(50, 1.0)
    b = rng.normal(size=50)
    f = ls.Factor(A, name)
    assert f.backend == name
    assert np.allclose(f.solve(b), np.linalg.solve(A.toarray(), b), rtol=1e-8, atol=1e-8)
    B = _laplacian(50, 3.0) * 2.0  # same pattern, other values
    f.refactor(B)
    assert np.allclose(f.solve(b), np.linalg.solve(B.toarray(), b), rtol=1e-8, atol=1e-8)


@pytest.mark.parametrize("name", BACKENDS)
def test_a_variable_without_terms_gets_a_zero_step(name: str) -> None:
    """A zero row and column (an alpha with no term at all) is not in the matrix's pattern;
    its step is 0 and the rest is the solve without it."""
    A = sp.block_diag([_laplacian(5, 1.0), sp.csr_matrix((1, 1))]).tocsr()
    A.eliminate_zeros()
    b = np.array([1.0, 0, 0, 0, 2.0, 0.0])
    x = ls.spd_solve(A, b, name)
    assert x[5] == 0.0
    assert np.allclose(x[:5], np.linalg.solve(_laplacian(5, 1.0).toarray(), b[:5]))


@pytest.mark.parametrize("name", BACKENDS)
def test_a_singular_block_is_solved_on_its_range(name: str) -> None:
    """A Laplacian without anchor (a part without strokes: a free rotation) and a right side
    in its range: the shifted solve satisfies A x = b."""
    A = _laplacian(30, 0.0)
    rng = np.random.default_rng(1)
    b = rng.normal(size=30)
    b -= b.mean()
    x = ls.spd_solve(A, b, name)
    assert np.allclose(A @ x, b, atol=1e-6)


def test_unknown_and_unavailable_backends_are_refused(monkeypatch: pytest.MonkeyPatch) -> None:
    with pytest.raises(ValueError, match="must be one of"):
        ls.backend("mumps")
    monkeypatch.setattr(ls, "cholmod_available", lambda: False)
    assert ls.backend("auto") == "superlu"
    with pytest.raises(ValueError, match="cvxopt"):
        ls.backend("cholmod")


@pytest.mark.parametrize("name", BACKENDS)
def test_face_factor_solves_each_face_and_refactors_only_on_a_new_face(name: str) -> None:
    """Q_FF d = r for three faces of a 2D grid Laplacian (anchored), against dense solves;
    the same face twice is one factorisation."""
    L1 = _laplacian(8, 0.5)
    Q = (sp.kron(L1, sp.identity(8)) + sp.kron(sp.identity(8), L1)).tocsr()
    rng = np.random.default_rng(2)
    ff = ls.FaceFactor(Q, name)
    dense = Q.toarray()
    faces = [np.ones(64, bool), rng.random(64) < 0.7, rng.random(64) < 0.4]
    for free in faces + [faces[-1]]:
        r = rng.normal(size=int(free.sum()))
        d = ff.solve(free, r)
        assert np.allclose(d, np.linalg.solve(dense[np.ix_(free, free)], r), atol=1e-8)
    assert ff.factorisations == 3


@pytest.mark.parametrize("name", BACKENDS)
def test_face_factor_takes_new_values_of_its_pattern(name: str) -> None:
    """After set_values the faces solve the new matrix (against dense solves); a matrix of
    another pattern is refused."""
    L1 = _laplacian(6, 0.5)
    Q = (sp.kron(L1, sp.identity(6)) + sp.kron(sp.identity(6), L1)).tocsr()
    Q.sort_indices()
    rng = np.random.default_rng(3)
    ff = ls.FaceFactor(Q, name)
    free = rng.random(36) < 0.8
    r = rng.normal(size=int(free.sum()))
    ff.solve(free, r)
    Q2 = Q.copy()
    Q2.data = Q2.data * (1.0 + rng.random(Q2.data.size))  # same pattern, other values
    Q2 = ((Q2 + Q2.T) * 0.5 + sp.identity(36) * 4.0).tocsr()
    Q2.sort_indices()
    assert ff.same_pattern(Q2)
    ff.set_values(Q2)
    d = ff.solve(free, r)
    assert np.allclose(d, np.linalg.solve(Q2.toarray()[np.ix_(free, free)], r), atol=1e-8)
    assert ff.factorisations == 2
    other = sp.identity(36, format="csr")
    assert not ff.same_pattern(other)
    with pytest.raises(ValueError, match="pattern"):
        ff.set_values(other)
