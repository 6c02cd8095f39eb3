"""Lower bounds of min E_angle by decomposition into blocks, with Lagrange multipliers.

The free pixels are partitioned into blocks (:func:`tile_blocks`). Block k holds its own
pixels, with their stroke and beta terms, every edge between two of them (weight 2, as in
(4)), every cut edge from one of them to a pixel of another block (weight 1: the other block
holds the other half), and a copy of each such outside pixel (its ring). So

    E_angle(x) = sum_k E_k(x restricted to block k, copies equal to their owners)     (I)

at every point x. Relaxing "each copy equals its owner" gives independent subproblems, and
adding the multiplier terms mu . (copy - owner) changes no side of (I) at a consistent point:
for each cut edge e = (i, j), the block of i gets + mu[e, 1] . y_j on its copy of j and
- mu[e, 0] . x_i on its own i, the block of j the mirror terms. Hence, for every mu,

    L(mu) = sum_k min E_k^mu  <=  min E_angle,

and a solver's proven lower bound of each min E_k^mu may stand in for it (a bound, not an
incumbent). mu = 0 is the plain block bound (cut edges cost nothing); a supergradient of the
concave L is (copy - owner) at the blocks' minimisers (:func:`supergradient`).

Coordinates. A copy and its owner must name the same cross by the same numbers, and a
multiplier needs numbers that do not jump around the Mobius band (off the strokes, (alpha,
beta) and (alpha + pi/2, -beta) are the same cross, models/FORMULATIONS.md). Every pixel i has
a chart centre c_i (taken from a reference point, any value is valid): the pixels on a block's
boundary (own pixels with a cut edge, and the ring copies) take alpha in the chart [c_i - pi/4,
c_i + pi/4], a fundamental domain of the band, so every cross has exactly one chart
representative in both blocks; their cut edges keep free jumps. Inside a block the gauge is
fixed on the breadth-first forest grown from those chart pixels and the block's other stroke
pixels (boxed in [0, pi/2]): tree edges have jump 0 and alpha bounds follow along the tree
(:mod:`bendbench.ground.gauge`'s argument; a part with no root gets one boxed pixel). A stroke
pixel in a chart that leaves the box keeps its seed stroke term through the branch of
:mod:`bendbench.ground.subproblem`.

Bounds that hold for some minimiser (so the subproblem keeps its optimum): every jump the best
of its parity, so |alpha_i - alpha_j + pi/2 p| <= pi/2 on every edge; without multipliers
(every term >= 0) and with U >= min E_k (the energy of a feasible point of the block), also
<= sqrt(U / w) on an edge of weight w and sqrt(d U / 2) along a tree path of d edges of weight
2 (Cauchy-Schwarz).
:func:`to_block` maps any point with best jumps into every block's coordinates within those
bounds, with (I) exact: the tests check both.
"""

from __future__ import annotations

import math
import re
from collections import deque
from dataclasses import dataclass
from typing import Any

import numpy as np

from bendbench.ground.energy import best_jumps
from bendbench.ground.gauge import edge_ends, flat, forest, grid, to_forest_gauge
from bendbench.ground.instance import Instance
from bendbench.ground.subproblem import HALF_PI, QUARTER_PI, SubPoint, Subproblem

#: Multipliers: (m, 2, 2) over the instance's edges (gauge.edge_ends order); [e, 0] the
#: (alpha, beta) coefficients on the copy of e's first end i, [e, 1] on the copy of j.
Multipliers = np.ndarray
Point = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]


def block_shape(block: Any) -> tuple[int, int] | None:
    """(w, h) of a block size as ``bendbench bound --block`` takes it: a side B >= 1 (B x B)
    or the text "B" or "WxH" (W wide, H high); None for anything else."""
    if isinstance(block, int) and not isinstance(block, bool):
        return (block, block) if block >= 1 else None
    if isinstance(block, str) and re.fullmatch(r"[1-9][0-9]{0,4}(x[1-9][0-9]{0,4})?", block):
        w, _, rest = block.partition("x")
        return int(w), int(rest or w)
    return None


