"""``glpk``: GLPK's ``glpsol`` on the model's free MPS file (MILP only).

glpsol's MPS reader does not know the ``OBJSENSE`` section Pyomo writes (minimisation is the
default, so the section is dropped). ``glpsol --freemps FILE --tmlim T --mipgap GAP -w SOL``
writes GLPK's raw solution: ``s mip ROWS COLS STATUS OBJ``, then ``j K VALUE`` per column in
the order the columns first appear in the COLUMNS section.
"""

from __future__ import annotations

import math
import tempfile
import time
from pathlib import Path

from bendbench.ground.options import ModelClass

from .base import Kind, RawResult, Runner, SolveRequest, Status, register
from .executables import run_exe, version_of, which_or_reason
from .files import attach_point, write_for

_STATUS = {"o": Status.OPTIMAL, "f": Status.FEASIBLE, "n": Status.INFEASIBLE,
           "u": Status.NO_SOLUTION}


def available() -> str | None:
    """None when ``glpsol`` is on PATH."""
    return which_or_reason("glpsol", "glpk-utils")


def mps_columns(text: str) -> list[str]:
    """Column names in order of first appearance in an MPS file's COLUMNS section."""
    names: list[str] = []
    seen: set[str] = set()
    section = ""
    for ln in text.splitlines():
        if not ln or ln.startswith("*"):
            continue
        if not ln[0].isspace():
            section = ln.split()[0]
            continue
        if section == "COLUMNS":
            name = ln.split()[0]
            if name not in seen:
                seen.add(name)
                names.append(name)
    return names


def solve(req: SolveRequest) -> RawResult:
    """Write MPS (without OBJSENSE), run glpsol under the limits, read the raw solution."""
    with tempfile.TemporaryDirectory(prefix="bendbench-glpk-") as tmp:
        path, colmap, _, build_s = write_for(req, str(RUNNER.reads), tmp)
        text = path.read_text()
        path.write_text(text.replace("OBJSENSE\n MIN\n", ""))
        sol = Path(tmp) / "glpk.sol"
        t = time.perf_counter()
        limit = max(1, math.ceil(req.remaining()))
        code, log = run_exe(["glpsol", "--freemps", str(path), "--tmlim", str(limit),
                             "--mipgap", str(req.gap), "-w", str(sol)], limit)
        solve_s = time.perf_counter() - t
        version = version_of(["glpsol", "--version"], "GLPSOL")
        if code is None:
            return RawResult(Status.TIME_LIMIT_KILLED, message="glpsol ignored --tmlim; killed",
                             build_s=build_s, solve_s=solve_s, solver_version=version)
        if not sol.exists():
            last = log.strip().splitlines()[-1] if log.strip() else ""
            return RawResult(Status.ERROR, message=f"glpsol wrote no solution: {last}",
                             build_s=build_s, solve_s=solve_s, solver_version=version)
        names = mps_columns(path.read_text())
        values: dict[str, float] = {}
        status, obj = Status.NO_SOLUTION, None
        for ln in sol.read_text().splitlines():
            parts = ln.split()
            if parts[:2] == ["s", "mip"]:
                status = _STATUS.get(parts[4], Status.NO_SOLUTION)
                obj = float(parts[5])
            elif parts and parts[0] == "j":
                values[names[int(parts[1]) - 1]] = float(parts[2])
        out = RawResult(status, build_s=build_s, solve_s=solve_s, solver_version=version,
                        message=f"glpsol status {status.value}",
                        bound=obj if status == Status.OPTIMAL else None)
        if status in (Status.OPTIMAL, Status.FEASIBLE):
            attach_point(out, req, colmap, values, obj)
        return out


RUNNER = register(Runner(
    name="glpk", kind=Kind.EXACT,
    summary="GLPK glpsol executable on MPS (MILP)",
    model_classes=frozenset({ModelClass.MILP}), formats=("mps",),
    accepts_start=False, available=available, solve=solve,
))
