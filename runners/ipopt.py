"""``ipopt``: Ipopt 3.14 (the seed paper's polish solver) through casadi, on the .nl file.

Ipopt is an interior-point NLP solver: it takes the polish QP (``qp_polish``, the paper's last
step, integers fixed), where the model is convex and its KKT point is the global optimum.
Its limits are ``max_wall_time`` (the budget less ``MARGIN_S``) and ``tol``. It reads the .nl
file in its objective form (``nl_form``): on waves-64-s1's polish QP it took 3.7 s from it and
9.9 s from the epigraph form, whose rows are each a nonlinear constraint for it.
"""

from __future__ import annotations

from bendbench.ground.options import ModelClass

from .base import Kind, RawResult, Runner, SolveRequest, register
from .casadi_nl import CasadiAdapter, CasadiModel, casadi_plugin_available
from .solver import solve_with

#: Ipopt checks its wall time once an iteration; it is given the budget less MARGIN_S.
MARGIN_S = 0.5
#: Ipopt's statuses that end at an optimum (the second to a looser tolerance).
OPTIMAL = ("Solve_Succeeded", "Solved_To_Acceptable_Level")
INFEASIBLE = ("Infeasible_Problem_Detected",)


class IpoptAdapter(CasadiAdapter):
    """Ipopt's limits and statuses (:class:`bendbench.runners.casadi_nl.CasadiAdapter`)."""

    plugin = "ipopt"

    def configure_plugin(self, m: CasadiModel, time_limit: float, threads: int,
                         gap: float) -> None:
        """Wall-time limit, a tight tolerance, output off."""
        m.options["ipopt"] = {"max_wall_time": max(0.5, time_limit - MARGIN_S),
                              "tol": 1e-9, "print_level": 0, "sb": "yes"}

    def read_status(self, status: str, is_mip: bool) -> tuple[bool, bool]:
        """Optimal on ``Solve_Succeeded`` (or acceptable), infeasible on a detected one."""
        return status in OPTIMAL, status in INFEASIBLE


def available() -> str | None:
    """None when casadi imports and carries Ipopt."""
    return casadi_plugin_available("ipopt")


def solve(req: SolveRequest) -> RawResult:
    """Write the .nl file, solve it with Ipopt under the request's limits."""
    return solve_with(IpoptAdapter(), RUNNER, req)


RUNNER = register(Runner(
    name="ipopt", kind=Kind.EXACT,
    summary="Ipopt (casadi) on the .nl file: the polish QP, a convex QP solved to its KKT point",
    model_classes=frozenset({ModelClass.CONVEX_QP}), formats=("nl",), nl_form="objective",
    accepts_start=True, available=available, solve=solve,
))
