"""Branch and bound over face indices: every point of a grid without holes falls in one class
of its faces' indices k (:mod:`bendbench.algorithms.singularities`), and min E_angle is at least
the least of the classes' bounds.

- **No singular face**: R_0 (:func:`~bendbench.algorithms.liftbound.lifted_bound`).
- **One singular face f, k_f = s = +-1**, every other face 0: the jumps are n_i - n_j plus s
  on the cut below f (:func:`~bendbench.algorithms.liftbound.cut`), so the class's least
  E_angle is the lifted search with those jumps.
- **Two singular faces f, g sharing an edge e, k_f = -k_g = +-1**, every other face 0: the
  jumps are n_i - n_j plus +-1 on e (one sign for each orientation): the lifted search again.
- **A face with |k_f| >= 2**: its four residuals sum to at least pi in size, so its edge terms
  to pi^2 / 2 at least (Cauchy-Schwarz, as FACE_COST): pi^2 / 2 plus the fold bound without
  its edges.
- **Any other point with two or more singular faces** holds a pair of them that shares no edge
  or shares one with indices of one sign (the faces' adjacency graph has no triangle, so three
  cannot all share edges): the pair's least edge energy (2 FACE_COST, or pi^2 / 3 for one sign
  over a shared edge: 2 (pi/2)^2 (4 + 4 + 2) / 15) plus the fold bound without their edges.

Each search's class holds only points whose one or two singular faces cost their pair or face
bound (the fold without their edges, plus FACE_COST or PAIR_COST_SHARED; a lone face also pays
on every ring of faces around it: :func:`single_face_bounds`, and under the seed's stroke rule
the exact energy of a window around it plus the fold outside: :mod:`~bendbench.algorithms.
windows`), so a class whose bound reaches
the target T is not searched; the others are searched at one level for all, at most T,
moved down and up as searches stay open or close (:mod:`~bendbench.algorithms.classsearch`),
and a class not searched, or
whose searches stay open, keeps the larger of its cheap bound and its searches'.

Under the stroke rule "either" the same classes bound min E_either: the searches take that
rule (:mod:`~bendbench.algorithms.liftbound`), every class constant is an edge energy (the
same under either rule), and the fold, which bounds only the first direction's strokes, gives
way to 0 for the rest of the energy (:class:`~bendbench.algorithms.singularities.NoFold`).
With that rest the classes of two or more faces are split finer: exactly two faces apart,
and exactly an alternating chain of three, are searched (their cuts summed:
:func:`apart_pairs`, :func:`alternating_chains`); two neighbours of one sign cost
PAIR_COST_SAME, any other three THREE_COST_OTHER and four or more FOUR_COST.
"""

from __future__ import annotations

import functools
import itertools
import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from bendbench.ground.instance import Instance

from .classsearch import search_levels
from .coarsen import Point, coarse_class_bounds, coarse_lifted_bound, r0_figures
from .liftbound import LiftResult, cut, lifted_bound, unlift
from .singularities import (
    FACE_COST,
    FoldDrops,
    NoFold,
    face_folds,
    faces,
    singular_bound,
    without_holes,
)
from .windows import window_bounds

#: The least edge energy of a face of index |k| >= 2, of two faces sharing an edge with
#: indices -1 and 1 (two unit faces of one orientation: 2 (pi/2)^2 (4 + 4 - 2) / 15, the
#: least norm of residuals with those two sums) and with indices of one sign (module doc).
FACE_COST_2 = math.pi ** 2 / 2
PAIR_COST_SHARED = math.pi ** 2 / 5
PAIR_COST_SAME = math.pi ** 2 / 3
#: The least edge energy of faces of unit index, 2 (pi/2)^2 t'(4I - A)^-1 t (A: which of
#: them share an edge, t their indices): three in a chain with alternating signs 2 pi^2 / 7;
#: any other three pi^2/5 + pi^2/8 (a dipole and a lone face); four or more pi^2 / 3 (a
#: square of four, alternating: more faces' constraints only raise the least norm).
THREE_COST = 2 * math.pi ** 2 / 7
THREE_COST_OTHER = math.pi ** 2 / 5 + math.pi ** 2 / 8
FOUR_COST = math.pi ** 2 / 3


