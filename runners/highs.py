"""``highs``: HiGHS through highspy, in process (MILP, convex QP).

The model comes from the vectorised builder (``models/arrays.py``: instance arrays to sparse
matrices to ``passModel``), the same model as the Pyomo module (``tests/test_arrays.py``)
without Pyomo's build and write (0.83 s + 3.42 s for the 64x64 MILP as .mps in
results/model_sizes.md). A new ``Highs`` object per
solve: a reused one counts its time limit across runs. HiGHS has no MIQP and no quadratic
constraints, so it accepts ``milp`` and ``qp_polish`` only.
"""

from __future__ import annotations

import time

import numpy as np

from bendbench.models.common import ModelClass

from .base import RawResult, Runner, SolveRequest, Status, register


def available() -> str | None:
    """None when highspy imports."""
    try:
        import highspy  # noqa: F401
    except ImportError as exc:
        return f"highspy is not installed ({exc})"
    return None


def solve(req: SolveRequest) -> RawResult:
    """Build the model from arrays, solve it with HiGHS under the request's limits."""
    import highspy

    from bendbench.ground.solution import Solution
    from bendbench.models.arrays import build, point_from_blocks, tight_point, to_highs

    t = time.perf_counter()
    inst = req.instance
    is_mip = req.formulation != "qp_polish"
    kwargs = {}
    if not is_mip:
        if req.start is None:
            raise ValueError("qp_polish needs the jumps to polish: pass a start")
        kwargs["solution"] = Solution(inst.name, *req.start)
    model = build(inst, str(req.formulation), **kwargs, **req.options)
    h = to_highs(model)
    build_s = time.perf_counter() - t
    h.setOptionValue("time_limit", req.remaining())
    h.setOptionValue("threads", int(req.threads))
    h.setOptionValue("mip_rel_gap", float(req.gap))
    start_obj = None
    if req.start is not None and is_mip:
        x0 = tight_point(inst, model, *req.start)
        sol = highspy.HighsSolution()
        sol.col_value = x0
        sol.value_valid = True
        h.setSolution(sol)
        start_obj = model.objective(x0)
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
        x = np.asarray(h.getSolution().col_value, dtype=float)
        fixed = None if is_mip else (req.start[2], req.start[3])  # type: ignore[index]
        out.alpha, out.beta, out.p_right, out.p_up = point_from_blocks(inst, model, x, fixed)
        out.objective = float(info.objective_function_value)
    return out


RUNNER = register(Runner(
    name="highs", summary="HiGHS (highspy), MILP and convex QP, built from arrays, in process",
    model_classes=frozenset({ModelClass.MILP, ModelClass.CONVEX_QP}), formats=("arrays",),
    is_global=True, accepts_start=True, available=available, solve=solve,
))
