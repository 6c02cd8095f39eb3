"""The solve skeleton every solver adapter shares: the model input, limits, start, the status
ladder and the result.

A solver adapter (one module per solver) keeps only what differs between solvers: how to read
the model it is given, count it, set its limits, hand it a start, watch its incumbents, run it
and read what it says (:class:`Adapter`). :func:`solve_with` does the rest in the same order for
all of them: the model is prepared in the input the runner declares first (``Runner.reads``:
the vectorised builder's arrays in process, or a model file with its column map), a free
edition's size limits are checked on the model the solver read, the limits and the start are
set, the solver runs, and its outcome becomes a :class:`RawResult` by one status ladder.
"""

from __future__ import annotations

import dataclasses
import math
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol, TypeVar

import numpy as np

from bendbench.ground import colmap
from bendbench.ground.options import DEFAULT, OFF, ModelClass
from bendbench.ground.solution import Solution
from bendbench.models import arrays, arrays_point
from bendbench.models.common import get_formulation

from .base import (
    SEED_OPTION,
    WORK_OPTION,
    Ask,
    ModelSize,
    RawResult,
    Runner,
    SolveRequest,
    Status,
    register,
)
from .files import OBJECTIVE_KEY, Written, write_for

Point = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]
T = TypeVar("T")


@dataclass
class ModelInput:
    """The model as a solver is handed it.

    Attributes:
        fmt: ``arrays`` or a file format (``nl``, ``lp``, ``mps``).
        build_s: seconds spent building (and writing) it.
        path, colmap: the model file and its column map (file formats).
        model: the vectorised builder's model (``arrays``).
        start: the start as column values: by column name (files; the model's objective there
            under ``OBJECTIVE_KEY``) or a column vector (arrays); None without a start.
        start_objective: the model's objective at the start.
        fixed_jumps: the jumps of a fixed-jump formulation (from the start), else None.
        written: the written file (files), with the model's objective at column values.
    """

    fmt: str
    build_s: float
    path: Path | None = None
    colmap: dict[str, Any] | None = None
    model: arrays.ArrayModel | None = None
    start: dict[str, float] | np.ndarray | None = None
    start_objective: float | None = None
    fixed_jumps: tuple[np.ndarray, np.ndarray] | None = None
    written: Written | None = None

    def point(self, req: SolveRequest, values: dict[str, float] | np.ndarray) -> Point:
        """alpha, beta and the (unrounded) jumps of the solver's column values."""
        if self.model is not None:
            return self.model.point(req.instance, np.asarray(values), self.fixed_jumps)
        assert self.colmap is not None and isinstance(values, dict)
        gauge_free = get_formulation(str(req.formulation)).gauge_free
        return colmap.point_from_columns(req.instance, self.colmap, values, self.fixed_jumps,
                                         gauge_free)


def prepare(req: SolveRequest, fmt: str, directory: str | Path,
            nl_form: str = "epigraph") -> ModelInput:
    """The request's model in ``fmt``: built from arrays, or written as a file into
    ``directory`` (an .nl file in ``nl_form``), with the start (if any) as column values."""
    f = get_formulation(str(req.formulation))
    fixed = (req.start[2], req.start[3]) if f.fixed_jumps and req.start is not None else None
    if fmt == "arrays":
        t = time.perf_counter()
        jumps = Solution(req.instance.name, *req.start) if fixed is not None else None
        model = arrays.build(req.instance, f.name, jumps, req.options)
        x0 = obj = None
        if req.start is not None and fixed is None:
            x0 = arrays_point.tight_point(req.instance, model, *req.start)
            obj = model.objective(x0)
        return ModelInput(fmt, time.perf_counter() - t, model=model, start=x0,
                          start_objective=obj, fixed_jumps=fixed)
    w = write_for(req, fmt, directory, nl_form)
    start = w.start if fixed is None else None
    return ModelInput(fmt, w.build_s, path=w.path, colmap=w.colmap, start=start,
                      start_objective=start[OBJECTIVE_KEY] if start else None,
                      fixed_jumps=fixed, written=w)


@dataclass
class Outcome:
    """What a solver says after it ran, read by its adapter.

    Attributes:
        optimal: it proved optimality (to its gap); infeasible: it proved infeasibility.
        has_solution: it holds a solution.
        objective: its objective at that solution; bound: its dual bound (None: none).
        nodes: branch-and-bound nodes; message: its status in its own words.
        extra: further figures for the record.
        status: a status the ladder cannot tell (a solver program killed at its deadline).
    """

    optimal: bool
    infeasible: bool
    has_solution: bool
    objective: float | None = None
    bound: float | None = None
    nodes: int | None = None
    message: str = ""
    extra: dict[str, Any] = field(default_factory=dict)
    status: Status | None = None


