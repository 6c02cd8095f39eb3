"""Build a formulation and write it to .nl / .mps / .lp with its column map and statistics."""

from __future__ import annotations

import os
from typing import Any

from bendbench.ground.errors import FormatError
from bendbench.ground.instance import Instance
from bendbench.ground.solution import Solution

from .common import dump_meta, get_formulation, model_stats, refusal, resolve_options, timed
from .common import write_model as _write_model


def export(inst: Instance, formulation: str, fmt: str, path: str | os.PathLike[str],
           options: dict[str, Any] | None = None, solution: Solution | None = None,
           stats: bool = False) -> dict[str, Any]:
    """Write formulation ``formulation`` of ``inst`` as ``fmt`` to ``path`` (+ ``.map.json``).

    Checks the options and that the format can hold the model before building anything.
    Returns a dict with ``build_s`` and ``write_s`` (wall seconds), the resolved ``options``,
    the number of ``columns``, and with ``stats`` the counts of :func:`model_stats`.
    """
    f = get_formulation(formulation)
    opts = resolve_options(f, dict(options or {}))
    why = refusal(f, fmt)
    if why:
        raise FormatError(f"formulation {f.name} cannot be written as .{fmt}: {why}", "--format")
    if solution is not None and f.name != "qp_polish":
        raise FormatError(f"only qp_polish takes a solution, not {f.name}", "--solution")
    kwargs: dict[str, Any] = dict(opts)
    if f.name == "qp_polish":
        kwargs["solution"] = solution
    model, build_s = timed(lambda: f.build(inst, **kwargs))
    colmap, write_s = timed(lambda: _write_model(model, f, fmt, path, dump_meta(inst, f, opts)))
    out: dict[str, Any] = {"formulation": f.name, "format": fmt, "options": opts,
                           "build_s": build_s, "write_s": write_s,
                           "columns": len(colmap["columns"])}
    if stats:
        out.update(model_stats(model))
    return out
