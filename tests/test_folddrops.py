"""The fold without sets of edges beyond DENSE_MAX (:meth:`FoldDrops._windowed`): A^-1 bounded
from above around each set by the matrix of a window of its own edges and strokes."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components
from test_bounds import certified_instance

from bendbench.algorithms import singularities as sg
from bendbench.ground.gauge import edge_ends
from bendbench.ground.instance import Instance
from bendbench.instances import generate
from conftest import tiny


def _masked() -> Instance:
    """spiral-12 with a column of holes cutting off a part without strokes, and corners whose
    faces cut a pixel off."""
    inst = generate("spiral", 12, 12, seed=1)
    mask = np.ones((12, 12), bool)
    mask[:, 9] = False
    mask[0, 0] = mask[11, 0] = False
    keep = mask[inst.stroke_y, inst.stroke_x]
    return tiny(12, 12, [(int(x), int(y), float(t), float(w)) for x, y, t, w in
                         zip(inst.stroke_x[keep], inst.stroke_y[keep], inst.theta[keep],
                             inst.weight[keep], strict=True)], mask=mask, name="masked")


CASES = [certified_instance("spiral-10-s1"), generate("ellipse", 16, 16, seed=1), _masked()]


@pytest.mark.parametrize("inst", CASES, ids=lambda i: i.name)
def test_the_windows_bound_the_fold_without_every_face_from_below(
        inst: Instance, monkeypatch: pytest.MonkeyPatch) -> None:
    """Windows smaller than the grid (margin 2, tiles of 3): every face's bound at most the
    fold solved again without its edges, within 0.05 of it at margin 2 and at 6, the median
    within 1e-3 at 6 (a narrow strip's far part lies outside its windows); the
    faces left NaN (the caller solves them again) are those whose edges cut the grid apart."""
    F = sg.faces(inst)
    i, j = edge_ends(inst)

    def parts(without: np.ndarray) -> int:
        e = ~np.isin(np.arange(i.size), without)
        graph = sp.coo_matrix((np.ones(int(e.sum())), (i[e], j[e])),
                              shape=(inst.n_free, inst.n_free))
        return connected_components(graph, directed=False)[0]

    exact = np.array([sg.fold_bound(inst, edge_weight=np.where(
        np.isin(np.arange(inst.n_edges), f), 0.0, 1.0)).bound for f in F])
    drops = sg.FoldDrops(inst)
    for margin, close in ((2, 0.05), (6, 1e-3)):  # close: the median gap
        monkeypatch.setattr(sg, "WINDOW_MARGIN", margin)
        monkeypatch.setattr(sg, "WINDOW_TILE", 3)
        got = drops._windowed(F)
        ok = ~np.isnan(got)
        assert all(parts(F[k]) > parts(F[:0]) for k in np.flatnonzero(~ok))
        assert (got[ok] <= exact[ok]).all()
        assert (got[ok] >= exact[ok] - 0.05).all()
        assert np.median(exact[ok] - got[ok]) <= close


def test_beyond_dense_max_b_sing_takes_the_windows(monkeypatch: pytest.MonkeyPatch) -> None:
    """With DENSE_MAX below the grid, B_sing comes from the windows and the cut-off faces'
    solves: at most the one-solve-per-face B_sing and within 1e-4 of it."""
    for inst in CASES:
        slow = sg.singular_bound_by_faces(inst)
        monkeypatch.setattr(sg, "DENSE_MAX", 20)
        monkeypatch.setattr(sg, "WINDOW_MARGIN", 3)
        fast = sg.singular_bound(inst)
        monkeypatch.undo()
        assert slow - 1e-4 <= fast <= slow


def test_a_window_that_keeps_the_edges_leaving_it_is_caught(
        monkeypatch: pytest.MonkeyPatch) -> None:
    """A_W taken as the principal block of A (the edges leaving W kept on its diagonal) is
    smaller than A^-1 there, not larger: some face's bound then lies above its fold solved
    again, which the test above would catch."""
    inst = generate("ellipse", 16, 16, seed=1)
    i, j = edge_ends(inst)
    n, m = inst.n_free, i.size
    s = sg.pixel_index(inst)[inst.stroke_y, inst.stroke_x]
    A = sp.coo_matrix((np.concatenate([np.ones(2 * m), -np.ones(2 * m)]),
                       (np.concatenate([i, j, i, j]), np.concatenate([i, j, j, i]))),
                      shape=(n, n)).toarray()
    np.add.at(A, (s, s), inst.weight)

    def principal(P: np.ndarray, i: np.ndarray, j: np.ndarray, s: np.ndarray,
                  weight: np.ndarray, Q: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
        X = np.linalg.inv(A[np.ix_(P, P)])
        at = np.searchsorted(P, Q)
        where = np.full(n, -1, dtype=np.int64)
        where[Q] = np.arange(Q.size)
        return X[np.ix_(at, at)], where

    F = sg.faces(inst)
    exact = sg.FoldDrops(inst).without(F)
    monkeypatch.setattr(sg, "WINDOW_MARGIN", 2)
    monkeypatch.setattr(sg, "_window_inverse", principal)
    got = sg.FoldDrops(inst)._windowed(F)
    assert np.nanmax(got - exact) > 1e-6


@pytest.mark.parametrize("inst", [*CASES, certified_instance("ellipse-8-s1")],
                         ids=lambda i: i.name)
def test_the_row_blocks_are_the_dense_inverse_s(inst: Instance) -> None:
    """A^-1 within rows and between neighbouring rows by the row sweeps equals the dense
    inverse there (within 1e-12), on full grids and on one with a column of holes; a pair two
    rows apart is left to the dense inverse, and the drops of rings (sets over more rows)
    come from it."""
    drops = sg.FoldDrops(inst)
    if not drops.dense:
        pytest.skip("a part without a stroke: no inverse")
    G = np.linalg.inv(drops._A)
    rows = np.nonzero(inst.mask)[0]
    p, q = np.meshgrid(np.arange(inst.n_free), np.arange(inst.n_free), indexing="ij")
    near = np.abs(rows[p] - rows[q]) <= 1
    got = drops._rows.at(p[near], q[near])
    assert got is not None
    assert np.abs(got - G[p[near], q[near]]).max() <= 1e-12 * np.abs(G).max()
    assert drops._rows.at(np.array([0]), np.array([inst.n_free - 1])) is None
    from bendbench.algorithms.faceindex import ring_edges
    ring = ring_edges(inst, sg.faces(inst).shape[0] // 2, 1)
    if ring is not None:
        drops.without(ring[None])
        assert drops._G is not None
