"""``highs``: HiGHS through highspy, in process, on the MPS file of the model (MILP, convex QP).

A new ``Highs`` object per solve: a reused one counts its time limit across runs. HiGHS has no
MIQP and no quadratic constraints, so it accepts ``milp`` and ``qp_polish`` only.
"""

from __future__ import annotations

import tempfile
import time

import numpy as np

from bendbench.models.common import ModelClass

from .base import RawResult, Runner, SolveRequest, Status, register, silent_stdout
from .files import OBJECTIVE_KEY, point_from_columns, write_for


def available() -> str | None:
    """None when highspy imports."""
    try:
        import highspy  # noqa: F401
    except ImportError as exc:
        return f"highspy is not installed ({exc})"
    return None


def solve(req: SolveRequest) -> RawResult:
    """Write the model as MPS, solve it with HiGHS under the request's limits."""
    import highspy

    with tempfile.TemporaryDirectory(prefix="bendbench-highs-") as tmp:
        path, colmap, start, build_s = write_for(req, "mps", tmp)
        with silent_stdout():  # the banner is printed on construction, before any option
            h = highspy.Highs()
        h.setOptionValue("output_flag", False)
        h.setOptionValue("time_limit", float(req.time_limit))
        h.setOptionValue("threads", int(req.threads))
        h.setOptionValue("mip_rel_gap", float(req.gap))
        if h.readModel(str(path)) != highspy.HighsStatus.kOk:
            return RawResult(Status.ERROR, message="HiGHS could not read the model file",
                             build_s=build_s)
        names = [h.getColName(i)[1] for i in range(h.getNumCol())]
        is_mip = req.formulation != "qp_polish"
        start_obj = None
        if start is not None and is_mip:
            sol = highspy.HighsSolution()
            sol.col_value = [start.get(n, 0.0) for n in names]
            sol.value_valid = True
            h.setSolution(sol)
            start_obj = start[OBJECTIVE_KEY]
        incumbents: list[float] = []
        if is_mip:
            h.cbMipImprovingSolution.subscribe(
                lambda e: incumbents.append(float(e.data_out.objective_function_value)))
        t = time.perf_counter()
        h.run()
        solve_s = time.perf_counter() - t
        ms = h.getModelStatus()
        info = h.getInfo()
        version = f"{h.versionMajor()}.{h.versionMinor()}.{h.versionPatch()}"
        has_sol = info.primal_solution_status == 2  # kSolutionStatusFeasible
        if ms == highspy.HighsModelStatus.kOptimal:
            status = Status.OPTIMAL
        elif ms == highspy.HighsModelStatus.kInfeasible:
            status = Status.INFEASIBLE
        elif has_sol:
            status = Status.FEASIBLE
        else:
            status = Status.NO_SOLUTION
        bound = float(info.mip_dual_bound) if is_mip else (
            float(info.objective_function_value) if status == Status.OPTIMAL else None)
        if bound is not None and not np.isfinite(bound):
            bound = None
        out = RawResult(status, bound=bound, build_s=build_s, solve_s=solve_s,
                        nodes=int(info.mip_node_count) if is_mip else None,
                        solver_version=version, message=h.modelStatusToString(ms),
                        start_objective=start_obj)
        if incumbents:
            out.extra["first_incumbent"] = incumbents[0]
        if has_sol:
            values = dict(zip(names, h.getSolution().col_value, strict=True))
            fixed = (req.start[2], req.start[3]) if not is_mip and req.start else None
            out.alpha, out.beta, out.p_right, out.p_up = point_from_columns(
                req.instance, colmap, values, fixed)
            out.objective = float(info.objective_function_value)
        return out


RUNNER = register(Runner(
    name="highs", summary="HiGHS (highspy), MILP and convex QP, in process",
    model_classes=frozenset({ModelClass.MILP, ModelClass.CONVEX_QP}), formats=("mps", "lp"),
    is_global=True, accepts_start=True, available=available, solve=solve,
))
