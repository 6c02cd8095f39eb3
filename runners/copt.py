"""``copt``: the Cardinal Optimizer through coptpy, in process, on the LP file of the model.

Accepts MILP, convex QP, convex MIQP and the bilinear (nonconvex) MIQCP. Without a licence file
coptpy runs size-limited (measured, results/edition_limits.md: 10000 variables and 10000
constraints for a continuous linear model, 2000 each once integer variables or quadratic terms
appear); a model over it is skipped with that reason before the solve. COPT's licence check
prints to the process's standard output, so the runner silences file descriptor 1 around it.
"""

from __future__ import annotations

import functools
import importlib.metadata
from typing import Any

from bendbench.ground.options import UP_TO_MIQCP
from bendbench.ground.stdio import silent_stdout

from .base import (
    Kind,
    Limits,
    ModelSize,
    Runner,
    SizeLimits,
    availability,
)
from .solver import ModelInput, Outcome, solver_adapter

EDITION = SizeLimits("COPT without licence (size-limited)",
                     Limits(variables=10000, constraints=10000),
                     integer=Limits(variables=2000, constraints=2000),
                     quadratic=Limits(variables=2000, constraints=2000))
_SIZE_TEXT = "(LICENSE)"  # CoptError "4, (LICENSE) Fail to solve problem" over the limit


@functools.cache
def _env() -> Any:
    import coptpy

    cfg = coptpy.EnvrConfig()
    cfg.set("nobanner", "1")
    with silent_stdout():
        return coptpy.Envr(cfg)


def _model() -> Any:
    m = _env().createModel()
    m.setParam("Logging", 0)
    m.setParam("LogToConsole", 0)
    return m


#: None when coptpy imports and starts an environment (size-limited without a licence).
available = availability("coptpy", "pip install coptpy", lambda _: _env(), "cannot start")


def fits(variables: int, constraints: int, integer: bool, quadratic: bool) -> bool:
    """Whether the installed licence solves a synthetic model of this size."""
    import coptpy

    m = _model()
    x = m.addVars(variables, lb=0.0, ub=1.0, vtype="I" if integer else "C")
    for j in range(constraints):
        m.addConstr(x[j % variables] <= 1)
    obj = coptpy.quicksum(x[i] for i in range(variables))
    if quadratic:
        obj = obj + x[0] * x[0]
    m.setObjective(obj)
    try:
        m.solve()
    except coptpy.CoptError as exc:
        if _SIZE_TEXT in str(exc):
            return False
        raise
    return int(m.status) == coptpy.COPT.OPTIMAL


@functools.cache
def restricted() -> bool:
    """Whether COPT runs without a licence: it refuses one variable over the linear limit."""
    assert EDITION.linear.variables is not None
    return not fits(EDITION.linear.variables + 1, 1, False, False)


def _incumbent_callback(coptpy: Any, out: list[float]) -> Any:
    """A COPT callback appending the objective of every new incumbent to ``out``."""

    class Incumbents(coptpy.CallbackBase):  # type: ignore[misc]
        def callback(self) -> None:
            if self.where() == coptpy.COPT.CBCONTEXT_INCUMBENT:
                out.append(float(self.getInfo(coptpy.COPT.CBInfo.BestObj)))

    return Incumbents()


@solver_adapter(Runner(
    name="copt", kind=Kind.EXACT,
    summary="COPT (coptpy) on the LP file, MILP to bilinear MIQCP",
    model_classes=UP_TO_MIQCP,
    formats=("lp",), accepts_start=True, available=available,
    edition=EDITION, restricted=restricted,
))
class CoptAdapter:
    """What COPT does its own way (:class:`bendbench.runners.solver.Adapter`)."""

    infinity = 1e29

    def __init__(self) -> None:
        import coptpy

        self.coptpy = coptpy
        self.errors = (coptpy.CoptError,)

    def version(self) -> str:
        """The coptpy package's version."""
        return importlib.metadata.version("coptpy")

    def open(self, inp: ModelInput) -> Any:
        """The LP file read into a new model (logging off)."""
        m = _model()
        m.read(str(inp.path))
        return m

    def size(self, m: Any) -> ModelSize:
        """Columns, linear + quadratic rows, integrality, quadratic terms."""
        return ModelSize(int(m.getAttr("Cols")), int(m.getAttr("Rows") + m.getAttr("QConstrs")),
                         self.is_mip(m), bool(m.getAttr("QElems") > 0
                                              or m.getAttr("QConstrs") > 0))

    def configure(self, m: Any, time_limit: float, threads: int, gap: float) -> None:
        """Time limit, threads, relative gap."""
        m.setParam("TimeLimit", time_limit)
        m.setParam("Threads", threads)
        m.setParam("RelGap", gap)

    def set_nodes(self, m: Any, nodes: int) -> None:
        """``NodeLimit``."""
        m.setParam("NodeLimit", nodes)

    def stopped_by(self, m: Any) -> str | None:
        """``NODELIMIT``, ``TIMEOUT``, else None."""
        copt = self.coptpy.COPT
        return {copt.NODELIMIT: "nodes", copt.TIMEOUT: "time"}.get(int(m.status))

    def is_mip(self, m: Any) -> bool:
        """``IsMIP``."""
        return bool(m.getAttr("IsMIP"))

    def set_start(self, m: Any, inp: ModelInput) -> float | None:
        """A MIP start of the named columns, loaded."""
        assert isinstance(inp.start, dict)
        given = [v for v in m.getVars() if v.name in inp.start]
        m.setMipStart(given, [inp.start[v.name] for v in given])
        m.loadMipStart()
        return inp.start_objective

    def watch(self, m: Any, incumbents: list[float]) -> None:
        """An incumbent callback."""
        m.setCallback(_incumbent_callback(self.coptpy, incumbents),
                      self.coptpy.COPT.CBCONTEXT_INCUMBENT)

    def optimize(self, m: Any) -> None:
        """``solve``."""
        m.solve()

    def outcome(self, m: Any, is_mip: bool) -> Outcome:
        """Status code, solution flags, MIP bound (a QP's optimum is its own bound)."""
        copt = self.coptpy.COPT
        code = int(m.status)
        optimal = code == copt.OPTIMAL
        has_sol = bool(m.hasmipsol) if is_mip else bool(m.haslpsol)
        bound = float(m.getAttr("BestBnd")) if is_mip else (float(m.objval) if optimal
                                                            else None)
        return Outcome(optimal, code == copt.INFEASIBLE, has_sol,
                       objective=float(m.objval) if has_sol else None, bound=bound,
                       nodes=int(m.getAttr("NodeCnt")) if is_mip else None,
                       message=f"copt status {code}")

    def values(self, m: Any, inp: ModelInput) -> dict[str, float]:
        """Column values by name."""
        return dict(zip((v.name for v in m.getVars()), m.getValues(), strict=True))

    def is_size_error(self, exc: BaseException) -> bool:
        """The size-limited edition's licence error."""
        return _SIZE_TEXT in str(exc)

    def close(self, m: Any) -> None:
        """Nothing to free by hand."""