#: The share of the classes' time the windows around lone faces take at most
#: (:mod:`~bendbench.algorithms.windows`).
WINDOW_SHARE = 0.25
#: The share of the classes' time their coarse grids' searches take at most (``coarse``).
COARSE_SHARE = 0.5
#: How many searches :func:`targeted_bound` makes at most.
ATTEMPTS = 5


def targeted_bound(inst: Instance, upper: float, cap: float, floor: float,
                   time_limit: float, node_limit: int = 10**7, strokes: str = "first",
                   find_point: bool = True) -> tuple[LiftResult, list[LiftResult]]:
    """The best bound of R_0 that matters within ``time_limit`` seconds. No bound above
    T = min(``cap``, ``upper``) is needed (the caller's bound is at most ``cap``), and a lower
    upper value prunes more (the bound is min(T, ...)), so the search runs against T with a
    quarter of the time; while it stays open, T is bisected between the best bound closed so
    far (at first ``floor``, the bound already held) and the least T left open, each search but
    the last with half the time left, ATTEMPTS searches at most. Once one closes below
    ``upper``, a last search against ``upper`` with half the time left looks for a point below
    it (each leaf is one; not when ``find_point`` is False). Returns the attempt of the highest
    bound (with the least leaf of all attempts as its ``best`` point) and every attempt;
    ``strokes`` the stroke rule (:func:`~bendbench.algorithms.liftbound.lifted_bound`)."""
    t0 = time.perf_counter()
    low, high = floor, min(cap, upper)
    T = high
    runs: list[LiftResult] = []
    for attempt in range(ATTEMPTS):
        left = time_limit - (time.perf_counter() - t0)
        share = left if attempt == ATTEMPTS - 1 else left / (4 if attempt == 0 else 2)
        r = lifted_bound(inst, T, node_limit=node_limit, time_limit=max(share, 1e-3),
                         strokes=strokes)
        runs.append(r)
        if r.complete and (T >= high or r.best < T):
            break  # the cap reached, or the least point below T met: nothing higher to prove
        if r.complete:
            low = max(low, r.bound)
        else:
            high = T
        if time.perf_counter() - t0 >= time_limit or high - low <= 1e-3 * max(high, 1.0):
            break
        T = 0.5 * (low + high)
    left = time_limit - (time.perf_counter() - t0)
    done = max(runs, key=lambda x: x.bound)
    if find_point and done.complete and done.upper < upper and done.best == math.inf \
            and left > 0:
        # the bound is held; half the time left looks for a point below ``upper``
        runs.append(lifted_bound(inst, upper, node_limit=node_limit, time_limit=left / 2,
                                 strokes=strokes))
    top = max(runs, key=lambda x: x.bound)
    least = min(runs, key=lambda x: x.best)
    return LiftResult(top.bound, least.best, least.a, least.b, least.k, top.complete,
                      sum(x.nodes for x in runs), sum(x.leaves for x in runs),
                      sum(x.qps for x in runs), time.perf_counter() - t0, top.upper), runs


@dataclass(frozen=True)
class ClassesResult:
    """The bound of the singular classes (module doc) against ``target``: ``bound`` (at most
    ``target``), the cheap parts (``face_2``: |k| >= 2; ``pairs``: two faces other than one
    dipole), how many single-face and dipole classes (each index sign one) were under the
    target, how many searches were made and closed, and the least leaf met (``best``, its
    ``point``) if any, the highest level at which every class closed (``level``), the side
    task's result (:func:`~bendbench.algorithms.classsearch.search_levels`) and how many
    classes their windows put at the target (``windowed``: :mod:`~bendbench.algorithms.
    windows`; not searched), how many more the coarse grids put there (``coarsened``;
    :func:`~bendbench.algorithms.coarsen.coarse_class_bounds`, its searches made and closed).
    """

    bound: float
    target: float
    face_2: float
    pairs: float
    classes: int
    searched: int
    closed: int
    nodes: int
    seconds: float
    best: float
    point: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None
    level: float = -math.inf
    side: Any = None
    windowed: int = 0
    coarsened: int = 0
    coarse_searches: int = 0
    coarse_closed: int = 0