def ladder(optimal: bool, infeasible: bool, has_solution: bool) -> Status:
    """The status ladder: proven optimal, proven infeasible, stopped with a solution, without."""
    if optimal:
        return Status.OPTIMAL
    if infeasible:
        return Status.INFEASIBLE
    return Status.FEASIBLE if has_solution else Status.NO_SOLUTION


def finite(value: float | None, big: float = 1e19) -> float | None:
    """``value`` if it is a finite number below ``big`` in size (solvers report a missing bound
    as an infinity or as their own huge number), else None."""
    if value is None or not math.isfinite(value) or abs(value) >= big:
        return None
    return float(value)


class Adapter(Protocol):
    """What differs between solvers (one implementation per solver module)."""

    #: exceptions of the solver's API that end a run (a size-limit error among them)
    errors: tuple[type[BaseException], ...]
    #: the size above which a bound means "none" in this solver
    infinity: float

    def version(self) -> str:
        """The solver's version string."""
        ...

    def open(self, inp: ModelInput) -> Any:
        """The solver's model of ``inp`` (read from its file, or passed as arrays)."""
        ...

    def size(self, m: Any) -> ModelSize:
        """What the solver counts in the model it read (for edition limits)."""
        ...

    def configure(self, m: Any, time_limit: float, threads: int, gap: float) -> None:
        """Set the time limit (seconds), threads and relative gap, and any setting the model
        needs."""
        ...

    def set_work(self, m: Any, work: float) -> None:
        """Set the deterministic limit (in the runner's ``work.unit``); only adapters of
        runners that declare one are asked."""
        ...

    def set_seed(self, m: Any, seed: int) -> None:
        """Set the random seed; only adapters of runners that declare one are asked."""
        ...

    def is_mip(self, m: Any) -> bool:
        """Whether the model has integer variables."""
        ...

    def set_start(self, m: Any, inp: ModelInput) -> float | None:
        """Hand the solver the start of ``inp`` (``inp.start``, not None); return the start's
        objective as the solver took it (``inp.start_objective`` as a rule), None if it
        refused the start."""
        ...

    def watch(self, m: Any, incumbents: list[float]) -> None:
        """Append the objective of every new incumbent to ``incumbents`` while it runs."""
        ...

    def optimize(self, m: Any) -> None:
        """Run the solver."""
        ...

    def outcome(self, m: Any, is_mip: bool) -> Outcome:
        """What the solver says after it ran."""
        ...

    def values(self, m: Any, inp: ModelInput) -> dict[str, float] | np.ndarray:
        """The solution's column values: by name (files) or as a vector (arrays)."""
        ...

    def is_size_error(self, exc: BaseException) -> bool:
        """Whether ``exc`` is the free edition's size-limit error."""
        ...

    def close(self, m: Any) -> None:
        """Free the solver's model."""
        ...


class FileAdapter(Adapter, Protocol):
    """An adapter that also solves a model file as it is, for ``bench-collection``
    (:mod:`bendbench.runners.model_files`): a node limit, and which limit ended a solve."""

    def set_nodes(self, m: Any, nodes: int) -> None:
        """Set the branch-and-bound node limit (deterministic on one thread)."""
        ...

    def stopped_by(self, m: Any) -> str | None:
        """The limit that ended the solve: ``nodes``, ``time`` (the wall clock), or None
        (it ended otherwise: optimal, infeasible, an error)."""
        ...


#: The adapter class of every runner registered by :func:`solver_adapter`, by name.
ADAPTERS: dict[str, type] = {}


def input_of(runner: Runner, req: SolveRequest) -> str:
    """The model input a solve uses: the runner's ``read`` option where it has one and it is
    not ``auto``, else the first declared input that holds the formulation."""
    asked = req.solver_options.get("read", "auto")
    if asked != "auto":
        return str(asked)
    fmt = runner.input_for(get_formulation(str(req.formulation)))
    if fmt is None:
        raise ValueError(f"{runner.name} reads no input that holds {req.formulation}")
    return fmt


