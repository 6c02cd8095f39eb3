"""``smooth_complex``: the complex 4-direction field, jumps read off (baseline; the algorithm is
:mod:`bendbench.algorithms.complex_field`)."""

from __future__ import annotations

import time

from bendbench.algorithms.complex_field import smooth_complex
from bendbench.ground.energy import energy

from .base import Kind, RawResult, Runner, SolveRequest, Status, register


def solve(req: SolveRequest) -> RawResult:
    """Solve the complex system, read off angles and jumps."""
    t = time.perf_counter()
    alpha, beta, pr, pu = smooth_complex(req.instance)
    e = energy(req.instance, alpha, beta, pr, pu)
    return RawResult(Status.FEASIBLE, objective=e.E_angle, alpha=alpha, beta=beta, p_right=pr,
                     p_up=pu, solve_s=time.perf_counter() - t, solver_version="bendbench",
                     message="complex 4-RoSy solve, best jumps")


RUNNER = register(Runner(
    name="smooth_complex", kind=Kind.BASELINE,
    summary="complex 4-direction field solve, jumps read off (baseline)",
    model_classes=frozenset(), formats=(), accepts_start=False,
    available=lambda: None, solve=solve,
    deterministic=True,
))
