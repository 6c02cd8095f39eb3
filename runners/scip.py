"""``scip``: SCIP through pyscipopt, every formulation, solved globally.

Two model inputs (option ``read``; ``auto`` takes the first that holds the formulation):

- ``arrays``: the vectorised builder's model (``milp``, ``miqp_exact``, ``qp_polish``) handed
  to SCIP in process with one epigraph variable per square of E_angle
  (:func:`bendbench.models.handover.to_scip`).
- ``nl``: Pyomo's .nl file, read by SCIP (every formulation; the route a benchmark of the
  exported files measures). Its objective is one nonlinear function with an epigraph variable
  ``nlobjvar``. Before it solves, SCIP checks that function's curvature by computing the
  eigenvalues of its dense Hessian over every variable (LAPACK ``dsyev``), a cubic cost that
  ignores the time limit: on large grids that alone outlasts the limit (results/scip_input.md,
  ``benchmarks/scip_input.py``).

``expr/pow/expandmaxexponent = 1`` keeps squares of sums as squares, so SCIP recognises the
convex objectives (with the default 2 it expands them and branches spatially;
results/scip_convexity.md). An incumbent SCIP returns may leave its epigraph variables above
the squares they bound (its trivial heuristic puts them at a bound): the objective it reports
is then that of the slack point, not of the point's energy. The runner hands SCIP the same
point with its epigraphs tight (``trySol``, which SCIP checks) and reports SCIP's objective of
that solution; the slack value is kept as ``incumbent_objective``.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from bendbench.ground.options import ModelClass, choice
from bendbench.models.common import get_formulation
from bendbench.models.handover import to_scip

from .base import (
    Kind,
    ModelSize,
    Runner,
    SolveRequest,
    WorkLimit,
    availability,
    holds,
)
from .files import OBJECTIVE_KEY
from .solver import ModelInput, Outcome, solver_adapter

#: SCIP's statuses that prove optimality (to the gap asked for).
OPTIMAL = ("optimal", "gaplimit")
INPUTS = ("arrays", "nl")


#: None when pyscipopt imports.
available = availability("pyscipopt", "install the project's [scip] extra")


def validate(formulation: str | None, options: dict[str, Any]) -> str | None:
    """Why ``read`` cannot hold the formulation (None when it can)."""
    read = options.get("read", "auto")
    if read != "auto" and formulation and not holds(read, get_formulation(formulation)):
        return f"scip's read={read} cannot hold {formulation}; use read=nl or read=auto"
    return None


@solver_adapter(Runner(
    name="scip", kind=Kind.EXACT,
    summary="SCIP (pyscipopt), every class, global: arrays in process (one epigraph per "
            "square) or the .nl file",
    model_classes=frozenset(ModelClass), formats=INPUTS, accepts_start=True,
    available=available, validate=validate, options={
        "read": choice("read", ("auto", *INPUTS), "auto",
                       "model input: arrays (in process, the vectorised builder's "
                       "formulations), nl (Pyomo's file, every formulation), auto (the first "
                       "that holds it)"),
        "squares": choice("squares", ("power", "expanded"), "power",
                          "arrays input: each square a power of its linear form, or multiplied "
                          "out into monomials"),
    },
    work=WorkLimit("nodes", "limits/totalnodes", "a branch-and-bound node, restarts "
                   "included"), seed="randomization/randomseedshift",
))
class ScipAdapter:
    """What SCIP does its own way (:class:`bendbench.runners.solver.Adapter`); one per solve
    (it knows which of its variables stand for which columns and epigraphs)."""

    errors = ()
    infinity = 1e19

    def __init__(self, squares: str = "power") -> None:
        import pyscipopt

        self.squares = squares
        self.scip = pyscipopt
        self.arrays: Any = None  # the ScipModel of the arrays route
        self.by_col: dict[str, Any] = {}  # .nl route: column name -> SCIP variable
        self.objvar: Any = None  # .nl route: nlobjvar
        self.started = False
        self._inp: ModelInput | None = None

    @classmethod
    def for_request(cls, req: SolveRequest) -> ScipAdapter:
        """The adapter with the request's ``squares``."""
        return cls(str(req.solver_options.get("squares", "power")))

    def version(self) -> str:
        """SCIP's version."""
        return str(self.scip.Model().version())

    def open(self, inp: ModelInput) -> Any:
        """The array model built in SCIP, or the .nl file read (output off). SCIP names the
        .nl's column K ``xK``, ``bK`` or ``iK`` and the objective's epigraph ``nlobjvar``."""
        self._inp = inp
        if inp.model is not None:
            self.arrays = to_scip(inp.model, squares=self.squares)
            return self.arrays.scip
        m = self.scip.Model()
        m.hideOutput()
        m.readProblem(str(inp.path))
        assert inp.colmap is not None
        cols = inp.colmap["columns"]
        for v in m.getVars():
            if v.name[1:].isdigit():
                self.by_col[cols[int(v.name[1:])]["name"]] = v
            elif v.name == "nlobjvar":
                self.objvar = v
        return m

    def size(self, m: Any) -> ModelSize:
        """Variables and constraints (SCIP has no size limit)."""
        return ModelSize(m.getNVars(), m.getNConss(), False, False)

    def configure(self, m: Any, time_limit: float, threads: int, gap: float) -> None:
        """Limits; squares kept as squares (``expr/pow/expandmaxexponent = 1``)."""
        m.setParam("limits/time", time_limit)
        m.setParam("limits/gap", gap)
        m.setParam("parallel/maxnthreads", threads)
        m.setParam("expr/pow/expandmaxexponent", 1)

    def set_work(self, m: Any, work: float) -> None:
        """SCIP's limit on branch-and-bound nodes, restarts included (``limits/totalnodes``)."""
        m.setParam("limits/totalnodes", max(1, int(work)))

    def set_seed(self, m: Any, seed: int) -> None:
        """SCIP's global seed shift (every random stream it draws from)."""
        m.setParam("randomization/randomseedshift", seed)

    def is_mip(self, m: Any) -> bool:
        """Whether a variable is binary or integer."""
        return any(v.vtype() in ("BINARY", "INTEGER") for v in m.getVars())

    def _solution(self, m: Any, inp: ModelInput, values: dict[str, float] | np.ndarray) -> Any:
        """A SCIP solution of column values with its epigraph variables tight."""
        if self.arrays is not None:
            return self.arrays.solution(np.asarray(values))
        assert isinstance(values, dict) and inp.written is not None
        values = inp.written.tight(values)
        sol = m.createOrigSol()
        for name, v in self.by_col.items():
            if name in values:
                m.setSolVal(sol, v, values[name])
        if self.objvar is not None:
            m.setSolVal(sol, self.objvar, inp.written.objective_at(values))
        return sol

    def set_start(self, m: Any, inp: ModelInput) -> float | None:
        """The start as a tight SCIP solution, checked when SCIP transforms the problem; its
        objective, None if SCIP refused it."""
        assert inp.start is not None
        start = inp.start if self.arrays is not None else {
            k: v for k, v in inp.start.items() if k != OBJECTIVE_KEY}  # type: ignore[union-attr]
        sol = self._solution(m, inp, start)
        obj = float(m.getSolObjVal(sol))
        self.started = bool(m.addSol(sol, free=False))
        return obj if self.started else None

    def watch(self, m: Any, incumbents: list[float]) -> None:
        """Nothing while it runs: the first incumbent is read from the stored solutions."""

    def optimize(self, m: Any) -> None:
        """``optimize``."""
        m.optimize()

    def _tighten(self, m: Any, inp: ModelInput) -> float | None:
        """Hand SCIP its best point with the epigraphs tight (while it is still in its solving
        stage, interrupted by a limit; a solve that ended has proved its incumbent within the
        gap); the slack objective it had before, if SCIP took the tight solution."""
        if m.getStatus() in OPTIMAL or m.getStatus() == "infeasible":
            return None
        before = float(m.getSolObjVal(m.getBestSol()))
        tight = self._solution(m, inp, self._values(m, m.getBestSol()))
        if float(m.getSolObjVal(tight)) < before - 1e-9 * max(1.0, abs(before)) \
                and m.trySol(tight, free=True):
            return before
        return None

    def outcome(self, m: Any, is_mip: bool) -> Outcome:
        """Status, stored solutions, dual bound (the incumbent's epigraphs tightened first);
        with a start, the incumbent SCIP began with."""
        status = m.getStatus()
        extra: dict[str, Any] = {}
        if self.started:
            extra["first_incumbent"] = _first_objective(m)
        has_sol = m.getNSols() > 0
        if has_sol:
            assert self._inp is not None
            slack = self._tighten(m, self._inp)
            if slack is not None:
                extra["incumbent_objective"] = slack
        return Outcome(status in OPTIMAL, status == "infeasible", has_sol,
                       objective=float(m.getSolObjVal(m.getBestSol())) if has_sol else None,
                       bound=float(m.getDualbound()), nodes=int(m.getNNodes()),
                       message=status, extra={k: v for k, v in extra.items() if v is not None})

    def _values(self, m: Any, sol: Any) -> dict[str, float] | np.ndarray:
        if self.arrays is not None:
            return self.arrays.values(sol)
        return {name: m.getSolVal(sol, v) for name, v in self.by_col.items()}

    def values(self, m: Any, inp: ModelInput) -> dict[str, float] | np.ndarray:
        """The best solution's column values."""
        return self._values(m, m.getBestSol())

    def is_size_error(self, exc: BaseException) -> bool:
        """SCIP has no size limit."""
        return False

    def close(self, m: Any) -> None:
        """Nothing to free by hand (the child process ends with the solve)."""


def _first_objective(m: Any) -> float | None:
    """The incumbent SCIP had when it started: the best stored solution of the earliest time
    stamp (a start SCIP accepted is stored before any heuristic runs)."""
    sols = m.getSols()
    if not sols:
        return None
    t0 = min(m.getSolTime(s) for s in sols)
    best = min(m.getSolObjVal(s) for s in sols if m.getSolTime(s) <= t0)
    return float(best) if math.isfinite(best) else None
