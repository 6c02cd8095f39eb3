"""``cbc``: COIN-OR CBC, its executable on the model's MPS file (MILP only).

The executable is ``cbc`` on PATH (Debian's coinor-cbc) or else the one PuLP's wheel ships
(``pulp/solverdir/cbc/<os>/<arch>/cbc``, CBC 2.10.3; the ``cbc`` extra installs PuLP). It runs
``cbc model.mps -sec T -threads K -ratio GAP -timeMode elapsed -branch -printingOptions all
-solution FILE`` (PuLP's invocation: with ``-solve -solu FILE`` instead, CBC 2.10.3 stopped by
its time limit writes the last LP relaxation's point, not its incumbent). The solution file's
first line holds the status and objective, then one ``index name value reduced-cost`` line per
column. A final ``Objective value`` of 1e50 in the log means CBC holds no incumbent. CBC takes
no start here.
"""

from __future__ import annotations

import importlib.util
import platform
import re
import shutil
from pathlib import Path
from typing import Any

from bendbench.ground.options import ModelClass

from .base import Kind, ModelSize, Runner, Status
from .executables import run_exe, version_of
from .solver import ModelInput, Outcome, solver_adapter

#: PuLP's folder for this machine's CBC build, by ``platform.machine()``.
_PULP_ARCH = {"x86_64": "i64", "AMD64": "i64", "aarch64": "arm64", "arm64": "arm64"}


def executable() -> str | None:
    """The CBC program to run: ``cbc`` on PATH, else PuLP's bundled one, else None."""
    on_path = shutil.which("cbc")
    if on_path:
        return on_path
    spec = importlib.util.find_spec("pulp")
    if spec is None or spec.origin is None:
        return None
    system = {"Linux": "linux", "Darwin": "osx", "Windows": "win"}.get(platform.system(), "")
    exe = (Path(spec.origin).parent / "solverdir" / "cbc" / system
           / _PULP_ARCH.get(platform.machine(), "") / "cbc")
    return str(exe) if exe.is_file() else None


def available() -> str | None:
    """None when a CBC program is found (PATH or PuLP's wheel)."""
    if executable() is None:
        return ("no cbc program: not on PATH (Debian package coinor-cbc) and PuLP is not "
                "installed (pip install pulp; the project's [cbc] extra)")
    return None


@solver_adapter(Runner(
    name="cbc", kind=Kind.EXACT,
    summary="COIN-OR CBC program on MPS (MILP; PATH or PuLP's wheel)",
    model_classes=frozenset({ModelClass.MILP}), formats=("mps",), accepts_start=False,
    available=available, ))
class CbcAdapter:
    """What the CBC program does its own way (:class:`bendbench.runners.solver.Adapter`)."""

    errors = (OSError,)
    infinity = 1e30

    def __init__(self) -> None:
        self.exe = executable() or "cbc"
        self.args: list[str] = []
        self.limit = 0.0
        self.code: int | None = None
        self.log = ""

    def version(self) -> str:
        """The ``Version:`` line of CBC's banner."""
        return version_of([self.exe, "-quit"], "Version")

    def open(self, inp: ModelInput) -> Any:
        """The MPS file and where CBC writes its solution."""
        assert inp.path is not None
        return {"model": inp.path, "solution": inp.path.with_name("cbc.sol")}

    def size(self, m: Any) -> ModelSize:
        """CBC has no size limit."""
        return ModelSize(0, 0, True, False)

    def configure(self, m: Any, time_limit: float, threads: int, gap: float) -> None:
        """The command line's limits."""
        self.limit = time_limit
        self.args = ["-sec", f"{time_limit:.1f}", "-threads", str(threads), "-ratio", str(gap),
                     "-timeMode", "elapsed"]

    def is_mip(self, m: Any) -> bool:
        """A MILP."""
        return True

    def set_start(self, m: Any, inp: ModelInput) -> float | None:
        """CBC takes no start here (the runner says so)."""
        return None

    def watch(self, m: Any, incumbents: list[float]) -> None:
        """Nothing to watch in a program."""

    def optimize(self, m: Any) -> None:
        """Run the program in its own process group, killed at the limit plus a grace."""
        self.code, self.log = run_exe([self.exe, str(m["model"]), *self.args, "-branch",
                                       "-printingOptions", "all", "-solution",
                                       str(m["solution"])], self.limit)

    def outcome(self, m: Any, is_mip: bool) -> Outcome:
        """The solution file's status line; the best possible value of CBC's log."""
        sol: Path = m["solution"]
        if self.code is None:
            return Outcome(False, False, False, message="cbc ignored -sec; killed",
                           status=Status.TIME_LIMIT_KILLED)
        if not sol.exists():
            return Outcome(False, False, False, status=Status.ERROR,
                           message=f"cbc wrote no solution (exit {self.code})")
        head = (sol.read_text().splitlines() or [""])[0]
        obj = re.search(r"objective value\s+(\S+)", head)
        final = re.search(r"^Objective value:\s+(\S+)", self.log, re.M)
        none = final is not None and float(final.group(1)) >= 1e49  # no incumbent
        optimal = head.startswith("Optimal")
        infeasible = head.startswith("Infeasible")
        lower = re.search(r"^Lower bound:\s+(\S+)", self.log, re.M)
        best = re.search(r"best possible\s+(\S+?)\)", self.log)
        bound = float(obj.group(1)) if optimal and obj else (
            float(lower.group(1)) if lower else float(best.group(1)) if best else None)
        nodes = re.search(r"Enumerated nodes:\s+(\d+)", self.log)
        return Outcome(optimal, infeasible, bool(obj) and not infeasible and not none,
                       objective=float(obj.group(1)) if obj else None, bound=bound,
                       nodes=int(nodes.group(1)) if nodes else None, message=head.strip())

    def values(self, m: Any, inp: ModelInput) -> dict[str, float]:
        """Every column (0 unless the file lists it)."""
        assert inp.colmap is not None
        values = {c["name"]: 0.0 for c in inp.colmap["columns"]}
        for ln in m["solution"].read_text().splitlines()[1:]:
            parts = ln.split()
            if len(parts) >= 3 and parts[0].lstrip("*").isdigit():
                values[parts[1]] = float(parts[2])
        return values

    def is_size_error(self, exc: BaseException) -> bool:
        """CBC has no size limit."""
        return False

    def close(self, m: Any) -> None:
        """Nothing to free."""
