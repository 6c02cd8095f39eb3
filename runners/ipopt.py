"""``ipopt``: Ipopt 3.14 (the seed paper's polish solver) through casadi, on the .nl file.

Ipopt is an interior-point NLP solver: it takes the polish QP (``qp_polish``, the paper's last
step, integers fixed), where the model is convex and its KKT point is the global optimum. It
also takes the convex MIQPs as their continuous relaxations (integrality dropped): a run then
returns no point (its jumps are fractional) and, when Ipopt converged, the relaxation's optimum
less the gap asked for and a feasibility allowance (``RELAX_ATOL``) as a bound on min E_angle.
That bound is weak: fractional jumps can zero every edge term.
Its limits are ``max_wall_time`` (the budget less ``MARGIN_S``) and ``tol``. It reads the .nl
file in its objective form (``nl_form``): the epigraph form's rows are each a nonlinear
constraint for it, and it is slower from them (results/nl_forms.md).
"""

from __future__ import annotations

import math

from bendbench.ground.options import ModelClass

from .base import Kind, Runner
from .casadi_nl import CasadiAdapter, CasadiModel, casadi_plugin_available
from .solver import Outcome, solver_adapter

#: Ipopt checks its wall time once an iteration; it is given the budget less MARGIN_S.
MARGIN_S = 0.5
#: Ipopt's statuses that end at an optimum (the second to a looser tolerance).
OPTIMAL = ("Solve_Succeeded", "Solved_To_Acceptable_Level")
INFEASIBLE = ("Infeasible_Problem_Detected",)
#: Below a relaxation's KKT objective, the bound keeps this allowance for the point's residual
#: infeasibility (Ipopt's ``tol`` 1e-9 on the scaled problem) besides the relative gap.
RELAX_ATOL = 1e-6


def available() -> str | None:
    """None when casadi imports and carries Ipopt."""
    return casadi_plugin_available("ipopt")


@solver_adapter(Runner(
    name="ipopt", kind=Kind.EXACT,
    summary="Ipopt (casadi) on the .nl file: the polish QP, and the convex MIQPs' continuous "
            "relaxations (a bound, no point)",
    model_classes=frozenset({ModelClass.CONVEX_QP, ModelClass.CONVEX_MIQP}), formats=("nl",),
    nl_form="objective", relaxes=frozenset({ModelClass.CONVEX_MIQP}), accepts_start=True,
    available=available, ))
class IpoptAdapter(CasadiAdapter):
    """Ipopt's limits and statuses (:class:`bendbench.runners.casadi_nl.CasadiAdapter`)."""

    plugin = "ipopt"

    def configure_plugin(self, m: CasadiModel, time_limit: float, threads: int,
                         gap: float) -> None:
        """Wall-time limit, a tight tolerance, output off."""
        m.options["ipopt"] = {"max_wall_time": max(0.5, time_limit - MARGIN_S),
                              "tol": 1e-9, "print_level": 0, "sb": "yes"}

    def configure(self, m: CasadiModel, time_limit: float, threads: int, gap: float) -> None:
        """As every casadi plugin, but integrality dropped: Ipopt solves a MIQP's continuous
        relaxation."""
        super().configure(m, time_limit, threads, gap)
        m.options.pop("discrete", None)

    def read_status(self, status: str, is_mip: bool) -> tuple[bool, bool]:
        """Optimal on ``Solve_Succeeded`` (or acceptable), infeasible on a detected one."""
        return status in OPTIMAL, status in INFEASIBLE

    def outcome(self, m: CasadiModel, is_mip: bool) -> Outcome:
        """A QP's outcome as every plugin's; a relaxation's: no point, and the bound its
        optimum gives (none unless Ipopt converged)."""
        if not is_mip:
            return super().outcome(m, is_mip)
        status = str(m.stats.get("return_status", "unknown"))
        converged, infeasible = self.read_status(status, is_mip)
        f = float(m.result["f"]) if m.result is not None else math.nan
        bound = (f - m.gap * abs(f) - RELAX_ATOL if converged and math.isfinite(f) else None)
        return Outcome(False, infeasible, False, bound=bound,
                       message=f"{status}; the continuous relaxation: a bound, no point")
