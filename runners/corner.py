"""``corner``: the corner start, then alternating descent (baseline; the algorithms are
``corner_start`` and ``alternate`` of :mod:`bendbench.algorithms.descent`).

Every free pixel takes its nearest stroke's angle as alpha + beta with alpha at a corner of
its box (models/FORMULATIONS.md, "Sheared optima"); then, while E_angle drops, each edge takes its
best jump for the current angles and the angles are polished with those jumps fixed (by
default over the jumps' gauge class).
"""

from __future__ import annotations

import time

from bendbench.algorithms.descent import UNWRAP, alternate, corner_start

from .base import Kind, RawResult, Runner, SolveRequest, Status, register


def solve(req: SolveRequest) -> RawResult:
    """Corner start and alternating descent within the request's time limit."""
    t = time.perf_counter()
    deadline = time.monotonic() + req.remaining()
    unwrap = bool(req.solver_options["unwrap"])
    (alpha, beta, pr, pu), e, rounds = alternate(req.instance, corner_start(req.instance),
                                                 deadline, unwrap=unwrap)
    return RawResult(Status.FEASIBLE, alpha=alpha, beta=beta, p_right=pr, p_up=pu,
                     solve_s=time.perf_counter() - t, solver_version="bendbench",
                     message=f"corner start, {rounds} round(s) of alternating descent",
                     extra={"descent_rounds": rounds})


RUNNER = register(Runner(
    name="corner", kind=Kind.BASELINE,
    summary="corner start (alpha at a box corner), alternating descent (baseline)",
    model_classes=frozenset(), formats=(), accepts_start=False,
    available=lambda: None, solve=solve, options={"unwrap": UNWRAP},
    deterministic=True,
))
