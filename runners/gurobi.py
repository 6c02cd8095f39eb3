"""``gurobi``: Gurobi through gurobipy, in process, on the LP file of the model.

Accepts MILP, convex QP, convex MIQP and the bilinear (nonconvex) MIQCP, all solved globally.
The pip package carries a size-limited licence (measured, results/edition_limits.md: 2000
variables and 2000 constraints; 200 variables once quadratic terms appear); a model over it is
skipped with that reason before the solve. Pyomo's MPS files hold quadratic objectives in a
QUADOBJ section gurobipy misreads, so the runner reads the LP file.
"""

from __future__ import annotations

import functools
import tempfile
import time
from typing import Any

from bendbench.models.common import UP_TO_MIQCP

from .base import Limits, ModelSize, RawResult, Runner, SizeLimits, SolveRequest, Status, register
from .files import OBJECTIVE_KEY, attach_point, write_for

EDITION = SizeLimits("gurobipy pip (restricted licence)", Limits(variables=2000, constraints=2000),
                     quadratic=Limits(variables=200))
_SIZE_ERROR = 10010  # GRB_ERROR_SIZE_LIMIT_EXCEEDED


def available() -> str | None:
    """None when gurobipy imports and a licence (the pip one included) starts an environment."""
    try:
        import gurobipy as gp
    except ImportError as exc:
        return f"gurobipy is not installed ({exc}); pip install gurobipy"
    try:
        _env(gp).dispose()
    except gp.GurobiError as exc:
        return f"gurobipy has no usable licence: {exc}"
    return None


def _env(gp: Any) -> Any:
    env = gp.Env(empty=True)
    env.setParam("OutputFlag", 0)
    env.start()
    return env


def fits(variables: int, constraints: int, integer: bool, quadratic: bool) -> bool:
    """Whether the installed licence solves a synthetic model of this size (False on its
    size-limit error)."""
    import gurobipy as gp

    with _env(gp) as env, gp.Model(env=env) as m:
        x = m.addVars(variables, lb=0.0, ub=1.0, vtype="I" if integer else "C")
        for j in range(constraints):
            m.addConstr(x[j % variables] <= 1)
        obj = gp.quicksum(x.values())
        if quadratic:
            obj += x[0] * x[0]
        m.setObjective(obj)
        m.Params.TimeLimit = 5
        try:
            m.optimize()
        except gp.GurobiError as exc:
            if exc.errno == _SIZE_ERROR:
                return False
            raise
    return True


@functools.cache
def restricted() -> bool:
    """Whether the licence is the size-limited one: it refuses one variable over the limit."""
    assert EDITION.linear.variables is not None
    return not fits(EDITION.linear.variables + 1, 1, False, False)


def solve(req: SolveRequest) -> RawResult:
    """Write the model as LP, solve it with Gurobi under the request's limits."""
    import gurobipy as gp
    from gurobipy import GRB

    with tempfile.TemporaryDirectory(prefix="bendbench-gurobi-") as tmp:
        path, colmap, start, build_s = write_for(req, "lp", tmp)
        version = ".".join(map(str, gp.gurobi.version()))
        env = _env(gp)
        try:
            m = gp.read(str(path), env)
        except gp.GurobiError as exc:
            status = Status.SKIPPED if exc.errno == _SIZE_ERROR else Status.ERROR
            env.dispose()
            return RawResult(status, message=f"gurobi: {exc}", build_s=build_s,
                             solver_version=version)
        size = ModelSize(m.NumVars, m.NumConstrs + m.NumQConstrs, bool(m.IsMIP),
                         bool(m.IsQP or m.IsQCP))
        why = EDITION.refusal(size) if restricted() else None
        if why:
            m.dispose()
            env.dispose()
            return RawResult(Status.SKIPPED, message=f"gurobi: {why}", build_s=build_s,
                             solver_version=version)
        m.Params.TimeLimit = req.remaining()
        m.Params.Threads = int(req.threads)
        m.Params.MIPGap = float(req.gap)
        if m.NumQConstrs:
            m.Params.NonConvex = 2  # the bilinear constraints of minlp_l1, globally
        is_mip = bool(m.IsMIP)
        start_obj = None
        if start is not None and is_mip:
            for v in m.getVars():
                if v.VarName in start:
                    v.Start = start[v.VarName]
            start_obj = start[OBJECTIVE_KEY]
        incumbents: list[float] = []

        def callback(model: Any, where: int) -> None:
            if where == GRB.Callback.MIPSOL:
                incumbents.append(float(model.cbGet(GRB.Callback.MIPSOL_OBJ)))

        t = time.perf_counter()
        try:
            m.optimize(callback if is_mip else None)
        except gp.GurobiError as exc:
            status = Status.SKIPPED if exc.errno == _SIZE_ERROR else Status.ERROR
            return RawResult(status, message=f"gurobi: {exc}", build_s=build_s,
                             solver_version=version)
        solve_s = time.perf_counter() - t
        has_sol = m.SolCount > 0
        if m.Status == GRB.OPTIMAL:
            status = Status.OPTIMAL
        elif m.Status in (GRB.INFEASIBLE, GRB.INF_OR_UNBD):
            status = Status.INFEASIBLE
        else:
            status = Status.FEASIBLE if has_sol else Status.NO_SOLUTION
        bound = None
        if is_mip:
            bound = float(m.ObjBound)
        elif status == Status.OPTIMAL:
            bound = float(m.ObjVal)
        out = RawResult(status, bound=bound if bound is not None and abs(bound) < 1e99 else None,
                        nodes=int(m.NodeCount) if is_mip else None, build_s=build_s,
                        solve_s=solve_s, solver_version=version,
                        message=f"gurobi status {m.Status}", start_objective=start_obj)
        if incumbents:
            out.extra["first_incumbent"] = incumbents[0]
        if has_sol:
            attach_point(out, req, colmap, {v.VarName: float(v.X) for v in m.getVars()}, m.ObjVal)
        m.dispose()
        env.dispose()
        return out


RUNNER = register(Runner(
    name="gurobi", summary="Gurobi (gurobipy) on the LP file, MILP to bilinear MIQCP, global",
    model_classes=UP_TO_MIQCP,
    formats=("lp", "mps"), is_global=True, accepts_start=True, available=available,
    solve=solve, edition=EDITION, restricted=restricted,
))
