"""Faces of the grid and what a singular one costs: B_sing, a bound of E_angle at every point
with a singular face.

With r_e = alpha_i - alpha_j + pi/2 p_e the residual of edge e = (i, j), the residuals of a
unit face, taken around it, sum to pi/2 times an integer k_f (the alphas telescope): its index
in quarter turns. A face with k_f != 0 has |sum r_e| >= pi/2 over its four edges, so
sum r_e^2 >= pi^2 / 16 (Cauchy-Schwarz), and as each edge term (4) is at least 2 r_e^2, its
four edge terms sum to at least pi^2 / 8. The fold bound without those four edges
(:func:`~bendbench.algorithms.foldbound.fold_bound`, edge weights 0 there) bounds the rest of
E_angle, so every point with a singular face has

    E_angle >= B_sing = pi^2 / 8 + min over faces f of fold bound without f's edges.

On a grid without holes the points without one lift to real angles
(:mod:`bendbench.algorithms.liftbound`), whose least energy R_0 completes the bound:
min E_angle >= min(B_sing, R_0).
"""

from __future__ import annotations

import math

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components
from scipy.sparse.linalg import splu

from bendbench.ground.gauge import edge_ends
from bendbench.ground.instance import Instance

from .foldbound import fold_bound
from .polish import pixel_index

HALF_PI = math.pi / 2
#: The least edge energy of a singular face (module doc).
FACE_COST = math.pi ** 2 / 8


def faces(inst: Instance) -> np.ndarray:
    """(F, 4) the edge indices (:func:`~bendbench.ground.gauge.edge_ends`' order) of every
    unit square of free pixels: right (y, x), right (y+1, x), up (y, x), up (y, x+1)."""
    H, W = inst.height, inst.width
    rid = np.full((H, W), -1, dtype=np.int64)
    uid = np.full((H, W), -1, dtype=np.int64)
    ey, ex = np.nonzero(inst.right_edges)
    fy, fx = np.nonzero(inst.up_edges)
    rid[ey, ex] = np.arange(ey.size)
    uid[fy, fx] = ey.size + np.arange(fy.size)
    f = np.stack([rid[:-1, :-1], rid[1:, :-1], uid[:-1, :-1], uid[:-1, 1:]], axis=-1)
    f = f.reshape(-1, 4)
    return f[(f >= 0).all(axis=1)]


def face_indices(inst: Instance, alpha: np.ndarray, p_right: np.ndarray, p_up: np.ndarray
                 ) -> np.ndarray:
    """(F,) the index k_f of every unit face (:func:`faces`' order) of a point (alpha, p_right,
    p_up as in :func:`~bendbench.ground.energy.energy`), in quarter turns: the residuals
    around the face over pi/2, rounded (they sum to a multiple of pi/2 up to round-off)."""
    i, j = edge_ends(inst)
    ey, ex = np.nonzero(inst.right_edges)
    fy, fx = np.nonzero(inst.up_edges)
    p = np.concatenate([np.asarray(p_right)[ey, ex], np.asarray(p_up)[fy, fx]])
    a = np.asarray(alpha)[inst.mask]
    r = a[i] - a[j] + HALF_PI * p
    F = faces(inst)
    k = (r[F[:, 0]] + r[F[:, 3]] - r[F[:, 1]] - r[F[:, 2]]) / HALF_PI
    return np.rint(k).astype(np.int64)


def without_holes(inst: Instance) -> bool:
    """Whether the unit faces span every cycle of the free pixels' grid graph (no holes):
    V - E + F equals the number of its connected parts."""
    i, j = edge_ends(inst)
    n = inst.n_free
    graph = sp.coo_matrix((np.ones(i.size), (i, j)), shape=(n, n))
    parts, _ = connected_components(graph, directed=False)
    return n - i.size + faces(inst).shape[0] == parts


#: The most free pixels :func:`singular_bound` inverts the fold's matrix for (dense).
DENSE_MAX = 4096


