"""Run one runner on one instance in a child process, then verify and polish its answer.

The child builds the model and solves it; the parent waits ``time_limit + grace`` seconds and
kills the child's whole process group if it is still running (status ``time_limit_killed``);
a child that dies (segfault, out of memory) or raises becomes status ``error`` with a message.
The parent then checks the returned point (box within ``BOX_TOL``, jumps within ``INT_TOL`` of
integers), re-evaluates it with the project's energy code, compares the solver's objective
with the energy its formulation's objective equals (``OBJ_RTOL``, ``OBJ_ATOL``), and polishes
the jumps with the polish QP. Every figure in the returned record comes from that check.
"""

from __future__ import annotations

import dataclasses
import math
import multiprocessing as mp
import os
import signal
import time
import traceback
from dataclasses import dataclass
from typing import Any

import numpy as np

from bendbench.algorithms.polish import DEFAULT_POLISH, polish
from bendbench.ground.energy import best_stroke_choice, energy
from bendbench.ground.errors import FormatError
from bendbench.ground.instance import Instance
from bendbench.ground.solution import Solution
from bendbench.models import get_formulation, resolve_options
from bendbench.models.common import resolve_choices

from .base import RUNNERS, RawResult, Runner, SolveRequest, Status

BOX_TOL = 1e-6
INT_TOL = 1e-5
OBJ_RTOL = 1e-5
OBJ_ATOL = 1e-5
#: Per objective term (edge, stroke and beta terms): a solver's feasibility tolerance (1e-6
#: by default) lets every auxiliary of an epigraph row sit that far off its tight value.
OBJ_ATOL_PER_TERM = 1e-6
#: Extra seconds a runner gets past its time limit before it is killed: 5 s + 10% of the limit.
GRACE_S, GRACE_FRACTION = 5.0, 0.1


def get_runner(name: str) -> Runner:
    """The registered runner ``name``, or a FormatError listing the known ones."""
    if name not in RUNNERS:
        raise FormatError(f"unknown solver {name!r}; known: {', '.join(sorted(RUNNERS))}",
                          "--solver")
    return RUNNERS[name]


def _child(conn: Any, runner_name: str, module: str, req: SolveRequest) -> None:
    import faulthandler
    import importlib

    os.setpgrp()  # own process group, so a kill reaches the solver's helpers too
    # A crash must kill the child at once (the parent reports the signal); an inherited
    # faulthandler (pytest installs one) can leave a crashed child hanging instead.
    faulthandler.disable()
    sent = _die_with_parent(conn)
    try:
        from threadpoolctl import threadpool_limits

        # BLAS threads as many as the solver's, so cells running side by side do not contend
        # (and a baseline's numbers do not depend on the machine's core count)
        threadpool_limits(limits=max(1, int(req.threads)))
        importlib.import_module(module)  # registers the runner in this fresh process
        out: Any = RUNNERS[runner_name].solve(req)
    except BaseException as exc:  # noqa: BLE001 - everything becomes a record
        tb = traceback.format_exception_only(type(exc), exc)[-1].strip()
        out = RawResult(Status.ERROR, message=f"{runner_name} raised {tb}")
    try:
        conn.send(out)
        sent.set()
        conn.close()
    except OSError:  # whoever asked is gone (a killed bench or worker): nobody to tell
        pass


def _die_with_parent(conn: Any) -> Any:
    """Kill this process group once nobody can read ``conn`` (the result pipe) any more.

    The child runs in its own process group, so a SIGKILL of the process that asked for it (a
    bench run, a Dask worker) does not reach it; nor does its parent's exit, as the fork
    server lives on while any of its children do. When the reading end of the result pipe
    closes, poll() reports an error on the writing end: the child then kills itself and its
    solver's helpers. Returns an event to set once the result is sent (the watch then stops).
    """
    import select
    import threading

    done = threading.Event()

    def watch() -> None:
        poller = select.poll()
        poller.register(conn.fileno(), select.POLLERR | select.POLLHUP)
        while not done.is_set():
            for _, ev in poller.poll(1000):
                if ev & (select.POLLERR | select.POLLHUP) and not done.is_set():
                    os.killpg(0, signal.SIGKILL)

    threading.Thread(target=watch, name="orphan-watch", daemon=True).start()
    return done


