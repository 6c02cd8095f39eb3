"""``alternate``: alternating descent from a given start (baseline;
``bendbench.algorithms.descent``).

From ``--start`` (a solution file or a baseline's name), or without one from the
``smooth_complex`` field: while E_angle drops, each edge takes its best jump for the current
angles, then the angles are polished with those jumps fixed (by default over the jumps' gauge
class: ``bendbench.algorithms.descent.unwrapped_polish``). E_angle never increases.
"""

from __future__ import annotations

import time

import numpy as np

from bendbench.algorithms.descent import alternate

from .base import RawResult, Runner, SolveRequest, Status, register
from .corner import UNWRAP


def solve(req: SolveRequest) -> RawResult:
    """Alternating descent from the request's start within its time limit."""
    from .smooth_complex import solve as smooth

    t = time.perf_counter()
    inst = req.instance
    if req.start is not None:
        start, whence = tuple(np.asarray(a) for a in req.start), "the given start"
    else:
        s = smooth(req)  # its jumps are the best ones for its angles
        start, whence = (s.alpha, s.beta, s.p_right, s.p_up), "smooth_complex"
    deadline = time.monotonic() + req.remaining()
    (alpha, beta, pr, pu), e, rounds = alternate(inst, start, deadline,  # type: ignore[arg-type]
                                                 unwrap=bool(req.options["unwrap"]))
    return RawResult(Status.FEASIBLE, alpha=alpha, beta=beta, p_right=pr, p_up=pu,
                     solve_s=time.perf_counter() - t, solver_version="bendbench",
                     message=f"{rounds} round(s) of alternating descent from {whence}",
                     extra={"descent_rounds": rounds, "start": whence})


RUNNER = register(Runner(
    name="alternate", summary="alternating descent: best jumps, polish, repeat (baseline)",
    model_classes=frozenset(), formats=(), is_global=False, accepts_start=True,
    available=lambda: None, solve=solve, options={
        "unwrap": UNWRAP,
    },
))
