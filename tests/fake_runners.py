"""Test doubles of solvers: one that hangs, one that segfaults, one that raises, one that lies,
one that kills the Dask worker it runs under.

Imported by the tests directly, and by ``bendbench`` child processes through
``BENDBENCH_RUNNER_MODULES=fake_runners``.
"""

from __future__ import annotations

import math
import os
import signal
import time

import numpy as np

from bendbench.ground.energy import energy
from bendbench.ground.options import ModelClass
from bendbench.runners.base import RUNNERS, Kind, RawResult, Runner, SolveRequest, Status, register


def _point(req: SolveRequest) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    inst = req.instance
    H, W = inst.height, inst.width
    alpha = np.where(inst.mask, math.pi / 4, np.nan)
    beta = np.where(inst.mask, 0.0, np.nan)
    return alpha, beta, np.zeros((H, W - 1)), np.zeros((H - 1, W))


def hang(req: SolveRequest) -> RawResult:
    """Ignores its time limit."""
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    while True:
        time.sleep(0.1)


def segfault(req: SolveRequest) -> RawResult:
    """Dies the way a crashing C solver does."""
    os.kill(os.getpid(), signal.SIGSEGV)
    time.sleep(5)
    raise AssertionError("unreachable")


def raises(req: SolveRequest) -> RawResult:
    """Raises an exception inside the solve."""
    raise RuntimeError("solver library failed: license not found")


def liar(req: SolveRequest) -> RawResult:
    """Returns a valid point with an objective 1.0 below its true energy."""
    a, b, pr, pu = _point(req)
    e = energy(req.instance, a, b, pr, pu).E_angle
    return RawResult(Status.OPTIMAL, objective=e - 1.0, alpha=a, beta=b, p_right=pr, p_up=pu)


def slack(req: SolveRequest) -> RawResult:
    """Stops (feasible) with an objective 1.0 above its point's energy: slack auxiliaries."""
    a, b, pr, pu = _point(req)
    e = energy(req.instance, a, b, pr, pu).E_angle
    return RawResult(Status.FEASIBLE, objective=e + 1.0, bound=0.0, alpha=a, beta=b,
                     p_right=pr, p_up=pu)


def slack_optimal(req: SolveRequest) -> RawResult:
    """Claims optimality with an objective 1.0 above its point's energy: its bound lies."""
    a, b, pr, pu = _point(req)
    e = energy(req.instance, a, b, pr, pu).E_angle
    return RawResult(Status.OPTIMAL, objective=e + 1.0, bound=e + 1.0, alpha=a, beta=b,
                     p_right=pr, p_up=pu)


def honest(req: SolveRequest) -> RawResult:
    """Returns the same point with its true energy as objective."""
    a, b, pr, pu = _point(req)
    e = energy(req.instance, a, b, pr, pu).E_angle
    return RawResult(Status.FEASIBLE, objective=e, alpha=a, beta=b, p_right=pr, p_up=pu)


def out_of_box(req: SolveRequest) -> RawResult:
    """Returns alpha 0.1 beyond its upper bound."""
    a, b, pr, pu = _point(req)
    a = np.where(req.instance.mask, math.pi / 2 + 0.1, np.nan)
    return RawResult(Status.OPTIMAL, objective=0.0, alpha=a, beta=b, p_right=pr, p_up=pu)


def slow(req: SolveRequest) -> RawResult:
    """A baseline that takes a second (for killing a bench run mid-suite)."""
    time.sleep(1.0)
    a, b, pr, pu = _point(req)
    return RawResult(Status.FEASIBLE, alpha=a, beta=b, p_right=pr, p_up=pu, solve_s=1.0)


#: A folder where fake_sleep notes its pid (one file per child), for the interrupt tests.
PIDS_ENV = "BENDBENCH_TEST_PIDS"


def sleep(req: SolveRequest) -> RawResult:
    """A baseline that notes its pid and sleeps a minute (a cell in flight when a command is
    interrupted)."""
    folder = os.environ.get(PIDS_ENV)
    if folder:
        with open(os.path.join(folder, str(os.getpid())), "w") as fh:
            fh.write(str(os.getpid()))
    time.sleep(60)
    a, b, pr, pu = _point(req)
    return RawResult(Status.FEASIBLE, alpha=a, beta=b, p_right=pr, p_up=pu, solve_s=60.0)


#: Set in the environment of the test's Dask workers: only there may fake_kill_worker kill.
KILL_ENV = "BENDBENCH_TEST_KILL_WORKER"


def kill_worker(req: SolveRequest) -> RawResult:
    """Kills the Dask worker process that asked for this run (the fork server's parent),
    as an out-of-memory killer or a lost node would; refuses outside the test's workers."""
    if os.environ.get(KILL_ENV) != "1":
        raise RuntimeError(f"fake_kill_worker runs only where {KILL_ENV}=1")
    forkserver = os.getppid()
    with open(f"/proc/{forkserver}/stat") as fh:
        worker = int(fh.read().rsplit(")", 1)[1].split()[1])  # field 4: the parent's pid
    os.kill(worker, signal.SIGKILL)
    time.sleep(60)  # the child's orphan watch ends this once the fork server is gone
    raise AssertionError("unreachable")


EXACT = frozenset({ModelClass.MINLP, ModelClass.CONVEX_MIQP})
for _name, _fn in (("fake_hang", hang), ("fake_segfault", segfault), ("fake_raise", raises),
                   ("fake_liar", liar), ("fake_honest", honest), ("fake_out_of_box", out_of_box),
                   ("fake_slack", slack), ("fake_slack_optimal", slack_optimal)):
    if _name not in RUNNERS:
        register(Runner(_name, "test double", Kind.HEURISTIC, EXACT, ("nl",), False,
                        lambda: None, _fn))
for _name, _fn in (("fake_slow", slow), ("fake_kill_worker", kill_worker),
                   ("fake_sleep", sleep)):
    if _name not in RUNNERS:
        register(Runner(_name, "test double baseline", Kind.BASELINE, frozenset(), (), False,
                        lambda: None, _fn))
