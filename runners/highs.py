"""``highs``: HiGHS through highspy, in process (MILP, convex QP).

The model comes from the vectorised builder (``models/arrays.py``: instance arrays to sparse
matrices to ``passModel``), the same model as the Pyomo module (``tests/test_arrays.py``)
without Pyomo's build and write (results/model_sizes.md and results/scale.md measure both).
A new ``Highs`` object per solve: a reused one counts its time limit across runs. HiGHS has no
MIQP and no quadratic constraints, so it accepts ``milp`` and ``qp_polish`` only.
"""

from __future__ import annotations

import importlib.metadata
from typing import Any

import highspy
import numpy as np

from bendbench.ground.options import ModelClass
from bendbench.models.handover import to_highs

from .base import Kind, ModelSize, Runner, WorkLimit
from .solver import ModelInput, Outcome, solver_adapter


def available() -> str | None:
    """None: highspy is a base dependency."""
    return None


@solver_adapter(Runner(
    name="highs", kind=Kind.EXACT,
    summary="HiGHS (highspy), MILP and convex QP, built from arrays, in process",
    model_classes=frozenset({ModelClass.MILP, ModelClass.CONVEX_QP}), formats=("arrays",),
    accepts_start=True, available=available,
    work=WorkLimit("nodes", "mip_max_nodes", "a branch-and-bound node (HiGHS has no "
                   "deterministic time)"), seed="random_seed",
))
class HighsAdapter:
    """What HiGHS does its own way (:class:`bendbench.runners.solver.Adapter`)."""

    errors = ()
    infinity = 1e30

    def version(self) -> str:
        """The highspy package's version (HiGHS's own: highspy 1.16.0 is HiGHS 1.16.0)."""
        return importlib.metadata.version("highspy")

    def open(self, inp: ModelInput) -> Any:
        """The array model passed to a new ``Highs`` (output off)."""
        assert inp.model is not None
        return to_highs(inp.model)

    def size(self, m: Any) -> ModelSize:
        """Columns and rows (HiGHS has no size limit)."""
        lp = m.getLp()
        return ModelSize(lp.num_col_, lp.num_row_, False, False)

    def configure(self, m: Any, time_limit: float, threads: int, gap: float) -> None:
        """Time limit, threads, relative MIP gap."""
        m.setOptionValue("time_limit", time_limit)
        m.setOptionValue("threads", threads)
        m.setOptionValue("mip_rel_gap", gap)

    def set_work(self, m: Any, work: float) -> None:
        """HiGHS's limit on branch-and-bound nodes (it has no deterministic time)."""
        m.setOptionValue("mip_max_nodes", max(1, int(work)))

    def set_seed(self, m: Any, seed: int) -> None:
        """HiGHS's random seed."""
        m.setOptionValue("random_seed", seed)

    def is_mip(self, m: Any) -> bool:
        """Whether a column is integer."""
        return any(v == highspy.HighsVarType.kInteger for v in m.getLp().integrality_)

    def set_start(self, m: Any, inp: ModelInput) -> float | None:
        """The start's column vector as HiGHS's starting solution."""
        sol = highspy.HighsSolution()
        sol.col_value = inp.start
        sol.value_valid = True
        m.setSolution(sol)
        return inp.start_objective

    def watch(self, m: Any, incumbents: list[float]) -> None:
        """HiGHS's improving-solution callback."""
        m.cbMipImprovingSolution.subscribe(
            lambda e: incumbents.append(float(e.data_out.objective_function_value)))

    def optimize(self, m: Any) -> None:
        """``run``."""
        m.run()

    def outcome(self, m: Any, is_mip: bool) -> Outcome:
        """Model status, primal solution status, MIP dual bound (a QP's optimum is its own
        bound)."""
        ms = m.getModelStatus()
        info = m.getInfo()
        optimal = ms == highspy.HighsModelStatus.kOptimal
        bound = float(info.mip_dual_bound) if is_mip else (
            float(info.objective_function_value) if optimal else None)
        return Outcome(optimal, ms == highspy.HighsModelStatus.kInfeasible,
                       info.primal_solution_status == 2,  # kSolutionStatusFeasible
                       objective=float(info.objective_function_value), bound=bound,
                       nodes=int(info.mip_node_count) if is_mip else None,
                       message=m.modelStatusToString(ms))

    def values(self, m: Any, inp: ModelInput) -> np.ndarray:
        """The solution's column vector."""
        return np.asarray(m.getSolution().col_value, dtype=float)

    def is_size_error(self, exc: BaseException) -> bool:
        """HiGHS has no size limit."""
        return False

    def close(self, m: Any) -> None:
        """Nothing to free by hand."""
