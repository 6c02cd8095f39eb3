"""The gauge of a cross field off the strokes, and a spanning forest that fixes it.

At a free pixel c without a stroke, the shift alpha_c += k pi/2, beta_c *= (-1)^k, with
p_e -= k on every edge e = (c, j) and p_e += k on every edge e = (i, c), leaves every term of
E_angle unchanged (models/FORMULATIONS.md (4); the w_beta term is even in beta; the stroke term (5),
which is not invariant, lives only on stroke pixels):

    alpha_c + k pi/2 - alpha_j + pi/2 (p - k) = alpha_c - alpha_j + pi/2 p,
    (-1)^(p - k) (-1)^k beta_c - beta_j = (-1)^p beta_c - beta_j,
    (-1)^(p + k) beta_i - (-1)^k beta_c = (-1)^k ((-1)^p beta_i - beta_c).

The box 0 <= alpha <= pi/2 of (1) is one choice of this gauge; :func:`forest` gives another:
every pixel but a tree's root has a parent edge whose jump is 0, the roots being the stroke
pixels (one root in a part without strokes). :func:`to_forest_gauge` and :func:`to_box` map a
point between the two without changing any energy term.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from .instance import Instance

HALF_PI = math.pi / 2


@dataclass(frozen=True)
class Forest:
    """A spanning forest of the free pixels (flat indices in row-major order of the mask).

    Attributes:
        i, j: (m,) the ends of every edge, right edges first then up edges (row-major), as
            :func:`bendbench.algorithms.polish.edge_lists` orders them.
        tree: (m,) whether an edge is a tree edge (jump 0 in the forest gauge).
        parent_edge: (n,) each pixel's tree edge to its parent, -1 at a root.
        depth: (n,) tree edges between a pixel and its root.
        order: (n,) the pixels in breadth-first order (parents before children).
        stroke: (n,) whether a pixel is a stroke pixel (every stroke pixel is a root).
    """

    i: np.ndarray
    j: np.ndarray
    tree: np.ndarray
    parent_edge: np.ndarray
    depth: np.ndarray
    order: np.ndarray
    stroke: np.ndarray


def edge_ends(inst: Instance) -> tuple[np.ndarray, np.ndarray]:
    """(i, j), each (m,): the flat pixel indices of the ends of every edge, right edges first,
    then up edges, each in row-major order."""
    index = np.full(inst.mask.shape, -1, dtype=np.int64)
    index[inst.mask] = np.arange(inst.n_free)
    ey, ex = np.nonzero(inst.right_edges)
    fy, fx = np.nonzero(inst.up_edges)
    return (np.concatenate([index[ey, ex], index[fy, fx]]),
            np.concatenate([index[ey, ex + 1], index[fy + 1, fx]]))


def forest(inst: Instance) -> Forest:
    """The breadth-first forest grown from every stroke pixel at once (each pixel hangs from a
    nearest stroke pixel, in grid steps), then from the first pixel of each part without
    strokes; neighbours are visited in edge order, so the forest is deterministic."""
    n = inst.n_free
    i, j = edge_ends(inst)
    m = i.size
    stroke = np.zeros(n, dtype=bool)
    index = np.full(inst.mask.shape, -1, dtype=np.int64)
    index[inst.mask] = np.arange(n)
    stroke[index[inst.stroke_y, inst.stroke_x]] = True
    nbr: list[list[tuple[int, int]]] = [[] for _ in range(n)]
    for e in range(m):
        nbr[int(i[e])].append((int(j[e]), e))
        nbr[int(j[e])].append((int(i[e]), e))
    parent = np.full(n, -1, dtype=np.int64)
    depth = np.full(n, -1, dtype=np.int64)
    tree = np.zeros(m, dtype=bool)
    order: list[int] = []

    def grow(roots: list[int]) -> None:
        queue = deque(roots)
        for r in roots:
            depth[r] = 0
        while queue:
            c = queue.popleft()
            order.append(c)
            for d, e in nbr[c]:
                if depth[d] < 0:
                    depth[d] = depth[c] + 1
                    parent[d] = e
                    tree[e] = True
                    queue.append(d)

    grow(np.flatnonzero(stroke).tolist())
    for c in range(n):
        if depth[c] < 0:
            grow([c])
    return Forest(i, j, tree, parent, depth, np.asarray(order, dtype=np.int64), stroke)


def shift(alpha: np.ndarray, beta: np.ndarray, p: np.ndarray, f: Forest, k: np.ndarray
          ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The gauge shift of the module doc by k (n,) integers at once: flat alpha, beta (n,)
    and jumps p (m,) in :class:`Forest` edge order; returns new arrays."""
    k = np.asarray(k, dtype=np.int64)
    return (alpha + HALF_PI * k, np.where(k % 2 == 1, -beta, beta), p - k[f.i] + k[f.j])


