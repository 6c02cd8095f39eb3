"""``bonmin``: Bonmin 4.8 (the seed paper's MINLP solver) through casadi, on the .nl file.

Bonmin is exact on convex MINLPs: its branch-and-bound (``B-BB``, an NLP by Ipopt at each node)
and its outer-approximation algorithms (``B-OA``, ``B-QG``, ``B-Hyb``, MILPs by Cbc) prove a
global optimum when every constraint and the objective are convex. On the nonconvex models
(``minlp_cubic``, ``minlp_l1``) its NLPs find local optima only, so it is a heuristic there
(``exact_on``): its "optimal" is a local optimum and it has no bound.

The outer-approximation algorithms need bounded integers: with p2 free (``jump_bounds=free``,
the paper's (7)) Cbc has no box to branch in and Bonmin calls the MIQP infeasible at once;
``validate`` refuses them without ``jump_bounds=tight``. Its time limit (``time_limit``) is
checked between nodes, and the limit it is given keeps a margin of the budget back
(:func:`limit_for`). Its root diving heuristics (``DiveMIPFractional`` and ``DiveFractional``,
each step an NLP) do not look at the clock, so a run with them can overrun its limit by a time
that grows with the model; without them Bonmin found no point on the default suite's 8x8 grids
(the committed run's ``bonmin/miqp_exact`` cells, results/summary.md). Option ``dives``:
``auto`` (the default) keeps them up to ``DIVE_COLUMNS`` columns; ``yes`` always (a run may
then be killed at its limit plus grace), ``no`` never.

Bonmin reads the .nl file in its objective form (``nl_form``): the epigraph form, one NLP row
per square, leaves it with fewer points (results/nl_forms.md).
"""

from __future__ import annotations

from typing import Any

from bendbench.ground.options import CONVEX_CLASSES, ModelClass, choice
from bendbench.models.common import get_formulation

from .base import Kind, Runner, SolveRequest
from .casadi_nl import CasadiAdapter, CasadiModel, casadi_plugin_available
from .solver import solver_adapter

ALGORITHMS = ("B-BB", "B-OA", "B-QG", "B-Hyb")
#: The outer-approximation algorithms (Cbc on MILPs): bounded integers only.
NEEDS_BOUNDED = ("B-OA", "B-QG", "B-Hyb")
#: Bonmin is given its budget less MARGIN_S seconds and MARGIN_FRACTION of it.
MARGIN_S, MARGIN_FRACTION = 1.0, 0.1
#: Up to this many columns ``dives=auto`` keeps Bonmin's diving heuristics on.
DIVE_COLUMNS = 200


def limit_for(seconds: float) -> float:
    """The time limit Bonmin is given for a budget of ``seconds``."""
    return max(0.5, seconds * (1.0 - MARGIN_FRACTION) - MARGIN_S)


def available() -> str | None:
    """None when casadi imports and carries Bonmin."""
    return casadi_plugin_available("bonmin")


def validate(formulation: str | None, options: dict[str, Any]) -> str | None:
    """Why the algorithm cannot go with the formulation's options (None when it can)."""
    alg = options.get("algorithm", "B-BB")
    if alg in NEEDS_BOUNDED and formulation and "jump_bounds" in get_formulation(
            formulation).options and options.get("jump_bounds") != "tight":
        return (f"bonmin's {alg} needs bounded integers: give jump_bounds=tight (with p2 free "
                "Cbc has no box and Bonmin calls the model infeasible)")
    return None


@solver_adapter(Runner(
    name="bonmin", kind=Kind.EXACT, exact_on=CONVEX_CLASSES,
    summary="Bonmin (casadi) on the .nl file: exact on convex MINLPs, a heuristic on the "
            "nonconvex ones",
    model_classes=frozenset({ModelClass.CONVEX_MIQP, ModelClass.NONCONVEX_MIQCP,
                             ModelClass.MINLP}),
    formats=("nl",), nl_form="objective", accepts_start=False, available=available,
    validate=validate,
    options={
        "algorithm": choice("algorithm", ALGORITHMS, "B-BB",
                            "B-BB: NLP branch and bound; B-OA, B-QG, B-Hyb: outer "
                            "approximation (need jump_bounds=tight)"),
        "dives": choice("dives", ("auto", "yes", "no"), "auto",
                        f"root diving heuristics (they ignore the time limit): auto keeps them "
                        f"up to {DIVE_COLUMNS} columns"),
    },
))
class BonminAdapter(CasadiAdapter):
    """Bonmin's limits and statuses (:class:`bendbench.runners.casadi_nl.CasadiAdapter`)."""

    plugin = "bonmin"

    def __init__(self, algorithm: str, dives: str) -> None:
        super().__init__()
        self.algorithm, self.dives = algorithm, dives

    @classmethod
    def for_request(cls, req: SolveRequest) -> BonminAdapter:
        """The adapter with the request's ``algorithm`` and ``dives``."""
        o = req.solver_options
        return cls(str(o.get("algorithm", "B-BB")), str(o.get("dives", "auto")))

    def configure_plugin(self, m: CasadiModel, time_limit: float, threads: int,
                         gap: float) -> None:
        """Algorithm, time limit (:func:`limit_for`), relative gap, diving heuristics
        (``dives``), logs off."""
        dive = self.dives == "yes" or (self.dives == "auto" and len(m.names) <= DIVE_COLUMNS)
        m.options["bonmin"] = {
            "algorithm": self.algorithm, "time_limit": limit_for(time_limit),
            "allowable_fraction_gap": gap, "bb_log_level": 0, "nlp_log_level": 0,
            "oa_log_level": 0, "milp_log_level": 0, "fp_log_level": 0, "lp_log_level": 0,
            "heuristic_dive_MIP_fractional": "yes" if dive else "no",
            "heuristic_dive_fractional": "yes" if dive else "no",
        }

    def read_status(self, status: str, is_mip: bool) -> tuple[bool, bool]:
        """``SUCCESS`` proves optimality (to the gap), ``INFEASIBLE`` infeasibility."""
        return status == "SUCCESS", status == "INFEASIBLE"
