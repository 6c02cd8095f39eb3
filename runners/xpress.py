"""``xpress``: FICO Xpress through its Python API, in process, on the LP file of the model.

Accepts MILP, convex QP, convex MIQP and the bilinear (nonconvex) MIQCP, which Xpress solves
with its global solver. Without a licence file the pip package runs under the Community
licence, size-limited (measured, results/edition_limits.md: 5000 rows + columns; 200 once
quadratic terms appear); a model over it is skipped with that reason before the solve.
"""

from __future__ import annotations

import functools
import tempfile
import time
import warnings
from typing import Any

from bendbench.models.common import UP_TO_MIQCP

from .base import Limits, ModelSize, RawResult, Runner, SizeLimits, SolveRequest, Status, register
from .files import OBJECTIVE_KEY, attach_point, write_for

EDITION = SizeLimits("Xpress Community licence", Limits(rows_plus_columns=5000),
                     quadratic=Limits(rows_plus_columns=200))
_SIZE_TEXT = "too many rows and columns"  # ?120 Error: Problem has too many rows and columns


def _xpress() -> Any:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the Community-licence notice, once per process
        import xpress

        xpress.problem()  # the licence is checked (and the notice issued) here
    return xpress


def available() -> str | None:
    """None when the xpress package imports and finds a licence (the Community one included)."""
    try:
        _xpress()
    except ImportError as exc:
        return f"xpress is not installed ({exc}); pip install xpress"
    except Exception as exc:  # xpress.InterfaceError / licence errors
        return f"xpress has no usable licence: {exc}"
    return None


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


def solve(req: SolveRequest) -> RawResult:
    """Write the model as LP, solve it with Xpress under the request's limits."""
    xp = _xpress()
    version = str(xp.getVersion() if hasattr(xp, "getVersion") else xp.getversion())
    with tempfile.TemporaryDirectory(prefix="bendbench-xpress-") as tmp:
        path, colmap, start, build_s = write_for(req, "lp", tmp)
        p = xp.problem()
        p.setOutputEnabled(False)
        try:
            return _solve(xp, p, req, path, colmap, start, build_s, version)
        except xp.SolverError as exc:
            status = Status.SKIPPED if _SIZE_TEXT in str(exc) else Status.ERROR
            return RawResult(status, message=f"xpress: {exc}", build_s=build_s,
                             solver_version=version)


def _solve(xp: Any, p: Any, req: SolveRequest, path: Any, colmap: dict[str, Any],
           start: dict[str, float] | None, build_s: float, version: str) -> RawResult:
    p.readProb(str(path))
    a = p.attributes
    quad = a.qelems > 0 or a.qconstraints > 0
    size = ModelSize(a.cols, a.rows, a.mipents > 0, quad)
    why = EDITION.refusal(size) if restricted() else None
    if why:
        return RawResult(Status.SKIPPED, message=f"xpress: {why}", build_s=build_s,
                         solver_version=version)
    p.controls.timelimit = req.remaining()
    p.controls.threads = int(req.threads)
    p.controls.miprelstop = float(req.gap)
    is_mip = a.mipents > 0
    names = p.getNameList(xp.Namespaces.COLUMN, 0, a.cols - 1)
    start_obj = None
    incumbents: list[float] = []
    if is_mip:
        p.addIntsolCallback(lambda prob, data: incumbents.append(float(prob.attributes.mipobjval)),
                            None)
    if start is not None and is_mip:
        idx = [j for j, n in enumerate(names) if n in start]
        p.addMipSol([start[names[j]] for j in idx], idx, "start")
        start_obj = start[OBJECTIVE_KEY]
    t = time.perf_counter()
    p.optimize()
    solve_s = time.perf_counter() - t
    sol_status = a.solstatus
    has_sol = sol_status in (xp.SolStatus.OPTIMAL, xp.SolStatus.FEASIBLE)
    if sol_status == xp.SolStatus.OPTIMAL:
        status = Status.OPTIMAL
    elif sol_status == xp.SolStatus.INFEASIBLE:
        status = Status.INFEASIBLE
    else:
        status = Status.FEASIBLE if has_sol else Status.NO_SOLUTION
    bound: float | None = float(a.bestbound) if is_mip or quad else None
    if bound is None and status == Status.OPTIMAL:
        bound = float(a.objval)
    out = RawResult(status, bound=bound if bound is not None and abs(bound) < 1e39 else None,
                    nodes=int(a.nodes) if is_mip else None, build_s=build_s, solve_s=solve_s,
                    solver_version=version, message=f"xpress {sol_status.name.lower()}",
                    start_objective=start_obj)
    if incumbents and start_obj is not None:
        out.extra["first_incumbent"] = incumbents[0]
    if has_sol:
        attach_point(out, req, colmap, dict(zip(names, p.getSolution(), strict=True)), a.objval)
    return out


RUNNER = register(Runner(
    name="xpress", summary="FICO Xpress (xpress) on the LP file, MILP to bilinear MIQCP, global",
    model_classes=UP_TO_MIQCP,
    formats=("lp", "mps"), is_global=True, accepts_start=True, available=available,
    solve=solve, edition=EDITION, restricted=restricted,
))
