"""The searches of the singular classes (:func:`~bendbench.algorithms.faceindex.classes_bound`)
at one level for all, lowered and raised as the searches close or not, on one process or
several.

The classes' bound is min(top, min over classes of h_c), each h_c a bound of its own class: its
cheap bound, raised by a search (:func:`~bendbench.algorithms.liftbound.lifted_bound` with the
class's jumps) to the level X it was searched against when that search closed, or to the least
open node's bound when it did not. A bound of X needs every class with h_c < X closed at X, and
a search against a lower level prunes more and closes sooner; so every search is made against
the current level X, the least h_c first, each with an even share of the time left (times the
processes free) over the classes still below X:

- a search that closes below X has met a point of its class below X, and its bound is that
  class's least energy: no level above it is reached, and it becomes the top (and X);
- a search that stays open makes X too high: ``high`` = X, and X moves a quarter of the way
  (STEP) down to B, the bound held so far (min(top, min h_c));
- once no class is below X (every one closed at X or above), X moves a quarter of the way up
  to ``high``; once the two meet (LEVEL_RTOL), ``high`` goes back to the top if a search at it
  stayed open because its time ran out (not its nodes: with more time it may close), else
  the search ends. It ends too when the time runs out, so no time is left unused while a
  level could still rise.

What this returns is min(top, min h_c) whatever the order and the time: each h_c only grows
and is a bound of its class, and a class never searched keeps its cheap bound.

With ``jobs`` > 1 the searches run on that many worker processes (a fork server's children:
safe beside threads), and one more task (``side``: R_0's search, :func:`~bendbench.
algorithms.faceindex.lift_bound`) can share them, its result lowering ``top`` when it comes.
"""

from __future__ import annotations

import concurrent.futures as cf
import math
import multiprocessing as mp
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from bendbench.ground.instance import Instance

from .liftbound import LiftResult, lifted_bound
from .lifting import unlift

#: Where the level's search stops: high - X at most this share of the top.
LEVEL_RTOL = 1e-3
#: How far the level moves, as a share of the way to where it goes (module doc).
STEP = 0.25


@dataclass
class Levels:
    """:func:`search_levels`' answer: every class's bound ``held`` (its cheap bound where it was
    not searched), min(top, min held) as ``bound``, the highest level at which every class
    closed (``level``; -inf if none), the counts, the least leaf met (``best``, its point) and
    the side task's result (None without one)."""

    bound: float
    held: list[float]
    level: float
    searched: int
    closed: int
    nodes: int
    best: float
    point: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None
    side: Any


def _search(inst: Instance, level: float, share: float, q: np.ndarray, strokes: str,
            node_limit: int) -> LiftResult:
    """One class's search against ``level`` (a worker's task)."""
    return lifted_bound(inst, level, time_limit=max(share, 1e-3), q=q, strokes=strokes,
                        node_limit=node_limit)


class _Inline:
    """An executor that runs each task when it is submitted (one process)."""

    def submit(self, fn: Callable[..., Any], *args: Any, **kwargs: Any) -> cf.Future[Any]:
        fut: cf.Future[Any] = cf.Future()
        fut.set_result(fn(*args, **kwargs))
        return fut


