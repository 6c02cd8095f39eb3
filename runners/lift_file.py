"""The project's own exact search as a solver of a collection's models: ``bendbench
bench-collection DIR --solvers lift``.

It takes a model whose optimum is min E_angle under the model's stroke rule (``miqp_gauge``
with ``upper_bound=auto``: exact under either rule, models/FORMULATIONS.md), and solves the
model's instance, not its file: the instance the model's sealed map names (the collection's
``instances/``), the rule of the map's options. :func:`~bendbench.algorithms.faceindex.
lift_bound` proves a bound of min E over the grid (branch and bound over face indices, each
search within the node limit, all within the time cap) against the model's start where the
collection gives one (the model's objective there, an upper value), and its best point is
handed back in the model's columns with its auxiliaries tight (the builder's
:meth:`~bendbench.models.export.Built.values_at`). As for every file solver, nothing is
believed: the caller checks the point against the model rebuilt from its map and scores it in
the model's objective; the bound (the larger of the search's and, under the first rule, the
fold bound's) is the search's claim, kept with its status (``optimal``
when it reaches the point's value within the gap, relative or ABS_GAP, else ``stopped``).
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from importlib.metadata import version as package_version
from pathlib import Path

import numpy as np

from bendbench.algorithms.faceindex import lift_bound
from bendbench.algorithms.foldbound import fold_bound
from bendbench.algorithms.singularities import without_holes
from bendbench.ground.colmap import find_instance, map_path, read
from bendbench.ground.energy import energy
from bendbench.ground.options import AUTO
from bendbench.models.common import FORMULATIONS, resolve_options
from bendbench.models.export import Built, build

from .file_answer import FileAnswer, FileLimits

#: The formulation the lift solver takes, and the option value that makes it exact.
LIFT_FORMULATION = "miqp_gauge"
#: The absolute gap below which a bound proves the point optimal (as solvers' epsilon).
ABS_GAP = 1e-9
#: The share of the time cap the searches take (the rest: building the model, its values).
SEARCH_SHARE = 0.8


def takes(row: Mapping[str, str]) -> bool:
    """Whether the lift solver takes a manifest row's model: ``miqp_gauge`` whose upper
    bound is ``auto`` (its optimum is min E_angle under its stroke rule)."""
    if row.get("formulation") != LIFT_FORMULATION:
        return False
    try:
        opts = json.loads(row.get("options") or "{}")
    except json.JSONDecodeError:
        return False
    return isinstance(opts, dict) and opts.get("upper_bound", AUTO) == AUTO


def _upper(built: Built, colmap: Mapping[str, object], start: dict[str, float] | None
           ) -> float | None:
    """The model's objective at the start (values by the vectorised builder's column names;
    it lies above min E whatever the start: it is only the searches' upper value), None
    without a start it can read."""
    if start is None or built.builder != "arrays" or "blocks" not in colmap:
        return None
    n = int(built.model.n_cols)
    if any(f"c{k}" not in start for k in range(n)):
        return None
    value = float(built.model.objective(np.array([start[f"c{k}"] for k in range(n)])))
    return value if math.isfinite(value) else None


def solve_lift(path: Path, names: list[str], limits: FileLimits,
               start: dict[str, float] | None) -> FileAnswer:
    """The lift search on the instance of model file ``path`` (its map beside it) within
    ``limits`` (nodes a search, seconds in all, the gap of ``optimal``), from the upper value
    of ``start``: the answer of the module doc."""
    version = f"bendbench lift {package_version('bendbench')}"
    colmap = read(path)
    f = FORMULATIONS.get(str(colmap["formulation"]))
    if f is None or f.name != LIFT_FORMULATION:
        return FileAnswer("error", f"the lift solver takes {LIFT_FORMULATION} only",
                          version=version)
    opts = resolve_options(f, dict(colmap["options"]))
    if opts.get("upper_bound") != AUTO:
        return FileAnswer("error", "the lift solver takes upper_bound=auto only (exact)",
                          version=version)
    rule = str(opts.get("strokes", "first"))
    inst = find_instance(colmap, map_path(path), None)
    if inst.n_strokes == 0 or not without_holes(inst):
        return FileAnswer("error", "the lift search needs a grid without holes, with strokes",
                          version=version)
    built = build(inst, f.name, dict(colmap["options"]),
                  builder="arrays" if "blocks" in colmap else "pyomo")
    zero = (np.zeros(inst.mask.shape), np.zeros(inst.mask.shape),
            np.zeros((inst.height, inst.width - 1), np.int64),
            np.zeros((inst.height - 1, inst.width), np.int64))
    upper = _upper(built, colmap, start)
    if upper is None:
        upper = energy(inst, *zero, strokes=rule).E_angle
    floor = fold_bound(inst).bound if rule == "first" else 0.0
    out = lift_bound(inst, upper, floor, SEARCH_SHARE * limits.seconds, strokes=rule,
                     node_limit=limits.nodes)
    bound = max(out.bound, floor)  # the fold bounds min E_angle too (the first rule)
    fig = out.figures
    closed = bool(fig.get("lift_complete")) and fig.get("classes_closed", 0) == fig.get(
        "classes", 0)
    nodes = int(fig.get("lift_nodes", 0)) + int(fig.get("classes_nodes", 0))
    if out.point is None:  # no point below the upper value: the bound alone
        return FileAnswer("stopped", "no point below the start's objective; the bound holds",
                          None, bound, None, nodes, version=version, hit_wall=not closed)
    _, vals = built.values_at(out.point)
    keep = set(names)
    values = {k: float(v) for k, v in vals.items() if k in keep and v is not None}
    value = energy(inst, *out.point, strokes=rule).E_angle
    status = "optimal" if bound >= value - limits.gap * abs(value) - ABS_GAP else "stopped"
    return FileAnswer(status, "the searches closed" if closed else "a search stayed open",
                      value, bound, values, nodes, version=version, hit_wall=not closed)