#: The most rings around a face :func:`single_face_bounds` takes.
RINGS = 3


def ring_edges(inst: Instance, face: int, r: int) -> np.ndarray | None:
    """The 8r + 4 edges (edge_ends' order) around the (2r+1) x (2r+1) faces centred on face
    number ``face`` of a full grid, or None where they leave the grid."""
    W, H = inst.width, inst.height
    x, y = face % (W - 1), face // (W - 1)
    x0, x1, y0, y1 = x - r, x + r + 1, y - r, y + r + 1  # the block's corner pixels
    if x0 < 0 or y0 < 0 or x1 > W - 1 or y1 > H - 1:
        return None
    xs, ys = np.arange(x0, x1), np.arange(y0, y1)
    nr = H * (W - 1)
    return np.concatenate([y0 * (W - 1) + xs, y1 * (W - 1) + xs,
                           nr + ys * W + x0, nr + ys * W + x1])


def single_face_bounds(inst: Instance, folds: np.ndarray, drops: FoldDrops | NoFold
                       ) -> np.ndarray:
    """(F,) a lower bound of E_angle at every point whose one singular face is f, of index
    +-1: around f every ring of faces (:func:`ring_edges`) encloses index +-1, so its 8r + 4
    residuals sum to pi/2 in size and its edge terms to pi^2 / (16 r + 8) at least; the rings
    are disjoint, so for each m (RINGS at most) the rings up to m plus the fold bound without
    them is a bound (``drops``: the fold without sets of edges), and so is FACE_COST plus
    ``folds`` (the fold without f's edges)."""
    nf = faces(inst).shape[0]
    out = FACE_COST + np.asarray(folds, dtype=float)
    for m in range(1, RINGS + 1):
        rows = [(f, ring) for f in range(nf) if (ring := [ring_edges(inst, f, r)
                                                          for r in range(m + 1)])[-1] is not None]
        if not rows:
            break
        cost = sum(math.pi ** 2 / (16 * r + 8) for r in range(m + 1))
        sets = np.array([np.concatenate(ring) for _, ring in rows])
        rest = np.maximum(drops.without(sets), 0.0)
        idx = np.array([f for f, _ in rows])
        out[idx] = np.maximum(out[idx], cost + rest)
    return out


def _pairs(inst: Instance) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """For every pair of faces: whether they share an edge (P,), the edges of both (P, 8; a
    shared one once, -1 for the other) and the shared edge (P,) (-1 for none)."""
    F = faces(inst)
    a, b = np.triu_indices(F.shape[0], k=1)
    both = np.concatenate([F[a], F[b]], axis=1)
    in_a = (F[b][:, :, None] == F[a][:, None, :]).any(axis=2)  # (P, 4): g's edges in f
    shared_edge = np.where(in_a.any(axis=1), np.where(in_a, F[b], -1).max(axis=1), -1)
    both[:, 4:][in_a] = -1
    return shared_edge >= 0, both, shared_edge


#: A class of face indices searched with the jumps of its terms (:func:`class_jumps`): each
#: ``("cut", face, index)`` (:func:`~bendbench.algorithms.liftbound.cut`) or ``("edge", edge,
#: jump)``, summed.
Spec = tuple[tuple[str, int, int], ...]
#: The most classes of two faces apart that :func:`apart_pairs` lists for a search; past it
#: they keep their cheap bound (memory and time: a 64x64 grid has 8 million pairs).
MAX_PAIR_CLASSES = 200000


def class_jumps(inst: Instance, spec: Spec, sign: int = 1) -> np.ndarray:
    """(m,) the jumps of a class's terms (:data:`Spec`), times ``sign``."""
    q = np.zeros(inst.n_edges, dtype=np.int64)
    for kind, at, index in spec:
        if kind == "cut":
            q += cut(inst, at, index)
        else:
            q[at] += index
    return sign * q


