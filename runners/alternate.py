"""``alternate``: alternating descent from a given start (baseline; the algorithm is
:func:`bendbench.algorithms.descent.alternate`).

From ``--start`` (a solution file or a baseline's name), or without one from the
``smooth_complex`` field: while E_angle drops, each edge takes its best jump for the current
angles, then the angles are polished with those jumps fixed (by default over the jumps' gauge
class). E_angle never increases.
"""

from __future__ import annotations

import time

import numpy as np

from bendbench.algorithms.complex_field import smooth_complex
from bendbench.algorithms.descent import UNWRAP, alternate

from .base import Kind, RawResult, Runner, SolveRequest, Status, register


def solve(req: SolveRequest) -> RawResult:
    """Alternating descent from the request's start within its time limit."""
    t = time.perf_counter()
    inst = req.instance
    if req.start is not None:
        start, whence = tuple(np.asarray(a) for a in req.start), "the given start"
    else:
        start, whence = smooth_complex(inst), "smooth_complex"  # its jumps are the best
    deadline = time.monotonic() + req.remaining()
    (alpha, beta, pr, pu), e, rounds = alternate(inst, start, deadline,  # type: ignore[arg-type]
                                                 unwrap=bool(req.solver_options["unwrap"]))
    return RawResult(Status.FEASIBLE, alpha=alpha, beta=beta, p_right=pr, p_up=pu,
                     solve_s=time.perf_counter() - t, solver_version="bendbench",
                     message=f"{rounds} round(s) of alternating descent from {whence}",
                     extra={"descent_rounds": rounds, "start": whence})


RUNNER = register(Runner(
    name="alternate", kind=Kind.BASELINE,
    summary="alternating descent: best jumps, polish, repeat (baseline)",
    model_classes=frozenset(), formats=(), accepts_start=True,
    available=lambda: None, solve=solve, options={"unwrap": UNWRAP},
))
