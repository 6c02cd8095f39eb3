"""Solutions from elsewhere: import a solver's solution file for an exported model and record it.

:func:`import_solution` reads the file (:mod:`bendbench.harness.solution_files`), checks its
point against the model behind the file (:mod:`bendbench.harness.feasibility`), maps it back to
the grid (:mod:`bendbench.ground.colmap`), verifies and polishes it as a solver's
(:func:`bendbench.harness.verify.verify_and_polish`), and records it with the records module.
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from bendbench.ground.colmap import (  # find_instance, instance_path: of this module too
    find_instance,
    instance_path,
    jumps_path,
    map_path,
    point_from_columns,
)
from bendbench.ground.errors import FormatError
from bendbench.ground.instance import Instance
from bendbench.ground.jsonio import (
    atomic_write_with,
    read_bytes,
    sha256_of,
)
from bendbench.ground.names import guard_outputs, guard_trees
from bendbench.ground.solution import read_solution
from bendbench.harness.best import update_best
from bendbench.harness.feasibility import Check, check_point, check_regenerates, load_map
from bendbench.harness.identity import Digests
from bendbench.harness.provenance import new_run_id
from bendbench.harness.records import (
    RecordFile,
    RunRecord,
    cell_key,
    keep_instance,
    make_record,
    run_record,
)
from bendbench.harness.solution_files import SolutionFile, column_values, read_solution_file
from bendbench.harness.suites import Method
from bendbench.harness.verify import OBJ_RTOL, objective_atol, verify_and_polish
from bendbench.models.common import (
    get_formulation,
)
from bendbench.runners.base import RawResult, Status

#: Record file of imported solutions, under the results folder.
EXTERNAL_RECORDS = "records/external.jsonl"
#: What an imported solution's records say the solver is (its claims beyond the point are not
#: checked: no bound is read).
EXTERNAL_KIND = "external"


# ---- importing -----------------------------------------------------------------------------
@dataclass
class Imported:
    """The outcome of an import: the appended record, the check (None if the file could not be
    read) and whether the polished solution was written."""

    record: dict[str, Any]
    check: Check | None
    written: bool


def map_jumps(colmap: dict[str, Any], mp: Path, inst: Instance) -> Any:
    """The fixed jumps (a Solution) of a fixed-jump model's map (its ``jumps_file``), None for
    a formulation whose jumps are free; a fixed-jump map without the file is a FormatError."""
    if not get_formulation(str(colmap["formulation"])).fixed_jumps:
        return None
    path = jumps_path(colmap, mp)
    if path is None:
        raise FormatError("qp_polish's map names no jumps_file (the fixed jumps)", None, str(mp))
    return read_solution(path, inst)


def import_solution(model_file: str, solution_file: str, out: str, solver: str = "external",
                    results: str = "results", instance: str | None = None,
                    sol_format: str = "auto", solve_s: float | None = None,
                    record: bool = True) -> Imported:
    """Read, check, map back, polish and record an external solution of ``model_file``.

    Returns the record (also appended to ``RESULTS/records/external.jsonl`` and merged into
    ``RESULTS/best.json`` when ``record``). A solution that fails the check is recorded with
    status ``rejected`` and the reason; only an accepted point is written (polished,
    ``bendbench.solution/1``) to ``out``. Bad arguments (no map, no instance) and a solution
    file that cannot be read (a FormatError naming its line) record nothing.
    """
    t0 = time.perf_counter()
    mp = map_path(model_file)
    colmap = load_map(model_file)
    root = Path(results)
    _guard_out(out, colmap, mp, root, {"model": model_file, "model's map": mp,
                                       "solution file": solution_file, "--instance": instance})
    inst = find_instance(colmap, mp, instance)
    jumps = map_jumps(colmap, mp, inst)
    try:  # the map's options are the file's: the model is written again and compared
        regen_note = check_regenerates(inst, colmap, model_file, jumps)
    except FormatError as exc:
        raise exc.at(str(mp)) from None
    form, opts = str(colmap["formulation"]), dict(colmap["options"])
    label = Method(f"ext:{solver}", form, opts).label
    base: dict[str, Any] = {  # the import's own fields, beside the run record's
        "external": True,
        "model_file": str(model_file), "model_sha256": sha256_of(model_file)
        if Path(model_file).exists() else None,
        # whether the file was written again from the map's options and compared byte for byte
        "model_regenerated": regen_note is None, "model_note": regen_note,
        "solution_in": str(solution_file), "solution_in_sha256": sha256_of(solution_file)
        if Path(solution_file).exists() else None,
    }
    check: Check | None = None
    sol_written = False
    try:  # a file that cannot be read is the caller's mistake: no record
        sol = read_solution_file(solution_file, sol_format)
        base["solution_format"] = sol.format
        values = column_values(colmap, sol, str(solution_file)) if sol.claim is None else None
    except OSError as exc:
        raise FormatError(f"cannot read: {exc.strerror}", None, str(solution_file)) from None
    if values is None:
        rec = _unsolved(inst, solver, form, opts, Status.NO_SOLUTION,
                        sol.message or "the file holds no solution", None, base)
    else:
        check = check_point(inst, colmap, values, jumps)
        base["check"] = {"feasible": check.feasible, "violations": len(check.violations),
                         "worst": [str(v) for v in check.violations[:5]],
                         "model_objective": check.objective, **check.tolerances}
        if not check.feasible:
            rec = _unsolved(inst, solver, form, opts, Status.REJECTED, check.summary(),
                            sol.objective, base)
        else:
            rec, sol_written = _accept(inst, colmap, values, jumps, sol, check, solver,
                                       form, opts, solve_s, out, base)
    rec["solve_s"] = solve_s
    rec = make_record(rec, cell=cell_key(inst.name, f"ext:{solver}", form, opts, None),
                      run_id=new_run_id("external-"), suite="external", method=label,
                      instance=inst.name, source=f"external:{model_file}", time_limit=None,
                      inst=inst, import_s=time.perf_counter() - t0,
                      solution_file=None, solution_out=os.path.abspath(out) if sol_written
                      else None)
    if record:
        if sol_written:  # the results folder keeps the point its record names
            kept = root / "solutions" / "external" / f"{rec['run_id']}.json"
            kept.parent.mkdir(parents=True, exist_ok=True)
            data = read_bytes(out)
            atomic_write_with(kept, lambda tmp: Path(tmp).write_bytes(data))
            rec["solution_file"] = os.path.relpath(kept, root)
        keep_instance(root, inst)
        digests = Digests([rec], folders=[root])
        digests.add(inst)
        RecordFile(root / EXTERNAL_RECORDS).append(rec)
        update_best(root / "best.json", [rec], EXTERNAL_RECORDS, digests)
    return Imported(rec, check, sol_written)


def _guard_out(out: str, colmap: dict[str, Any], mp: Path, root: Path,
               inputs: dict[str, Any]) -> None:
    """-o is never an input (the model, its map, the solution, the instance, the jumps) nor
    one of the results folder's own files (FormatError naming -o)."""
    guard_outputs({"-o": out}, {**inputs,
                                "the map's instance_file": instance_path(colmap, mp),
                                "the map's jumps_file": jumps_path(colmap, mp),
                                "--results (best.json)": root / "best.json",
                                "--results (records)": root / EXTERNAL_RECORDS})
    guard_trees({"--results (solutions/)": root / "solutions",
                 "--results (instances/)": root / "instances"}, {"-o": out})


