"""``multistart``: seeded multi-start descent (baseline; the algorithm is
:func:`bendbench.algorithms.multistart.multistart`).

The corner start, the complex field and greedy rounding (and ``--start``, if given), each
descended, then seeded starts made from them and from the incumbent (windows kicked, turned
or grafted from the corner and greedy fields, whole fields jittered, uniform random points),
each descended by best jumps and the polish (by default over the jumps' gauge class); the
lowest E_angle is kept. It uses the time it is given: it stops at the time limit, at E_angle
0, or after ``work_limit`` starts. With a number of starts and a seed its answer is the same
on every run on one machine (a suite's repeats vary the seed).
"""

from __future__ import annotations

import time

import numpy as np

from bendbench.algorithms.descent import UNWRAP, Trajectory
from bendbench.algorithms.multistart import CYCLE, multistart
from bendbench.ground.options import DEFAULT, OFF

from .base import (
    SEED_OPTION,
    WORK_OPTION,
    Kind,
    RawResult,
    Runner,
    SolveRequest,
    Status,
    WorkLimit,
    register,
)

#: The seed of the moves when the option says ``default``.
DEFAULT_SEED = 0


def solve(req: SolveRequest) -> RawResult:
    """The multi-start search within the request's time limit (and its starts, if given)."""
    t = time.perf_counter()
    t0 = time.monotonic()
    o = req.solver_options
    work = o.get(WORK_OPTION, OFF)
    seed = o.get(SEED_OPTION, DEFAULT)
    seed = DEFAULT_SEED if seed == DEFAULT else int(seed)
    start = tuple(np.asarray(a) for a in req.start) if req.start is not None else None
    traj = Trajectory([], [])
    point, e, st = multistart(req.instance, t0 + req.remaining(),
                              None if work == OFF else max(1, int(work)), seed,
                              bool(o["unwrap"]), start, traj, t0)  # type: ignore[arg-type]
    alpha, beta, pr, pu = point
    moves = ", ".join(f"{m} {st.improved[m]}/{st.tried[m]}" for m in dict.fromkeys(CYCLE))
    return RawResult(Status.FEASIBLE, alpha=alpha, beta=beta, p_right=pr, p_up=pu,
                     solve_s=time.perf_counter() - t, solver_version="bendbench",
                     message=(f"{st.starts} starts (seed {seed}), best from {st.found_by}; "
                              f"improved/tried: {moves}; stopped: {st.stopped}"),
                     extra={"trajectory": {"t": traj.times, "E_angle": traj.energies},
                            "multistart": {"seed": seed, "starts": st.starts,
                                           "bases": st.bases, "tried": st.tried,
                                           "improved": st.improved, "found_by": st.found_by,
                                           "stopped": st.stopped, "E_angle": e}})


RUNNER = register(Runner(
    name="multistart", kind=Kind.BASELINE,
    summary="seeded multi-start: base fields, kicked/grafted/jittered/random starts, each "
            "descended (baseline)",
    model_classes=frozenset(), formats=(), accepts_start=True,
    available=lambda: None, solve=solve, options={"unwrap": UNWRAP},
    work=WorkLimit("starts", "starts", "one start made and descended, the base fields "
                   "(corner, complex field, greedy) first"),
    seed=f"the moves' random stream; default: {DEFAULT_SEED}",
))
