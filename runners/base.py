"""The runner contract: what a solver or baseline declares, and the typed result it returns.

A runner is one module of this package. A solver's module is its adapter class (what the
solver does its own way, :class:`bendbench.runners.solver.Adapter`) under
``@solver_adapter(Runner(...))``, which registers the declared data with the shared solve
skeleton; a baseline's module ends in ``RUNNER = register(Runner(...))`` with its own
``solve``. A runner declares as data its kind (baseline, heuristic, exact), the model classes
it accepts, the file formats it reads (the first is the one it reads), whether it takes a
start, its own options and its free edition's limits; ``available()`` says why it cannot run
here. One question, :meth:`Runner.can_run`, asks everything that decides whether it runs what
it is asked (the method, its options, the start, this machine, the edition's limits) and
answers with a :class:`Refusal` or None. ``solve`` turns a :class:`SolveRequest` into a
:class:`RawResult`. Runners never verify or polish: the harness does that for all of them
(``bendbench.harness.verify``), in the parent process, with the project's own energy code.
"""

from __future__ import annotations

import enum
import importlib
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from bendbench.ground.instance import Instance
from bendbench.ground.options import DEFAULT, OFF, ModelClass, Number, Option, Options, WordOr
from bendbench.models.common import get_formulation
from bendbench.models.writer import refusal


class Kind(str, enum.Enum):
    """What a runner is, which decides how its time and its bound are read (the values are
    what records store as ``solver_kind``)."""

    BASELINE = "baseline"    # solves the problem its own way, no formulation; done when it stops
    HEURISTIC = "heuristic"  # works on a formulation, proves nothing; done when it stops
    EXACT = "exact"          # a global solver: done when it proves optimality, its bound valid


class Status(str, enum.Enum):
    """Outcome of one run (the values are what records store)."""

    OPTIMAL = "optimal"                      # solver proved optimality (to its gap)
    FEASIBLE = "feasible"                    # stopped (time, gap, baseline) with a solution
    NO_SOLUTION = "no_solution"              # stopped without any solution
    INFEASIBLE = "infeasible"
    TIME_LIMIT_KILLED = "time_limit_killed"  # ignored its limit; killed at limit + grace
    ERROR = "error"                          # crash, exception, unreadable output
    OBJECTIVE_MISMATCH = "objective_mismatch"  # its objective disagrees with our energy
    SKIPPED = "skipped"                      # not run here, with a reason
    REJECTED = "rejected"                    # an imported point that fails the model check
    UNREADABLE = "unreadable"                # an imported solution file that cannot be read


@dataclass(frozen=True)
class SolveRequest:
    """What a runner is asked to do.

    Attributes:
        instance: the instance.
        formulation: registered formulation name (None for baselines).
        options: the formulation's resolved options (empty for baselines).
        time_limit: seconds for the solve.
        threads: solver threads (1 unless asked otherwise).
        start: an optional start (alpha, beta, p_right, p_up) in the grid layout.
        gap: relative optimality gap at which to stop.
        started: ``time.monotonic()`` when the cell's child was started (set by ``run.py``);
            the time limit is the child's wall budget, model build included, so a solver gets
            :meth:`remaining` seconds.
        solver_options: the runner's own resolved options.
    """

    instance: Instance
    formulation: str | None
    options: Options
    time_limit: float
    threads: int = 1
    start: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None = None
    gap: float = 1e-4
    started: float | None = None
    solver_options: Options = field(default_factory=Options)

    def remaining(self, floor: float = 1.0) -> float:
        """Seconds left of the time limit since ``started`` (at least ``floor``, so a solver
        asked after a long build still gets a moment; the kill at limit + grace stays)."""
        if self.started is None:
            return float(self.time_limit)
        return max(floor, float(self.time_limit) - (time.monotonic() - self.started))


@dataclass
class RawResult:
    """What a runner reports, before verification.

    Attributes:
        status: the solver's outcome.
        objective: its objective value at the returned point (None if none).
        bound: its best dual bound (None if it gives none).
        nodes: branch-and-bound nodes, where the solver reports them.
        alpha, beta: (H, W) angles, radians (None without a solution).
        p_right, p_up: integer jumps (None without a solution).
        build_s, solve_s: wall seconds spent building the model and solving it.
        message: solver message or error text.
        solver_version: version string of the solver.
        start_objective: objective of the start the solver accepted, if it reports one.
        extra: further solver-specific figures.
    """

    status: Status
    objective: float | None = None
    bound: float | None = None
    nodes: int | None = None
    alpha: np.ndarray | None = None
    beta: np.ndarray | None = None
    p_right: np.ndarray | None = None
    p_up: np.ndarray | None = None
    build_s: float = 0.0
    solve_s: float = 0.0
    message: str = ""
    solver_version: str = ""
    start_objective: float | None = None
    extra: dict[str, Any] = field(default_factory=dict)

    @property
    def gap(self) -> float | None:
        """The solver's relative gap (objective - bound) / max(|objective|, 1e-10), None
        without both."""
        if self.objective is None or self.bound is None:
            return None
        return (self.objective - self.bound) / max(abs(self.objective), 1e-10)