def _unsolved(inst: Instance, solver: str, form: str, opts: dict[str, Any], status: Status,
              message: str, objective: float | None, base: dict[str, Any]) -> RunRecord:
    """The run record of an import that gives no point to verify (unreadable, no solution,
    rejected by the check)."""
    return run_record(inst, solver=solver, formulation=form, options=opts, status=status.value,
                      message=message, raw=None, polished=None, objective=objective, **base)


def _accept(inst: Instance, colmap: dict[str, Any], values: dict[str, float], jumps: Any,
            sol: SolutionFile, check: Check, solver: str, form: str, opts: dict[str, Any],
            solve_s: float | None, out: str, base: dict[str, Any]
            ) -> tuple[RunRecord, bool]:
    """A checked point through the harness's verification and polish; write the solution."""
    fixed = (jumps.p_right, jumps.p_up) if jumps is not None else None
    if check.point is not None:  # the vectorised builder's file: its check built the point
        alpha, beta, pr, pu = check.point
    else:
        alpha, beta, pr, pu = point_from_columns(inst, colmap, values, fixed,
                                                 get_formulation(form).gauge_free)
    raw = RawResult(Status.FEASIBLE, objective=sol.objective, alpha=alpha, beta=beta,
                    p_right=pr, p_up=pu, solve_s=float(solve_s or 0.0),
                    solver_version="external",
                    message="; ".join(x for x in (sol.message, check.summary()) if x))
    outcome = verify_and_polish(inst, raw, solver=solver, kind=EXTERNAL_KIND,
                                f=get_formulation(form), options=opts, bound_of=None,
                                time_limit=None, threads=1, wall=float(solve_s or 0.0))
    rec = outcome.record
    rec.update(base)  # the import's own fields
    if sol.objective is not None and check.objective is not None:
        # the file's objective must be the model's objective at the file's own values (a
        # relaxation's objective may lie below the point's energy, never off its own model)
        tol = objective_atol(inst) + OBJ_RTOL * abs(check.objective)
        if not abs(sol.objective - check.objective) <= tol:
            rec["status"] = Status.OBJECTIVE_MISMATCH.value
            rec["message"] = (f"the file's objective {sol.objective!r} is not the model's "
                              f"objective at its values, {check.objective!r} (tolerance "
                              f"{tol:.2e})")
    if outcome.solution is None:
        return rec, False
    outcome.solution.write(out, inst)
    return rec, True