def to_forest_gauge(alpha: np.ndarray, beta: np.ndarray, p: np.ndarray, f: Forest
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The same field with every tree edge's jump 0, by one :func:`shift` (flat arrays as
    there): a tree edge e = (i, j) gets p_e - k_i + k_j = 0, so with the roots at k = 0 each
    pixel, parents first, takes k_j = k_i - p_e (child j) or k_i = k_j + p_e (child i)."""
    p = np.asarray(p, dtype=np.int64)
    k = np.zeros(f.stroke.size, dtype=np.int64)
    for c in f.order.tolist():
        e = int(f.parent_edge[c])
        if e >= 0:
            k[c] = k[f.i[e]] - p[e] if int(f.j[e]) == c else k[f.j[e]] + p[e]
    return shift(np.asarray(alpha, dtype=float), np.asarray(beta, dtype=float), p, f, k)


def to_box(alpha: np.ndarray, beta: np.ndarray, p: np.ndarray, f: Forest
           ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The same field with every pixel's alpha in [0, pi/2] (1): each pixel off the strokes
    is shifted by k = -floor(alpha / (pi/2)) (stroke pixels are left as they are: they are in
    the box already in every gauge this module makes). Values within 1e-9 of a multiple of
    pi/2 round to it, so that alpha lands on 0 rather than just below pi/2 + ..."""
    q = np.asarray(alpha, dtype=float) / HALF_PI
    near = np.abs(q - np.round(q)) < 1e-9
    k = -np.where(near, np.round(q), np.floor(q)).astype(np.int64)
    k[f.stroke] = 0
    a, b, pp = shift(alpha, beta, p, f, k)
    a = np.where(near & ~f.stroke, np.maximum(a, 0.0), a)
    return a, b, pp


def flat(inst: Instance, alpha: np.ndarray, beta: np.ndarray, p_right: np.ndarray,
         p_up: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Grid arrays (alpha, beta (H, W), p_right (H, W-1), p_up (H-1, W)) as flat arrays over
    the free pixels (n,) and the edges (m,) in :class:`Forest` order."""
    ey, ex = np.nonzero(inst.right_edges)
    fy, fx = np.nonzero(inst.up_edges)
    return (np.asarray(alpha)[inst.mask], np.asarray(beta)[inst.mask],
            np.concatenate([np.asarray(p_right)[ey, ex], np.asarray(p_up)[fy, fx]]))


def grid(inst: Instance, a: np.ndarray, b: np.ndarray, p: np.ndarray
         ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The inverse of :func:`flat`: alpha, beta (H, W) (NaN outside the mask), p_right,
    p_up (0 where no edge), of p's dtype."""
    H, W = inst.height, inst.width
    alpha, beta = np.full((H, W), np.nan), np.full((H, W), np.nan)
    alpha[inst.mask], beta[inst.mask] = a, b
    ey, ex = np.nonzero(inst.right_edges)
    fy, fx = np.nonzero(inst.up_edges)
    pr, pu = np.zeros((H, W - 1), dtype=p.dtype), np.zeros((H - 1, W), dtype=p.dtype)
    pr[ey, ex] = p[:ey.size]
    pu[fy, fx] = p[ey.size:]
    return alpha, beta, pr, pu


def gauge_to_box(inst: Instance, alpha: np.ndarray, beta: np.ndarray, p_right: np.ndarray,
                 p_up: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """A point of a gauge-free model (grid arrays; jumps may be unrounded floats) with every
    alpha brought into the box (1) by :func:`to_box`; the energy terms do not change."""
    f = forest(inst)
    return grid(inst, *to_box(*flat(inst, alpha, beta, p_right, p_up), f))


def box_to_forest(inst: Instance, alpha: np.ndarray, beta: np.ndarray, p_right: np.ndarray,
                  p_up: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """A point (grid arrays, integer jumps) in the forest gauge of :func:`forest` (every tree
    edge's jump 0), by :func:`to_forest_gauge`; the energy terms do not change."""
    f = forest(inst)
    a, b, p = flat(inst, alpha, beta, p_right, p_up)
    return grid(inst, *to_forest_gauge(a, b, np.rint(p).astype(np.int64), f))
