"""Where ``bendbench bench`` runs its cells: this machine, or a Dask cluster.

``--scheduler local`` (the default) runs ``--jobs`` cells at a time here, each in its own child
process (:func:`bendbench.runners.run.run_in_child`). ``--scheduler dask`` starts a Dask
``LocalCluster`` of ``--jobs`` worker processes with one task slot each; ``--scheduler
ADDRESS`` (``tcp://HOST:8786``) uses a running Dask scheduler and its workers, wherever they
are (dask-jobqueue's SLURM or PBS clusters among them; README "Sweeps on a cluster").

A cell is one Dask task (:func:`run_on_worker`); the instance travels with the task, so workers
need bendbench installed but not the instance files. Workers return records and solutions and
never write the results store: the bench process appends each record as its task finishes
(:func:`bendbench.harness.bench.run_suite`). A task whose worker is lost (a killed or crashed worker
process) is submitted once more; lost a second time, the cell is recorded as ``error``. Each
attempt has its own task key, so a cell can finish only once and is recorded only once.

Dask's scheduler also resubmits a task after a worker loss, up to its
``distributed.scheduler.allowed-failures`` (default 3) times, before it reports the task as
lost. The ``LocalCluster`` here is started with 0, so "retried once" means once; an external
scheduler keeps its own setting, which the records note (``where.allowed_failures``); its
``distributed.scheduler.worker-saturation`` above 1 lets a worker hold queued cells, which a
lost worker takes with it (they are retried too).
"""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import dataclasses
import importlib
import multiprocessing as mp
import re
import sys
from collections import deque
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from typing import Any, Protocol

from bendbench.ground.errors import FormatError, SchedulerError
from bendbench.harness.cells import CellResult, CellTask, error_record, execute_cell
from bendbench.runners.run import stopped_children

#: Attempts of a cell whose worker is lost (the first run and one retry).
MAX_ATTEMPTS = 2
#: Seconds between checks for finished cells and free task slots.
POLL_S = 1.0
#: Seconds to wait for a Dask scheduler to answer.
CONNECT_TIMEOUT_S = 20
#: The LocalCluster's scheduler: a task lost with its worker is reported at once (bendbench
#: retries it once), and a worker holds only the tasks it runs (no queued cell dies with it).
LOCAL_CLUSTER_CONFIG = {"distributed.scheduler.allowed-failures": 0,
                        "distributed.scheduler.worker-saturation": 1.0}
_ADDRESS = re.compile(r"^([a-z]+://)?[\w.\-\[\]:]+:\d+$")


@dataclass(frozen=True)
class Call:
    """A task that is not a cell: ``module.function(*args)`` (importable where it runs, with
    picklable arguments and result), named ``key`` (unique in its batch); a block solve of the
    decomposition bound is one."""

    module: str
    function: str
    args: tuple[Any, ...]
    key: str


def run_call(call: Call) -> Any:
    """Run a :class:`Call` here (a local thread or a Dask worker) and return its value. A Dask
    worker's process is daemonic; the call may start a child (the block solves do, killed at
    their limits), as a cell's does (:func:`run_on_worker`)."""
    mp.current_process().daemon = False
    return getattr(importlib.import_module(call.module), call.function)(*call.args)


class Scheduler(Protocol):
    """Runs cell tasks and calls, and yields their results as they finish (in any order)."""

    label: str

    def run(self, tasks: list[CellTask], started: Callable[[CellTask], Any]
            ) -> Iterator[CellResult]:
        """Yield one result per task; ``started(task)`` when a task is handed out."""
        ...

    def map(self, calls: list[Call]) -> Iterator[tuple[int, Any, str]]:
        """Yield (index in ``calls``, value, "") per call as it finishes, or (index, None,
        why) for a call that raised or whose worker was lost twice."""
        ...


def is_address(spec: str) -> bool:
    """Whether ``spec`` looks like a Dask scheduler address (``tcp://HOST:PORT``, HOST:PORT)."""
    return bool(_ADDRESS.match(spec))


@contextlib.contextmanager
def open_scheduler(spec: str, jobs: int = 1, threads: int = 1) -> Iterator[Scheduler]:
    """The scheduler ``spec`` names (``local``, ``dask`` or a scheduler address), opened for
    the duration of the ``with`` block; ``jobs`` cells at a time (local pool size, or the
    LocalCluster's workers), ``threads`` solver threads each. An unknown name or an unreachable
    address is a FormatError naming ``--scheduler``."""
    if jobs < 1:
        raise FormatError("must be >= 1", "--jobs")
    if spec == "local":
        yield LocalScheduler(jobs)
    elif spec == "dask" or is_address(spec):
        sched = DaskScheduler(None if spec == "dask" else spec, jobs, threads)
        try:
            yield sched
        finally:
            sched.close()
    else:
        raise FormatError(f"unknown scheduler {spec!r}; use local, dask, or the address of a "
                          "running Dask scheduler (tcp://HOST:8786)", "--scheduler")


