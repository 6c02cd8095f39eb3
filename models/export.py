"""Build a formulation and write it to .nl / .mps / .lp with its column map and statistics,
through Pyomo's writers or the vectorised builder and HiGHS's writer."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from bendbench.ground.errors import FormatError
from bendbench.ground.instance import Instance
from bendbench.ground.solution import Solution

from . import arrays, handover
from .common import get_formulation, make, no_solution_for, resolve_options
from .writer import dump_meta, model_stats, refusal, timed
from .writer import write_model as _write_model

#: The builders ``export`` can use: Pyomo (every formulation and format) or the vectorised
#: builder (its formulations, .mps and .lp).
BUILDERS = ("pyomo", "arrays")


def export(inst: Instance, formulation: str, fmt: str, path: str | os.PathLike[str],
           options: dict[str, Any] | None = None, solution: Solution | None = None,
           stats: bool = False, builder: str = "pyomo", nl_form: str = "epigraph"
           ) -> dict[str, Any]:
    """Write formulation ``formulation`` of ``inst`` as ``fmt`` to ``path`` (+ ``.map.json``).

    Checks the options, the builder, and that the format can hold the model before building
    anything. Returns a dict with ``build_s`` and ``write_s`` (wall seconds), the resolved
    ``options``, the number of ``columns``, and with ``stats`` the counts of
    :func:`model_stats`. An .nl file is written in ``nl_form`` (:func:`write_model`).
    """
    f = get_formulation(formulation)
    opts = resolve_options(f, dict(options or {}))
    if builder not in BUILDERS:
        raise FormatError(f"must be one of {', '.join(BUILDERS)}", "--builder")
    if Path(path).suffix != f".{fmt}":
        raise FormatError(f"a .{fmt} model's file name ends in .{fmt}, not "
                          f"{Path(path).suffix or 'nothing'!r} (solvers choose the format by "
                          "it)", "-o")
    why = refusal(f, fmt)
    if why:
        raise FormatError(f"formulation {f.name} cannot be written as .{fmt}: {why}", "--format")
    if solution is not None and not f.fixed_jumps:
        raise FormatError(no_solution_for(f), "--solution")
    if builder == "arrays":
        if fmt not in arrays.FILE_FORMATS:
            raise FormatError(f"the vectorised builder writes {' or '.join(arrays.FILE_FORMATS)};"
                              f" .{fmt} comes from Pyomo", "--format")
        model, build_s = timed(lambda: arrays.build(inst, f.name, solution, opts))
        colmap, write_s = timed(lambda: handover.write(model, inst, fmt, path))
        columns, counts = model.n_cols, (model.stats() if stats else {})
    else:
        model, build_s = timed(lambda: make(f, inst, opts, solution))
        colmap, write_s = timed(lambda: _write_model(model, f, fmt, path,
                                                     dump_meta(inst, f, opts), nl_form))
        columns, counts = len(colmap["columns"]), (model_stats(model) if stats else {})
    return {"formulation": f.name, "format": fmt, "options": opts, "builder": builder,
            "build_s": build_s, "write_s": write_s, "columns": columns, **counts}
