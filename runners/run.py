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
from collections.abc import Iterator
from contextlib import contextmanager
from multiprocessing import forkserver as mp_forkserver
from typing import Any

from threadpoolctl import threadpool_limits

from bendbench.ground.errors import FormatError

from .base import RUNNERS, RawResult, Runner, SolveRequest, Status

#: Extra seconds a runner gets past its time limit before it is killed: 5 s + 10% of the limit.
GRACE_S, GRACE_FRACTION = 5.0, 0.1


#: The children running now (each the leader of its own process group), and whether new ones
#: are refused: what an interrupted command kills (:func:`stopped_children`).
_LIVE: dict[int, Any] = {}
_LIVE_LOCK = threading.Lock()
_STOPPING = threading.Event()


@contextmanager
def stopped_children() -> Iterator[int]:
    """Kill the process group of every child running now and refuse new ones until the block
    ends (an interrupted command: Ctrl-C, SIGTERM, with cells in flight on other threads);
    yields how many were killed. A refused child's call returns at once as not started."""
    _STOPPING.set()
    try:
        with _LIVE_LOCK:
            procs = list(_LIVE.values())
        for proc in procs:
            _kill_group(proc.pid, starting=True)
        yield len(procs)
    finally:
        _STOPPING.clear()


def stopping() -> bool:
    """Whether the command is being interrupted (:func:`stopped_children` is in force): a
    child that ended now was killed for it, and what it did not finish is no answer."""
    return _STOPPING.is_set()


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
    started threads in the caller (HiGHS does) is broken in a plain fork of it (HiGHS then
    returns "Not Set" without solving).
    """
    limit = req.time_limit + (grace_for(req.time_limit) if grace is None else grace)
    req = dataclasses.replace(req, started=time.monotonic())
    result, wall, why = _in_child(_child, (runner.name, runner.solve.__module__, req), limit,
                                  runner.name)
    if result is None:
        status = Status.TIME_LIMIT_KILLED if why.startswith("killed") else Status.ERROR
        if status is Status.TIME_LIMIT_KILLED:
            why = (f"{runner.name} still running {wall:.1f} s after the start (limit "
                   f"{req.time_limit:g} s + grace); killed")
        return RawResult(status, message=why), wall
    return result, wall


#: The signals held back from the main thread while a child starts (:func:`_hold_signals`).
_HELD = {signal.SIGINT, signal.SIGTERM}


def _hold_signals() -> list[Any] | None:
    """Hold Ctrl-C and SIGTERM back from the main thread (where Python runs its handlers)
    while a child starts and is registered: an interrupt inside the start would leave a child
    running that nothing kills (its pid not yet known), holding the command's output pipes
    open. Returns what :func:`_release` restores (None off the main thread: nothing held)."""
    if threading.current_thread() is not threading.main_thread():
        return None
    return [signal.pthread_sigmask(signal.SIG_BLOCK, _HELD)]


def _release(held: list[Any] | None) -> None:
    """Restore the signal mask :func:`_hold_signals` changed (once; later calls do nothing)."""
    if held:
        signal.pthread_sigmask(signal.SIG_SETMASK, held.pop())


def grace_for(time_limit: float) -> float:
    """Seconds past ``time_limit`` before a child is killed: GRACE_S + GRACE_FRACTION of it."""
    return GRACE_S + GRACE_FRACTION * time_limit


def _call(conn: Any, module: str, function: str, args: tuple[Any, ...], threads: int) -> None:
    os.setpgrp()
    faulthandler.disable()
    sent = _die_with_parent(conn)
    try:
        threadpool_limits(limits=max(1, int(threads)))
        out: Any = (True, getattr(importlib.import_module(module), function)(*args))
    except BaseException as exc:  # noqa: BLE001 - the caller gets the error as text
        out = (False, traceback.format_exception_only(type(exc), exc)[-1].strip())
    try:
        conn.send(out)
        sent.set()
        conn.close()
    except OSError:
        pass


def call_in_child(module: str, function: str, args: tuple[Any, ...], time_limit: float,
                  threads: int = 1, grace: float | None = None) -> tuple[Any, float, str]:
    """``module.function(*args)`` in a child process (from the fork server, own process group,
    BLAS threads ``threads``) killed at ``time_limit`` + grace (:func:`grace_for`):
    (its return value, wall seconds, "") or (None, wall seconds, why: ``killed ...``, the
    exception it raised, or how it died)."""
    limit = time_limit + (grace_for(time_limit) if grace is None else grace)
    out, wall, why = _in_child(_call, (module, function, args, threads), limit, function)
    if out is None:
        return None, wall, why
    ok, value = out
    return (value, wall, "") if ok else (None, wall, f"{function} raised {value}")


def _in_child(target: Any, args: tuple[Any, ...], limit: float, what: str
              ) -> tuple[Any, float, str]:
    """Run ``target(conn, *args)`` in a fork-server child and wait ``limit`` seconds for what
    it sends: (that, wall s, "") or (None, wall s, why)."""
    ctx = mp.get_context("forkserver")
    # The fork server imports the runners once, so a child does not pay for importing Pyomo
    # and the solver packages again (most of a second, every cell).
    ctx.set_forkserver_preload(["bendbench.runners"])
    parent, child = ctx.Pipe(duplex=False)
    t0 = time.perf_counter()
    proc = ctx.Process(target=target, args=(child, *args), daemon=True)
    # the fork server starts here, not while signals are held (it and every child it forks
    # would inherit the held mask)
    mp_forkserver.ensure_running()
    held = _hold_signals()
    try:
        with _LIVE_LOCK:
            if _STOPPING.is_set():
                parent.close()
                child.close()
                return None, 0.0, f"{what} not started: the command was interrupted"
            proc.start()
            _LIVE[proc.pid] = proc
        try:
            _release(held)  # an interrupt held back arrives here, where the child is killed
            return _wait(proc, parent, child, limit, what, t0)
        except BaseException:  # Ctrl-C or SIGTERM while waiting: the child goes too
            _kill_group(proc.pid, starting=True)
            raise
        finally:
            with _LIVE_LOCK:
                _LIVE.pop(proc.pid, None)
    finally:
        _release(held)


def _wait(proc: Any, parent: Any, child: Any, limit: float, what: str, t0: float
          ) -> tuple[Any, float, str]:
    """Wait ``limit`` seconds for what the started child ``proc`` sends on ``parent``."""
    child.close()
    result: Any = None
    got = False
    ready = parent.poll(limit)
    if ready:
        try:
            result, got = parent.recv(), True
        except (EOFError, OSError):
            pass  # the child closed the pipe: it died; wait below for its status
    wall = time.perf_counter() - t0
    if not got:
        if ready:
            proc.join(10)
        if proc.is_alive():
            _kill_group(proc.pid)
            proc.join(5)
            if not ready:
                return None, wall, f"killed: {what} still running {wall:.1f} s after the start"
        code = proc.exitcode
        if code is not None and code < 0:
            return None, wall, f"{what} died from signal {signal.Signals(-code).name}"
        return None, wall, f"{what} exited with status {code} without a result"
    proc.join(10)
    _kill_group(proc.pid)  # anything the solver left behind
    return result, wall, ""


def _kill_group(pid: int | None, starting: bool = False) -> None:
    """Kill a child's process group (its leader may be gone, its members not). A child
    killed just after its start may not have made its group yet (``os.setpgrp`` is its first
    step, after the fork server's preparation): with ``starting``, a child still in the fork
    server's group is killed by its pid (nothing else can be in that group under it)."""
    if pid is None:
        return
    try:
        os.killpg(pid, signal.SIGKILL)
        return
    except PermissionError:
        return
    except ProcessLookupError:
        if not starting:
            return
    try:
        if os.getpgid(pid) == pid:  # it made its group meanwhile
            os.killpg(pid, signal.SIGKILL)
        else:
            os.kill(pid, signal.SIGKILL)
    except (ProcessLookupError, PermissionError):  # gone
        pass
