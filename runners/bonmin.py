"""``bonmin``: Bonmin 4.8 (the seed paper's MINLP solver) through casadi, on the .nl file.

Bonmin is exact on convex MINLPs: its branch-and-bound (``B-BB``, an NLP by Ipopt at each node)
and its outer-approximation algorithms (``B-OA``, ``B-QG``, ``B-Hyb``, MILPs by Cbc) prove a
global optimum when every constraint and the objective are convex. On the nonconvex models
(``minlp_cubic``, ``minlp_l1``) its NLPs find local optima only, so it is a heuristic there
(``exact_on``): its "optimal" is a local optimum and it has no bound.

The outer-approximation algorithms need bounded integers: with p2 free (``jump_bounds=free``,
the paper's (7)) Cbc has no box to branch in and Bonmin calls spiral-4-s1's MIQP infeasible at
once (measured with casadi 3.8.2); ``validate`` refuses them without ``jump_bounds=tight``.
Its time limit (``time_limit``) is checked between nodes, and the limit it is given keeps a
margin of the budget back (:func:`limit_for`). Its root diving heuristics (``DiveMIPFractional``
and ``DiveFractional``, each step an NLP) do not look at the clock. Measured with a 10 s limit
on crossing-N-s1's miqp_exact (dives on, Bonmin's default): 26.9 s at 10x10 (740 columns),
61.9 s at 12x12 (1080); at 16x16 with 5 s, 191.8 s (then 10.775, near the best known 10.770).
On the seven 8x8 grids of the default suite (464 columns, the objective form of the .nl file)
they found a point on 5 of 7 and ran to 15.8 s of wall time (the committed run's
``bonmin/miqp_exact[dives=yes,...]`` cells); with them off Bonmin found none and stopped
within 1 s of the limit it was given on each. Option ``dives``:
``auto`` (the default) keeps them up to ``DIVE_COLUMNS`` columns, where they stayed within the
limit; ``yes`` always (a run may then be killed at its limit plus grace), ``no`` never.

Bonmin reads the .nl file in its objective form (``nl_form``): with its dives, on lines-8-s1
and arcs-8-s1, it found points from it where the epigraph form, one NLP row per square, left it
without any in 10 s (results/nl_forms.md).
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