def singular_bound_by_faces(inst: Instance) -> float:
    """B_sing of the module doc, one fold solve per face (inf on a grid without faces)."""
    low = math.inf
    for f in faces(inst):
        w = np.ones(inst.n_edges)
        w[f] = 0.0
        low = min(low, fold_bound(inst, edge_weight=w).bound)
    return FACE_COST + low


def singular_bound(inst: Instance, drops: FoldDrops | NoFold | None = None) -> float:
    """B_sing of the module doc (inf on a grid without faces): FACE_COST plus the least of
    :func:`face_folds` (from ``drops``, made here if not given)."""
    folds = face_folds(inst, drops)
    return FACE_COST + max(float(folds.min()), 0.0) if folds.size else math.inf


def face_folds(inst: Instance, drops: FoldDrops | NoFold | None = None) -> np.ndarray:
    """(F,) for every face (:func:`faces`' order) a lower bound of the fold bound without its
    four edges (:meth:`FoldDrops.without`)."""
    return (drops or FoldDrops(inst)).without(faces(inst))


class NoFold:
    """Stands for :class:`FoldDrops` where the fold does not bound the energy (the stroke
    rule "either", whose strokes may follow the second direction, which the fold leaves out):
    the bound 0 of the rest of a point's energy, a sum of squares, without any edges."""

    def __init__(self, inst: Instance) -> None:
        self.inst = inst

    def without(self, sets: np.ndarray) -> np.ndarray:
        """(K,) zeros, one for every row of ``sets`` (K, r)."""
        return np.zeros(len(sets))


#: Sets of edges :meth:`FoldDrops.without` takes at a time (memory: CHUNK x (2r)^2 floats).
CHUNK = 20000
#: Beyond DENSE_MAX: the pixels of margin around a tile's sets in the window whose fold
#: matrix bounds A^-1 there (:meth:`FoldDrops._windowed`), and the side of a tile (sets are
#: grouped by the corner of their box, one window factorised per tile).
WINDOW_MARGIN = 12
WINDOW_TILE = 8


