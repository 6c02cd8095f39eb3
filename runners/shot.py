"""``shot``: the SHOT convex MINLP solver (shotpy) on the .nl file, in process.

SHOT (supporting hyperplane optimisation) builds a polyhedral outer approximation of the convex
constraints and objective, solved as MILPs by HiGHS or Cbc (option ``mip``), while its primal
heuristics (fixed-integer NLPs by Ipopt) find points. On convex MINLPs its dual bound is global;
on the nonconvex models its cuts may cut off optima, so it is a heuristic there
(``exact_on``). shotpy is a pre-release wheel (``pip install --pre shotpy``); it reads the .nl
file itself and stops on time (``Termination.TimeLimit``). It takes no start. It reads the .nl
file in its objective form (``nl_form``), from which it reaches lower points within a limit
than from the epigraph form (results/nl_forms.md).
"""

from __future__ import annotations

import importlib.metadata
from typing import Any

import numpy as np

from bendbench.ground.options import CONVEX_CLASSES, ModelClass, choice
from bendbench.ground.stdio import silent_stdout

from .base import Kind, ModelSize, Runner, SolveRequest, availability
from .solver import ModelInput, Outcome, solver_adapter

MIP_SOLVERS = {"highs": 3, "cbc": 2}
#: SHOT's tolerance on nonlinear rows when it accepts a point (its default 1e-5).
NONLINEAR_TOL = 1e-6
#: SHOT's absolute objective gap (its default 1e-3 stops at 0.2 % on a 0.45 optimum).
ABS_GAP = 1e-6


#: None when shotpy imports.
available = availability("SHOTpy", "install the project's [minlp] extra (shotpy is a "
                         "pre-release: pip install --pre shotpy)")


@solver_adapter(Runner(
    name="shot", kind=Kind.EXACT, exact_on=CONVEX_CLASSES,
    summary="SHOT (shotpy) on the .nl file: exact on convex MINLPs, a heuristic on the "
            "nonconvex ones",
    model_classes=frozenset({ModelClass.CONVEX_MIQP, ModelClass.NONCONVEX_MIQCP,
                             ModelClass.MINLP}),
    formats=("nl",), nl_form="objective", accepts_start=False, available=available, options={
        "mip": choice("mip", tuple(MIP_SOLVERS), "highs", "SHOT's MILP solver"),
    },
))
class ShotAdapter:
    """What SHOT does its own way (:class:`bendbench.runners.solver.Adapter`)."""

    infinity = 1e300

    def __init__(self, mip: str) -> None:
        import SHOTpy

        self.shot = SHOTpy
        self.mip = mip
        self.errors: tuple[type[BaseException], ...] = (RuntimeError,)
        self.names: list[str] = []
        self.path = ""

    @classmethod
    def for_request(cls, req: SolveRequest) -> ShotAdapter:
        """The adapter with the request's ``mip`` solver."""
        return cls(str(req.solver_options.get("mip", "highs")))

    def version(self) -> str:
        """shotpy's version."""
        return f"SHOT (shotpy {importlib.metadata.version('shotpy')})"

    def open(self, inp: ModelInput) -> Any:
        """A SHOT solver with its settings made before it reads the .nl file (most are fixed
        once it has read it); logs off."""
        assert inp.path is not None and inp.colmap is not None
        self.names = [str(c["name"]) for c in inp.colmap["columns"]]
        s = self.shot.Solver()
        s.updateSetting("Output.Console.LogLevel", 6)
        s.updateSetting("Output.File.LogLevel", 6)
        s.updateSetting("Output.OutputDirectory", 0)  # its files, if any, beside the model
        s.updateSetting("Dual.MIP.Solver", MIP_SOLVERS[self.mip])
        self.path = str(inp.path)
        return s

    def size(self, m: Any) -> ModelSize:
        """Columns (no size limit)."""
        return ModelSize(len(self.names), 0, True, True)

    def configure(self, m: Any, time_limit: float, threads: int, gap: float) -> None:
        """Time limit, relative and absolute gap, MIP threads; then the file is read."""
        m.updateSetting("Termination.TimeLimit", float(time_limit))
        m.updateSetting("Termination.ObjectiveGap.Relative", float(gap))
        m.updateSetting("Termination.ObjectiveGap.Absolute", ABS_GAP)
        m.updateSetting("Dual.MIP.NumberOfThreads", int(threads))
        # its 1e-5 let each epigraph row of the .nl sit that far below its square, the
        # objective with them: the verifier allows a solver 1e-6 a term (OBJ_ATOL_PER_TERM)
        m.updateSetting("Primal.Tolerance.NonlinearConstraint", NONLINEAR_TOL)
        with silent_stdout():
            if not m.setProblem(self.path):
                raise RuntimeError(f"SHOT could not read {self.path}")

    def is_mip(self, m: Any) -> bool:
        """SHOT is handed the MINLPs (it takes no start, so this decides nothing)."""
        return True

    def set_start(self, m: Any, inp: ModelInput) -> float | None:
        """SHOT takes no start (the runner declares none)."""
        return None

    def watch(self, m: Any, incumbents: list[float]) -> None:
        """Nothing while it runs."""

    def optimize(self, m: Any) -> None:
        """``solveProblem`` (stdout silenced: HiGHS prints its banner from C)."""
        with silent_stdout():
            m.solveProblem()

    def outcome(self, m: Any, is_mip: bool) -> Outcome:
        """Return status, termination reason, primal and global dual bounds."""
        st = m.getModelReturnStatus()
        S = self.shot.ModelReturnStatus
        has = bool(m.hasPrimalSolution())
        return Outcome(st == S.OptimalGlobal, st == S.InfeasibleGlobal, has,
                       objective=float(m.getPrimalBound()) if has else None,
                       bound=float(m.getGlobalDualBound()),
                       message=f"{st.name}, {m.getTerminationReason().name}")

    def values(self, m: Any, inp: ModelInput) -> dict[str, float]:
        """The best point by column name (SHOT keeps the file's column order)."""
        x = np.asarray(m.getPrimalSolution().point, dtype=float)
        if x.size != len(self.names):
            raise RuntimeError(f"SHOT returned {x.size} values for {len(self.names)} columns")
        return dict(zip(self.names, x.tolist(), strict=True))

    def is_size_error(self, exc: BaseException) -> bool:
        """No size limit."""
        return False

    def close(self, m: Any) -> None:
        """Nothing to free by hand."""
