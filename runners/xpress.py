"""``xpress``: FICO Xpress through its Python API, in process, on the LP file of the model.

Accepts MILP, convex QP, convex MIQP and the bilinear (nonconvex) MIQCP, which Xpress solves
with its global solver. Without a licence file the pip package runs under the Community
licence, size-limited (measured, results/edition_limits.md: 5000 rows + columns; 200 once
quadratic terms appear); a model over it is skipped with that reason before the solve.
"""

from __future__ import annotations

import functools
import warnings
from typing import Any

from bendbench.ground.options import UP_TO_MIQCP

from .base import (
    Kind,
    Limits,
    ModelSize,
    Runner,
    SizeLimits,
    availability,
)
from .solver import ModelInput, Outcome, solver_adapter

EDITION = SizeLimits("Xpress Community licence", Limits(rows_plus_columns=5000),
                     quadratic=Limits(rows_plus_columns=200))
_SIZE_TEXT = "too many rows and columns"  # ?120 Error: Problem has too many rows and columns


def _xpress() -> Any:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the Community-licence notice, once per process
        import xpress

        xpress.problem()  # the licence is checked (and the notice issued) here
    return xpress


#: None when the xpress package imports and finds a licence (the Community one included).
available = availability("xpress", "pip install xpress", lambda _: _xpress())


def fits(variables: int, constraints: int, integer: bool, quadratic: bool) -> bool:
    """Whether the installed licence solves a synthetic model of this size (False on its
    size-limit error)."""
    xp = _xpress()
    p = xp.problem()
    p.setOutputEnabled(False)
    vt = xp.integer if integer else xp.continuous
    x = [p.addVariable(lb=0.0, ub=1.0, vartype=vt) for _ in range(variables)]
    for j in range(constraints):
        p.addConstraint(x[j % variables] <= 1)
    obj = xp.Sum(x)
    if quadratic:
        obj = obj + x[0] * x[0]
    p.setObjective(obj)
    try:
        p.optimize()
    except xp.SolverError as exc:
        if _SIZE_TEXT in str(exc):
            return False
        raise
    return True


@functools.cache
def restricted() -> bool:
    """Whether the licence is the Community one: it refuses one row + column over the limit."""
    assert EDITION.linear.rows_plus_columns is not None
    return not fits(EDITION.linear.rows_plus_columns, 1, False, False)


@solver_adapter(Runner(
    name="xpress", kind=Kind.EXACT,
    summary="FICO Xpress (xpress) on the LP file, MILP to bilinear MIQCP, global",
    model_classes=UP_TO_MIQCP,
    formats=("lp",), accepts_start=True, available=available,
    edition=EDITION, restricted=restricted,
))
class XpressAdapter:
    """What Xpress does its own way (:class:`bendbench.runners.solver.Adapter`)."""

    infinity = 1e39

    def __init__(self) -> None:
        self.xp = _xpress()
        self.errors = (self.xp.SolverError,)
        self.names: list[str] = []

    def version(self) -> str:
        """Xpress's version string."""
        xp = self.xp
        return str(xp.getVersion() if hasattr(xp, "getVersion") else xp.getversion())

    def open(self, inp: ModelInput) -> Any:
        """The LP file read into a new problem (output off)."""
        p = self.xp.problem()
        p.setOutputEnabled(False)
        p.readProb(str(inp.path))
        # the names now: after optimize the attributes describe the presolved problem
        self.names = p.getNameList(self.xp.Namespaces.COLUMN, 0, p.attributes.cols - 1)
        return p

    def size(self, m: Any) -> ModelSize:
        """Columns, rows, integrality, quadratic terms."""
        a = m.attributes
        return ModelSize(a.cols, a.rows, a.mipents > 0, a.qelems > 0 or a.qconstraints > 0)

    def configure(self, m: Any, time_limit: float, threads: int, gap: float) -> None:
        """Time limit, threads, relative MIP stop."""
        m.controls.timelimit = time_limit
        m.controls.threads = threads
        m.controls.miprelstop = gap

    def set_nodes(self, m: Any, nodes: int) -> None:
        """``maxnode``."""
        m.controls.maxnode = nodes

    def stopped_by(self, m: Any) -> str | None:
        """The stop status ``NODELIMIT``, ``TIMELIMIT``, else None."""
        stop = self.xp.StopType(m.attributes.stopstatus)
        return {self.xp.StopType.NODELIMIT: "nodes", self.xp.StopType.TIMELIMIT: "time"}.get(
            stop)

    def is_mip(self, m: Any) -> bool:
        """Whether there are MIP entities."""
        return m.attributes.mipents > 0

    def set_start(self, m: Any, inp: ModelInput) -> float | None:
        """A MIP solution of the named columns."""
        assert isinstance(inp.start, dict)
        names = self.names
        idx = [j for j, n in enumerate(names) if n in inp.start]
        m.addMipSol([inp.start[names[j]] for j in idx], idx, "start")
        return inp.start_objective

    def watch(self, m: Any, incumbents: list[float]) -> None:
        """An integer-solution callback."""
        m.addIntsolCallback(lambda prob, data: incumbents.append(
            float(prob.attributes.mipobjval)), None)

    def optimize(self, m: Any) -> None:
        """``optimize``."""
        m.optimize()

    def outcome(self, m: Any, is_mip: bool) -> Outcome:
        """Solution status and best bound (a global solve's bound for quadratic models)."""
        xp, a = self.xp, m.attributes
        st = a.solstatus
        optimal = st == xp.SolStatus.OPTIMAL
        has_sol = st in (xp.SolStatus.OPTIMAL, xp.SolStatus.FEASIBLE)
        quad = a.qelems > 0 or a.qconstraints > 0
        bound = float(a.bestbound) if is_mip or quad else (float(a.objval) if optimal else None)
        return Outcome(optimal, st == xp.SolStatus.INFEASIBLE, has_sol,
                       objective=float(a.objval) if has_sol else None, bound=bound,
                       nodes=int(a.nodes) if is_mip else None,
                       message=f"xpress {st.name.lower()}")

    def values(self, m: Any, inp: ModelInput) -> dict[str, float]:
        """Column values by name."""
        return dict(zip(self.names, m.getSolution(), strict=True))

    def is_size_error(self, exc: BaseException) -> bool:
        """The Community licence's size-limit message."""
        return _SIZE_TEXT in str(exc)

    def close(self, m: Any) -> None:
        """Nothing to free by hand."""
