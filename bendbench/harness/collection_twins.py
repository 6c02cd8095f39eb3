"""Points and bounds shared among a collection's models of one instance whose objectives name
one energy (models/FORMULATIONS.md, "The models"): its twins.

Every jump model of an instance whose objective names energy E (E_angle, E_mixed or E_L1)
holds each grid point (alpha, beta, jumps) whose jumps its bounds allow, its auxiliaries at
their tight values, and its objective there is E under its stroke rule; a relaxation's is
never above it. So the best point an exact model's solver found is, mapped through the grid
(:meth:`bendbench.models.export.Built.values_at`), a point of each other model of that
energy, checked against that model rebuilt from its map and re-scored in its own objective
(:func:`twin_points`): ``strokes=either`` models thus get the points of ``strokes=first``
ones (the either energy is never above the first at a point), ``miqp_gauge`` those of
``miqp_exact``, ``minlp_l1`` those of ``milp``, and the other way round. The points go to
the models of the instance's other energies too, scored in theirs: a field optimal for
E_either may be the best known of E_mixed or E_L1 under that rule.

An exact model (:func:`energy_class`: no relaxation, free jumps, a ``miqp_gauge`` whose
``upper_bound`` is ``auto``) has the optimum min E over the grid under its stroke rule, the
same for every exact model of that energy and rule (the facts the formulations' tests
prove: hull McCormick, the bounded jumps, the gauge). A bound one of them proves is
therefore a bound of each of the others (:func:`twin_bounds`), and a point of one that
undercuts another's claimed optimum is a contradiction the reference values list.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from bendbench.ground.colmap import column_names, map_path, point_from_columns
from bendbench.ground.energy import energy
from bendbench.ground.errors import FormatError
from bendbench.ground.names import inside
from bendbench.ground.options import AUTO
from bendbench.harness.collection_shared import best_answer
from bendbench.harness.collection_sols import write_miplib_sol
from bendbench.harness.collection_values import SOLVED, TWIN_BOUND
from bendbench.harness.external import find_instance
from bendbench.harness.feasibility import check_point, load_map
from bendbench.harness.solution_files import read_solution_file
from bendbench.models.common import FORMULATIONS, resolve_options
from bendbench.models.export import build

#: The status of an answer that is a twin model's point checked on this one.
TWIN_POINT = "twin point"
#: Where the twins' points are written inside the collection folder.
TWIN_POINTS = Path("bench") / "twins"


def energy_class(row: dict[str, str]) -> tuple[str, str, bool] | None:
    """(the energy the model's objective names, its stroke rule, whether it is exact: its
    optimum is that energy's minimum) of a manifest row; None for a fixed-jump model or a
    formulation this code does not know."""
    f = FORMULATIONS.get(row["formulation"])
    if f is None or f.fixed_jumps:
        return None
    try:
        opts = resolve_options(f, json.loads(row["options"]))
    except (ValueError, FormatError):
        return None
    exact = not f.is_relaxation(opts) and (
        f.bound_valid_below is None or opts.get(f.bound_valid_below) == AUTO)
    return f.energy_of_objective(opts), str(opts.get("strokes", "first")), exact


def _grid_point(file: Path, colmap: dict[str, Any], values: dict[str, float]
                ) -> tuple[Any, tuple[np.ndarray, ...]] | None:
    """(the instance, its grid point alpha, beta, p_right, p_up in the box with integer
    jumps) of checked column ``values`` of the model file ``file``; None when they are not a
    feasible point of it."""
    try:
        inst = find_instance(colmap, map_path(file), None)
        check = check_point(inst, colmap, values)
    except FormatError:
        return None
    if not check.feasible:
        return None
    f = FORMULATIONS[str(colmap["formulation"])]
    a, b, pr, pu = check.point if check.point is not None else point_from_columns(
        inst, colmap, values, None, f.gauge_free)
    return inst, (a, b, np.rint(pr).astype(np.int64), np.rint(pu).astype(np.int64))


def _classes(by_name: dict[str, dict[str, dict[str, str]]]
             ) -> dict[str, tuple[str, str, str, bool]]:
    """By model name, (its instance, and :func:`energy_class`'s energy, stroke rule, exact)
    of every model that has a class."""
    out = {}
    for name, files in by_name.items():
        row = next(iter(files.values()), None)
        cls = energy_class(row) if row is not None else None
        if row is not None and cls is not None:
            out[name] = (row["instance"], *cls)
    return out


def twin_points(root: Path, by_name: dict[str, dict[str, dict[str, str]]],
                answers: dict[str, list[dict[str, Any]]],
                value_of: Callable[[str], float | None]) -> dict[str, list[dict[str, Any]]]:
    """By model name, the answers of status :data:`TWIN_POINT`: for each instance, the best
    point of its exact models of each energy under each stroke rule (``answers``, each
    checked), scored in the energy and rule of every jump model of the instance (each holds
    every grid point its jump bounds allow: a field optimal for one energy may be the best
    known of another), the least mapped into each model whose best known value
    (``value_of``) it would lower by more than 1e-9 relative, checked there, re-scored, and
    written as MIPLIB's ``.sol`` under :data:`TWIN_POINTS` (every column of every format of
    the model, so that each of its files can get it)."""
    classes = _classes(by_name)
    groups: dict[str, list[str]] = {}
    for name, (inst_name, _, _, _) in classes.items():
        groups.setdefault(inst_name, []).append(name)
    out: dict[str, list[dict[str, Any]]] = {}
    for _, names in sorted(groups.items()):
        sources = []  # the best answer of the instance's exact models of each energy and rule
        for kind in sorted({classes[n][1] for n in names}):
            for rule in ("first", "either"):
                pts = [(n, a) for n in names if classes[n][1:] == (kind, rule, True)
                       for a in [best_answer(answers.get(n, []))] if a is not None]
                if pts:
                    sources.append(min(pts, key=lambda x: float(x[1]["objective_rescored"])))
        grid = []
        for src, a in sources:
            row = by_name[src].get(str(a["file_format"]))
            if row is None:
                continue
            file = inside(root / "models", root / row["file"], "manifest.csv: file")
            values = read_solution_file(root / str(a["point_file"])).values or {}
            got = _grid_point(file, load_map(file), values)
            if got is not None:
                grid.append((src, a, *got))
        for name in names:
            kind, rule = classes[name][1:3]
            scored = [(float(getattr(energy(inst, *pt, strokes=rule), kind)), src, a, pt)
                      for src, a, inst, pt in grid if src != name]
            if not scored:
                continue
            e, src, a, pt = min(scored, key=lambda x: x[0])
            now = value_of(name)
            if now is not None and not e < now - 1e-9 * max(1.0, abs(now)):
                continue
            shared = _share(root, by_name[name], name, pt, f"{a['solver']} on {src}")
            if shared is not None:
                out.setdefault(name, []).append(shared)
    return out


def _share(root: Path, files: dict[str, dict[str, str]], name: str,
           point: tuple[np.ndarray, ...], solver: str) -> dict[str, Any] | None:
    """The grid ``point`` in model ``name``'s columns (its first file's builder), checked and
    scored there and written under :data:`TWIN_POINTS`; the answer, or None where it is not
    a feasible point of the model (jumps outside its bounds)."""
    fmt, row = next(iter(files.items()))
    file = inside(root / "models", root / row["file"], "manifest.csv: file")
    colmap = load_map(file)
    inst = find_instance(colmap, map_path(file), None)
    built = build(inst, str(colmap["formulation"]), dict(colmap["options"]),
                  builder="arrays" if "blocks" in colmap else "pyomo")
    _, values = built.values_at(point)
    if any(v is None for v in values.values()):
        return None
    full = {k: float(v) for k, v in values.items()}
    mine = {n: full[n] for n in column_names(colmap) if n in full}
    try:
        check = check_point(inst, colmap, mine)
    except FormatError:
        return None
    if not check.feasible:
        return None
    value = check.own_objective
    p = root / TWIN_POINTS / f"{name}.sol"
    p.parent.mkdir(parents=True, exist_ok=True)
    digest = write_miplib_sol(p, value, full)
    return {"name": name, "solver": solver, "status": TWIN_POINT, "file_format": fmt,
            "bound": None, "feasible": True, "objective_rescored": value,
            "check": check.summary(), "point_file": p.relative_to(root).as_posix(),
            "point_sha256": digest}


def twin_bounds(by_name: dict[str, dict[str, dict[str, str]]],
                answers: dict[str, list[dict[str, Any]]]) -> dict[str, list[dict[str, Any]]]:
    """By exact model name, the answers of status :data:`TWIN_BOUND`: every bound a solver's
    status proved (optimal, or stopped by a limit) on another exact model of the same
    instance, energy and stroke rule, naming the model and solver it came from, marked
    ``distrusted`` as its source is."""
    groups: dict[tuple[str, str, str], list[str]] = {}
    for name, (inst_name, kind, rule, exact) in _classes(by_name).items():
        if exact:
            groups.setdefault((inst_name, kind, rule), []).append(name)
    out: dict[str, list[dict[str, Any]]] = {}
    for names in groups.values():
        for src in names:
            for a in answers.get(src, []):
                if a.get("status") not in SOLVED or a.get("bound") is None:
                    continue
                for name in names:
                    if name != src:
                        out.setdefault(name, []).append({
                            "name": name, "solver": f"{a['solver']} on {src}",
                            "status": TWIN_BOUND, "bound": float(a["bound"]),
                            "distrusted": bool(a.get("distrusted")), "feasible": None,
                            "objective_rescored": None, "point_file": None})
    return out