def run_in_child(runner: Runner, req: SolveRequest, grace: float | None = None
                 ) -> tuple[RawResult, float]:
    """Run ``runner.solve(req)`` in a child process with a hard deadline; (result, wall s).

    Children come from a fork server, not from forking the caller: a solver library that
    started threads in the caller (HiGHS does) is broken in a plain fork of it (measured: HiGHS
    then returned "Not Set" without solving).
    """
    ctx = mp.get_context("forkserver")
    # The fork server imports the runners once, so a child does not pay for importing Pyomo
    # and the solver packages (about 0.9 s a cell, measured in the default suite's records).
    ctx.set_forkserver_preload(["bendbench.runners"])
    parent, child = ctx.Pipe(duplex=False)
    limit = req.time_limit + (GRACE_S + GRACE_FRACTION * req.time_limit if grace is None
                              else grace)
    t0 = time.perf_counter()
    req = dataclasses.replace(req, started=time.monotonic())
    proc = ctx.Process(target=_child, args=(child, runner.name, runner.solve.__module__, req),
                       daemon=True)
    proc.start()
    child.close()
    result: RawResult | None = None
    ready = parent.poll(limit)
    if ready:
        try:
            result = parent.recv()
        except (EOFError, OSError):
            result = None  # the child closed the pipe: it died; wait below for its status
    wall = time.perf_counter() - t0
    if result is None:
        if ready:
            proc.join(10)
        if proc.is_alive():
            _kill_group(proc.pid)
            proc.join(5)
            if not ready:
                return RawResult(Status.TIME_LIMIT_KILLED, message=(
                    f"{runner.name} still running {wall:.1f} s after the start (limit "
                    f"{req.time_limit:g} s + grace); killed")), wall
        code = proc.exitcode
        if code is not None and code < 0:
            msg = f"{runner.name} died from signal {signal.Signals(-code).name}"
        else:
            msg = f"{runner.name} exited with status {code} without a result"
        return RawResult(Status.ERROR, message=msg), wall
    proc.join(10)
    _kill_group(proc.pid)  # anything the solver left behind
    return result, wall


def _kill_group(pid: int | None) -> None:
    if pid is None:
        return
    try:
        os.killpg(pid, signal.SIGKILL)
    except (ProcessLookupError, PermissionError):
        pass


@dataclass
class RunOutcome:
    """The verified record of one run and the polished solution (None without one)."""

    record: dict[str, Any]
    solution: Solution | None


def objective_energy_key(formulation: str | None, options: dict[str, Any]) -> str | None:
    """Which energy the formulation's objective equals at a tight integer point."""
    if formulation is None:
        return "E_angle"
    f = get_formulation(formulation)
    if f.name == "minlp_l1" and options.get("fully_l1"):
        return "E_L1"
    return f.objective_energy


def bound_meaning(runner: Runner, formulation: str | None, options: dict[str, Any]) -> str | None:
    """What the solver's bound is a lower bound of, or None when it bounds nothing we report.

    A global solver's bound on ``minlp_cubic`` or ``miqp_exact`` bounds min E_angle (with the
    paper's McCormick (26) ``miqp_exact`` is a relaxation, whose bound is still valid; tight jump
    bounds keep the optimum, FORMULATIONS.md). On the 1-norm formulations it bounds the minimum
    of their own energy; on ``qp_polish`` only the energy with these jumps fixed.
    """
    if formulation is None or not runner.is_global:
        return None
    if formulation in ("minlp_cubic", "miqp_exact"):
        return "min E_angle"
    if formulation == "qp_polish":
        return "min E_angle with the given jumps"
    return f"min {objective_energy_key(formulation, options)}"