def apart_pairs(inst: Instance, target: float, shared: np.ndarray | None = None
                ) -> list[tuple[float, Spec]] | None:
    """For every two faces f, g that share no edge, the cheap bound of the points whose
    singular faces are exactly f and g, of unit index, and the terms of two of their four
    sign classes (the other two are their negatives): FACE_COST each, and the rings of one
    of them that neither hold the other nor touch its edges (rings up to the Chebyshev
    distance less 2; each encloses that face's index alone: :func:`single_face_bounds`).
    Only the pairs whose bound lies below ``target``; None when they are more than
    MAX_PAIR_CLASSES. Every other term is left at 0: for a rest bounded by 0 (NoFold).
    ``shared``: :func:`_pairs`' first part, made here if not given."""
    F = faces(inst)
    W, H = inst.width, inst.height
    shared = _pairs(inst)[0] if shared is None else shared
    a, b = np.triu_indices(F.shape[0], k=1)
    a, b = a[~shared], b[~shared]
    x, y = np.arange(F.shape[0]) % (W - 1), np.arange(F.shape[0]) // (W - 1)
    fits = np.minimum.reduce([np.full(x.size, RINGS), x, y, W - 2 - x, H - 2 - y])
    cost = np.cumsum([0.0] + [math.pi ** 2 / (16 * r + 8) for r in range(1, RINGS + 1)])
    d = np.maximum(np.abs(x[a] - x[b]), np.abs(y[a] - y[b]))
    rings = np.maximum(cost[np.clip(np.minimum(fits[a], d - 2), 0, RINGS)],
                       cost[np.clip(np.minimum(fits[b], d - 2), 0, RINGS)])
    low = 2 * FACE_COST + rings
    keep = np.flatnonzero(low < target)
    if 2 * keep.size > MAX_PAIR_CLASSES:
        return None
    return [(float(low[k]), (("cut", int(a[k]), 1), ("cut", int(b[k]), sign)))
            for k in keep for sign in (1, -1)]


def alternating_chains(inst: Instance, target: float, shared: np.ndarray | None = None
                       ) -> list[tuple[float, Spec]]:
    """For every chain of three faces f - h - g (h shares an edge with each), the terms of
    the points whose singular faces are exactly those, of indices 1, -1, 1 (their negatives
    are the other sign class) with their cheap bound THREE_COST, where it lies below
    ``target``; for a rest of the energy bounded by 0 (NoFold). ``shared``: as
    :func:`apart_pairs`'."""
    if THREE_COST >= target:
        return []
    F = faces(inst)
    shared = _pairs(inst)[0] if shared is None else shared
    a, b = np.triu_indices(F.shape[0], k=1)
    near: dict[int, list[int]] = {}
    for f, g in zip(a[shared], b[shared], strict=True):
        near.setdefault(int(f), []).append(int(g))
        near.setdefault(int(g), []).append(int(f))
    return [(THREE_COST, (("cut", f, 1), ("cut", h, -1), ("cut", g, 1)))
            for h, ends in sorted(near.items()) for f, g in itertools.combinations(ends, 2)]