class LocalScheduler:
    """``jobs`` cells at a time on this machine, each cell in its own child process."""

    label = "local"

    def __init__(self, jobs: int) -> None:
        self.jobs = jobs

    def run(self, tasks: list[CellTask], started: Callable[[CellTask], Any]
            ) -> Iterator[CellResult]:
        """Yield the cells' results as they finish."""
        def one(t: CellTask) -> CellResult:
            started(t)
            return execute_cell(t)

        with cf.ThreadPoolExecutor(max_workers=self.jobs) as pool:
            futures = [pool.submit(one, t) for t in tasks]
            with ended_on_interrupt(pool):
                for fut in cf.as_completed(futures):
                    yield fut.result()

    def map(self, calls: list[Call]) -> Iterator[tuple[int, Any, str]]:
        """The calls ``jobs`` at a time in threads of this process (each call runs its heavy
        part in child processes of its own)."""
        with cf.ThreadPoolExecutor(max_workers=self.jobs) as pool:
            futures = {pool.submit(run_call, c): k for k, c in enumerate(calls)}
            with ended_on_interrupt(pool):
                for fut in cf.as_completed(futures):
                    try:
                        yield futures[fut], fut.result(), ""
                    except Exception as exc:  # noqa: BLE001 - the call's own error, reported
                        yield futures[fut], None, f"{type(exc).__name__}: {exc}"


@contextlib.contextmanager
def ended_on_interrupt(pool: cf.ThreadPoolExecutor) -> Iterator[None]:
    """On Ctrl-C, SIGTERM or a consumer that stops reading (any exception out of the block):
    kill the children of the cells in flight and drop the cells not started, so the pool's
    threads end at once instead of running their cells to the end."""
    try:
        yield
    except BaseException:
        with stopped_children():
            pool.shutdown(wait=True, cancel_futures=True)
        raise


def run_on_worker(task: CellTask) -> CellResult:
    """The Dask task of one cell: run it on this worker
    (:func:`bendbench.harness.cells.execute_cell`) and return the record, with the worker's
    address, name and task slots in ``where``."""
    from distributed import get_worker

    # Dask's worker processes are daemonic and multiprocessing refuses children to daemonic
    # processes (they could be orphaned). The cell's child is safe to start: it watches its
    # parent and kills its own process group when orphaned (runners/run.py, _child).
    mp.current_process().daemon = False
    w = get_worker()
    where = {"worker": w.address, "worker_name": str(w.name),
             "worker_nthreads": int(w.state.nthreads)}
    return execute_cell(task, where)