def tile_blocks(inst: Instance, size: int | tuple[int, int],
                offset: tuple[int, int] = (0, 0)) -> np.ndarray:
    """(n,) block id of every free pixel (row-major order of the mask): the size x size tiles
    of the grid (``size`` (w, h): w wide, h high) shifted by ``offset`` (x, y) pixels,
    numbered 0.. in row-major order of the tiles that hold a free pixel."""
    w, h = (size, size) if isinstance(size, int) else size
    if w < 1 or h < 1:
        raise ValueError(f"block size must be >= 1, got {size}")
    ys, xs = np.nonzero(inst.mask)
    tx, ty = (xs + offset[0]) // w, (ys + offset[1]) // h
    key = ty * (inst.width // w + 2) + tx
    _, ids = np.unique(key, return_inverse=True)
    return ids.astype(np.int64)


@dataclass(frozen=True, eq=False)
class Decomposition:
    """An instance cut into blocks, with the chart centre of every pixel.

    Attributes:
        inst: the instance.
        block: (n,) block id of every free pixel.
        centre: (n,) chart centre c_i of every pixel, radians (in [0, pi/2] at strokes).
        i, j: (m,) the instance's edges (:func:`bendbench.ground.gauge.edge_ends`).
        cut: (m,) whether an edge joins two blocks.
        stroke: (n,) whether a pixel is a stroke pixel; theta, weight: (n,) its target and
            weight (0 elsewhere).
        boundary: (n,) whether a pixel has a cut edge.
    """

    inst: Instance
    block: np.ndarray
    centre: np.ndarray
    i: np.ndarray
    j: np.ndarray
    cut: np.ndarray
    stroke: np.ndarray
    theta: np.ndarray
    weight: np.ndarray
    boundary: np.ndarray

    @property
    def n_blocks(self) -> int:
        """Number of blocks."""
        return int(self.block.max()) + 1 if self.block.size else 0


def decompose(inst: Instance, block: np.ndarray, reference: Point | None = None
              ) -> Decomposition:
    """The decomposition of ``inst`` into the blocks ``block`` (n,), chart centres from
    ``reference`` (alpha, beta, p_right, p_up; integer jumps), unwrapped on the forest gauge
    (:func:`bendbench.ground.gauge.to_forest_gauge`) so that the reference's cut edges are
    smooth in chart coordinates; without one, every centre is pi/4 (the box)."""
    n = inst.n_free
    block = np.asarray(block, dtype=np.int64)
    if block.shape != (n,):
        raise ValueError(f"block must have shape ({n},), got {block.shape}")
    i, j = edge_ends(inst)
    if reference is None:
        centre = np.full(n, QUARTER_PI)
    else:
        f = forest(inst)
        a, b, p = flat(inst, *reference)
        centre, _, _ = to_forest_gauge(a, b, np.rint(p).astype(np.int64), f)
    index = np.full(inst.mask.shape, -1, dtype=np.int64)
    index[inst.mask] = np.arange(n)
    sk = index[inst.stroke_y, inst.stroke_x]
    stroke = np.zeros(n, bool)
    stroke[sk] = True
    theta, weight = np.zeros(n), np.zeros(n)
    theta[sk], weight[sk] = inst.theta, inst.weight
    centre = np.where(stroke, np.clip(centre, 0.0, HALF_PI), centre)
    cut = block[i] != block[j]
    boundary = np.zeros(n, bool)
    boundary[i[cut]] = boundary[j[cut]] = True
    return Decomposition(inst, block, np.asarray(centre, dtype=float), i, j, cut, stroke,
                         theta, weight, boundary)


@dataclass(frozen=True, eq=False)
class Block:
    """One block's subproblem and how its local indices map to the instance.

    Attributes:
        index: the block id.
        sub: the subproblem.
        pixels: (n_local,) global pixel of every local pixel: the own pixels first (``own``
            of them), then the ring copies.
        own: number of own pixels.
        edges: (m_local,) global edge of every local edge.
        order: own local pixels, roots first then breadth-first (parents before children).
        parent: (n_local,) local edge to the parent in the block's forest, -1 at a root and
            at the ring.
        chart: (n_local,) whether a pixel's alpha lives in its chart (boundary and ring).
    """

    index: int
    sub: Subproblem
    pixels: np.ndarray
    own: int
    edges: np.ndarray
    order: np.ndarray
    parent: np.ndarray
    chart: np.ndarray


def jump_range(lo_a: np.ndarray, hi_a: np.ndarray, lo_b: np.ndarray, hi_b: np.ndarray,
               cap: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(p_lo, p_hi) int arrays: every jump p with |alpha_a - alpha_b + pi/2 p| <= cap for some
    alpha_a in [lo_a, hi_a], alpha_b in [lo_b, hi_b] (cap <= pi/2, per edge: so every best
    jump of its parity is in the range)."""
    v_lo = -(hi_a - lo_b) / HALF_PI
    v_hi = -(lo_a - hi_b) / HALF_PI
    c = cap / HALF_PI
    return (np.ceil(v_lo - c - 1e-9).astype(np.int64),
            np.floor(v_hi + c + 1e-9).astype(np.int64))


def build_block(dec: Decomposition, k: int, mu: Multipliers | None = None,
                upper: float | None = None) -> Block:
    """Block ``k``'s subproblem (module doc) with multipliers ``mu`` (None: none) and, without
    multipliers, an upper bound ``upper`` of its minimum (None: none) for the residual caps."""
    inst, blk = dec.inst, dec.block
    if upper is not None and mu is not None and np.any(mu[dec.cut]):
        raise ValueError("an upper bound caps residuals only without multipliers")
    own = np.flatnonzero(blk == k)
    touch = np.flatnonzero((blk[dec.i] == k) | (blk[dec.j] == k))
    ends = np.concatenate([dec.i[touch], dec.j[touch]])
    ring = np.unique(ends[blk[ends] != k])
    pixels = np.concatenate([own, ring])
    no, n = own.size, pixels.size
    local = {int(g): q for q, g in enumerate(pixels.tolist())}
    li = np.array([local[int(g)] for g in dec.i[touch]], dtype=np.int64)
    lj = np.array([local[int(g)] for g in dec.j[touch]], dtype=np.int64)
    cut = dec.cut[touch]
    w = np.where(cut, 1.0, 2.0)
    u = None if upper is None else max(upper, 0.0)
    # each term w r^2 alone is at most U: |r| <= sqrt(U / w), on each edge with its weight
    cap = np.full(touch.size, HALF_PI) if u is None else np.minimum(HALF_PI, np.sqrt(u / w))
    inner = HALF_PI if u is None else min(HALF_PI, math.sqrt(u / 2))  # internal edges
    chart = np.zeros(n, bool)
    chart[:no] = dec.boundary[own]
    chart[no:] = True
    c = dec.centre[pixels]
    lo = np.where(chart, c - QUARTER_PI, 0.0)
    hi = np.where(chart, c + QUARTER_PI, HALF_PI)
    # the block's forest over its internal edges, grown from the chart pixels and the strokes
    depth, root, parent, order = _forest(no, n, li, lj, cut,
                                         [q for q in range(no) if chart[q]
                                          or dec.stroke[pixels[q]]])
    d = depth[:no].astype(float)
    reach = d * inner if u is None else np.minimum(d * inner, np.sqrt(d * u / 2))
    lo[:no] = np.where(d > 0, lo[root[:no]] - reach, lo[:no])
    hi[:no] = np.where(d > 0, hi[root[:no]] + reach, hi[:no])
    tree = np.zeros(touch.size, bool)
    tree[parent[parent >= 0]] = True
    p_lo, p_hi = jump_range(lo[li], hi[li], lo[lj], hi[lj], cap)
    p_lo, p_hi = np.where(tree, 0, p_lo), np.where(tree, 0, p_hi)
    sq = np.flatnonzero(dec.stroke[own])
    sc = c[sq]
    shift = np.where(~chart[sq], 0.0,
                     np.where(sc - QUARTER_PI < -1e-12, HALF_PI,
                              np.where(sc + QUARTER_PI > HALF_PI + 1e-12, -HALF_PI, 0.0)))
    tilt = _tilt(mu, touch, cut, li, lj, no, n)
    wb = np.zeros(n)
    wb[:no] = inst.w_beta
    sub = Subproblem(
        name=f"{inst.name}:block{k}", alpha_lo=lo, alpha_hi=hi, stroke=sq.astype(np.int64),
        theta=dec.theta[own[sq]], weight=dec.weight[own[sq]], shift=shift, beta_weight=wb,
        tilt=tilt, edge_i=li, edge_j=lj, edge_weight=w, p_lo=p_lo, p_hi=p_hi, r_cap=cap)
    return Block(k, sub, pixels, no, touch, np.asarray(order, dtype=np.int64), parent, chart)


def _forest(no: int, n: int, li: np.ndarray, lj: np.ndarray, cut: np.ndarray,
            seeds: list[int]) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[int]]:
    """A breadth-first forest over the block's internal edges (ends ``li``, ``lj`` among its
    ``no`` own pixels of ``n``), grown from ``seeds`` and then from each part they do not
    reach: each pixel's depth (-1: not in it), root and parent edge, and the order met."""
    nbr: list[list[tuple[int, int]]] = [[] for _ in range(no)]
    for e in np.flatnonzero(~cut).tolist():
        nbr[int(li[e])].append((int(lj[e]), e))
        nbr[int(lj[e])].append((int(li[e]), e))
    depth = np.full(n, -1, dtype=np.int64)
    root = np.arange(n)
    parent = np.full(n, -1, dtype=np.int64)
    order: list[int] = []

    def grow(roots: list[int]) -> None:
        queue = deque(roots)
        for r in roots:
            depth[r] = 0
        while queue:
            u = queue.popleft()
            order.append(u)
            for v, e in nbr[u]:
                if depth[v] < 0:
                    depth[v], root[v], parent[v] = depth[u] + 1, root[u], e
                    queue.append(v)

    grow(seeds)
    for q in range(no):
        if depth[q] < 0:  # a part of the block with no chart pixel and no stroke
            grow([q])
    return depth, root, parent, order


def _tilt(mu: Multipliers | None, touch: np.ndarray, cut: np.ndarray, li: np.ndarray,
          lj: np.ndarray, no: int, n: int) -> np.ndarray:
    """The (n, 2) linear tilt of the block's (alpha, beta) by the multipliers ``mu`` of its
    cut edges: the copy held here gains the multiplier, the own end pays for its copy there."""
    tilt = np.zeros((n, 2))
    if mu is not None:
        for e in np.flatnonzero(cut).tolist():
            g = int(touch[e])
            a, b = int(li[e]), int(lj[e])
            if b >= no:   # the copy of j is held here; i is own and pays for its copy there
                tilt[b] += mu[g, 1]
                tilt[a] -= mu[g, 0]
            else:
                tilt[a] += mu[g, 0]
                tilt[b] -= mu[g, 1]
    return tilt


def to_block(dec: Decomposition, blk: Block, point: Point) -> SubPoint:
    """The point (alpha, beta (H, W) in the box, integer jumps; the jumps are replaced by the
    best ones, :func:`bendbench.ground.energy.best_jumps`, which only lowers E_angle) in
    block ``blk``'s coordinates: every chart pixel shifted into its chart, every tree edge's
    jump 0. Its energy terms are the point's, so over all blocks they sum to its E_angle."""
    alpha, beta = point[0], point[1]
    pr, pu = best_jumps(dec.inst, alpha, beta)
    a, b, p = flat(dec.inst, alpha, beta, pr, pu)
    g = blk.pixels
    al, bl = a[g], b[g]
    pe = p[blk.edges].astype(np.int64)
    sub = blk.sub
    k = np.zeros(g.size, dtype=np.int64)
    c = dec.centre[g]
    k[blk.chart] = np.ceil((c[blk.chart] - QUARTER_PI - al[blk.chart]) / HALF_PI - 1e-12)
    for q in blk.order.tolist():
        e = int(blk.parent[q])
        if e < 0:
            continue
        i, j = int(sub.edge_i[e]), int(sub.edge_j[e])
        k[q] = k[i] - pe[e] if j == q else k[j] + pe[e]
    an = al + HALF_PI * k
    bn = np.where(k % 2 == 1, -bl, bl)
    pn = pe - k[sub.edge_i] + k[sub.edge_j]
    qn = (k[sub.stroke] != 0).astype(np.int64)
    return SubPoint(an, bn, pn, qn)


def from_block(dec: Decomposition, blk: Block, pt: SubPoint) -> Point:
    """The instance's point (alpha, beta (H, W) in the box, integer jumps) of a point of a
    block that holds every pixel (one block, no ring): each pixel shifted back into the box,
    its jumps moved with it; the energy terms do not change. A ValueError for a block with a
    ring."""
    if blk.own != blk.pixels.size or blk.own != dec.inst.n_free:
        raise ValueError("only a block of every pixel maps back to the instance")
    sub = blk.sub
    k = np.floor(pt.alpha / HALF_PI + 1e-12).astype(np.int64)
    k[sub.stroke] = 0  # boxed roots (a block with no ring has no charts)
    a = np.clip(pt.alpha - HALF_PI * k, 0.0, HALF_PI)
    b = np.where(k % 2 == 1, -pt.beta, pt.beta)
    p = np.asarray(pt.p, dtype=np.int64) + k[sub.edge_i] - k[sub.edge_j]
    aa, bb = np.zeros(blk.own), np.zeros(blk.own)
    aa[blk.pixels], bb[blk.pixels] = a, b
    pp = np.zeros(dec.i.size, dtype=np.int64)
    pp[blk.edges] = p
    alpha, beta, pr, pu = grid(dec.inst, aa, bb, pp)
    return alpha, beta, pr, pu


def kkt_multipliers(dec: Decomposition, point: Point) -> Multipliers:
    """The multipliers that make ``point`` stationary in every block (its cut edges' forces,
    2 r per residual), chart coordinates as :func:`decompose` sets them from the same point."""
    inst = dec.inst
    f = forest(inst)
    a, b, p = flat(inst, *point)
    a, b, p = to_forest_gauge(a, b, np.rint(p).astype(np.int64), f)
    sgn = 1.0 - 2.0 * np.mod(p, 2)
    ra = a[dec.i] - a[dec.j] + HALF_PI * p
    rb = sgn * b[dec.i] - b[dec.j]
    mu = np.zeros((dec.i.size, 2, 2))
    mu[:, 1, 0], mu[:, 1, 1] = 2 * ra, 2 * rb
    mu[:, 0, 0], mu[:, 0, 1] = -2 * ra, -2 * rb * sgn
    return mu * dec.cut[:, None, None]


def supergradient(dec: Decomposition, blocks: dict[int, Block],
                  points: dict[int, SubPoint]) -> Multipliers:
    """A supergradient of L at the multipliers the blocks were built with: per cut edge, each
    copy's chart coordinates minus its owner's, at the blocks' minimisers ``points``."""
    g = np.zeros((dec.i.size, 2, 2))
    where = {k: {int(px): q for q, px in enumerate(b.pixels.tolist())}
             for k, b in blocks.items()}

    def coords(k: int, px: int) -> np.ndarray:
        q = where[k][px]
        return np.array([points[k].alpha[q], points[k].beta[q]])

    for e in np.flatnonzero(dec.cut).tolist():
        i, j = int(dec.i[e]), int(dec.j[e])
        ki, kj = int(dec.block[i]), int(dec.block[j])
        g[e, 1] = coords(ki, j) - coords(kj, j)
        g[e, 0] = coords(kj, i) - coords(ki, i)
    return g
