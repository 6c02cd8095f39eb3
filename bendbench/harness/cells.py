"""Cells as tasks: everything one (instance, method) pair needs to run anywhere (a local thread
or a Dask worker), and the record it comes back with."""

from __future__ import annotations

import os
import socket
from dataclasses import dataclass
from typing import Any

from bendbench.ground.errors import FormatError
from bendbench.ground.instance import Instance
from bendbench.harness.records import Record, RunRecord, make_record, run_record
from bendbench.harness.solve import run, start_point
from bendbench.harness.suites import Cell


@dataclass(frozen=True)
class CellTask:
    """Everything one cell needs to run anywhere: a local thread or a Dask worker.

    Attributes:
        cell: the (instance, method) pair and its time limit.
        suite: the suite's name; run_id: the run the record belongs to.
        threads: solver threads (and BLAS threads of the solver's process) for this cell.
        scheduler: where the cell runs, for the record (``local``, ``dask-local``,
            ``dask@ADDRESS``).
        attempt: 1, or 2 when the cell is retried after its worker was lost.
        command: the command line, stored in the record.
        instance: the loaded instance when it travels with the task (Dask: workers need no
            access to the instance files); None loads it from ``cell.instance`` where it runs.
        retried_after: why the previous attempt ended (a lost worker), for the record.
    """

    cell: Cell
    suite: str
    run_id: str
    threads: int = 1
    scheduler: str = "local"
    attempt: int = 1
    command: str | None = None
    instance: Instance | None = None
    retried_after: str | None = None

    @property
    def key(self) -> str:
        """A task name unique to this run, cell and attempt (what Dask calls the task)."""
        return f"bendbench-{self.run_id}-{self.cell.digest}-a{self.attempt}"


@dataclass
class CellResult:
    """A finished cell: its flattened record and, when it found one, its polished solution
    (a :class:`bendbench.ground.solution.Solution`) with the instance it solves."""

    cell: Cell
    record: Record
    solution: Any = None
    instance: Instance | None = None


def execute_cell(task: CellTask, where: dict[str, Any] | None = None) -> CellResult:
    """Run one cell here: load the instance (unless it came with the task), run the method in a
    child process with limits (:func:`bendbench.harness.solve.run`), verify, polish, flatten.

    Nothing is written: the caller (the process that owns the results store) appends the
    record and writes the solution. ``where`` (worker address, host, ...) goes into the record;
    by default this host and process.
    """
    cell = task.cell
    place = {"scheduler": task.scheduler, "worker": "local", "host": socket.gethostname(),
             "pid": os.getpid(), **(where or {})}
    inst = task.instance
    if inst is None:
        try:
            inst = cell.instance.load()
        except (FormatError, OSError) as exc:
            return CellResult(cell, error_record(task, f"instance not loadable: {exc}", None,
                                                       place))
    try:
        start = (start_point(inst, cell.method.start, cell.time_limit)
                 if cell.method.start else None)
        res = run(inst, cell.run_method(), time_limit=cell.time_limit, threads=task.threads,
                  start=start)
    except FormatError as exc:
        return CellResult(cell, error_record(task, str(exc), inst, place), None, inst)
    return CellResult(cell, cell_record(res.record, task, inst, place), res.solution, inst)


def error_record(task: CellTask, message: str, inst: Instance | None,
                 where: dict[str, Any] | None = None) -> Record:
    """The record of a cell that ended without a run record (status ``error``)."""
    m = task.cell.method
    rec = run_record(inst, solver=m.solver, formulation=m.formulation, options=m.options,
                     status="error", message=message, threads=task.threads)
    return cell_record(rec, task, inst, where or {"scheduler": task.scheduler})


def cell_record(run_rec: RunRecord, task: CellTask, inst: Instance | None,
                where: dict[str, Any]) -> Record:
    """The record of a cell: the run record with the cell's identity, the task's fields
    (where it ran, attempt, command) and provenance (:func:`bendbench.harness.records.
    make_record`)."""
    cell = task.cell
    extra: dict[str, Any] = {"where": where, "scheduler": task.scheduler,
                             "attempt": task.attempt}
    if task.retried_after:
        extra["retried_after"] = task.retried_after
    if task.command:
        extra["command"] = task.command
    if cell.method.start:
        extra["start"] = cell.method.start
    if cell.repeats > 1:
        extra["repeat"], extra["repeats"] = cell.repeat, cell.repeats
    if cell.seed is not None:
        extra["seed"] = cell.seed
    return make_record(run_rec, cell=cell.key, run_id=task.run_id, suite=task.suite,
                       method=cell.method.label, instance=cell.instance.name,
                       source=cell.instance.source, time_limit=cell.time_limit, inst=inst,
                       **extra)
