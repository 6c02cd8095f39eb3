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
import tempfile
import time
from typing import Any

from bendbench.models.common import UP_TO_MIQCP

from .base import (
    Limits,
    ModelSize,
    RawResult,
    Runner,
    SizeLimits,
    SolveRequest,
    Status,
    register,
    silent_stdout,
)
from .files import OBJECTIVE_KEY, attach_point, write_for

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


def available() -> str | None:
    """None when coptpy imports and starts an environment (size-limited without a licence)."""
    try:
        import coptpy
    except ImportError as exc:
        return f"coptpy is not installed ({exc}); pip install coptpy"
    try:
        _env()
    except coptpy.CoptError as exc:
        return f"coptpy cannot start: {exc}"
    return None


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


def solve(req: SolveRequest) -> RawResult:
    """Write the model as LP, solve it with COPT under the request's limits."""
    import coptpy

    version = importlib.metadata.version("coptpy")
    with tempfile.TemporaryDirectory(prefix="bendbench-copt-") as tmp:
        path, colmap, start, build_s = write_for(req, "lp", tmp)
        m = _model()
        try:
            return _solve(coptpy, m, req, path, colmap, start, build_s, version)
        except coptpy.CoptError as exc:
            status = Status.SKIPPED if _SIZE_TEXT in str(exc) else Status.ERROR
            return RawResult(status, message=f"copt: {exc}", build_s=build_s,
                             solver_version=version)


def _solve(coptpy: Any, m: Any, req: SolveRequest, path: Any, colmap: dict[str, Any],
           start: dict[str, float] | None, build_s: float, version: str) -> RawResult:
    m.read(str(path))
    is_mip = bool(m.getAttr("IsMIP"))
    quad = m.getAttr("QElems") > 0 or m.getAttr("QConstrs") > 0
    size = ModelSize(int(m.getAttr("Cols")), int(m.getAttr("Rows") + m.getAttr("QConstrs")),
                     is_mip, bool(quad))
    why = EDITION.refusal(size) if restricted() else None
    if why:
        return RawResult(Status.SKIPPED, message=f"copt: {why}", build_s=build_s,
                         solver_version=version)
    m.setParam("TimeLimit", req.remaining())
    m.setParam("Threads", int(req.threads))
    m.setParam("RelGap", float(req.gap))
    variables = m.getVars()
    start_obj = None
    if start is not None and is_mip:
        given = [v for v in variables if v.name in start]
        m.setMipStart(given, [start[v.name] for v in given])
        m.loadMipStart()
        start_obj = start[OBJECTIVE_KEY]
    incumbents: list[float] = []
    if is_mip and start is not None:
        m.setCallback(_incumbent_callback(coptpy, incumbents), coptpy.COPT.CBCONTEXT_INCUMBENT)
    t = time.perf_counter()
    m.solve()
    solve_s = time.perf_counter() - t
    code = int(m.status)
    has_sol = bool(m.hasmipsol) if is_mip else bool(m.haslpsol)
    if code == coptpy.COPT.OPTIMAL:
        status = Status.OPTIMAL
    elif code == coptpy.COPT.INFEASIBLE:
        status = Status.INFEASIBLE
    else:
        status = Status.FEASIBLE if has_sol else Status.NO_SOLUTION
    bound: float | None = float(m.getAttr("BestBnd")) if is_mip else None
    if bound is None and status == Status.OPTIMAL:
        bound = float(m.objval)
    out = RawResult(status, bound=bound if bound is not None and abs(bound) < 1e29 else None,
                    nodes=int(m.getAttr("NodeCnt")) if is_mip else None, build_s=build_s,
                    solve_s=solve_s, solver_version=version, message=f"copt status {code}",
                    start_objective=start_obj)
    if incumbents:
        out.extra["first_incumbent"] = incumbents[0]
    if has_sol:
        values = dict(zip((v.name for v in variables), m.getValues(), strict=True))
        attach_point(out, req, colmap, values, m.objval)
    return out


RUNNER = register(Runner(
    name="copt", summary="COPT (coptpy) on the LP file, MILP to bilinear MIQCP",
    model_classes=UP_TO_MIQCP,
    formats=("lp", "mps"), is_global=True, accepts_start=True, available=available,
    solve=solve, edition=EDITION, restricted=restricted,
))