class FoldDrops:
    """The fold bound without sets of edges, from one fold solve and one inverse of its matrix
    (made once, for every set asked of :meth:`without`): its blocks within and between
    neighbouring rows, enough for sets of edges in two rows (faces), and the dense inverse for
    any other set."""

    def __init__(self, inst: Instance) -> None:
        self.inst = inst
        n = inst.n_free
        self.i, self.j = i, j = edge_ends(inst)
        s = pixel_index(inst)[inst.stroke_y, inst.stroke_x]
        graph = sp.coo_matrix((np.ones(i.size), (i, j)), shape=(n, n))
        _, comp = connected_components(graph, directed=False)
        self.keep = np.isin(comp, comp[s[inst.weight > 0]])  # (n,) parts with a stroke
        self.fb = fold_bound(inst) if n > DENSE_MAX or self.keep.all() else None
        self.dense = n <= DENSE_MAX and bool(self.keep.all())
        self._G: np.ndarray | None = None
        if self.dense:
            m = i.size
            A = np.zeros((n, n))
            np.add.at(A, (np.concatenate([i, j, i, j]), np.concatenate([i, j, j, i])),
                      np.concatenate([np.ones(m), np.ones(m), -np.ones(m), -np.ones(m)]))
            np.add.at(A, (s, s), inst.weight)
            self._A = A
            self._rows = RowInverse(A, np.nonzero(inst.mask)[0])

    def _inverse_at(self, ends: np.ndarray) -> np.ndarray:
        """(K, q, q) A^-1 at every pair of the pixels ``ends`` (K, q): from its blocks within
        and between neighbouring rows (:class:`RowInverse`) where the pixels lie in two
        neighbouring rows, else from the dense inverse (made once, when first needed)."""
        got = self._rows.at(ends[:, :, None], ends[:, None, :])
        if got is not None:
            return got
        if self._G is None:
            self._G = np.linalg.inv(self._A)
        return self._G[ends[:, :, None], ends[:, None, :]]

    def without(self, sets: np.ndarray) -> np.ndarray:
        """(K,) for every row of ``sets`` (K, r) (edge indices, -1 for none) a lower bound of
        the fold bound without those edges. Leaving edges D (r x n, rows e_i - e_j) out of the
        fold's matrix A (Q(tau) = tau'A tau - 2 b'tau + c) lowers its minimum by
        d'(I - D A^-1 D')^-1 d, d = D tau* (Woodbury), the drop raised by 1e-9 of it and 1e-12
        against round-off. A set whose removal leaves I - D A^-1 D' nearly singular (it cuts
        a pixel off) has its fold solved again, and so has every set on a grid of at most
        DENSE_MAX free pixels with parts without a stroke. Beyond DENSE_MAX, A^-1 is bounded
        from above around each set instead (:meth:`_windowed`)."""
        sets = np.asarray(sets, dtype=np.int64).reshape(len(sets), -1)
        i, j = self.i, self.j
        out = np.full(len(sets), np.nan)
        if not self.dense and self.inst.n_free > DENSE_MAX and len(sets):
            out = self._windowed(sets)
        if self.dense and len(sets):
            r = sets.shape[1]
            D = _differences(r)
            for lo in range(0, len(sets), CHUNK):
                e = sets[lo:lo + CHUNK]
                # an absent edge: both ends on pixel 0, a zero row of D
                ends = np.stack([np.where(e >= 0, i[e], 0), np.where(e >= 0, j[e], 0)],
                                axis=-1).reshape(len(e), 2 * r)
                out[lo:lo + CHUNK] = _less_drops(self.fb.bound, np.broadcast_to(
                    D, (len(e), r, 2 * r)), self._inverse_at(ends), self.fb.tau[ends])
        for k in np.flatnonzero(np.isnan(out)):  # a pixel cut off, say: that fold solved again
            w = np.ones(self.inst.n_edges)
            w[sets[k][sets[k] >= 0]] = 0.0
            out[k] = fold_bound(self.inst, edge_weight=w).bound
        return out

    def _windowed(self, sets: np.ndarray) -> np.ndarray:
        """(K,) :meth:`without`'s bound for every row of ``sets`` (K, r) without A^-1 (NaN
        where this cannot bound it). A set in the parts without a stroke leaves the fold as it
        is. For a set in the parts with one, let W be those parts' pixels within WINDOW_MARGIN
        of its tile's sets and A_W the fold's matrix of W's own edges and strokes: A is A_W
        plus the rest's matrix plus the Laplacian of the edges leaving W (each >= 0), so for
        every v, v'D A^-1 D'v = max_x 2 v'Dx - x'Ax <= max over x on W of the same with A_W,
        which is v'D A_W^+ D'v (D'v sums to 0 on each part of W, and a part of W without a
        stroke, where A_W is singular, has one pixel grounded). With M_W that bound raised by
        1e-9 times its largest entry against round-off, M = D A^-1 D' <= M_W, and where
        I - M_W is positive definite the drop d'(I - M)^-1 d is at most d'(I - M_W)^-1 d."""
        inst, i, j, fb = self.inst, self.i, self.j, self.fb
        assert fb is not None
        ys, xs = np.nonzero(inst.mask)  # the free pixels' rows and columns (their order)
        has = sets >= 0
        e = np.where(has, sets, 0)
        ends = np.stack([i[e], j[e]], axis=-1)  # (K, r, 2); an absent edge: a zero row of D
        kept = self.keep[ends] | ~has[..., None]
        out = np.full(len(sets), np.nan)
        out[(~self.keep[ends] | ~has[..., None]).all(axis=(1, 2))] = fb.bound
        inside = kept.all(axis=(1, 2)) & has.any(axis=1)
        big = np.iinfo(np.int64).max
        y0 = np.where(has[..., None], ys[ends], big).min(axis=(1, 2))
        x0 = np.where(has[..., None], xs[ends], big).min(axis=(1, 2))
        y0, x0 = np.where(inside, y0, 0), np.where(inside, x0, 0)
        tile = (y0 // WINDOW_TILE) * (inst.width // WINDOW_TILE + 1) + x0 // WINDOW_TILE
        s = pixel_index(inst)[inst.stroke_y, inst.stroke_x]
        r = sets.shape[1]
        D = _differences(r)
        for t in np.unique(tile[inside]):
            ks = np.flatnonzero(inside & (tile == t))
            py, px = ys[ends[ks]][has[ks]], xs[ends[ks]][has[ks]]
            box = ((ys >= py.min() - WINDOW_MARGIN) & (ys <= py.max() + WINDOW_MARGIN)
                   & (xs >= px.min() - WINDOW_MARGIN) & (xs <= px.max() + WINDOW_MARGIN))
            X, where = _window_inverse(np.flatnonzero(box & self.keep), i, j, s, inst.weight,
                                       np.unique(ends[ks][has[ks]]), inst.n_free)
            loc = where[ends[ks]].reshape(len(ks), 2 * r)  # absent edges: any pixel
            out[ks] = _less_drops(fb.bound, D[None] * has[ks][:, :, None],
                                  X[loc[:, :, None], loc[:, None, :]],
                                  fb.tau[ends[ks]].reshape(len(ks), 2 * r),
                                  1e-9 * max(float(np.abs(X).max()), 1.0))
        return out


def _differences(r: int) -> np.ndarray:
    """(r, 2r) the rows e_i - e_j of r edges over their ends (i_1, j_1, i_2, j_2, ...)."""
    D = np.zeros((r, 2 * r))
    D[np.arange(r), 2 * np.arange(r)] = 1.0
    D[np.arange(r), 2 * np.arange(r) + 1] = -1.0
    return D


def _less_drops(bound: float, D: np.ndarray, G: np.ndarray, tau: np.ndarray,
                margin: float = 0.0) -> np.ndarray:
    """(K,) the fold bound ``bound`` less each set's Woodbury drop d'(I - D G D')^-1 d
    (:meth:`FoldDrops.without`), d = D tau, the drop raised by 1e-9 of it and 1e-12: D
    (K, r, 2r) the rows of each set's edges over its ends, G (K, 2r, 2r) A^-1 at its ends (or
    a bound of it from above, with I - D G D' less ``margin`` I), tau (K, 2r) the fold's
    minimiser there; NaN where I - D G D' is not safely positive definite."""
    r = D.shape[1]
    IM = np.eye(r)[None] - np.einsum("fak,fkl,fbl->fab", D, G, D) - margin * np.eye(r)
    d = np.einsum("fak,fk->fa", D, tau)
    ok = np.linalg.eigvalsh(IM)[:, 0] > 1e-6
    drop = np.einsum("fa,fa->f", d[ok], np.linalg.solve(IM[ok], d[ok][..., None])[..., 0])
    out = np.full(len(D), np.nan)
    out[ok] = bound - drop * (1 + 1e-9) - 1e-12
    return out


def _window_inverse(P: np.ndarray, i: np.ndarray, j: np.ndarray, s: np.ndarray,
                    weight: np.ndarray, Q: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """A_W^+ at the pixels ``Q`` (q,) of the window ``P`` (pixel indices, sorted): A_W the
    fold's matrix of the edges (``i``, ``j``) with both ends in P and of the strokes ``s``
    (weights ``weight``) there, one pixel of each part of P without a stroke grounded (its
    row and column of the answer 0). Returns the (q, q) block and each pixel's place in it
    (-1 elsewhere; ``n`` pixels in all), from a sparse LU with one step of refinement."""
    loc = np.full(n, -1, dtype=np.int64)
    loc[P] = np.arange(P.size)
    e = (loc[i] >= 0) & (loc[j] >= 0)
    a, b = loc[i[e]], loc[j[e]]
    k = P.size
    ones = np.ones(a.size)
    A = sp.coo_matrix((np.concatenate([ones, ones, -ones, -ones]),
                       (np.concatenate([a, b, a, b]), np.concatenate([a, b, b, a]))),
                      shape=(k, k)).tocsr()
    diag = np.zeros(k)
    on = (loc[s] >= 0) & (weight > 0)
    np.add.at(diag, loc[s[on]], weight[on])
    A = (A + sp.diags(diag)).tocsr()
    _, comp = connected_components(A, directed=False)
    first = np.unique(comp, return_index=True)[1]
    grounded = first[~np.isin(comp[first], comp[diag > 0])]  # a pixel of each unanchored part
    free = np.setdiff1d(np.arange(k), grounded)
    red = np.full(k, -1, dtype=np.int64)
    red[free] = np.arange(free.size)
    Ar = A[free][:, free].tocsc()
    q = loc[Q]
    cols = red[q]
    E = np.zeros((free.size, q.size))
    E[cols[cols >= 0], np.flatnonzero(cols >= 0)] = 1.0
    lu = splu(Ar)
    Xr = lu.solve(E)
    Xr -= lu.solve(Ar @ Xr - E)
    X = np.zeros((q.size, q.size))
    X[np.ix_(cols >= 0, np.arange(q.size))] = Xr[cols[cols >= 0]]
    X[:, cols < 0] = 0.0
    where = np.full(n, -1, dtype=np.int64)
    where[Q] = np.arange(q.size)
    return X, where


class RowInverse:
    """The blocks of A^-1 within each row of pixels and between neighbouring rows, for an SPD
    matrix A (n, n) over a grid's free pixels whose edges join pixels in one row or in
    neighbouring rows (A block tridiagonal by rows; ``rows`` (n,) each pixel's row, pixels in
    row-major order): by the recursive Green's function sweeps, g_0 = D_0^-1,
    g_k = (D_k - B_{k-1}' g_{k-1} B_{k-1})^-1 forward (D_k, B_k the blocks of row k and
    between rows k and k+1), then G_kk = g_k + g_k B_k G_{k+1,k+1} B_k' g_k and
    G_{k,k+1} = -g_k B_k G_{k+1,k+1} backward: H inverses of a row's size in place of one of
    the grid's."""

    def __init__(self, A: np.ndarray, rows: np.ndarray) -> None:
        H = int(rows.max()) + 1 if rows.size else 0
        self.start = np.searchsorted(rows, np.arange(H + 1))
        self.rows = rows
        w = int(np.diff(self.start).max()) if H else 0
        self.diag = np.zeros((H, w, w))
        self.off = np.zeros((max(H - 1, 0), w, w))
        blk = [slice(int(self.start[k]), int(self.start[k + 1])) for k in range(H)]
        g: list[np.ndarray] = []
        for k in range(H):
            Dk = A[blk[k], blk[k]]
            if k:
                Bp = A[blk[k - 1], blk[k]]
                Dk = Dk - Bp.T @ g[k - 1] @ Bp
            g.append(np.linalg.inv(Dk))
        Gn: np.ndarray | None = None
        for k in range(H - 1, -1, -1):
            nk = blk[k].stop - blk[k].start
            if Gn is None:
                Gk = g[k]
            else:
                gB = g[k] @ A[blk[k], blk[k + 1]]
                self.off[k, :nk, :Gn.shape[0]] = -gB @ Gn
                Gk = g[k] + gB @ Gn @ gB.T
            self.diag[k, :nk, :nk] = Gk
            Gn = Gk

    def at(self, p: np.ndarray, q: np.ndarray) -> np.ndarray | None:
        """A^-1 at the pixel pairs (``p``, ``q``) (broadcast), or None if a pair lies more than
        one row apart."""
        rp, rq = self.rows[p], self.rows[q]
        dr = rq - rp
        if np.abs(dr).max(initial=0) > 1:
            return None
        cp, cq = p - self.start[rp], q - self.start[rq]
        same = self.diag[rp, cp, cq]
        if not len(self.off):
            return same
        top = np.minimum(rp, rq).clip(max=len(self.off) - 1)
        down = self.off[top, np.where(dr >= 0, cp, cq), np.where(dr >= 0, cq, cp)]
        return np.where(dr == 0, same, down)