def verify_and_polish(inst: Instance, runner: Runner, req: SolveRequest, raw: RawResult,
                      wall: float, polish_method: str = DEFAULT_POLISH) -> RunOutcome:
    """Check, re-score and polish a raw result; return the record and the polished solution."""
    strokes = req.options.get("strokes", "first")
    key = objective_energy_key(req.formulation, req.options)
    rec: dict[str, Any] = {
        "instance": inst.name, "width": inst.width, "height": inst.height,
        "free_pixels": inst.n_free, "edges": inst.n_edges, "w_beta": inst.w_beta,
        "formulation": req.formulation, "options": dict(req.options), "solver": runner.name,
        "solver_version": raw.solver_version, "status": raw.status.value,
        "time_limit": req.time_limit, "threads": req.threads,
        "objective": raw.objective, "objective_energy": key, "bound": raw.bound,
        "gap": raw.gap,
        "bound_of": bound_meaning(runner, req.formulation, req.options) if raw.bound is not None
        else None,
        "nodes": raw.nodes, "build_s": raw.build_s, "solve_s": raw.solve_s, "polish_s": None,
        "wall_s": wall, "message": raw.message, "start_objective": raw.start_objective,
        "tolerances": {"box": BOX_TOL, "integer": INT_TOL, "objective_rel": OBJ_RTOL,
                       "objective_abs": _objective_atol(inst)},
        "raw": None, "polished": None, "shear": None, **raw.extra,
    }
    if raw.alpha is None or raw.status in (Status.ERROR, Status.TIME_LIMIT_KILLED):
        return RunOutcome(rec, None)
    try:
        alpha, beta, pr, pu = _checked_point(inst, raw)
    except FormatError as exc:
        rec["status"] = Status.ERROR.value
        rec["message"] = f"returned point rejected: {exc}"
        return RunOutcome(rec, None)
    e_raw = energy(inst, alpha, beta, pr, pu, strokes=strokes)
    rec["raw"] = e_raw.as_dict()
    if raw.objective is not None and key is not None:
        target = e_raw.as_dict()[key]
        tol = _objective_atol(inst) + OBJ_RTOL * abs(target)
        relaxed = req.options.get("mccormick") == "paper"
        # A relaxation (paper McCormick) may report less than the energy, never more.
        bad = raw.objective > target + tol or (not relaxed and raw.objective < target - tol)
        if bad:
            rec["status"] = Status.OBJECTIVE_MISMATCH.value
            rec["message"] = (f"solver objective {raw.objective!r} but {key} of its point is "
                              f"{target!r} (tolerance {tol:.2e})")
    q = best_stroke_choice(inst, alpha, beta) if strokes == "either" else None
    pol = polish(inst, pr, pu, q=q, start=(alpha, beta), method=polish_method)
    rec["polish_s"] = pol.seconds
    rec["polish_method"] = pol.method
    e_pol = energy(inst, pol.alpha, pol.beta, pr, pu, strokes=strokes)
    rec["polished"] = e_pol.as_dict()
    rec["shear"] = float(np.abs(pol.beta[inst.mask]).mean()) if inst.n_free else 0.0
    sol = Solution(inst.name, pol.alpha, pol.beta, pr, pu, formulation=req.formulation,
                   solver=runner.name, status=rec["status"], objective=raw.objective,
                   bound=raw.bound, time_s=wall,
                   extra={"E_angle_raw": e_raw.E_angle, "E_angle": e_pol.E_angle,
                          "options": rec["options"]})
    return RunOutcome(rec, sol)


def _objective_atol(inst: Instance) -> float:
    """Absolute objective tolerance of an instance: OBJ_ATOL + OBJ_ATOL_PER_TERM per term."""
    return OBJ_ATOL + OBJ_ATOL_PER_TERM * (2 * inst.n_edges + inst.n_strokes + inst.n_free)