def classes_bound(inst: Instance, target: float, time_limit: float,
                  drops: FoldDrops | NoFold | None = None, strokes: str = "first",
                  node_limit: int = 100000, jobs: int = 1,
                  side: Callable[..., Any] | None = None,
                  side_cap: Callable[[Any], float] | None = None, coarse: int = 1,
                  ref: Point | None = None) -> ClassesResult:
    """The least E_angle bound over every point with a singular face (module doc), at most
    ``target``, within ``time_limit`` seconds and ``node_limit`` nodes a search (``drops``:
    the fold without sets of edges, made here if not given: :class:`NoFold` under
    ``strokes="either"``, whose energy the fold does not bound), the classes searched at one
    level on ``jobs`` processes beside the task ``side``, handed the time left after the
    windows (:func:`~bendbench.algorithms.classsearch.search_levels`); with ``coarse`` >= 2
    the classes still below the level after the windows are first bounded through the coarse
    grids of that stride (:func:`~bendbench.algorithms.coarsen.coarse_class_bounds`, shares
    of the reference ``ref``, COARSE_SHARE of the time); a grid whose pixels are not all
    free, or without faces, is a ValueError."""
    t0 = time.perf_counter()
    F = faces(inst)
    if not inst.mask.all() or F.shape[0] == 0 or inst.n_strokes == 0:
        raise ValueError("the classes of face indices need a full grid with faces and strokes")
    drops = drops or (NoFold(inst) if strokes == "either" else FoldDrops(inst))
    folds = np.maximum(face_folds(inst, drops), 0.0)
    face_2 = FACE_COST_2 + float(folds.min())
    pairs = math.inf
    searched: list[tuple[float, Spec]] = []  # the classes of two or three faces to search
    if F.shape[0] > 1:
        shared, both, edge = _pairs(inst)
        rest = np.maximum(drops.without(both), 0.0)
        other = np.where(shared, PAIR_COST_SAME, 2 * FACE_COST) + rest
        pairs = float(other.min())
        if isinstance(drops, NoFold):  # two faces apart and chains of three are searched
            apart = apart_pairs(inst, min(target, face_2, THREE_COST_OTHER, FOUR_COST), shared)
            if apart is not None:  # else they keep the pairs' bound, 2 FACE_COST
                pairs = min(PAIR_COST_SAME, THREE_COST_OTHER, FOUR_COST)
                searched += apart + alternating_chains(inst, min(target, face_2, pairs), shared)
        searched += [(float(PAIR_COST_SHARED + rest[k]), (("edge", int(edge[k]), 1),))
                    for k in np.flatnonzero(shared & (PAIR_COST_SHARED + rest < target))]
    T = min(target, face_2, pairs)
    single = single_face_bounds(inst, folds, drops)
    todo = [(float(single[f]), (("cut", f, 1),)) for f in range(F.shape[0])
            if single[f] < T] + [d for d in searched if d[0] < T]
    todo.sort(key=lambda c: c[0])
    runs = [(low, spec, sign) for low, spec in todo for sign in (1, -1)]
    if not isinstance(drops, NoFold):  # the seed's rule: a window around each lone face
        lone = [spec[0][1] for _, spec in todo if spec[0][0] == "cut" and len(spec) == 1]
        wb = window_bounds(inst, lone, T, WINDOW_SHARE * time_limit)
        runs = [(max(low, wb.get((spec[0][1], sign), low)) if spec == (("cut", spec[0][1], 1),)
                 else low, spec, sign) for low, spec, sign in runs]
    lows = [low for low, _, _ in runs]
    jumps = [class_jumps(inst, spec, sign) for _, spec, sign in runs]
    windowed, made, closed = sum(low >= T for low in lows), 0, 0
    if coarse > 1 and ref is not None:
        lows, made, closed = coarse_class_bounds(inst, ref, coarse, jumps, lows, T,
                                                 COARSE_SHARE * time_limit, strokes, node_limit)
    out = search_levels(inst, lows, jumps, T, time_limit - (time.perf_counter() - t0),
                        strokes, node_limit, jobs, side, side_cap)
    return ClassesResult(out.bound, T, face_2, pairs, len(runs), out.searched, out.closed,
                         out.nodes, time.perf_counter() - t0, out.best, out.point, out.level,
                         out.side, windowed, sum(low >= T for low in lows) - windowed, made,
                         closed)


@dataclass(frozen=True)
class LiftOutcome:
    """:func:`lift_bound`'s answer: ``bound`` <= min E_angle (E_either under that stroke rule),
    the best point its searches met (``point``, its ``energy`` under the rule; None if none
    was below the upper value) and its figures
    (for a record)."""

    bound: float
    point: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None
    energy: float
    figures: dict[str, Any]