class DaskScheduler:
    """Cells as tasks of a Dask cluster: a new LocalCluster (``address`` None) or a running
    scheduler at ``address``."""

    def __init__(self, address: str | None, jobs: int, threads: int) -> None:
        try:
            import dask
            from distributed import Client, LocalCluster
        except ImportError as exc:
            raise FormatError(f"needs dask.distributed ({exc.name} is not installed): pip "
                              "install 'bendbench[dask]'", "--scheduler") from None
        self.cluster = None
        if address is None:
            with dask.config.set(LOCAL_CLUSTER_CONFIG):
                # one task slot a worker: a cell is a process with its own solver threads
                self.cluster = LocalCluster(n_workers=jobs, threads_per_worker=1,
                                            processes=True, host="127.0.0.1",
                                            dashboard_address=None)
            self.client = Client(self.cluster)
            self.label = "dask-local"
        else:
            try:
                self.client = Client(address, timeout=CONNECT_TIMEOUT_S)
            except (OSError, TimeoutError) as exc:
                raise FormatError(f"cannot reach the Dask scheduler at {address}: {exc}",
                                  "--scheduler") from None
            self.label = f"dask@{address}"
        self.address = self.client.scheduler.address
        self.allowed_failures = self._allowed_failures()
        if address is not None and self.allowed_failures not in (None, 0):
            print(f"bendbench: the Dask scheduler resubmits a task lost with its worker "
                  f"{self.allowed_failures} time(s) itself before bendbench's one retry "
                  "(distributed.scheduler.allowed-failures)", file=sys.stderr)

    def _allowed_failures(self) -> int | None:
        try:
            return int(self.client.run_on_scheduler(_scheduler_allowed_failures))
        except Exception:  # noqa: BLE001 - a scheduler may forbid running functions
            return None

    def close(self) -> None:
        """Close the client and, if this scheduler started one, the LocalCluster."""
        self.client.close()
        if self.cluster is not None:
            self.cluster.close()

    def _slots(self) -> int:
        try:
            return max(1, sum(self.client.nthreads().values()))
        except Exception:  # noqa: BLE001
            return 1

    def run(self, tasks: list[CellTask], started: Callable[[CellTask], Any]
            ) -> Iterator[CellResult]:
        """Submit the cells, no more at a time than the cluster has task slots (so a lost
        worker takes only the cell it was running), each with its instance loaded here, and
        yield their results as they finish; retry a cell once after a lost worker, then record
        it as ``error``."""
        from distributed import KilledWorker, wait

        where = {"scheduler_address": self.address, "allowed_failures": self.allowed_failures}
        queue: deque[CellTask] = deque(tasks)
        loaded = _InstanceCache(tasks)
        active: dict[Any, CellTask] = {}

        def failed(t: CellTask, message: str) -> CellResult:
            return CellResult(t.cell, error_record(t, message, t.instance, {
                "scheduler": t.scheduler, **where}), None, t.instance)

        while queue or active:
            while queue and len(active) < self._slots():
                t = queue.popleft()
                if t.instance is None:
                    inst, why = loaded.get(t)
                    if inst is None:
                        yield failed(t, why)
                        continue
                    t = dataclasses.replace(t, instance=inst)
                started(t)
                active[self.client.submit(run_on_worker, t, key=t.key, pure=False)] = t
            if not active:
                continue
            try:
                done, _ = wait(list(active), timeout=POLL_S, return_when="FIRST_COMPLETED")
            except TimeoutError:
                continue  # a chance to hand out more cells as workers join or come back
            for fut in done:
                t = active.pop(fut)
                try:
                    res = fut.result()
                except KilledWorker as exc:
                    last = getattr(getattr(exc, "last_worker", None), "address", "?")
                    msg = f"worker {last} lost while it held the cell ({type(exc).__name__})"
                    if t.attempt < MAX_ATTEMPTS:
                        queue.appendleft(dataclasses.replace(t, attempt=t.attempt + 1,
                                                             retried_after=msg))
                        fut.release()
                        continue
                    res = failed(t, f"worker lost on {t.attempt} attempts (a killed or crashed "
                                 f"worker process); last: {msg}")
                except Exception as exc:  # noqa: BLE001 - the task itself raised
                    if fut.status == "cancelled":
                        raise SchedulerError(
                            f"lost the Dask scheduler at {self.address} ({exc}); the records "
                            "so far are kept, --resume continues") from None
                    res = failed(t, f"the task raised {type(exc).__name__}: {exc}")
                fut.release()
                loaded.done(t)
                res.record.setdefault("where", {}).update(
                    {k: v for k, v in where.items() if v is not None})
                res.instance = res.instance or t.instance
                yield res


    def map(self, calls: list[Call]) -> Iterator[tuple[int, Any, str]]:
        """The calls as Dask tasks, no more at a time than the cluster has slots; a call whose
        worker is lost is submitted once more."""
        from distributed import KilledWorker, wait

        queue: deque[tuple[int, int]] = deque((k, 1) for k in range(len(calls)))
        active: dict[Any, tuple[int, int]] = {}
        while queue or active:
            while queue and len(active) < self._slots():
                k, attempt = queue.popleft()
                fut = self.client.submit(run_call, calls[k], key=f"{calls[k].key}-a{attempt}",
                                         pure=False)
                active[fut] = (k, attempt)
            try:
                done, _ = wait(list(active), timeout=POLL_S, return_when="FIRST_COMPLETED")
            except TimeoutError:
                continue
            for fut in done:
                k, attempt = active.pop(fut)
                try:
                    value, why = fut.result(), ""
                except KilledWorker as exc:
                    if attempt < MAX_ATTEMPTS:
                        queue.appendleft((k, attempt + 1))
                        fut.release()
                        continue
                    value, why = None, f"worker lost on {attempt} attempts ({exc})"
                except Exception as exc:  # noqa: BLE001 - the call raised
                    if fut.status == "cancelled":
                        raise SchedulerError(f"lost the Dask scheduler at {self.address} "
                                             f"({exc})") from None
                    value, why = None, f"{type(exc).__name__}: {exc}"
                fut.release()
                yield k, value, why


def _scheduler_allowed_failures(dask_scheduler: Any) -> int:
    return dask_scheduler.allowed_failures


class _InstanceCache:
    """Instances loaded once for all their cells, dropped when their last cell is done."""

    def __init__(self, tasks: list[CellTask]) -> None:
        self.left: dict[str, int] = {}
        for t in tasks:
            self.left[t.cell.instance.name] = self.left.get(t.cell.instance.name, 0) + 1
        self.cache: dict[str, Any] = {}

    def get(self, t: CellTask) -> tuple[Any, str]:
        """(instance, "") or (None, why it could not be loaded)."""
        name = t.cell.instance.name
        if name not in self.cache:
            try:
                self.cache[name] = t.cell.instance.load()
            except (FormatError, OSError) as exc:
                self.done(t)
                return None, f"instance not loadable: {exc}"
        return self.cache[name], ""

    def done(self, t: CellTask) -> None:
        """One cell of the task's instance finished."""
        name = t.cell.instance.name
        self.left[name] -= 1
        if self.left[name] <= 0:
            self.cache.pop(name, None)