@dataclass(frozen=True)
class ModelSize:
    """What a solver counts in the model it read (what free-edition limits are about)."""

    variables: int
    constraints: int
    integer: bool
    quadratic: bool


@dataclass(frozen=True)
class Limits:
    """One tier of size limits (None: that count is not limited in this tier)."""

    variables: int | None = None
    constraints: int | None = None
    rows_plus_columns: int | None = None

    def excess(self, size: ModelSize) -> str | None:
        """How ``size`` exceeds this tier (None when it fits)."""
        over = []
        if self.variables is not None and size.variables > self.variables:
            over.append(f"{size.variables} variables > {self.variables}")
        if self.constraints is not None and size.constraints > self.constraints:
            over.append(f"{size.constraints} constraints > {self.constraints}")
        rc = size.variables + size.constraints
        if self.rows_plus_columns is not None and rc > self.rows_plus_columns:
            over.append(f"{rc} rows + columns > {self.rows_plus_columns}")
        return ", ".join(over) or None


@dataclass(frozen=True)
class SizeLimits:
    """The limits of a free (size-limited) edition, as measured by
    ``benchmarks/edition_limits.py`` (results/edition_limits.md).

    Attributes:
        edition: its name, for messages.
        linear: limits of a continuous linear model.
        integer: limits once integer variables appear (None: as ``linear``).
        quadratic: limits once quadratic terms appear (None: as ``linear``).
    """

    edition: str
    linear: Limits
    integer: Limits | None = None
    quadratic: Limits | None = None

    def refusal(self, size: ModelSize) -> str | None:
        """Why this edition cannot solve a model of ``size`` (None when it can)."""
        tiers = [("", self.linear)]
        if size.integer and self.integer is not None:
            tiers.append(("with integer variables, ", self.integer))
        if size.quadratic and self.quadratic is not None:
            tiers.append(("with quadratic terms, ", self.quadratic))
        for what, tier in tiers:
            why = tier.excess(size)
            if why:
                return f"over the {self.edition} size limit ({what}{why})"
        return None


@dataclass(frozen=True)
class WorkLimit:
    """A solver's deterministic limit (MIPLIB's and Mittelmann's work units where a solver has
    them): on one machine, the same cell under the same work limit gives the same answer.

    Attributes:
        unit: what it counts (``ticks``, ``work units``, ``nodes``).
        parameter: the solver's own name of the limit.
        note: what one unit is, in words.
    """

    unit: str
    parameter: str
    note: str


@dataclass(frozen=True)
class Ask:
    """What :meth:`Runner.can_run` is asked about: each field left at its default is not
    asked.

    Attributes:
        formulation: the formulation's name (None: a baseline's run); with ``method=False``
            nothing about the method is asked.
        options: the resolved options (the formulation's and the runner's own), for the
            runner's own check (``Runner.validate``).
        start: whether a start is given.
        size: the size of the model it read, for its free edition's limits.
        here: whether it can run on this machine (package, licence).
        method: whether the method is asked about (False: it was resolved already, or
            only the machine or the edition is asked).
    """

    formulation: str | None = None
    options: Mapping[str, Any] | None = None
    start: bool | None = None
    size: ModelSize | None = None
    here: bool = False
    method: bool = True


@dataclass(frozen=True)
class Refusal:
    """Why a runner cannot run what it was asked (:meth:`Runner.can_run`): the reason, and
    what it is about: the command-line flag (``--formulation``, ``--option``, ``--start``: the
    method is wrong) or ``here`` / ``size`` (this machine, the free edition: the cell is
    skipped, with the reason)."""

    reason: str
    about: str

    @property
    def skips(self) -> bool:
        """A refusal of this machine or edition: the cell is skipped, not wrong."""
        return self.about in ("here", "size")

    def __str__(self) -> str:
        return self.reason


#: The runner options a work limit and a seed add (:func:`register`).
WORK_OPTION, SEED_OPTION = "work_limit", "seed"


