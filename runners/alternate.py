"""``alternate``: alternating descent from a given start (baseline; the algorithm is
:func:`bendbench.algorithms.descent.alternate`).

From ``--start`` (a solution file or a baseline's name), or without one from the field of
the ``from`` option (``smooth_complex``, the default, ``greedy`` or ``corner``, made inside
the runner's own time): while E_angle drops, each edge takes its best jump for the current
angles, then the angles are polished with those jumps fixed (by default over the jumps' gauge
class). E_angle never increases.
"""

from __future__ import annotations

import time

import numpy as np

from bendbench.algorithms.complex_field import smooth_complex
from bendbench.algorithms.descent import UNWRAP, alternate, corner_start
from bendbench.algorithms.greedy import greedy
from bendbench.ground.options import choice

from .base import Kind, RawResult, Runner, SolveRequest, Status, register


def solve(req: SolveRequest) -> RawResult:
    """Alternating descent from the request's start within its time limit."""
    t = time.perf_counter()
    inst = req.instance
    deadline = time.monotonic() + req.remaining()
    if req.start is not None:
        start, whence = tuple(np.asarray(a) for a in req.start), "the given start"
    else:
        whence = req.solver_options["from"]
        start = FROM[whence](inst, deadline)
    (alpha, beta, pr, pu), e, rounds = alternate(inst, start, deadline,  # type: ignore[arg-type]
                                                 unwrap=bool(req.solver_options["unwrap"]))
    return RawResult(Status.FEASIBLE, alpha=alpha, beta=beta, p_right=pr, p_up=pu,
                     solve_s=time.perf_counter() - t, solver_version="bendbench",
                     message=f"{rounds} round(s) of alternating descent from {whence}",
                     extra={"descent_rounds": rounds, "start": whence})


#: The fields ``from`` names: (instance, deadline) -> point.
FROM = {
    "smooth_complex": lambda inst, deadline: smooth_complex(inst),  # its jumps are the best
    "greedy": lambda inst, deadline: greedy(inst, True, max(1.0, deadline - time.monotonic()))[:4],
    "corner": lambda inst, deadline: corner_start(inst),
}

RUNNER = register(Runner(
    name="alternate", kind=Kind.BASELINE,
    summary="alternating descent: best jumps, polish, repeat (baseline)",
    model_classes=frozenset(), formats=(), accepts_start=True,
    available=lambda: None, solve=solve, options={
        "unwrap": UNWRAP,
        "from": choice("from", tuple(FROM), "smooth_complex",
                       "without --start: the field descended (made within the time limit)"),
    },
    deterministic=True,
))
