"""Exact solves of block subproblems (:mod:`bendbench.ground.subproblem`), for the
decomposition bound: CPLEX (its Community Edition where the block fits its 1000 variables and
1000 rows) or SCIP, on the MIQP of :mod:`bendbench.models.blocks`, in process or in a child
process killed at its limit plus grace (:func:`solve_in_child`).

What comes back is a :class:`BlockAnswer`: the solver's proven lower bound of the block's
minimum (its dual bound, taken only from a status that proves it: optimal, or stopped by a
limit (time, nodes, gap) with a finite dual bound; any other status (infeasible, which a block
with a feasible reference point cannot be, unbounded, unknown, an error) is ``failed`` and the
block keeps its trivial bound; an incumbent objective never stands in for it), lowered by its
margin, and its incumbent, re-scored by :func:`bendbench.ground.subproblem.sub_energy`, never
by the solver's objective.

The margin is derived from the tolerance the solver states (:func:`margin`). A dual bound is
the value of node relaxations that the solver calls optimal when every reduced cost is within
its dual feasibility (optimality) tolerance ``eps`` of the right sign. By weak duality, with the
node's multipliers, the relaxation's minimum over the column box is at least the value the
solver states less ``sum_j |d_j^wrong| (ub_j - lb_j)`` (a reduced cost d_j of the wrong sign
on column j can gain at most its size times the column's width): so at most
``eps * sum_j (ub_j - lb_j)`` is lost, summed over the columns the solver was given (for SCIP
also each square's epigraph column, bounded on the box), all of them finite in a block model
(residual columns are capped at pi/2). A feasibility tolerance only enlarges the set the solver
minimises over, which lowers its bound, so it needs no margin. CPLEX is asked for its smallest
optimality tolerance (1e-9) and SCIP keeps its own (``numerics/dualfeastol``, 1e-7); both
are read back from the solver after the solve. Scaling is off in both, so the tolerance holds
on the columns as given; what is trusted is that presolve's reductions keep it
(docs/reliability.md).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from bendbench.ground.subproblem import SubPoint, Subproblem, lower_bound_trivial, sub_energy
from bendbench.ground.subproblem import violation as sub_violation
from bendbench.models import blocks as block_model
from bendbench.models.handover import epigraph_caps, to_cplex, to_scip

from . import scip as scip_runner
from .base import RUNNERS, Ask, ModelSize
from .run import call_in_child

SOLVERS = ("auto", "cplex", "scip")
#: SCIP's statuses of a solve stopped by a limit: its dual bound is proven.
SCIP_LIMITS = frozenset({"timelimit", "nodelimit", "totalnodelimit", "stallnodelimit",
                         "memlimit", "sollimit", "bestsollimit", "restartlimit",
                         "userinterrupt"})
#: Relative gap at which a block solve stops (its bound, not its incumbent, is what counts).
BLOCK_GAP = 1e-6
#: The optimality (dual feasibility) tolerance CPLEX is asked for: the smallest it takes.
CPLEX_OPTIMALITY = 1e-9


@dataclass
class BlockAnswer:
    """One block solve.

    Attributes:
        status: ``optimal`` (proved to the gap), ``stopped`` (limit reached), ``failed``
            (no bound from the solver: error, kill, crash).
        bound: a proven lower bound of the block's minimum: the solver's, lowered by
            ``margin`` (the trivial bound of its signs when the solver gave none).
        solver_bound: the solver's own bound (None if it gave none).
        margin: what the solver's bound is lowered by (:func:`margin`; None without one).
        tolerance: the solver's dual feasibility tolerance it was derived from.
        energy: E_sub of the incumbent (None without one).
        point: the incumbent (None without one).
        solver: which solver ran; seconds: wall time; message: the solver's status or error.
        nodes: branch-and-bound nodes.
    """

    status: str
    bound: float
    solver_bound: float | None
    energy: float | None
    point: SubPoint | None
    solver: str
    seconds: float
    message: str = ""
    nodes: int | None = None
    margin: float | None = None
    tolerance: float | None = None
    extra: dict[str, Any] = field(default_factory=dict)


def cplex_fits(sub: Subproblem) -> bool:
    """Whether the block's MIQP fits the installed CPLEX (its Community Edition's size limits
    when that is what is installed)."""
    cplex = RUNNERS["cplex"]
    if cplex.can_run(Ask(method=False, here=True)) is not None:
        return False
    if not cplex.restricted():  # the full edition: no model to build to know
        return True
    model = block_model.build(sub)
    size = ModelSize(model.n_cols, int(model.A.shape[0]), bool(model.integer.any()), True)
    return cplex.can_run(Ask(method=False, size=size)) is None


def choose(sub: Subproblem, solver: str = "auto") -> str:
    """The solver a block goes to: ``solver`` itself, or for ``auto`` CPLEX where it fits and
    SCIP elsewhere; a ValueError when the one named cannot run here."""
    if solver not in SOLVERS:
        raise ValueError(f"block solver must be one of {', '.join(SOLVERS)}, got {solver!r}")
    if solver == "auto":
        return "cplex" if cplex_fits(sub) else "scip"
    runner = RUNNERS[solver]
    why = runner.can_run(Ask(method=False, here=True))
    if why:
        raise ValueError(f"block solver {solver} cannot run here: {why}")
    return solver


@dataclass
class Outcome:
    """What a block solver said: its status kind (``optimal``, ``stopped``, ``failed``), its
    dual bound, its incumbent's columns, its message, its nodes, and the dual feasibility
    tolerance it states (None when it could not be read) with the summed width of the columns
    it was given (:func:`margin`)."""

    status: str
    bound: float | None
    x: np.ndarray | None
    message: str
    nodes: int | None
    tolerance: float | None
    width: float


def solve_block(sub: Subproblem, solver: str, time_limit: float, threads: int = 1,
                start: SubPoint | None = None, gap: float = BLOCK_GAP) -> BlockAnswer:
    """Solve block ``sub`` with ``solver`` (``cplex`` or ``scip``) within ``time_limit``
    seconds, from ``start`` if given; the answer's bound is the solver's, lowered by its
    margin (:func:`margin`)."""
    t0 = time.perf_counter()
    model = block_model.build(sub)
    x0 = block_model.columns(model, sub, start) if start is not None \
        and sub_violation(sub, start) is None else None
    if solver == "cplex":
        out = _cplex(model, time_limit, threads, gap, x0)
    elif solver == "scip":
        out = _scip(model, time_limit, threads, gap, x0)
    else:
        raise ValueError(f"unknown block solver {solver!r}")
    return answer(sub, model, solver, out, time.perf_counter() - t0)


def column_width(model: Any, solver: str) -> float:
    """The summed width sum_j (ub_j - lb_j) of the columns ``solver`` is given for block
    model ``model``: its own columns, and for SCIP each square's epigraph column
    (:func:`bendbench.models.handover.epigraph_caps`); infinite if one is unbounded."""
    width = float(np.sum(model.ub - model.lb))
    if solver == "scip" and model.residuals is not None:
        caps, kept = epigraph_caps(model)
        width += float(np.sum(caps[kept]))
    return width


def margin(tolerance: float | None, width: float) -> float:
    """What a dual bound stated under dual feasibility tolerance ``tolerance`` is lowered by,
    on columns of summed width ``width`` (module doc): ``tolerance * width``; infinite when
    either is unknown or infinite (the bound is then not taken)."""
    if tolerance is None or not math.isfinite(tolerance) or tolerance < 0 \
            or not math.isfinite(width):
        return math.inf
    return tolerance * width


def answer(sub: Subproblem, model: Any, solver: str, out: Outcome, seconds: float
           ) -> BlockAnswer:
    """A :class:`BlockAnswer` from a solver's raw outcome: the incumbent rounded, checked and
    re-scored; the bound lowered by its margin, or the trivial bound without a proving status,
    a finite bound or a finite margin."""
    pt = energy = None
    message = out.message
    if out.x is not None:
        cand = block_model.point(model, sub, out.x)
        if sub_violation(sub, cand) is None:
            pt, energy = cand, sub_energy(sub, cand)
        else:
            message = f"{message}; incumbent dropped: {sub_violation(sub, cand)}"
    bound = out.bound
    given = bound if bound is not None and math.isfinite(bound) else None
    m = margin(out.tolerance, out.width)
    if out.status == "failed" or given is None or not math.isfinite(m):
        if out.status != "failed" and given is not None:
            message = f"{message}; no margin: tolerance {out.tolerance!r}, width {out.width!r}"
        return BlockAnswer("failed", lower_bound_trivial(sub), given, energy, pt, solver,
                           seconds, message, out.nodes, None, out.tolerance)
    return BlockAnswer(out.status, max(given - m, lower_bound_trivial(sub)), given, energy, pt,
                       solver, seconds, message, out.nodes, m, out.tolerance)


def _cplex(model: Any, time_limit: float, threads: int, gap: float, x0: np.ndarray | None
           ) -> Outcome:
    import cplex

    c = to_cplex(model)
    try:
        p = c.parameters
        p.threads.set(max(1, threads))
        p.timelimit.set(max(0.1, time_limit))
        p.mip.tolerances.mipgap.set(gap)
        p.mip.tolerances.absmipgap.set(gap)
        # the margin's terms (module doc): the smallest optimality tolerance, the dual simplex
        # at the root and at every node (whose reduced costs it bounds), no scaling
        p.simplex.tolerances.optimality.set(CPLEX_OPTIMALITY)
        p.mip.strategy.startalgorithm.set(p.mip.strategy.startalgorithm.values.dual)
        p.mip.strategy.subalgorithm.set(p.mip.strategy.subalgorithm.values.dual)
        p.read.scale.set(p.read.scale.values.none)
        if x0 is not None:
            c.MIP_starts.add(cplex.SparsePair(list(range(x0.size)), x0.tolist()),
                             c.MIP_starts.effort_level.check_feasibility)
        c.solve()
        sol = c.solution
        code = sol.get_status()
        msg = sol.get_status_string()
        optimal = code in (sol.status.MIP_optimal, sol.status.optimal_tolerance)
        try:
            bound: float | None = float(sol.MIP.get_best_objective())
        except cplex.exceptions.CplexError:  # a continuous block: its optimum is proven
            bound = float(sol.get_objective_value()) if code == sol.status.optimal else None
        try:
            x: np.ndarray | None = np.array(sol.get_values())
        except cplex.exceptions.CplexError:
            x = None
        nodes = int(sol.progress.get_num_nodes_processed())
        return Outcome(cplex_kind(msg, optimal), bound, x, msg, nodes,
                       float(p.simplex.tolerances.optimality.get()),
                       column_width(model, "cplex"))
    finally:
        c.end()


def _scip(model: Any, time_limit: float, threads: int, gap: float, x0: np.ndarray | None
          ) -> Outcome:
    sm = to_scip(model, x0)
    m = sm.scip
    m.setParam("limits/time", max(0.1, time_limit))
    m.setParam("limits/gap", gap)
    m.setParam("limits/absgap", gap)
    m.setParam("parallel/maxnthreads", max(1, threads))
    m.setParam("expr/pow/expandmaxexponent", 1)
    m.setParam("lp/scaling", 0)  # the margin's tolerance on the columns as given
    m.optimize()
    status = m.getStatus()
    bound = float(m.getDualbound())
    x = sm.values(m.getBestSol()) if m.getNSols() > 0 else None
    return Outcome(scip_kind(status), bound, x, status, int(m.getNNodes()),
                   float(m.getParam("numerics/dualfeastol")), column_width(model, "scip"))


def scip_kind(status: str) -> str:
    """A block answer's status from SCIP's: ``optimal``, ``stopped`` (a limit: the dual bound
    is proven) or ``failed`` (infeasible, unbounded, unknown: no bound is believed)."""
    if status in scip_runner.OPTIMAL:
        return "optimal"
    return "stopped" if status in SCIP_LIMITS else "failed"


def cplex_kind(message: str, optimal: bool) -> str:
    """A block answer's status from CPLEX's status string: ``optimal``, ``stopped`` (a time,
    deterministic-time or node limit, or an abort, with or without an incumbent) or
    ``failed`` (infeasible, unbounded, numerical trouble)."""
    if optimal:
        return "optimal"
    low = message.lower()
    return "stopped" if "limit" in low or "abort" in low else "failed"


def solve_in_child(sub: Subproblem, solver: str, time_limit: float, threads: int = 1,
                   start: SubPoint | None = None) -> BlockAnswer:
    """:func:`solve_block` in a child process killed at its limit plus grace; a kill, a crash
    or an exception is a ``failed`` answer with the block's trivial bound."""
    out, wall, why = call_in_child(__name__, "solve_block", (sub, solver, time_limit, threads,
                                                              start), time_limit, threads)
    if out is None:
        return BlockAnswer("failed", lower_bound_trivial(sub), None, None, None, solver, wall,
                           why)
    return out
