"""Seeded multi-start descent: many starts, each descended to a local minimum, the best kept.

E_angle has many local minima (every arrangement of the field's singularities is one), and
alternating descent (:func:`bendbench.algorithms.descent.alternate`) stops at the first it
meets. This module makes starts and descends each; the incumbent is the lowest E_angle met.

The starts, in this order (each one counts towards ``starts``):

1. the *base fields*, each descended: the corner start, the complex field and greedy rounding
   (cheapest first, greedy within the time that is left), and a given start if there is one;
2. then, from a random stream seeded by ``seed``, the moves of :data:`CYCLE` in turn:

   - ``kick``: a k x k window of the incumbent set to one random cross (alpha uniform in
     [0, pi/2], beta uniform in [-pi/4, pi/4]);
   - ``turn``: the window's crosses turned by one random angle t in [0, pi/2): alpha + t
     wrapped into [0, pi/2), beta kept;
   - ``graft``: the window takes the angles of the corner field or of greedy's (in turn): the
     incumbent moved towards those fields;
   - ``jitter``: the corner field or greedy's (in turn), every angle moved by Gaussian noise
     of :data:`JITTER` radians and clipped to its box;
   - ``random``: every angle uniform in its box (a plain multi-start's start).

   A window's side k is uniform in [1, max(1, min(H, W) // 2)], its place uniform where it
   fits. Every start is descended in full (a descent of the window and a margin alone, the
   rest fixed, is cheaper but misses most of the improvements a full one finds: the gauge
   class's polish moves the whole field).

A start is accepted when its descended E_angle is below the incumbent's by more than
:data:`bendbench.algorithms.descent.DESCENT_RTOL` (relative). The search stops after
``starts`` starts, at the deadline, or at E_angle 0 (E_angle is a sum of squares). For one
seed and one number of starts the run is the same on one machine (nothing in it reads the
clock but the deadline and greedy's limit).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from bendbench.algorithms.complex_field import smooth_complex
from bendbench.algorithms.descent import DESCENT_RTOL, Point, Trajectory, alternate, corner_start
from bendbench.algorithms.greedy import greedy
from bendbench.ground.energy import best_jumps
from bendbench.ground.instance import Instance

HALF_PI = math.pi / 2
QUARTER_PI = math.pi / 4
#: The moves after the base fields, in turn (module doc).
CYCLE = ("kick", "turn", "graft") * 5 + ("jitter", "random")
#: Standard deviation of a jitter's noise on every angle, radians.
JITTER = 0.2


@dataclass
class MultistartStats:
    """What a multi-start run did.

    Attributes:
        starts: starts made and descended (the base fields included).
        bases: each base field's E_angle after descent.
        tried, improved: per move, how many were made and how many lowered the incumbent.
        stopped: why it stopped (``starts``, ``time limit``, ``E_angle 0``).
        found_by: the start (a base's name or a move's) the final incumbent came from.
    """

    starts: int = 0
    bases: dict[str, float] = field(default_factory=dict)
    tried: dict[str, int] = field(default_factory=lambda: dict.fromkeys(CYCLE, 0))
    improved: dict[str, int] = field(default_factory=lambda: dict.fromkeys(CYCLE, 0))
    stopped: str = ""
    found_by: str = ""


def _bases(inst: Instance, deadline: float, given: Point | None
           ) -> list[tuple[str, Callable[[], Point]]]:
    """The base fields as (name, maker), cheapest first (greedy last, within the time left)."""
    out: list[tuple[str, Callable[[], Point]]] = []
    if given is not None:
        out.append(("the given start", lambda: given))
    out.append(("corner", lambda: corner_start(inst)))
    out.append(("smooth_complex", lambda: smooth_complex(inst)))
    out.append(("greedy", lambda: greedy(inst, True, max(1.0, deadline - time.monotonic()))[:4]))
    return out


def _boxed(inst: Instance, alpha: np.ndarray, beta: np.ndarray) -> Point:
    """The angles clipped to the box (NaN off the mask) with their best jumps."""
    a = np.where(inst.mask, np.clip(alpha, 0.0, HALF_PI), np.nan)
    b = np.where(inst.mask, np.clip(beta, -QUARTER_PI, QUARTER_PI), np.nan)
    return (a, b, *best_jumps(inst, a, b))


def random_point(inst: Instance, rng: np.random.Generator) -> Point:
    """Every alpha uniform in [0, pi/2], every beta in [-pi/4, pi/4], the best jumps."""
    shape = inst.mask.shape
    return _boxed(inst, rng.uniform(0.0, HALF_PI, shape), rng.uniform(-QUARTER_PI, QUARTER_PI,
                                                                      shape))


def jittered(inst: Instance, point: Point, rng: np.random.Generator) -> Point:
    """``point``'s angles moved by Gaussian noise of :data:`JITTER` rad, clipped, best jumps."""
    shape = inst.mask.shape
    return _boxed(inst, point[0] + rng.normal(0.0, JITTER, shape),
                  point[1] + rng.normal(0.0, JITTER, shape))