@dataclass(frozen=True)
class Runner:
    """A registered solver or baseline.

    Attributes:
        name: registry key (the ``--solver`` value).
        summary: one line.
        kind: baseline, heuristic or exact (:class:`Kind`).
        model_classes: the formulation classes it accepts (empty for baselines).
        formats: the model inputs it reads, the one it uses first (``arrays``: the vectorised
            builder's model handed over in process; ``nl``, ``lp``, ``mps``: a model file).
        accepts_start: whether it takes a start (``--start``); one given to a runner that
            does not is an error.
        available: () -> None when it can run here, else the reason it cannot.
        solve: SolveRequest -> RawResult (set by
            :func:`bendbench.runners.solver.solver_adapter` for a solver adapter).
        edition: the size limits of the solver's free edition (None: no free edition with
            limits); ``solve`` checks them on the model it read, before optimising, when
            ``restricted()`` says the installed licence is that edition.
        restricted: () -> whether the installed licence is the size-limited edition.
        options: the runner's own options (``--option KEY=VALUE``), name -> Option.
        formulations: the formulation names it accepts within its classes (None: all).
        validate: (formulation name, resolved options) -> why they do not go together, or
            None; checked with the options, before anything runs.
        reference: whether it is the graphics baseline the report sets every field beside
            (BendFields' own algorithm, greedy rounding).
        exact_on: for an exact runner, the model classes on which it proves global optima
            (None: all it accepts); on its other classes it is a heuristic (Bonmin and SHOT
            are exact on convex MINLPs only), its bound counts for nothing and its
            "optimal" is a local optimum (:meth:`kind_for`).
        nl_form: the form of the .nl file it reads: ``epigraph`` (MINLPLib's, one row per
            square) or ``objective`` (the model's own nonlinear objective).
        relaxes: the classes among ``model_classes`` it solves as their continuous
            relaxations (integrality dropped): a run gives a bound and no point.
        work: its deterministic limit (None: it has none, only the wall time); registering
            adds the option ``work_limit`` (``off``, the default, or an amount in its unit).
        seed: the solver's random-seed parameter (None: it takes none); registering adds the
            option ``seed`` (``default``, the solver's own, or an integer); a suite's repeats
            set it to the repeat's number.
        deterministic: whatever the limit, the same cell gives the same answer on one machine
            (the project's own algorithms that run no clock: greedy, corner, ...).
    """

    name: str
    summary: str
    kind: Kind
    model_classes: frozenset[ModelClass]
    formats: tuple[str, ...]
    accepts_start: bool
    available: Callable[[], str | None]
    solve: Callable[[SolveRequest], RawResult] | None = None
    edition: SizeLimits | None = None
    restricted: Callable[[], bool] = lambda: False
    options: dict[str, Option] = field(default_factory=dict)
    formulations: frozenset[str] | None = None
    validate: Callable[[str | None, dict[str, Any]], str | None] | None = None
    reference: bool = False
    exact_on: frozenset[ModelClass] | None = None
    nl_form: str = "epigraph"
    relaxes: frozenset[ModelClass] = frozenset()
    work: WorkLimit | None = None
    seed: str | None = None
    deterministic: bool = False

    @property
    def repeatable(self) -> bool:
        """Whether a cell of it can be made to give the same answer on one machine: it is
        deterministic, or it has a work limit."""
        return self.deterministic or self.work is not None

    def kind_for(self, formulation: Any) -> Kind:
        """Its kind on ``formulation`` (a registered Formulation, None for a baseline's run):
        an exact runner is a heuristic on the classes outside ``exact_on``."""
        if self.kind is Kind.EXACT and self.exact_on is not None and formulation is not None \
                and formulation.model_class not in self.exact_on:
            return Kind.HEURISTIC
        return self.kind

    def can_run(self, ask: Ask) -> Refusal | None:
        """The one question before a run: why this runner cannot run what ``ask`` says (None
        when it can). Asked in order, each only when ``ask`` gives what it needs: the method
        (a baseline takes no formulation, a solver needs one of its classes and names, held
        by one of its inputs), the runner's own check of the options, the start (one given
        to a runner that takes none, none given to a fixed-jump formulation), this machine,
        the free edition's size limits."""
        if ask.method:
            if self.is_baseline and ask.formulation is not None:
                return Refusal(f"{self.name} is a baseline and takes no formulation",
                               "--formulation")
            if not self.is_baseline and ask.formulation is None:
                return Refusal(f"solver {self.name} needs --formulation", "--formulation")
        f = get_formulation(ask.formulation) if ask.formulation is not None else None
        if ask.method:
            why = self.refuses(f) if f is not None else None
            if why is None and f is not None and self.formats and self.input_for(f) is None:
                why = f"{self.name} reads no input that holds {f.name}"
            if why:
                return Refusal(why, "--formulation")
        if ask.options is not None and self.validate is not None:
            why = self.validate(ask.formulation, dict(ask.options))
            if why:
                return Refusal(why, "--option")
        if ask.start is not None:
            if ask.start and not self.accepts_start:
                return Refusal(f"solver {self.name} takes no start", "--start")
            if f is not None and f.fixed_jumps and not ask.start:
                return Refusal(f"{f.name} keeps the jumps of a start fixed: give one",
                               "--start")
        if ask.here:
            why = self.available()
            if why:
                return Refusal(why, "here")
        if ask.size is not None and self.edition is not None and self.restricted():
            why = self.edition.refusal(ask.size)
            if why:
                return Refusal(why, "size")
        return None

    def refuses(self, formulation: Any) -> str | None:
        """Why this runner does not take ``formulation`` (a registered Formulation), or None."""
        if formulation.model_class not in self.model_classes:
            accepted = ", ".join(sorted(c.value for c in self.model_classes))
            return (f"solver {self.name} does not accept {formulation.name} "
                    f"({formulation.model_class.value}); it accepts {accepted}")
        if self.formulations is not None and formulation.name not in self.formulations:
            return (f"solver {self.name} does not accept {formulation.name}; it accepts "
                    f"{', '.join(sorted(self.formulations))}")
        return None

    @property
    def is_baseline(self) -> bool:
        """A baseline needs no formulation (it solves the problem its own way)."""
        return self.kind is Kind.BASELINE

    @property
    def is_global(self) -> bool:
        """Whether a bound it proves is a valid global bound of its formulation on some of its
        classes (:meth:`kind_for` says on which)."""
        return self.kind is Kind.EXACT

    def is_global_for(self, formulation: Any) -> bool:
        """Whether a bound it proves on ``formulation`` is a valid global bound of it."""
        return self.kind_for(formulation) is Kind.EXACT

    @property
    def reads(self) -> str | None:
        """The model input it reads first (the first of ``formats``; None for baselines)."""
        return self.formats[0] if self.formats else None

    def input_for(self, formulation: Any) -> str | None:
        """The first of its inputs that holds ``formulation`` (a registered Formulation):
        ``arrays`` the vectorised builder's formulations, a file format what
        :func:`bendbench.models.common.refusal` lets it hold; None if none does."""
        for fmt in self.formats:
            if holds(fmt, formulation):
                return fmt
        return None