def lift_bound(inst: Instance, upper: float, fold: float, time_limit: float,
               strokes: str = "first", node_limit: int = 10**7,
               goal: float = math.inf, jobs: int = 1, coarse: int = 1,
               ref: Point | None = None, coarse_classes: int = 1) -> LiftOutcome:
    """min(R_0, the singular classes' bound) (module doc) within ``time_limit`` seconds: R_0
    searched by :func:`targeted_bound` against ``upper`` with half the time (all of it where
    no class will be searched: B_sing at or above what R_0 is searched against, or a grid
    that is not full), then, where B_sing lies below what R_0 reached, the classes against
    that (on a full grid; elsewhere B_sing stands for them). ``fold`` is the bound already held
    (the searches' floor). A grid with holes or without strokes gets no bound (-inf). Under
    ``strokes="either"`` it bounds min E_either: the searches take that rule, and the fold
    gives way to 0 (:class:`~bendbench.algorithms.singularities.NoFold`) in B_sing and the
    classes. ``node_limit``: the nodes of each search at most. ``goal``: the bound sought;
    R_0 is searched against min(``upper``, ``goal``) and no further (and the time left goes
    to the classes, not to a search for a point below ``upper``), so the classes, searched
    against what R_0 reached, have fewer members below it and need fewer nodes each.
    ``jobs`` > 1: R_0 and the classes at once on that many processes, R_0 with the whole time
    on one of them, the classes against min(``upper``, ``goal``) on the others (and on all
    once R_0 is done, whose bound then caps them). ``coarse`` >= 2: R_0 bounded through the
    coarse grids of that stride instead, their searches against the reference point ``ref``'s
    restrictions (:func:`~bendbench.algorithms.coarsen.coarse_lifted_bound`);
    ``coarse_classes`` >= 2: the singular classes first through the coarse grids of that
    stride (:func:`classes_bound`, shares of ``ref``)."""
    t0 = time.perf_counter()
    drops = NoFold(inst) if strokes == "either" else FoldDrops(inst)
    bs = singular_bound(inst, drops)
    figures: dict[str, Any] = {"singular_bound": bs}
    if math.isfinite(goal):
        figures["lift_goal"] = goal
    if not (inst.n_strokes and without_holes(inst)):  # no lift: no bound of this method
        return LiftOutcome(-math.inf, None, math.inf, {**figures, "lift_bound": None})
    cap = min(upper, goal)
    classes = bool(inst.mask.all() and faces(inst).shape[0]) and bs < cap
    r0: Callable[..., Any] = functools.partial(
        targeted_bound, inst, upper, cap, fold, node_limit=node_limit, strokes=strokes,
        find_point=goal >= upper)
    if coarse > 1:
        if ref is None:
            raise ValueError("R_0 through coarse grids needs a reference point")
        r0 = functools.partial(coarse_lifted_bound, inst, ref, coarse, strokes=strokes,
                               node_limit=node_limit, goal=cap)
    c = None
    if coarse_classes > 1 and ref is None:
        raise ValueError("the classes through coarse grids need a reference point")
    if classes and jobs > 1:  # R_0 beside the classes, with the time the windows leave
        figures["lift_jobs"] = jobs
        c = classes_bound(inst, cap, time_limit, drops, strokes, min(node_limit, 100000),
                          jobs, r0, lambda out: out[0].bound, coarse_classes, ref)
        r, runs = c.side
    else:
        start = time_limit - (time.perf_counter() - t0)  # B_sing's face folds took the rest
        r, runs = r0(time_limit=start if not classes else start / 2)
        left = time_limit - (time.perf_counter() - t0)
        if classes and bs < r.bound and left > 0:
            c = classes_bound(inst, r.bound, left, drops, strokes, min(node_limit, 100000),
                              coarse=coarse_classes, ref=ref)
    point, least = None, math.inf
    if r.a is not None and r.b is not None:
        point, least = unlift(inst, r.a, r.b, r.k), r.best
    figures.update(r0_figures(r, runs, coarse))
    singular = bs
    if c is not None:
        singular = max(bs, c.bound)
        figures.update({"classes_bound": c.bound, "classes_target": c.target,
                        "classes_windowed": c.windowed,
                        **({"classes_coarsened": c.coarsened,
                            "classes_coarse_searches": c.coarse_searches,
                            "classes_coarse_closed": c.coarse_closed}
                           if coarse_classes > 1 else {}),
                        "classes_face_2": c.face_2, "classes_pairs": c.pairs,
                        "classes": c.classes, "classes_searched": c.searched,
                        "classes_closed": c.closed, "classes_nodes": c.nodes,
                        "classes_level": c.level, "classes_seconds": round(c.seconds, 3)})
        if c.point is not None and c.best < least:
            point, least = c.point, c.best
    lift = min(singular, r.bound)
    figures["lift_bound"] = lift
    return LiftOutcome(lift, point, least, figures)