def _checked_point(inst: Instance, raw: RawResult
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The raw point with the box and integrality checked (to tolerances), then snapped."""
    H, W = inst.height, inst.width
    alpha = np.asarray(raw.alpha, dtype=float)
    beta = np.asarray(raw.beta, dtype=float)
    pr = np.asarray(raw.p_right, dtype=float)
    pu = np.asarray(raw.p_up, dtype=float)
    for name, a, shape in (("alpha", alpha, (H, W)), ("beta", beta, (H, W)),
                           ("p_right", pr, (H, W - 1)), ("p_up", pu, (H - 1, W))):
        if a.shape != shape:
            raise FormatError(f"shape {a.shape}, expected {shape}", name)
    m = inst.mask
    for name, a, lo, hi in (("alpha", alpha, 0.0, math.pi / 2),
                            ("beta", beta, -math.pi / 4, math.pi / 4)):
        v = a[m]
        if not np.isfinite(v).all():
            raise FormatError("not finite at a free pixel", name)
        worst = max(float((lo - v).max(initial=0.0)), float((v - hi).max(initial=0.0)))
        if worst > BOX_TOL:
            raise FormatError(f"outside its box by {worst:.3g}", name)
    for name, p, e in (("p_right", pr, inst.right_edges), ("p_up", pu, inst.up_edges)):
        v = p[e]
        if not np.isfinite(v).all():
            raise FormatError("not finite on an edge", name)
        off = float(np.abs(v - np.round(v)).max(initial=0.0))
        if off > INT_TOL:
            raise FormatError(f"{off:.3g} away from an integer", name)
    alpha = np.where(m, np.clip(alpha, 0.0, math.pi / 2), np.nan)
    beta = np.where(m, np.clip(beta, -math.pi / 4, math.pi / 4), np.nan)
    pr_i = np.where(inst.right_edges, np.round(np.nan_to_num(pr)), 0).astype(np.int64)
    pu_i = np.where(inst.up_edges, np.round(np.nan_to_num(pu)), 0).astype(np.int64)
    return alpha, beta, pr_i, pu_i


def solver_options(runner: Runner, formulation: Any, options: dict[str, Any]) -> dict[str, Any]:
    """A solver's options resolved: the formulation's (``resolve_options``) and the runner's
    own (``runner.options``, as ``lns``'s window), each checked and defaulted."""
    own = {k: v for k, v in options.items() if k in runner.options}
    rest = {k: v for k, v in options.items() if k not in runner.options}
    out = resolve_options(formulation, rest)
    if runner.options:
        out.update(resolve_choices(runner.options, own, f"solver {runner.name}"))
    why = runner.validate(formulation.name, out) if runner.validate else None
    if why:
        raise FormatError(why, "--option")
    return out


def run(inst: Instance, solver: str, formulation: str | None = None,
        options: dict[str, Any] | None = None, time_limit: float = 60.0, threads: int = 1,
        start: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None = None,
        grace: float | None = None, polish_method: str = DEFAULT_POLISH) -> RunOutcome:
    """Run ``solver`` on ``inst`` (building ``formulation``) under limits; verify and polish.

    An unknown solver or formulation, bad options, or a formulation of a class the solver does
    not accept raise FormatError. An unavailable solver gives a ``skipped`` record with the
    reason.
    """
    runner = get_runner(solver)
    if runner.is_baseline:
        if formulation is not None:
            raise FormatError(f"{solver} is a baseline and takes no formulation", "--formulation")
        opts: dict[str, Any] = resolve_choices(runner.options, dict(options or {}),
                                               f"baseline {solver}")
    else:
        if formulation is None:
            raise FormatError(f"solver {solver} needs --formulation", "--formulation")
        f = get_formulation(formulation)
        why = runner.refuses(f)
        if why:
            raise FormatError(why, "--formulation")
        opts = solver_options(runner, f, dict(options or {}))
    req = SolveRequest(inst, formulation, opts, float(time_limit), threads, start)
    why = runner.available()
    if why:
        rec = {"instance": inst.name, "width": inst.width, "height": inst.height,
               "formulation": formulation, "options": opts, "solver": solver,
               "status": Status.SKIPPED.value, "message": why}
        return RunOutcome(rec, None)
    raw, wall = run_in_child(runner, req, grace)
    return verify_and_polish(inst, runner, req, raw, wall, polish_method)
