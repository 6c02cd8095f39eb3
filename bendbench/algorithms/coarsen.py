"""R_0 bounded through coarse grids: every s-th pixel of every s-th row, at each of the s^2
offsets, as instances of their own.

For stride s and offset (px, py), the coarse grid G_o holds the free pixels (x, y) with
x = px (mod s) and y = py (mod s), and an edge between two of them s apart in a row or a
column. A point x of the fine grid restricts to each G_o: the same (alpha, beta) at its pixels
and, on each coarse edge, the sum of the fine jumps along the straight path of s fine edges
under it (with no pixel off the grid: a coarse pixel whose path to a coarse neighbour leaves
the free pixels is left out of G_o, with its terms, each >= 0). Along a path, lifted by its
own jumps, the coarse edge term is 2 [(a_0 - a_s)^2 + (b_0 - b_s)^2] and, by Cauchy-Schwarz,
(a_0 - a_s)^2 <= s sum_t (a_t - a_t+1)^2 (the same for b), so it is at most s times the path's
fine edge terms. A fine edge lies on the paths of at most s offsets (one for each offset
across its direction's rows, that row's parity fixed), so

    sum of the fine edge terms >= (1 / s^2) sum_o (G_o's edge terms),

and every fine pixel is a pixel of exactly one G_o, its stroke and w_beta terms with it. With
G_o's stroke weights and w_beta s^2 times the fine ones (:func:`coarse_instance`),

    E_angle(x) >= (1 / s^2) sum_o E_angle_o(x restricted to G_o)          (C)

at every point x (:func:`restrict`), under either stroke rule (a stroke's term is its own).
A fine point without singular faces restricts to coarse points without singular faces (a
coarse face's jumps around it sum the s^2 fine faces' inside), so

    R_0 >= (1 / s^2) sum_o R_0(G_o),

each R_0(G_o) bounded by its own lift search (:func:`~bendbench.algorithms.liftbound.
lifted_bound`: its bound holds open or closed) or by G_o's fold bound, whichever is larger.
A coarse grid is a quarter of the fine one at s = 2: its searches close where the fine grid's
stay open, and its stroke terms, four times as heavy, hold its field as the fine strokes do.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from bendbench.ground.energy import energy
from bendbench.ground.instance import Instance

from .foldbound import fold_bound
from .liftbound import LiftResult, cut, lifted_bound
from .singularities import faces, without_holes

Point = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]


def coarse_mask(mask: np.ndarray, stride: int, px: int, py: int) -> np.ndarray:
    """(h, w) bool: the pixels of offset (px, py) kept in its coarse grid (module doc): free,
    and every fine pixel of the paths to the coarse neighbours on its right and below free
    too (the right or lower end of a path that leaves the free pixels is dropped)."""
    s = stride
    keep = mask[py::s, px::s].copy()
    h, w = keep.shape
    for cy in range(h):
        for cx in range(w):
            y, x = py + s * cy, px + s * cx
            if cx + 1 < w and keep[cy, cx] and keep[cy, cx + 1] \
                    and not mask[y, x:x + s + 1].all():
                keep[cy, cx + 1] = False
            if cy + 1 < h and keep[cy, cx] and keep[cy + 1, cx] \
                    and not mask[y:y + s + 1, x].all():
                keep[cy + 1, cx] = False
    return keep


def coarse_instance(inst: Instance, stride: int, px: int, py: int) -> Instance:
    """G_o of the module doc for offset (px, py), 0 <= px, py < ``stride``: the kept pixels
    (:func:`coarse_mask`), their strokes with weights ``stride``^2 times theirs, w_beta
    ``stride``^2 times the fine one. A stride below 2 is a ValueError."""
    s = int(stride)
    if s < 2 or not (0 <= px < s and 0 <= py < s):
        raise ValueError(f"a coarse grid needs a stride >= 2 and an offset below it, got "
                         f"{stride} at ({px}, {py})")
    keep = coarse_mask(inst.mask, s, px, py)
    on = (inst.stroke_x % s == px) & (inst.stroke_y % s == py)
    cx, cy = (inst.stroke_x - px) // s, (inst.stroke_y - py) // s
    on[on] = keep[cy[on], cx[on]]
    return Instance(name=f"{inst.name}-coarse{s}-{px}-{py}", width=keep.shape[1],
                    height=keep.shape[0], mask=keep, stroke_x=cx[on], stroke_y=cy[on],
                    theta=inst.theta[on], weight=inst.weight[on] * s * s,
                    w_beta=inst.w_beta * s * s)


def restrict(point: Point, sub: Instance, stride: int, px: int, py: int) -> Point:
    """The restriction of the fine ``point`` (alpha, beta (H, W), p_right (H, W-1), p_up
    (H-1, W)) to the coarse grid ``sub`` of offset (px, py) (module doc): its pixels' alpha
    and beta, each coarse edge's jump the sum of the fine jumps on its path (0 where it has no
    edge)."""
    alpha, beta, pr, pu = point
    s, h, w = stride, sub.height, sub.width
    ys, xs = py + s * np.arange(h), px + s * np.arange(w)
    a = np.where(sub.mask, alpha[np.ix_(ys, xs)], 0.0)
    b = np.where(sub.mask, beta[np.ix_(ys, xs)], 0.0)
    right = np.zeros((h, max(w - 1, 0)), dtype=np.int64)
    up = np.zeros((max(h - 1, 0), w), dtype=np.int64)
    for t in range(s):
        right += np.asarray(pr)[np.ix_(ys, xs[:-1] + t)] if w > 1 else 0
        up += np.asarray(pu)[np.ix_(ys[:-1] + t, xs)] if h > 1 else 0
    return a, b, np.where(sub.right_edges, right, 0), np.where(sub.up_edges, up, 0)


@dataclass(frozen=True)
class CoarsePart:
    """One coarse grid's share: its offset, its bound of R_0(G_o) (already divided by s^2),
    the upper value its search ran against (the reference's restriction, divided by s^2),
    whether the search closed, and its seconds."""

    px: int
    py: int
    bound: float
    upper: float
    complete: bool
    seconds: float


def _grids(inst: Instance, ref: Point, s: int, strokes: str
           ) -> tuple[list[tuple[int, int]], list[Instance], list[float]]:
    """The offsets (px, py), their coarse grids and the energies of ``ref``'s restrictions
    there (0 for a grid without strokes)."""
    offsets = [(px, py) for py in range(s) for px in range(s)]
    subs = [coarse_instance(inst, s, px, py) for px, py in offsets]
    uppers = [energy(sub, *restrict(ref, sub, s, px, py), strokes=strokes).E_angle
              if sub.n_strokes else 0.0 for sub, (px, py) in zip(subs, offsets, strict=True)]
    return offsets, subs, uppers


def coarse_lifted_bound(inst: Instance, ref: Point, stride: int, time_limit: float,
                        strokes: str = "first", node_limit: int = 10**7,
                        goal: float = math.inf) -> tuple[LiftResult, list[CoarsePart]]:
    """R_0 >= (1 / s^2) sum_o R_0(G_o) (module doc) within ``time_limit`` seconds: each G_o's
    lift search (each with an even share of the time left) against U_o, the energy of
    ``ref``'s restriction there, or against U_o g / C where the ``goal`` g lies below
    C = sum_o U_o / s^2 (a lower upper value prunes more; the parts that close then sum to g),
    at least G_o's fold bound (under the seed's stroke rule; 0 under "either", which the fold
    does not bound). Returns the sum as a LiftResult (no point; its ``upper`` C, at most
    ``ref``'s energy by (C)) and the parts."""
    t0 = time.perf_counter()
    s = int(stride)
    offsets, subs, uppers = _grids(inst, ref, s, strokes)
    ceiling = sum(uppers) / s**2
    share = min(1.0, goal / ceiling) if ceiling > 0 else 1.0
    parts: list[CoarsePart] = []
    nodes = leaves = qps = 0
    for n, ((px, py), sub, U_o) in enumerate(zip(offsets, subs, uppers, strict=True)):
        t = time.perf_counter()
        if sub.n_strokes == 0:  # no stroke: its least energy is 0
            parts.append(CoarsePart(px, py, 0.0, 0.0, True, 0.0))
            continue
        U = U_o * share
        floor = fold_bound(sub).bound if strokes == "first" else 0.0
        low, done = floor, False
        left = (time_limit - (time.perf_counter() - t0)) / (len(offsets) - n)
        if without_holes(sub) and left > 0:
            r = lifted_bound(sub, U, node_limit=node_limit, time_limit=left, strokes=strokes)
            low, done = max(floor, r.bound), r.complete
            nodes, leaves, qps = nodes + r.nodes, leaves + r.leaves, qps + r.qps
        parts.append(CoarsePart(px, py, min(low, U) / s**2, U / s**2, done,
                                time.perf_counter() - t))
    total = float(sum(p.bound for p in parts))
    return LiftResult(total, math.inf, None, None, None, all(p.complete for p in parts),
                      nodes, leaves, qps, time.perf_counter() - t0, ceiling), parts


def r0_figures(r: LiftResult, runs: list[Any], coarse: int) -> dict[str, Any]:
    """A record's figures of an R_0 bound ``r``: the direct search's attempts ``runs``
    (LiftResults), or, at ``coarse`` >= 2, the coarse grids' parts (CoarseParts) and stride."""
    out = {"lifted_bound": r.bound, "lift_complete": r.complete, "lift_upper": r.upper,
           "lift_nodes": r.nodes, "lift_leaves": r.leaves, "lift_qps": r.qps,
           "lift_seconds": round(r.seconds, 3)}
    if coarse > 1:
        return {**out, "coarse_stride": coarse,
                "coarse_parts": [[p.px, p.py, p.bound, p.upper, p.complete, round(p.seconds, 3)]
                                 for p in runs]}
    return {**out, "lift_attempts": [[x.upper, x.bound, x.complete, x.nodes,
                                      round(x.seconds, 3)] for x in runs]}


def coarse_indices(inst: Instance, q: np.ndarray, sub: Instance, stride: int, px: int,
                   py: int) -> np.ndarray:
    """(F_o,) the face indices that every fine point of the class of the fine jumps ``q`` (m,)
    (a lift's class on the full grid ``inst``: its face indices those of q) has on the coarse
    grid ``sub`` of offset (px, py) once restricted (:func:`restrict`): each coarse face's
    index the sum of the fine faces' inside it (its coarse edges' paths go round them), a
    fine face outside every coarse face counted in none."""
    return _summed(_fine_indices(faces(inst), q), _face_map(inst, sub, stride, px, py), sub)


def _fine_indices(F: np.ndarray, q: np.ndarray) -> np.ndarray:
    """(F,) the index of each face (``F`` (F, 4): :func:`faces`) under the jumps ``q``."""
    return q[F[:, 0]] + q[F[:, 3]] - q[F[:, 1]] - q[F[:, 2]]


def _face_map(inst: Instance, sub: Instance, stride: int, px: int, py: int) -> np.ndarray:
    """(F,) the face of the coarse grid ``sub`` (offset (px, py)) each fine face of the full
    grid ``inst`` lies inside, -1 for none."""
    f = np.arange((inst.width - 1) * (inst.height - 1))
    x, y = f % (inst.width - 1), f // (inst.width - 1)
    cx, cy = (x - px) // stride, (y - py) // stride
    inside = (x >= px) & (y >= py) & (cx <= sub.width - 2) & (cy <= sub.height - 2)
    return np.where(inside, cy * (sub.width - 1) + cx, -1)


def _summed(k: np.ndarray, fmap: np.ndarray, sub: Instance) -> np.ndarray:
    """(F_o,) the fine faces' indices ``k`` summed into the coarse faces of ``fmap``."""
    n = max(sub.width - 1, 0) * max(sub.height - 1, 0)
    inside = fmap >= 0
    return np.bincount(fmap[inside], weights=k[inside], minlength=n).astype(np.int64)


def coarse_class_bounds(inst: Instance, ref: Point, stride: int, jumps: list[np.ndarray],
                        lows: list[float], target: float, time_limit: float,
                        strokes: str = "first", node_limit: int = 100000,
                        search_limit: float = 60.0) -> tuple[list[float], int, int]:
    """Each class's bound raised through the coarse grids (module doc, (C)): a fine point of
    the class of jumps ``jumps[c]`` (m,) on the full grid ``inst`` restricts on each G_o to
    a point of the coarse class of :func:`coarse_indices` (no singular face if none is
    inside), so the class's least E_angle is at least (1 / s^2) sum_o of that coarse class's
    bound: its lift search with the coarse cuts (:func:`~bendbench.algorithms.liftbound.cut`)
    against U_o target / C (U_o the energy of ``ref``'s restriction, C their sum / s^2; a
    bound min(U, least leaf, least open node) either way). The classes below ``target`` are
    taken in the order of their bounds ``lows``, each coarse class searched once (at most
    ``search_limit`` seconds), until ``time_limit`` seconds are spent. Returns every class's
    bound (max(``lows[c]``, the sum) where reached), the coarse searches made and closed."""
    t0 = time.perf_counter()
    s = int(stride)
    offsets, subs, uppers = _grids(inst, ref, s, strokes)
    ceiling = sum(uppers) / s**2
    share = target / ceiling if ceiling > 0 else 1.0
    out = [float(v) for v in lows]
    F = faces(inst)
    maps = [_face_map(inst, sub, s, px, py) for (px, py), sub in zip(offsets, subs, strict=True)]
    found: dict[tuple[int, bytes], float] = {}
    made = closed = 0
    for c in sorted((c for c in range(len(lows)) if lows[c] < target), key=lows.__getitem__):
        total, k = 0.0, _fine_indices(F, jumps[c])
        for o, sub in enumerate(subs):
            U = uppers[o] * share
            K = _summed(k, maps[o], sub)
            key = (o, K.tobytes())
            if key not in found:
                left = time_limit - (time.perf_counter() - t0)
                if not sub.n_strokes or not sub.mask.all():
                    found[key] = 0.0  # no stroke (least energy 0), or no cut: the trivial bound
                elif left <= 0:
                    found[key] = -math.inf  # out of time: no bound of this class from here
                else:
                    q = np.zeros(sub.n_edges, dtype=np.int64)
                    for f in np.flatnonzero(K):
                        q += cut(sub, int(f), int(K[f]))
                    r = lifted_bound(sub, U, time_limit=min(left, search_limit), q=q,
                                     strokes=strokes, node_limit=node_limit)
                    found[key] = min(r.bound, U)
                    made, closed = made + 1, closed + int(r.complete)
            total += found[key] / s**2
        if math.isfinite(total):
            out[c] = max(out[c], total)
    return out, made, closed