def least_size(req: SolveRequest) -> ModelSize:
    """A size every model of the request has at least, counted from the instance alone:
    alpha and beta of every free pixel are columns of every formulation, integer columns
    wherever the jumps are free, quadratic terms in the (MI)QP classes; no row is counted.
    What a free edition refuses at this size it refuses at the model's own."""
    f = get_formulation(str(req.formulation))
    quadratic = f.model_class in (ModelClass.CONVEX_QP, ModelClass.CONVEX_MIQP)
    return ModelSize(variables=2 * req.instance.n_free, constraints=0,
                     integer=not f.fixed_jumps, quadratic=quadratic)


def solve_with(adapter: Adapter, runner: Runner, req: SolveRequest) -> RawResult:
    """Solve ``req`` with ``adapter`` in the input the runner reads (its ``formats[0]``): build,
    check the edition's limits on the model read, set limits and start, run, read the outcome
    by the status ladder. A solver error becomes ``error`` (``skipped`` when it is the edition's
    size limit)."""
    fmt = input_of(runner, req)
    if runner.edition is not None:  # a model surely over the edition is never built
        least = least_size(req)
        why = runner.can_run(Ask(method=False, size=least))
        if why:
            return RawResult(Status.SKIPPED, solver_version=adapter.version(),
                             message=f"{runner.name}: {why.reason}; counted before the model "
                             f"was built (at least {least.variables} variables: alpha and "
                             "beta of every free pixel)")
    with tempfile.TemporaryDirectory(prefix=f"bendbench-{runner.name}-") as tmp:
        inp = prepare(req, fmt, tmp, runner.nl_form)
        version = adapter.version()

        def failed(status: Status, message: str) -> RawResult:
            return RawResult(status, message=f"{runner.name}: {message}", build_s=inp.build_s,
                             solver_version=version)

        m = None
        try:
            t = time.perf_counter()
            m = adapter.open(inp)
            inp.build_s += time.perf_counter() - t  # handing it over is part of the build
            why = (runner.can_run(Ask(method=False, size=adapter.size(m)))
                   if runner.edition is not None else None)
            if why:
                return failed(Status.SKIPPED, why.reason)
            adapter.configure(m, req.remaining(), int(req.threads), float(req.gap))
            work = req.solver_options.get(WORK_OPTION, OFF)
            if runner.work is not None and work != OFF:
                adapter.set_work(m, float(work))
            seed = req.solver_options.get(SEED_OPTION, DEFAULT)
            if runner.seed is not None and seed != DEFAULT:
                adapter.set_seed(m, int(seed))
            is_mip = adapter.is_mip(m)
            started = inp.start is not None and is_mip
            start_objective = adapter.set_start(m, inp) if started else None
            incumbents: list[float] = []
            if started:
                adapter.watch(m, incumbents)
            t = time.perf_counter()
            adapter.optimize(m)
            solve_s = time.perf_counter() - t
            o = adapter.outcome(m, is_mip)
            out = RawResult(o.status or ladder(o.optimal, o.infeasible, o.has_solution),
                            bound=finite(o.bound, adapter.infinity), nodes=o.nodes,
                            build_s=inp.build_s, solve_s=solve_s, solver_version=version,
                            message=o.message,
                            start_objective=start_objective)
            out.extra.update(o.extra)
            if incumbents:
                out.extra["first_incumbent"] = incumbents[0]
            if o.has_solution:
                out.alpha, out.beta, out.p_right, out.p_up = inp.point(req, adapter.values(m, inp))
                out.objective = o.objective
            return out
        except adapter.errors as exc:
            return failed(Status.SKIPPED if adapter.is_size_error(exc) else Status.ERROR,
                          str(exc))
        finally:
            if m is not None:
                adapter.close(m)


def solver_adapter(runner: Runner) -> Callable[[type[T]], type[T]]:
    """Register ``runner`` (its declared data) with the decorated adapter class as its solver:
    its ``solve(req)`` is :func:`solve_with` on ``cls.for_request(req)`` where the class has
    that (an adapter that reads the request's options), else on ``cls()``."""

    def register_class(cls: type[T]) -> type[T]:
        make = getattr(cls, "for_request", None)

        def solve(req: SolveRequest) -> RawResult:
            return solve_with(make(req) if make is not None else cls(), registered, req)

        solve.__doc__ = f"Solve ``req`` with {runner.name} (:func:`solve_with`)."
        solve.__module__ = cls.__module__  # what a child process imports to register it
        registered = register(dataclasses.replace(runner, solve=solve))
        ADAPTERS[runner.name] = cls
        return cls

    return register_class
