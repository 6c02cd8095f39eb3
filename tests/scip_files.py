"""Reading and solving exported model files with real external readers (HiGHS, SCIP)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

from bendbench.ground.colmap import column_names, file_view, map_path


def colmap(path: Path) -> dict[str, Any]:
    """The column map written beside a model file, as that file's view."""
    return file_view(json.loads(map_path(path).read_text()), Path(path).name)


def epigraph_rows(path: Path) -> int:
    """How many rows of SCIP's feasibility tolerance the objective of a model file may sit
    below the energy of its point: one per epigraph row of an .nl file (one per square), one
    for the other formats."""
    cm = colmap(path)
    if "columns" not in cm:
        return max(1, sum(b["count"] for b in cm["blocks"] if b["kind"] == "epi"))
    return max(1, sum(c["kind"] == "epi" for c in cm["columns"]))


def scip_solve(path: Path, time_limit: float = 60.0, gap: float = 1e-7
               ) -> tuple[str, float, float, dict[str, float]]:
    """Solve a model file with SCIP to relative ``gap``: (status, objective, dual bound, values).

    Status ``optimal`` also stands for SCIP's ``gaplimit`` (stopped at ``gap``); values are by
    column-map name.

    SCIP's default feasibility tolerance (1e-6) applies; a nonlinear objective is an epigraph
    row for SCIP, so its reported objective may sit that much below the objective at its point.
    Tightening feastol to 1e-8 made SCIP stall on 2x2 instances (measured), so callers compare
    with an absolute slack of that size.

    Names are those of the column map: LP/MPS keep the file's names; for .nl SCIP names
    columns by their index (``x12``, ``i30``), which the map's order resolves.
    """
    pyscipopt = pytest.importorskip("pyscipopt")
    m = pyscipopt.Model()
    m.hideOutput()
    m.readProblem(str(path))
    m.setParam("limits/time", time_limit)
    m.setParam("limits/gap", gap)
    # Keep squares of sums as they are: expanded, SCIP no longer sees a convex objective.
    m.setParam("expr/pow/expandmaxexponent", 1)
    m.optimize()
    status = "optimal" if m.getStatus() == "gaplimit" else m.getStatus()
    if m.getNSols() == 0:
        return status, float("nan"), m.getDualbound(), {}
    sol = m.getBestSol()
    names = column_names(colmap(path))
    values = {}
    for v in m.getVars():
        name = v.name
        if path.suffix == ".nl":
            if not name[1:].isdigit():
                continue  # SCIP's own auxiliaries, such as nlobjvar
            name = names[int(name[1:])]
        values[name] = m.getSolVal(sol, v)
    return status, m.getObjVal(), m.getDualbound(), values
