"""Model files for file-reading solvers: write one for a request, map its solution back."""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pyomo.environ as pyo

from bendbench.ground.solution import Solution
from bendbench.models import get_formulation
from bendbench.models.common import make
from bendbench.models.writer import (
    active_objective,
    dump_meta,
    label,
    set_point,
    tighten_epigraphs,
    write_model,
)

from .base import SolveRequest

#: Key of the start's objective value among the start values (for solvers whose readers add
#: an objective variable, such as SCIP's ``nlobjvar`` for a nonlinear objective in .nl).
OBJECTIVE_KEY = "__objective__"


def build_model(req: SolveRequest) -> pyo.ConcreteModel:
    """The Pyomo model of the request (a fixed-jump formulation takes its jumps from
    ``req.start``)."""
    f = get_formulation(str(req.formulation))
    jumps = (Solution(req.instance.name, *req.start) if f.fixed_jumps and req.start is not None
             else None)
    return make(f, req.instance, req.options, jumps)


@dataclass
class Written:
    """A request's model written as a file.

    Attributes:
        path: the model file; colmap: its column map.
        start: the start's column values by name (auxiliaries at their tight values, the
            model's objective there under ``OBJECTIVE_KEY``), None without a start.
        build_s: build and write seconds.
        model: the Pyomo model written (for :meth:`objective_at`).
    """

    path: Path
    colmap: dict[str, Any]
    start: dict[str, float] | None
    build_s: float
    model: pyo.ConcreteModel

    def _set(self, values: dict[str, float]) -> dict[str, Any]:
        by_label = {label(v): v for v in self.model.component_data_objects(pyo.Var)}
        for name, x in values.items():
            if name in by_label:
                by_label[name].set_value(float(x), skip_validation=True)
        return by_label

    def objective_at(self, values: dict[str, float]) -> float:
        """The written model's objective at column values by name (Pyomo's evaluation): the
        value a solver's objective variable takes when it is tight."""
        self._set(values)
        return float(pyo.value(active_objective(self.model).expr))

    def tight(self, values: dict[str, float]) -> dict[str, float]:
        """``values`` with the epigraph columns (an .nl file's ``epi_k``) at their tight values,
        the terms at the point: a solver's incumbent whose epigraphs sit above their terms
        has the same point at a lower objective."""
        by_label = self._set(values)
        tighten_epigraphs(self.model)
        epi = getattr(self.model, "epi", None)
        return {name: (float(by_label[name].value) if name in by_label
                       and by_label[name].parent_component() is epi else x)
                for name, x in values.items()}


def write_for(req: SolveRequest, fmt: str, directory: str | Path,
              nl_form: str = "epigraph") -> Written:
    """Build and write the request's model as ``fmt`` into ``directory`` (:class:`Written`);
    an .nl file in ``nl_form`` (:func:`bendbench.models.common.write_model`)."""
    t = time.perf_counter()
    m = build_model(req)
    f = get_formulation(str(req.formulation))
    path = Path(directory) / f"model.{fmt}"
    colmap = write_model(m, f, fmt, path, dump_meta(req.instance, f, req.options), nl_form)
    start = None
    if req.start is not None:
        set_point(m, req.instance, *req.start)
        values = {label(v): v.value for v in m.component_data_objects(pyo.Var)}
        start = {c["name"]: (1.0 if c["kind"] == "constant" else values.get(c["name"]))
                 for c in colmap["columns"]}
        start = {k: float(v) for k, v in start.items() if v is not None}
        start[OBJECTIVE_KEY] = float(pyo.value(active_objective(m).expr))
    return Written(path, colmap, start, time.perf_counter() - t, m)