RUNNERS: dict[str, Runner] = {}


def holds(fmt: str, formulation: Any) -> bool:
    """Whether model input ``fmt`` can hold ``formulation`` (a registered Formulation)."""
    if fmt == "arrays":
        return formulation.arrays is not None and "arrays" in formulation.arrays_formats
    return refusal(formulation, fmt) is None


def availability(package: str, install: str, start: Callable[[Any], object] | None = None,
                 failure: str = "has no usable licence") -> Callable[[], str | None]:
    """An ``available()`` for a solver's Python package: None when ``package`` imports and
    ``start(module)`` (a licence check, optional) raises nothing; else the reason, with how to
    install it (``install``) or what failed (``failure``)."""

    def available() -> str | None:
        try:
            mod = importlib.import_module(package)
        except ImportError as exc:
            return f"{package} is not installed ({exc}); {install}"
        if start is not None:
            try:
                start(mod)
            except Exception as exc:  # noqa: BLE001 - each package has its own licence errors
                return f"{package} {failure}: {exc}"
        return None

    available.__doc__ = f"None when {package} imports" + (" and starts" if start else "") + "."
    return available


def register(r: Runner) -> Runner:
    """Add ``r`` to the registry; a duplicate name is refused. A runner with a work limit gets
    the option ``work_limit``, one with a seed the option ``seed`` (capabilities as data: the
    options follow from what it declares)."""
    if r.name in RUNNERS:
        raise ValueError(f"runner {r.name!r} is registered twice")
    if r.solve is None:
        raise ValueError(f"runner {r.name!r} has no solve")
    if r.work is not None:
        r.options.setdefault(WORK_OPTION, Option(
            WORK_OPTION, OFF, WordOr(OFF, Number(float, lo=0.0, lo_open=True)),
            f"deterministic limit in {r.work.unit} ({r.work.parameter}: {r.work.note}); off: "
            "the wall-time limit alone"))
    if r.seed is not None:
        r.options.setdefault(SEED_OPTION, Option(
            SEED_OPTION, DEFAULT, WordOr(DEFAULT, Number(int, lo=0, hi=2**31 - 1)),
            f"random seed ({r.seed}); default: the solver's own"))
    RUNNERS[r.name] = r
    return r
