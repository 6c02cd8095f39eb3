"""``scip``: SCIP through pyscipopt, reading the model's .nl file (every formulation).

SCIP solves every class here globally. Two settings matter (measured, README):
``expr/pow/expandmaxexponent = 1`` keeps squares of sums as squares, so SCIP recognises the
convex objectives of ``miqp_exact`` and ``qp_polish`` (with the default 2 it expands them and
branches spatially); the .nl format keeps those squares (.lp and .mps hold them expanded).
"""

from __future__ import annotations

import math
import tempfile
import time

from bendbench.models.common import ModelClass

from .base import RawResult, Runner, SolveRequest, Status, register
from .files import OBJECTIVE_KEY, attach_point, write_for

_STATUS = {"optimal": Status.OPTIMAL, "gaplimit": Status.OPTIMAL, "infeasible": Status.INFEASIBLE}


def available() -> str | None:
    """None when pyscipopt imports."""
    try:
        import pyscipopt  # noqa: F401
    except ImportError as exc:
        return f"pyscipopt is not installed ({exc}); install the project's [scip] extra"
    return None


def solve(req: SolveRequest) -> RawResult:
    """Write the model as .nl, solve it with SCIP under the request's limits."""
    import pyscipopt

    with tempfile.TemporaryDirectory(prefix="bendbench-scip-") as tmp:
        path, colmap, start, build_s = write_for(req, "nl", tmp)
        m = pyscipopt.Model()
        m.hideOutput()
        m.readProblem(str(path))
        m.setParam("limits/time", req.remaining())
        m.setParam("limits/gap", float(req.gap))
        m.setParam("parallel/maxnthreads", int(req.threads))
        m.setParam("expr/pow/expandmaxexponent", 1)
        cols = colmap["columns"]
        by_col, objvar = {}, None
        for v in m.getVars():
            if v.name[1:].isdigit():
                by_col[cols[int(v.name[1:])]["name"]] = v
            elif v.name == "nlobjvar":
                objvar = v
        start_obj = None
        if start is not None:
            sol = m.createSol()
            for name, v in by_col.items():
                if name in start:
                    m.setSolVal(sol, v, start[name])
            if objvar is not None:
                m.setSolVal(sol, objvar, start[OBJECTIVE_KEY])
            obj = float(m.getSolObjVal(sol))
            if m.addSol(sol, free=False):  # checked when SCIP transforms the problem
                start_obj = obj
        t = time.perf_counter()
        m.optimize()
        solve_s = time.perf_counter() - t
        raw_status = m.getStatus()
        nsols = m.getNSols()
        status = _STATUS.get(raw_status, Status.FEASIBLE if nsols else Status.NO_SOLUTION)
        bound = m.getDualbound()
        out = RawResult(status, bound=bound if math.isfinite(bound) and abs(bound) < 1e19
                        else None, nodes=int(m.getNNodes()), build_s=build_s, solve_s=solve_s,
                        solver_version=str(m.version()), message=raw_status,
                        start_objective=start_obj)
        if nsols:
            best = m.getBestSol()
            values = {name: m.getSolVal(best, v) for name, v in by_col.items()}
            attach_point(out, req, colmap, values, m.getObjVal())
            if start_obj is not None:
                out.extra["first_incumbent"] = _first_objective(m)
        return out


def _first_objective(m: object) -> float | None:
    """The incumbent SCIP had when it started: the best stored solution of the earliest time
    stamp (a start SCIP accepted is stored before any heuristic runs)."""
    sols = m.getSols()  # type: ignore[attr-defined]
    if not sols:
        return None
    t0 = min(m.getSolTime(s) for s in sols)  # type: ignore[attr-defined]
    return float(min(m.getSolObjVal(s) for s in sols  # type: ignore[attr-defined]
                     if m.getSolTime(s) <= t0))  # type: ignore[attr-defined]


RUNNER = register(Runner(
    name="scip", summary="SCIP (pyscipopt) on the .nl file, every class, global",
    model_classes=frozenset(ModelClass), formats=("nl", "mps", "lp"), is_global=True,
    accepts_start=True, available=available, solve=solve,
))
