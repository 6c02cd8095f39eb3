"""A lone singular face's bound from an exact window around it
(:func:`~bendbench.algorithms.faceindex.classes_bound`'s cheap bound, beside the rings').

The class (f, s) holds the points whose one singular face is f, of index s = +-1. E_angle is a
sum of terms; split them into the window's (the pixels within RADIUS of f's four: the edges
between two of them, their strokes and w_beta terms) and the rest. At a point of the class the
window's own faces have index 0 but f's, so the window's terms are at least the least energy
of that class of the window as an instance of its own (a full grid: its points with those
indices have the jumps n_i - n_j plus s on the cut below f), which the lift search with that
cut bounds (:func:`~bendbench.algorithms.liftbound.lifted_bound`: its bound holds whether or
not it closes). The rest is at least the fold bound with the window's edges and strokes given
weight 0 (the w_beta terms outside left at their least, 0). So every point of the class has

    E_angle >= fold bound of the rest + the window's lifted bound,

and a class whose sum reaches the target needs no search of the whole grid. A window without
a stroke counts 0 there. Under the stroke rule "either" the fold does not bound the rest, so
no window is used (:func:`window_bounds` is for the seed's rule).
"""

from __future__ import annotations

import math
import time

import numpy as np

from bendbench.ground.gauge import edge_ends
from bendbench.ground.instance import Instance

from .foldbound import fold_bound
from .liftbound import lifted_bound
from .lifting import cut

#: The window's reach beyond the face's four pixels, in pixels.
RADIUS = 3


def window(inst: Instance, face: int, r: int = RADIUS) -> tuple[Instance, int, np.ndarray]:
    """The window of pixels within ``r`` of face number ``face``'s four (a full grid's) as an
    instance of its own, the face's number there, and the (H, W) mask of its pixels."""
    W, H = inst.width, inst.height
    x, y = face % (W - 1), face // (W - 1)
    x0, x1, y0, y1 = max(0, x - r), min(W, x + 2 + r), max(0, y - r), min(H, y + 2 + r)
    inside = np.zeros((H, W), dtype=bool)
    inside[y0:y1, x0:x1] = True
    keep = inside[inst.stroke_y, inst.stroke_x]
    sub = Instance(name=f"{inst.name}-window{face}", width=x1 - x0, height=y1 - y0,
                   mask=np.ones((y1 - y0, x1 - x0), dtype=bool),
                   stroke_x=inst.stroke_x[keep] - x0, stroke_y=inst.stroke_y[keep] - y0,
                   theta=inst.theta[keep], weight=inst.weight[keep], w_beta=inst.w_beta)
    return sub, (y - y0) * (x1 - x0 - 1) + (x - x0), inside


def window_parts(inst: Instance, face: int, target: float, search_limit: float,
                 deadline: float = math.inf, r: int = RADIUS) -> tuple[float, dict[int, float]]:
    """(rest, {index: window}) of face number ``face``'s classes (module doc): the fold bound
    without the window's terms, and for index +1 and -1 the window's lifted bound against
    ``target`` less the rest, each search at most ``search_limit`` seconds and not past
    ``deadline`` (:func:`time.perf_counter`'s clock); 0 where the window holds no stroke or
    the rest reaches ``target``."""
    sub, local, inside = window(inst, face, r)
    i, j = edge_ends(inst)
    px = inside[inst.mask]
    rest = fold_bound(inst, (~(px[i] & px[j])).astype(float),
                      (~inside[inst.stroke_y, inst.stroke_x]).astype(float)).bound
    parts = {}
    for s in (1, -1):
        parts[s] = 0.0
        if sub.n_strokes and rest < target:
            limit = min(search_limit, deadline - time.perf_counter())
            parts[s] = lifted_bound(sub, target - rest, q=cut(sub, local, s),
                                    time_limit=max(limit, 1e-3)).bound
    return rest, parts


def window_bounds(inst: Instance, faces: list[int], target: float, time_limit: float,
                  search_limit: float = 5.0) -> dict[tuple[int, int], float]:
    """{(face, index): a lower bound of E_angle on that class} (module doc) for the ``faces``
    in turn (a full grid's; index +1 and -1 each), each window searched against ``target``
    less its rest with at most ``search_limit`` seconds, until ``time_limit`` seconds are
    spent (the faces not reached are left out). Each bound is at most ``target``."""
    deadline = time.perf_counter() + time_limit
    out: dict[tuple[int, int], float] = {}
    for f in faces:
        if time.perf_counter() >= deadline:
            break
        rest, parts = window_parts(inst, f, target, search_limit, deadline)
        for s, w in parts.items():
            out[(f, s)] = min(rest + w, target)
    return out