def search_levels(inst: Instance, lows: list[float], jumps: list[np.ndarray], top: float,
                  time_limit: float, strokes: str = "first", node_limit: int = 100000,
                  jobs: int = 1, side: Callable[..., Any] | None = None,
                  side_cap: Callable[[Any], float] | None = None) -> Levels:
    """min(``top``, every class's bound) (module doc) within ``time_limit`` seconds: class c
    has the cheap bound ``lows[c]`` and the jumps ``jumps[c]`` (m,); ``jobs`` processes;
    ``side`` (picklable, called as ``side(time_limit=...)`` with the whole ``time_limit``)
    runs beside the searches, and ``side_cap`` of its result (at most ``top``) lowers ``top``
    when it is done."""
    t0 = time.perf_counter()
    held = [float(v) for v in lows]
    st = _State(top)
    pool: Any = _Inline() if jobs <= 1 else cf.ProcessPoolExecutor(
        jobs, mp.get_context("forkserver"))
    busy: dict[cf.Future[Any], tuple[int, float, float]] = {}
    side_out = None
    try:
        if side is not None:  # in one process: run here, its result taken below
            busy[pool.submit(side, time_limit=time_limit)] = (-1, top, 0.0)
        while True:
            left = time_limit - (time.perf_counter() - t0)
            side_busy = any(k < 0 for k, _, _ in busy.values())
            inflight = {k for k, _, _ in busy.values()}
            below = [c for c in range(len(held)) if held[c] < st.X and c not in inflight]
            if left > 0 and below and len(busy) < max(jobs, 1):
                c = min(below, key=held.__getitem__)
                share = left * max(jobs - int(side_busy), 1) / len(below)
                busy[pool.submit(_search, inst, st.X, share, jumps[c], strokes,
                                 node_limit)] = (c, st.X, share)
                continue
            if len(busy) == int(side_busy) and not below:  # no class below X, none searched
                if left > 0 and st.rise(min([st.top, *held])):
                    continue
                if not busy:
                    break
            elif not busy:
                break  # the time is up
            done, _ = cf.wait(list(busy), return_when=cf.FIRST_COMPLETED)
            for fut in done:
                c, level, share = busy.pop(fut)
                if c < 0:
                    side_out = fut.result()
                    st.cap(side_cap(side_out) if side_cap else st.top)
                    continue
                r = fut.result()
                st.searched += 1
                st.nodes += r.nodes
                held[c] = max(held[c], r.bound)
                st.closed += int(r.complete)
                if r.a is not None and r.b is not None and r.best < st.best:
                    st.best, st.point = r.best, unlift(inst, r.a, r.b, r.k, jumps[c])
                if r.complete and r.bound < level:
                    st.cap(r.bound)  # a point below the level: no bound above its class's
                elif not r.complete:
                    st.fail(level, min([st.top, *held]), r.seconds >= 0.5 * share)
    except BaseException:
        if isinstance(pool, cf.ProcessPoolExecutor):
            for proc in list(getattr(pool, "_processes", {}).values()):
                proc.terminate()
            pool.shutdown(wait=True, cancel_futures=True)
        raise
    if isinstance(pool, cf.ProcessPoolExecutor):
        pool.shutdown(wait=True)
    bound = min([st.top, *held])
    return Levels(bound, held, st.level, st.searched, st.closed, st.nodes, st.best, st.point,
                  side_out)


class _State:
    """The level X, the least level found too high (``high``), the highest at which every
    class closed (``level``), the top, the counts and the least leaf."""

    def __init__(self, top: float) -> None:
        self.top = self.high = self.X = top
        self.level = -math.inf
        self.timed = False  # whether a search at ``high`` stayed open for want of time
        self.searched = self.closed = self.nodes = 0
        self.best = math.inf
        self.point: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None = None

    def cap(self, value: float) -> None:
        """The top lowered to ``value`` (R_0's bound, or a class's least energy): no level
        above it."""
        self.top = min(self.top, value)
        self.high = min(self.high, self.top)
        self.X = min(self.X, self.top)

    def fail(self, high: float, held: float, timed: bool) -> None:
        """A search at level ``high`` did not close (``timed``: it used its time, rather than
        stopping at its node limit): X a quarter of the way down from it to the bound ``held``
        (to that bound, within the tolerance)."""
        if high < self.high:
            self.high, self.timed = high, timed
        elif high == self.high:
            self.timed = self.timed or timed
        base = max(held, self.level)
        self.X = min(self.X, self.high - STEP * (self.high - base))
        if self.X - base <= LEVEL_RTOL * max(abs(self.top), 1.0):
            self.X = base  # within the tolerance of the bound held: the level is that

    def rise(self, held: float) -> bool:
        """Every class is at X or above: record it, and X a quarter of the way up to
        ``high``. Where the two have met, ``high`` goes back to the top if a search at it
        stayed open for want of time (the caller has time left: the searches get longer
        shares as fewer classes lie below the level); else False: done."""
        self.level = max(self.level, min(self.X, held))
        tol = LEVEL_RTOL * max(abs(self.top), 1.0)
        if self.high - self.X <= 2 * tol:
            if self.top - self.X <= 2 * tol or not self.timed:
                return False
            self.high, self.timed = self.top, False
        self.X += STEP * (self.high - self.X)
        return True
