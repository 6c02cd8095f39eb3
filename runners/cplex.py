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
from typing import Any

from bendbench.ground.options import ModelClass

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

EDITION = SizeLimits("CPLEX Community Edition", Limits(variables=1000, constraints=1000))
_SIZE_ERROR = 1016  # CPXERR_RESTRICTED_VERSION: "Community Edition. Problem size limits exceeded"
_START = re.compile(r"MIP start '[^']*' defined initial solution")


#: None when the cplex package imports.
available = availability("cplex", "pip install cplex")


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


@solver_adapter(Runner(
    name="cplex", kind=Kind.EXACT,
    summary="CPLEX (cplex) on the LP file, MILP, convex QP and MIQP",
    model_classes=frozenset({ModelClass.MILP, ModelClass.CONVEX_QP, ModelClass.CONVEX_MIQP}),
    formats=("lp",), accepts_start=True, available=available,
    edition=EDITION, restricted=restricted,
    work=WorkLimit("ticks", "dettimelimit", "CPLEX's deterministic time, a fixed count of its "
                   "own operations"), seed="randomseed",
))
class CplexAdapter:
    """What CPLEX does its own way (:class:`bendbench.runners.solver.Adapter`); one per solve
    (it holds the solve's CPLEX object and its log)."""

    infinity = 1e70

    def __init__(self) -> None:
        import cplex

        self.cplex = cplex
        self.errors = (cplex.exceptions.CplexError,)
        self.log = io.StringIO()
        self.c = _quiet(self.log)
        self.started = False

    def version(self) -> str:
        """CPLEX's version string."""
        return str(self.c.get_version())

    def open(self, inp: ModelInput) -> Any:
        """The LP file read."""
        self.c.read(str(inp.path))
        return self.c

    def size(self, m: Any) -> ModelSize:
        """Variables, linear + quadratic constraints, integrality, quadratic terms."""
        quad = (m.objective.get_num_quadratic_nonzeros() > 0
                or m.quadratic_constraints.get_num() > 0)
        return ModelSize(m.variables.get_num(),
                         m.linear_constraints.get_num() + m.quadratic_constraints.get_num(),
                         self.is_mip(m), quad)

    def configure(self, m: Any, time_limit: float, threads: int, gap: float) -> None:
        """Time limit, threads, relative MIP gap."""
        m.parameters.timelimit.set(time_limit)
        m.parameters.threads.set(threads)
        m.parameters.mip.tolerances.mipgap.set(gap)

    def set_work(self, m: Any, work: float) -> None:
        """CPLEX's deterministic time limit, in ticks."""
        m.parameters.dettimelimit.set(work)

    def set_seed(self, m: Any, seed: int) -> None:
        """CPLEX's random seed."""
        m.parameters.randomseed.set(seed)

    def set_nodes(self, m: Any, nodes: int) -> None:
        """``mip.limits.nodes``."""
        m.parameters.mip.limits.nodes.set(nodes)

    def stopped_by(self, m: Any) -> str | None:
        """Node limit (statuses 105, 106), time limit (107, 108, 11), else None."""
        st = m.solution.status
        code = m.solution.get_status()
        if code in (st.node_limit_feasible, st.node_limit_infeasible):
            return "nodes"
        if code in (st.MIP_time_limit_feasible, st.MIP_time_limit_infeasible,
                    st.abort_time_limit):
            return "time"
        return None

    def is_mip(self, m: Any) -> bool:
        """Whether there are integer or binary variables."""
        return m.variables.get_num_integer() + m.variables.get_num_binary() > 0

    def set_start(self, m: Any, inp: ModelInput) -> float | None:
        """A MIP start checked for feasibility."""
        assert isinstance(inp.start, dict)
        ind = [n for n in m.variables.get_names() if n in inp.start]
        m.MIP_starts.add(self.cplex.SparsePair(ind=ind, val=[inp.start[n] for n in ind]),
                         m.MIP_starts.effort_level.check_feasibility, "start")
        self.started = True
        return inp.start_objective

    def watch(self, m: Any, incumbents: list[float]) -> None:
        """A generic callback on candidate incumbents."""
        m.set_callback(_Candidates(incumbents), self.cplex.callbacks.Context.id.candidate)

    def optimize(self, m: Any) -> None:
        """``solve``."""
        m.solve()

    def outcome(self, m: Any, is_mip: bool) -> Outcome:
        """Status code, feasibility, MIP bound (a QP's optimum is its own bound); whether the
        log says the start defined the initial incumbent."""
        sol = m.solution
        code = sol.get_status()
        st = sol.status
        optimal = code in (st.optimal, st.MIP_optimal, st.optimal_tolerance)
        has_sol = sol.is_primal_feasible()
        bound = float(sol.MIP.get_best_objective()) if is_mip else (
            float(sol.get_objective_value()) if optimal else None)
        extra = {"start_accepted": bool(_START.search(self.log.getvalue()))} \
            if self.started else {}
        return Outcome(optimal, code in (st.infeasible, st.MIP_infeasible), has_sol,
                       objective=float(sol.get_objective_value()) if has_sol else None,
                       bound=bound,
                       nodes=int(sol.progress.get_num_nodes_processed()) if is_mip else None,
                       message=sol.get_status_string(), extra=extra)

    def values(self, m: Any, inp: ModelInput) -> dict[str, float]:
        """Column values by name."""
        return dict(zip(m.variables.get_names(), m.solution.get_values(), strict=True))

    def is_size_error(self, exc: BaseException) -> bool:
        """The Community Edition's size-limit error code."""
        return len(exc.args) > 2 and exc.args[2] == _SIZE_ERROR

    def close(self, m: Any) -> None:
        """``end``."""
        m.end()
