"""``lns``: windowed improvement (a large-neighbourhood search; the loop is
:func:`bendbench.algorithms.lns.lns`, the window solvers :mod:`bendbench.runners.windows`).

Start: ``--start`` (a solution file or a baseline's name) or, without one, the best (lowest
E_angle after alternating descent) of the ``starts`` option's baselines: ``best`` greedy,
smooth_complex and corner, ``cheap`` only smooth_complex and corner, ``multistart`` the
multi-start search (:mod:`bendbench.algorithms.multistart`, seed 0) for the first half of the
time limit. Then sweeps of
overlapping ``window`` x ``window`` windows: each window's exact subproblem (its angles and the
jumps of its edges free, everything else fixed) built from arrays on the cropped instance and
solved by ``sub_solver`` (``scip`` for ``miqp_exact``; ``highs`` for ``milp``, whose jumps
are then polished for E_angle) within ``window_time`` seconds, accepted when E_angle drops;
an alternating descent after every sweep. Stops at the time limit or when a full sweep
improves nothing. The record keeps the trajectory (seconds, E_angle) of accepted steps.
"""

from __future__ import annotations

import functools
import importlib
import math
import time
from collections.abc import Iterator
from typing import Any

import numpy as np

from bendbench.algorithms.complex_field import smooth_complex
from bendbench.algorithms.descent import UNWRAP, Trajectory, alternate, corner_start
from bendbench.algorithms.greedy import greedy
from bendbench.algorithms.lns import lns
from bendbench.algorithms.multistart import multistart
from bendbench.ground.options import OFF, ModelClass, Number, Option, choice
from bendbench.models import FORMULATIONS

from .base import WORK_OPTION, Kind, RawResult, Runner, SolveRequest, Status, WorkLimit, register
from .windows import WINDOW_SOLVERS, window_solvers

#: Under a work limit (a budget of windows), each window's solve stops at this many nodes.
WINDOW_NODES = 200


def _starts(req: SolveRequest, deadline: float, which: str
            ) -> Iterator[tuple[str, tuple[np.ndarray, ...]]]:
    """The starts, cheapest first (each is descended before the next is made, so greedy,
    last, cannot leave the cheap ones undescended when the budget is short)."""
    inst = req.instance
    if req.start is not None:
        yield "the given start", tuple(np.asarray(a) for a in req.start)
        return
    if which == "multistart":  # half of the time left, the windows the rest
        half = time.monotonic() + (deadline - time.monotonic()) / 2
        yield "multistart", multistart(inst, half, unwrap=bool(req.solver_options["unwrap"]))[0]
        return
    yield "smooth_complex", smooth_complex(inst)  # its jumps are the best for its angles
    yield "corner", corner_start(inst)
    if which == "best":
        a, b, pr, pu, _ = greedy(inst, True, max(1.0, deadline - time.monotonic()))
        yield "greedy", (a, b, pr, pu)


def validate(formulation: str | None, options: dict) -> str | None:
    """Why the sub-solver does not fit the formulation (None when it does)."""
    sub = options.get("sub_solver", "auto")
    allowed = (window_solvers(FORMULATIONS[formulation]) if formulation in FORMULATIONS
               else ())
    if sub != "auto" and sub not in allowed:
        return (f"{formulation} windows are solved by {' or '.join(allowed)}, not {sub} "
                "(sub_solver)")
    return None


def solve(req: SolveRequest) -> RawResult:
    """Pick the start, run the LNS until the time limit or no improvement."""
    t = time.perf_counter()
    t0 = time.monotonic()
    inst = req.instance
    o = req.solver_options
    why = validate(req.formulation, o)
    if why:
        raise ValueError(why)
    form = str(req.formulation)
    sub = o["sub_solver"] if o["sub_solver"] != "auto" else window_solvers(
        FORMULATIONS[form])[0]
    window = WINDOW_SOLVERS[sub]
    if window.package:  # fail here, with the reason, if it is missing
        importlib.import_module(window.package)
    solver: Any = functools.partial(window.solve, formulation=form)
    budget = o.get(WORK_OPTION, OFF)
    max_windows = None
    window_time = float(o["window_time"])
    if budget != OFF:  # a work limit: so many windows, each to a node limit, no window clock
        max_windows = max(1, int(budget))
        solver = functools.partial(solver, nodes=WINDOW_NODES)
        window_time = math.inf
    deadline = t0 + req.remaining()
    traj = Trajectory([], [])
    best, e_best, whence, tried = None, math.inf, "", {}
    for name, pt in _starts(req, deadline, o["starts"]):
        p, e, _ = alternate(inst, pt, deadline,  # type: ignore[arg-type]
                            unwrap=bool(o["unwrap"]))
        tried[name] = e
        if e < e_best:
            best, e_best, whence = p, e, name
    assert best is not None
    traj.add(time.monotonic() - t0, e_best)
    point, e, st = lns(inst, best, solver, int(o["window"]), deadline, window_time,
                       o["order"], traj, t0, bool(o["unwrap"]), max_windows)
    alpha, beta, pr, pu = point
    return RawResult(Status.FEASIBLE, alpha=alpha, beta=beta, p_right=pr, p_up=pu,
                     solve_s=time.perf_counter() - t, solver_version="bendbench",
                     message=(f"start {whence}; {st.sweeps} sweep(s), {st.windows} windows "
                              f"({st.proven} proven), {st.accepted} accepted; {st.stopped}"),
                     extra={"trajectory": {"t": traj.times, "E_angle": traj.energies},
                            "lns": {"start": whence, "starts": tried, "sub_solver": sub,
                                    "sweeps": st.sweeps, "windows": st.windows,
                                    "accepted": st.accepted, "proven": st.proven,
                                    "stopped": st.stopped, "E_angle": e}})


RUNNER = register(Runner(
    name="lns", kind=Kind.HEURISTIC,
    summary="windowed exact subproblems (SCIP miqp_exact or HiGHS milp) + descent",
    model_classes=frozenset({ModelClass.CONVEX_MIQP, ModelClass.MILP}), formats=(),
    accepts_start=True, available=lambda: None, solve=solve,
    formulations=frozenset(n for n, f in FORMULATIONS.items() if window_solvers(f)),
    validate=validate,
    work=WorkLimit("windows", "windows", f"a window subproblem, solved to at most "
                   f"{WINDOW_NODES} branch-and-bound nodes with no window clock"),
    options={
        "sub_solver": choice("sub_solver", ("auto", *WINDOW_SOLVERS), "auto",
                             "window solver: scip for miqp_exact, highs for milp (auto)"),
        "window": Option("window", 4, Number(int, lo=2, hi=64),
                         "window side k (pixels); windows overlap by k/2"),
        "window_time": Option("window_time", 2.0, Number(float, lo=0.0, lo_open=True),
                              "seconds a window's subproblem may take"),
        "order": choice("order", ("sweep", "energy"), "sweep",
                        "windows row by row, or those of highest energy first"),
        "unwrap": UNWRAP,
        "starts": choice("starts", ("best", "cheap", "multistart"), "best",
                         "without --start: best of greedy, smooth_complex, corner (best), of "
                         "the last two (cheap), or the multistart search for half the time "
                         "(multistart)"),
    },
))
