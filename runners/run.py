"""Child-process isolation: one runner's solve in a child process with a hard deadline.

The child builds the model and solves it; the parent waits ``time_limit + grace`` seconds and
kills the child's whole process group if it is still running (status ``time_limit_killed``);
a child that dies (segfault, out of memory) or raises becomes status ``error`` with a message.
The answer goes back as a :class:`bendbench.runners.base.RawResult`; the harness verifies it.
"""

from __future__ import annotations

import dataclasses
import faulthandler
import importlib
import multiprocessing as mp
import os
import select
import signal
import threading
import time
import traceback
from typing import Any

from threadpoolctl import threadpool_limits

from bendbench.ground.errors import FormatError

from .base import RUNNERS, RawResult, Runner, SolveRequest, Status

#: Extra seconds a runner gets past its time limit before it is killed: 5 s + 10% of the limit.
GRACE_S, GRACE_FRACTION = 5.0, 0.1


def get_runner(name: str) -> Runner:
    """The registered runner ``name``, or a FormatError listing the known ones."""
    if name not in RUNNERS:
        raise FormatError(f"unknown solver {name!r}; known: {', '.join(sorted(RUNNERS))}",
                          "--solver")
    return RUNNERS[name]


def _child(conn: Any, runner_name: str, module: str, req: SolveRequest) -> None:
    os.setpgrp()  # own process group, so a kill reaches the solver's helpers too
    # A crash must kill the child at once (the parent reports the signal); an inherited
    # faulthandler (pytest installs one) can leave a crashed child hanging instead.
    faulthandler.disable()
    sent = _die_with_parent(conn)
    try:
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
    # and the solver packages again (most of a second, every cell).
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
