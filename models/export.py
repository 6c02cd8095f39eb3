"""Build a formulation once and write it to .nl / .mps / .lp with its column map and
statistics, through Pyomo's writers or the vectorised builder and HiGHS's writer: what
``bendbench export`` and ``bendbench export-collection`` both use."""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pyomo.environ as pyo

from bendbench.ground.colmap import seal_gzipped
from bendbench.ground.errors import FormatError
from bendbench.ground.instance import Instance
from bendbench.ground.jsonio import gzip_in_place
from bendbench.ground.solution import Solution

from . import arrays, arrays_point, handover, nlfile
from .common import Formulation, get_formulation, make, no_solution_for, resolve_options
from .writer import (
    CONSTANT_COLUMN,
    active_objective,
    dump_meta,
    epigraph_counts,
    label,
    model_stats,
    refusal,
    set_point,
    timed,
)
from .writer import write_model as _write_model

#: The builders ``export`` can use: Pyomo (every formulation and format) or the vectorised
#: builder (its formulations, every format).
BUILDERS = ("pyomo", "arrays")
#: The counts of a written model the collection's manifest states.
COUNTS = ("continuous", "binary", "integer", "constraints", "nonzeros")


def arrays_refusal(fmt: str, f: Formulation | None = None) -> str | None:
    """Why the vectorised builder cannot write ``fmt`` (of formulation ``f``; None when it
    can)."""
    have = arrays.FILE_FORMATS if f is None else tuple(
        k for k in f.arrays_formats if k in arrays.FILE_FORMATS)
    if fmt in have:
        return None
    return (f"the vectorised builder writes {', '.join(have)}"
            + (f" of {f.name}" if f is not None else "") + f"; .{fmt} comes from Pyomo")


