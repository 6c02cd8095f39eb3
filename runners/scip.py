"""``scip``: SCIP through pyscipopt, reading the model's .nl file (every formulation).

SCIP solves every class here globally. Two settings matter (measured, README and
results/scip_convexity.md): ``expr/pow/expandmaxexponent = 1`` keeps squares of sums as
squares, so SCIP recognises the convex objectives of ``miqp_exact`` and ``qp_polish`` (with the
default 2 it expands them and branches spatially); the .nl format keeps those squares (.lp and
.mps hold them expanded).
"""

from __future__ import annotations

import math
from typing import Any

from bendbench.ground.options import ModelClass

from .base import Kind, ModelSize, RawResult, Runner, SolveRequest, availability, register
from .files import OBJECTIVE_KEY
from .solver import ModelInput, Outcome, solve_with

#: SCIP's statuses that prove optimality (to the gap asked for).
OPTIMAL = ("optimal", "gaplimit")


class ScipAdapter:
    """What SCIP does its own way (:class:`bendbench.runners.solver.Adapter`); one per solve
    (it maps SCIP's variables of the .nl file to the column map's names)."""

    errors = ()
    infinity = 1e19

    def __init__(self) -> None:
        import pyscipopt

        self.scip = pyscipopt
        self.by_col: dict[str, Any] = {}
        self.objvar: Any = None
        self.started = False

    def version(self) -> str:
        """SCIP's version."""
        return str(self.scip.Model().version())

    def open(self, inp: ModelInput) -> Any:
        """The .nl file read (output off); SCIP names column K ``xK``, ``bK`` or ``iK``, and
        a nonlinear objective's epigraph variable ``nlobjvar``."""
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

    def is_mip(self, m: Any) -> bool:
        """Whether a variable is binary or integer."""
        return any(v.vtype() in ("BINARY", "INTEGER") for v in m.getVars())

    def set_start(self, m: Any, inp: ModelInput) -> float | None:
        """The start as a SCIP solution (the objective variable at the start's objective),
        checked when SCIP transforms the problem; its objective, None if SCIP refused it."""
        assert isinstance(inp.start, dict)
        sol = m.createSol()
        for name, v in self.by_col.items():
            if name in inp.start:
                m.setSolVal(sol, v, inp.start[name])
        if self.objvar is not None:
            m.setSolVal(sol, self.objvar, inp.start[OBJECTIVE_KEY])
        obj = float(m.getSolObjVal(sol))
        self.started = bool(m.addSol(sol, free=False))
        return obj if self.started else None

    def watch(self, m: Any, incumbents: list[float]) -> None:
        """Nothing while it runs: the first incumbent is read from the stored solutions."""

    def optimize(self, m: Any) -> None:
        """``optimize``."""
        m.optimize()

    def outcome(self, m: Any, is_mip: bool) -> Outcome:
        """Status, stored solutions, dual bound; with a start, the incumbent SCIP began
        with."""
        status = m.getStatus()
        extra = {"first_incumbent": _first_objective(m)} if self.started else {}
        has_sol = m.getNSols() > 0
        return Outcome(status in OPTIMAL, status == "infeasible", has_sol,
                       objective=float(m.getObjVal()) if has_sol else None,
                       bound=float(m.getDualbound()), nodes=int(m.getNNodes()),
                       message=status, extra={k: v for k, v in extra.items() if v is not None})

    def values(self, m: Any, inp: ModelInput) -> dict[str, float]:
        """The best solution's values by column name."""
        best = m.getBestSol()
        return {name: m.getSolVal(best, v) for name, v in self.by_col.items()}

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


#: None when pyscipopt imports.
available = availability("pyscipopt", "install the project's [scip] extra")


def solve(req: SolveRequest) -> RawResult:
    """Write the model as .nl, solve it with SCIP under the request's limits."""
    return solve_with(ScipAdapter(), RUNNER, req)


RUNNER = register(Runner(
    name="scip", kind=Kind.EXACT, summary="SCIP (pyscipopt) on the .nl file, every class, global",
    model_classes=frozenset(ModelClass), formats=("nl",), accepts_start=True,
    available=available, solve=solve,
))
