"""``gurobi``: Gurobi through gurobipy, in process, on the LP file of the model.

Accepts MILP, convex QP, convex MIQP and the bilinear (nonconvex) MIQCP, all solved globally.
The pip package carries a size-limited licence (measured, results/edition_limits.md: 2000
variables and 2000 constraints; 200 variables once quadratic terms appear); a model over it is
skipped with that reason before the solve. Pyomo's MPS files hold quadratic objectives in a
QUADOBJ section gurobipy misreads, so the runner reads the LP file.
"""

from __future__ import annotations

import functools
from typing import Any

from bendbench.ground.options import UP_TO_MIQCP

from .base import (
    Kind,
    Limits,
    ModelSize,
    Runner,
    SizeLimits,
    WorkLimit,
    availability,
)
from .solver import ModelInput, Outcome, solver_adapter

EDITION = SizeLimits("gurobipy pip (restricted licence)", Limits(variables=2000, constraints=2000),
                     quadratic=Limits(variables=200))
_SIZE_ERROR = 10010  # GRB_ERROR_SIZE_LIMIT_EXCEEDED


#: None when gurobipy imports and a licence (the pip one included) starts an environment.
available = availability("gurobipy", "pip install gurobipy", lambda gp: _env(gp).dispose())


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


@solver_adapter(Runner(
    name="gurobi", kind=Kind.EXACT,
    summary="Gurobi (gurobipy) on the LP file, MILP to bilinear MIQCP, global",
    model_classes=UP_TO_MIQCP,
    formats=("lp",), accepts_start=True, available=available,
    edition=EDITION, restricted=restricted,
    work=WorkLimit("work units", "WorkLimit", "Gurobi's deterministic work, about a second of "
                   "one thread"), seed="Seed",
))
class GurobiAdapter:
    """What Gurobi does its own way (:class:`bendbench.runners.solver.Adapter`); one per solve
    (it holds the solve's environment and incumbent callback)."""

    infinity = 1e99

    def __init__(self) -> None:
        import gurobipy as gp

        self.gp = gp
        self.errors = (gp.GurobiError,)
        self.env: Any = None
        self.callback: Any = None

    def version(self) -> str:
        """``MAJOR.MINOR.TECHNICAL``."""
        return ".".join(map(str, self.gp.gurobi.version()))

    def open(self, inp: ModelInput) -> Any:
        """The LP file read into a new environment (output off)."""
        self.env = _env(self.gp)
        return self.gp.read(str(inp.path), self.env)

    def size(self, m: Any) -> ModelSize:
        """Variables, linear + quadratic constraints, integrality, quadratic terms."""
        return ModelSize(m.NumVars, m.NumConstrs + m.NumQConstrs, bool(m.IsMIP),
                         bool(m.IsQP or m.IsQCP))

    def configure(self, m: Any, time_limit: float, threads: int, gap: float) -> None:
        """Limits; NonConvex = 2 for the bilinear constraints of minlp_l1 (solved globally)."""
        m.Params.TimeLimit = time_limit
        m.Params.Threads = threads
        m.Params.MIPGap = gap
        if m.NumQConstrs:
            m.Params.NonConvex = 2

    def set_work(self, m: Any, work: float) -> None:
        """Gurobi's work limit, in work units."""
        m.Params.WorkLimit = work

    def set_seed(self, m: Any, seed: int) -> None:
        """Gurobi's random seed."""
        m.Params.Seed = seed

    def set_nodes(self, m: Any, nodes: int) -> None:
        """``NodeLimit``."""
        m.Params.NodeLimit = nodes

    def stopped_by(self, m: Any) -> str | None:
        """``NODE_LIMIT``, ``TIME_LIMIT``, else None."""
        grb = self.gp.GRB
        return {grb.NODE_LIMIT: "nodes", grb.TIME_LIMIT: "time"}.get(m.Status)

    def is_mip(self, m: Any) -> bool:
        """``IsMIP``."""
        return bool(m.IsMIP)

    def set_start(self, m: Any, inp: ModelInput) -> float | None:
        """Each named column's ``Start``."""
        assert isinstance(inp.start, dict)
        for v in m.getVars():
            if v.VarName in inp.start:
                v.Start = inp.start[v.VarName]
        return inp.start_objective

    def watch(self, m: Any, incumbents: list[float]) -> None:
        """A MIPSOL callback (handed to ``optimize``)."""
        where_sol = self.gp.GRB.Callback.MIPSOL
        obj = self.gp.GRB.Callback.MIPSOL_OBJ

        def callback(model: Any, where: int) -> None:
            if where == where_sol:
                incumbents.append(float(model.cbGet(obj)))

        self.callback = callback

    def optimize(self, m: Any) -> None:
        """``optimize``, with the incumbent callback if one is set."""
        m.optimize(self.callback)

    def outcome(self, m: Any, is_mip: bool) -> Outcome:
        """Status code, solution count, MIP bound (a QP's optimum is its own bound)."""
        grb = self.gp.GRB
        optimal = m.Status == grb.OPTIMAL
        has_sol = m.SolCount > 0
        bound = float(m.ObjBound) if is_mip else (float(m.ObjVal) if optimal else None)
        return Outcome(optimal, m.Status in (grb.INFEASIBLE, grb.INF_OR_UNBD), has_sol,
                       objective=float(m.ObjVal) if has_sol else None, bound=bound,
                       nodes=int(m.NodeCount) if is_mip else None,
                       message=f"gurobi status {m.Status}")

    def values(self, m: Any, inp: ModelInput) -> dict[str, float]:
        """Column values by name."""
        return {v.VarName: float(v.X) for v in m.getVars()}

    def is_size_error(self, exc: BaseException) -> bool:
        """Gurobi's size-limit error code."""
        return getattr(exc, "errno", None) == _SIZE_ERROR

    def close(self, m: Any) -> None:
        """Dispose of the model and its environment."""
        m.dispose()
        if self.env is not None:
            self.env.dispose()
