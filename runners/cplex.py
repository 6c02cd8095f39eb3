"""``cplex``: IBM CPLEX through its Python API, in process, on the LP file of the model.

Accepts MILP, convex QP and convex MIQP (CPLEX refuses the nonconvex quadratic constraints of
``minlp_l1``: "CPLEX Error 5002: ... is not convex"). The pip package is the Community Edition,
size-limited (measured, results/edition_limits.md: 1000 variables and 1000 constraints); a model
over it is skipped with that reason before the solve. It reads the LP file: Pyomo's MPS QUADOBJ
section names columns CPLEX has not seen yet (Error 1449).
"""

from __future__ import annotations

import functools
import io
import re
import tempfile
import time
from typing import Any

from bendbench.models.common import ModelClass

from .base import Limits, ModelSize, RawResult, Runner, SizeLimits, SolveRequest, Status, register
from .files import OBJECTIVE_KEY, attach_point, write_for

EDITION = SizeLimits("CPLEX Community Edition", Limits(variables=1000, constraints=1000))
_SIZE_ERROR = 1016  # CPXERR_RESTRICTED_VERSION: "Community Edition. Problem size limits exceeded"
_START = re.compile(r"MIP start '[^']*' defined initial solution")


def available() -> str | None:
    """None when the cplex package imports."""
    try:
        import cplex  # noqa: F401
    except ImportError as exc:
        return f"cplex is not installed ({exc}); pip install cplex"
    return None


def _quiet(log: io.StringIO | None = None) -> Any:
    import cplex

    c = cplex.Cplex()
    c.set_log_stream(log)
    c.set_results_stream(log)
    c.set_warning_stream(None)
    c.set_error_stream(None)
    return c


def fits(variables: int, constraints: int, integer: bool, quadratic: bool) -> bool:
    """Whether the installed edition solves a synthetic model of this size (False on its
    size-limit error)."""
    import cplex

    c = _quiet()
    try:
        c.variables.add(obj=[1.0] * variables, lb=[0.0] * variables, ub=[1.0] * variables,
                        types=("I" if integer else "C") * variables)
        c.linear_constraints.add(
            lin_expr=[cplex.SparsePair([j % variables], [1.0]) for j in range(constraints)],
            senses="L" * constraints, rhs=[1.0] * constraints)
        if quadratic:
            c.objective.set_quadratic_coefficients(0, 0, 1.0)
        c.solve()
    except cplex.exceptions.CplexError as exc:
        if exc.args[2] == _SIZE_ERROR:
            return False
        raise
    finally:
        c.end()
    return True


@functools.cache
def restricted() -> bool:
    """Whether this is the Community Edition: it refuses one variable over the limit."""
    assert EDITION.linear.variables is not None
    return not fits(EDITION.linear.variables + 1, 1, False, False)


class _Candidates:
    """Generic callback: the objectives of the candidate incumbents, in order."""

    def __init__(self, out: list[float]) -> None:
        self.out = out

    def invoke(self, ctx: Any) -> None:
        if ctx.in_candidate() and ctx.is_candidate_point():
            self.out.append(float(ctx.get_candidate_objective()))


def solve(req: SolveRequest) -> RawResult:
    """Write the model as LP, solve it with CPLEX under the request's limits."""
    import cplex

    with tempfile.TemporaryDirectory(prefix="bendbench-cplex-") as tmp:
        path, colmap, start, build_s = write_for(req, "lp", tmp)
        log = io.StringIO()
        c = _quiet(log)
        version = c.get_version()
        try:
            return _solve(cplex, c, req, path, colmap, start, build_s, version, log)
        except cplex.exceptions.CplexError as exc:
            status = Status.SKIPPED if exc.args[2] == _SIZE_ERROR else Status.ERROR
            return RawResult(status, message=f"cplex: {exc}", build_s=build_s,
                             solver_version=version)
        finally:
            c.end()


def _solve(cplex: Any, c: Any, req: SolveRequest, path: Any, colmap: dict[str, Any],
           start: dict[str, float] | None, build_s: float, version: str,
           log: io.StringIO) -> RawResult:
    c.read(str(path))
    n_int = c.variables.get_num_integer() + c.variables.get_num_binary()
    quad = c.objective.get_num_quadratic_nonzeros() > 0 or c.quadratic_constraints.get_num() > 0
    size = ModelSize(c.variables.get_num(),
                     c.linear_constraints.get_num() + c.quadratic_constraints.get_num(),
                     n_int > 0, quad)
    why = EDITION.refusal(size) if restricted() else None
    if why:
        return RawResult(Status.SKIPPED, message=f"cplex: {why}", build_s=build_s,
                         solver_version=version)
    c.parameters.timelimit.set(req.remaining())
    c.parameters.threads.set(int(req.threads))
    c.parameters.mip.tolerances.mipgap.set(float(req.gap))
    is_mip = n_int > 0
    names = c.variables.get_names()
    start_obj = None
    if start is not None and is_mip:
        ind = [n for n in names if n in start]
        c.MIP_starts.add(cplex.SparsePair(ind=ind, val=[start[n] for n in ind]),
                         c.MIP_starts.effort_level.check_feasibility, "start")
        start_obj = start[OBJECTIVE_KEY]
    incumbents: list[float] = []
    if is_mip:
        c.set_callback(_Candidates(incumbents), cplex.callbacks.Context.id.candidate)
    t = time.perf_counter()
    c.solve()
    solve_s = time.perf_counter() - t
    sol = c.solution
    code = sol.get_status()
    has_sol = sol.is_primal_feasible()
    if code in (sol.status.optimal, sol.status.MIP_optimal, sol.status.optimal_tolerance):
        status = Status.OPTIMAL
    elif code in (sol.status.infeasible, sol.status.MIP_infeasible):
        status = Status.INFEASIBLE
    else:
        status = Status.FEASIBLE if has_sol else Status.NO_SOLUTION
    if is_mip:
        bound = float(sol.MIP.get_best_objective())
    else:
        bound = float(sol.get_objective_value()) if status == Status.OPTIMAL else None
    out = RawResult(status, bound=bound if bound is not None and abs(bound) < 1e70 else None,
                    nodes=int(sol.progress.get_num_nodes_processed()) if is_mip else None,
                    build_s=build_s, solve_s=solve_s, solver_version=version,
                    message=sol.get_status_string(), start_objective=start_obj)
    if start_obj is not None:
        # CPLEX logs whether the start defined its initial incumbent; the first candidate the
        # callback sees is that start (to full precision; the log rounds it).
        out.extra["start_accepted"] = bool(_START.search(log.getvalue()))
        if incumbents:
            out.extra["first_incumbent"] = incumbents[0]
    if has_sol:
        values = dict(zip(names, sol.get_values(), strict=True))
        attach_point(out, req, colmap, values, sol.get_objective_value())
    return out


RUNNER = register(Runner(
    name="cplex", summary="CPLEX (cplex) on the LP file, MILP, convex QP and MIQP",
    model_classes=frozenset({ModelClass.MILP, ModelClass.CONVEX_QP, ModelClass.CONVEX_MIQP}),
    formats=("lp", "mps"), is_global=True, accepts_start=True, available=available,
    solve=solve, edition=EDITION, restricted=restricted,
))