@dataclass
class Built:
    """A formulation of an instance built once by one builder, to be written in any format
    that holds it.

    Attributes:
        inst, f, options, jumps: the instance, the formulation, its resolved options and the
            jumps of a fixed-jump model (None otherwise).
        builder: ``pyomo`` or ``arrays``.
        model: the Pyomo model or the :class:`~bendbench.models.arrays.ArrayModel`.
        build_s: wall seconds of the build.
        highs: the vectorised model handed to HiGHS, made for its first .mps or .lp file and
            kept for the other.
    """

    inst: Instance
    f: Formulation
    options: dict[str, Any]
    jumps: Solution | None
    builder: str
    model: Any
    build_s: float
    highs: Any = field(default=None, repr=False, compare=False)

    def refusal(self, fmt: str) -> str | None:
        """Why ``fmt`` cannot hold this model (None when it can)."""
        why = refusal(self.f, fmt)
        if why is None and self.builder == "arrays":
            why = arrays_refusal(fmt, self.f)
        return why

    def write(self, fmt: str, path: str | os.PathLike[str],
              meta: dict[str, Any] | None = None, nl_form: str = "epigraph",
              gzip_file: bool = False) -> dict[str, Any]:
        """Write the model as ``fmt`` to ``path`` (gzipped into ``PATH.gz`` when
        ``gzip_file``, no plain file left) with its sealed column map (``meta``: the map's
        further fields); return the map."""
        why = self.refusal(fmt)
        if why:
            raise FormatError(f"formulation {self.f.name} cannot be written as .{fmt}: {why}",
                              "--format")
        if self.builder == "arrays":
            if fmt != "nl" and self.highs is None:
                self.highs = handover.to_highs(self.model, linear_rows=True)
            return handover.write(self.model, self.inst, fmt, path, meta, nl_form, gzip_file,
                                  self.highs)
        colmap = _write_model(self.model, self.f, fmt, path,
                              {**dump_meta(self.inst, self.f, self.options), **(meta or {})},
                              nl_form)
        return seal_gzipped(colmap, gzip_in_place(path)) if gzip_file else colmap

    def stats(self) -> dict[str, int]:
        """The model's counts (:func:`~bendbench.models.writer.model_stats`)."""
        return self.model.stats() if self.builder == "arrays" else model_stats(self.model)

    def counts(self, colmap: dict[str, Any], stats: dict[str, int]) -> dict[str, int]:
        """The counts of the file behind ``colmap`` as a solver reads them, from the model's
        ``stats``: an .nl file in the epigraph form has a column and a row per epigraph more;
        the vectorised builder's .lp a column for an objective constant (fixed by its bounds);
        Pyomo's .mps and .lp files hold an objective's constant as a column fixed at 1
        (``ONE_VAR_CONSTANT``, listed in the map), which the .mps fixes by a row of its own
        and the .lp by its bounds (its row written only when the model has no other)."""
        out = {k: stats[k] for k in COUNTS}
        if self.builder != "pyomo":
            if any(b.get("kind") == "constant" for b in colmap.get("blocks", ())):
                out["continuous"] += 1  # an .lp file's objective constant, fixed in the bounds
            if colmap.get("file_format") == "nl" and colmap.get("objective_form") == "epigraph":
                lay = nlfile.layout(self.model, "epigraph")
                out["continuous"] += lay.epigraphs
                out["constraints"] += lay.epigraphs
                out["nonzeros"] += int(lay.pattern.nnz) + lay.epigraphs
            return out
        if colmap.get("objective_form") == "epigraph":
            for k, v in epigraph_counts(self.model).items():
                out[k] += v
        if any(c.get("kind") == "constant" for c in colmap.get("columns", ())):
            out["continuous"] += 1
            if colmap.get("file_format") == "mps" or stats["constraints"] == 0:
                out["constraints"] += 1
                out["nonzeros"] += 1
        return out

    def values_at(self, point: tuple[Any, ...]) -> tuple[float, dict[str, float | None]]:
        """The model's objective and its columns' values by file name at ``point`` (alpha,
        beta, jumps) with its auxiliaries tight: ``c0, c1, ...`` for the vectorised builder,
        its .nl file's epigraph columns (``c{N+k}``) at their squares; Pyomo's labels, with the
        LP writer's objective-constant column at 1 (None: a variable without a value)."""
        if self.builder == "arrays":
            x = arrays_point.tight_point(self.inst, self.model, *point)
            xe = nlfile.values(self.model, nlfile.layout(self.model, "epigraph"), x)
            values = dict(zip([f"c{k}" for k in range(xe.size)],
                              np.asarray(xe, dtype=float).tolist(), strict=True))
            values[CONSTANT_COLUMN] = 1.0  # an .lp file's objective constant
            return self.model.objective(x), values
        set_point(self.model, self.inst, *point)
        values = {label(v): v.value for v in self.model.component_data_objects(pyo.Var)}
        values[CONSTANT_COLUMN] = 1.0
        return float(pyo.value(active_objective(self.model))), values


def build(inst: Instance, formulation: str, options: dict[str, Any] | None = None,
          solution: Solution | None = None, builder: str = "pyomo") -> Built:
    """Formulation ``formulation`` of ``inst`` built by ``builder`` (options resolved; the
    jumps of a fixed-jump formulation from ``solution``)."""
    f = get_formulation(formulation)
    opts = resolve_options(f, dict(options or {}))
    if builder not in BUILDERS:
        raise FormatError(f"must be one of {', '.join(BUILDERS)}", "--builder")
    if solution is not None and not f.fixed_jumps:
        raise FormatError(no_solution_for(f), "--solution")
    if builder == "arrays":
        model, build_s = timed(lambda: arrays.build(inst, f.name, solution, opts))
    else:
        model, build_s = timed(lambda: make(f, inst, opts, solution))
    return Built(inst, f, dict(opts), solution, builder, model, build_s)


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
    if builder == "arrays" and arrays_refusal(fmt, f):
        raise FormatError(str(arrays_refusal(fmt, f)), "--format")
    b = build(inst, f.name, opts, solution, builder)
    colmap, write_s = timed(lambda: b.write(fmt, path, nl_form=nl_form))
    columns = b.model.n_cols if builder == "arrays" else len(colmap["columns"])
    return {"formulation": f.name, "format": fmt, "options": opts, "builder": builder,
            "build_s": b.build_s, "write_s": write_s, "columns": columns,
            **(b.stats() if stats else {})}