def window_move(inst: Instance, move: str, cur: Point, source: Point,
                rng: np.random.Generator) -> tuple[Point, tuple[int, int, int]]:
    """``cur`` with one random k x k window changed by ``move`` (``kick``, ``turn`` or
    ``graft`` from ``source``; module doc). Returns the moved point (its jumps the best for its
    angles) and the window (x0, y0, k)."""
    H, W = inst.height, inst.width
    k = int(rng.integers(1, max(1, min(H, W) // 2) + 1))
    y0, x0 = int(rng.integers(0, H - k + 1)), int(rng.integers(0, W - k + 1))
    win = (slice(y0, y0 + k), slice(x0, x0 + k))
    a, b = np.array(cur[0], copy=True), np.array(cur[1], copy=True)
    if move == "kick":
        a[win], b[win] = rng.uniform(0.0, HALF_PI), rng.uniform(-QUARTER_PI, QUARTER_PI)
    elif move == "turn":
        a[win] = np.mod(a[win] + rng.uniform(0.0, HALF_PI), HALF_PI)
    elif move == "graft":
        a[win], b[win] = source[0][win], source[1][win]
    else:
        raise ValueError(f"not a window move: {move!r}")
    return _boxed(inst, a, b), (x0, y0, k)


def multistart(inst: Instance, deadline: float, starts: int | None = None, seed: int = 0,
               unwrap: bool = True, start: Point | None = None,
               trajectory: Trajectory | None = None, t0: float | None = None
               ) -> tuple[Point, float, MultistartStats]:
    """The multi-start search of the module doc until ``starts`` starts (None: no count), the
    deadline (``time.monotonic()``) or E_angle 0. ``seed`` seeds the moves; ``unwrap`` is the
    descent's (:func:`bendbench.algorithms.descent.alternate`); ``start`` (alpha, beta,
    p_right, p_up) a further base field, descended first. Every improvement of the incumbent
    goes into ``trajectory`` (seconds from ``t0``). Returns the best point, its E_angle and
    the statistics."""
    t0 = time.monotonic() if t0 is None else t0
    st = MultistartStats()
    best: Point | None = None
    e_best = math.inf
    bases: dict[str, Point] = {}

    def done() -> bool:
        if starts is not None and st.starts >= starts:
            st.stopped = "starts"
        elif e_best <= 0.0:
            st.stopped = "E_angle 0"
        elif best is not None and time.monotonic() >= deadline:
            st.stopped = "time limit"
        return bool(st.stopped)

    def offer(name: str, point: Point, e: float) -> None:
        nonlocal best, e_best
        if best is None or e < e_best - DESCENT_RTOL * max(abs(e_best), 1e-12):
            if best is not None and name in st.improved:
                st.improved[name] += 1
            best, e_best, st.found_by = point, e, name
            if trajectory is not None:
                trajectory.add(time.monotonic() - t0, e)

    for name, make in _bases(inst, deadline, start):
        if done():
            break
        st.starts += 1
        p, e, _ = alternate(inst, make(), deadline, unwrap=unwrap)
        bases[name], st.bases[name] = p, e
        offer(name, p, e)
    rng = np.random.default_rng(seed)
    fields = [bases[n] for n in ("corner", "greedy") if n in bases]
    while not done():
        move = CYCLE[(st.starts - len(bases)) % len(CYCLE)]
        source = fields[st.tried[move] % len(fields)] if fields else best
        st.tried[move] += 1
        st.starts += 1
        assert best is not None and source is not None
        if move == "random":
            p, e, _ = alternate(inst, random_point(inst, rng), deadline, unwrap=unwrap)
        elif move == "jitter":
            p, e, _ = alternate(inst, jittered(inst, source, rng), deadline, unwrap=unwrap)
        else:
            moved, _ = window_move(inst, move, best, source, rng)
            p, e, _ = alternate(inst, moved, deadline, unwrap=unwrap)
        offer(move, p, e)
    assert best is not None
    return best, e_best, st
