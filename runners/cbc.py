"""``cbc``: COIN-OR CBC, the ``cbc`` executable on the model's MPS file (MILP only).

``cbc model.mps -sec T -threads K -ratio GAP -solve -solu FILE``; the solution file's first
line holds the status and objective, then one ``index name value reduced-cost`` line per
column with a nonzero value.
"""

from __future__ import annotations

import re
import tempfile
import time
from pathlib import Path

from bendbench.ground.options import ModelClass

from .base import Kind, RawResult, Runner, SolveRequest, Status, register
from .executables import run_exe, version_of, which_or_reason
from .files import attach_point, write_for


def available() -> str | None:
    """None when ``cbc`` is on PATH."""
    return which_or_reason("cbc", "coinor-cbc")


def solve(req: SolveRequest) -> RawResult:
    """Write MPS, run cbc under the limits, read its solution file."""
    with tempfile.TemporaryDirectory(prefix="bendbench-cbc-") as tmp:
        path, colmap, _, build_s = write_for(req, str(RUNNER.reads), tmp)
        sol = Path(tmp) / "cbc.sol"
        t = time.perf_counter()
        left = req.remaining()
        code, log = run_exe(["cbc", str(path), "-sec", f"{left:.1f}", "-threads",
                             str(req.threads), "-ratio", str(req.gap), "-solve", "-solu",
                             str(sol)], left)
        solve_s = time.perf_counter() - t
        version = version_of(["cbc", "-quit"], "Version")
        if code is None:
            return RawResult(Status.TIME_LIMIT_KILLED, message="cbc ignored -sec; killed",
                             build_s=build_s, solve_s=solve_s, solver_version=version)
        if not sol.exists():
            return RawResult(Status.ERROR, message=f"cbc wrote no solution (exit {code})",
                             build_s=build_s, solve_s=solve_s, solver_version=version)
        lines = sol.read_text().splitlines()
        head = lines[0] if lines else ""
        m = re.search(r"objective value\s+(\S+)", head)
        if head.startswith("Optimal"):
            status = Status.OPTIMAL
        elif head.startswith("Infeasible"):
            status = Status.INFEASIBLE
        else:
            status = Status.FEASIBLE if m else Status.NO_SOLUTION
        bound = None
        bm = re.search(r"best possible\s+(\S+?)\)", log)
        if status == Status.OPTIMAL and m:
            bound = float(m.group(1))
        elif bm:
            bound = float(bm.group(1))
        nodes = re.search(r"Enumerated nodes:\s+(\d+)", log)
        out = RawResult(status, bound=bound, build_s=build_s, solve_s=solve_s,
                        nodes=int(nodes.group(1)) if nodes else None, solver_version=version,
                        message=head.strip())
        if m and status != Status.INFEASIBLE:
            values = {c["name"]: 0.0 for c in colmap["columns"]}
            for ln in lines[1:]:
                parts = ln.split()
                if len(parts) >= 3 and parts[0].lstrip("*").isdigit():
                    values[parts[1]] = float(parts[2])
            attach_point(out, req, colmap, values, float(m.group(1)))
        return out


RUNNER = register(Runner(
    name="cbc", kind=Kind.EXACT,
    summary="COIN-OR CBC executable on MPS (MILP)",
    model_classes=frozenset({ModelClass.MILP}), formats=("mps",),
    accepts_start=False, available=available, solve=solve,
))
