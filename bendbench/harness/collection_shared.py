"""Points shared among a collection's sibling models: a point one model's solver found, checked
against every model of the same instance and formulation whose file of the same format has the
same columns (the variants that differ only in bounds or rows: tight or free jump bounds, the
paper's McCormick rows or the hull's) and re-scored in that model's own objective.

A variant whose feasible set holds another's (free jump bounds hold the tight ones) thus
gets the other's best points, and a solver's claim of optimality that such a point undercuts
is a contradiction the reference values list (:func:`bendbench.harness.collection_values.
reference`), as MIPLIB's maintainers check a claimed optimum against every known solution.
A shared point proves no bound: its answer's status is :data:`SHARED`.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from bendbench.ground.colmap import column_names, map_path
from bendbench.ground.errors import FormatError
from bendbench.ground.names import inside
from bendbench.harness.external import find_instance, map_jumps
from bendbench.harness.feasibility import check_point, load_map
from bendbench.harness.solution_files import read_solution_file

#: The status of an answer that is another model's point checked on this one.
SHARED = "shared"


def score_point(file: Path, colmap: dict[str, Any], values: dict[str, float] | None
                ) -> tuple[bool | None, float | None, str]:
    """Check column ``values`` against the model rebuilt from the map ``colmap`` of the model
    file ``file``: (feasible, the model's own objective there, the check's summary); (None,
    None, why) without values, (False, None, why) when they are not the model's columns."""
    if values is None:
        return None, None, "no point"
    try:
        mp = map_path(file)
        inst = find_instance(colmap, mp, None)
        check = check_point(inst, colmap, values, map_jumps(colmap, mp, inst))
    except FormatError as exc:  # a point that is not one of the model's columns
        return False, None, f"not checked: {exc}"
    return check.feasible, check.own_objective, check.summary()


def best_answer(answers: list[dict[str, Any]]) -> dict[str, Any] | None:
    """The answer of least re-scored objective among those with a feasible point on file
    (None: none has one)."""
    pts = [a for a in answers if a.get("feasible") and a.get("point_file")
           and a.get("objective_rescored") is not None]
    return min(pts, key=lambda a: float(a["objective_rescored"])) if pts else None


def _layout(colmap: dict[str, Any]) -> tuple[Any, ...]:
    """What makes two files' columns the same: their names in order, blocks and sequence."""
    return (tuple(column_names(colmap)), repr(colmap.get("blocks")),
            repr(colmap.get("sequence")), repr(colmap.get("columns")))


def shared_points(root: Path, by_name: dict[str, dict[str, dict[str, str]]],
                  answers: dict[str, list[dict[str, Any]]]) -> dict[str, list[dict[str, Any]]]:
    """By model name, the answers of status :data:`SHARED`: for each model whose solvers
    found a feasible point (``answers``, each checked already), its best point checked on every
    sibling (same instance and formulation, a file of the point's format with the same
    columns, ``by_name``: name -> format -> manifest row) and re-scored there; only the
    feasible ones, each naming the model and solver it came from."""
    best = {name: a for name, got in answers.items() if (a := best_answer(got)) is not None}
    groups: dict[tuple[str, str], list[str]] = {}
    for name, files in by_name.items():
        row = next(iter(files.values()), None)
        if row is not None:
            groups.setdefault((row["instance"], row["formulation"]), []).append(name)
    maps: dict[tuple[str, str], dict[str, Any] | None] = {}

    def colmap_of(name: str, fmt: str) -> dict[str, Any] | None:
        if (name, fmt) not in maps:
            row = by_name[name].get(fmt)
            try:
                maps[(name, fmt)] = None if row is None else load_map(
                    inside(root / "models", root / row["file"], "manifest.csv: file"))
            except FormatError:
                maps[(name, fmt)] = None
        return maps[(name, fmt)]

    out: dict[str, list[dict[str, Any]]] = {}
    for src, a in sorted(best.items()):
        row = next(iter(by_name.get(src, {}).values()), None)
        fmt = str(a.get("file_format"))
        own = colmap_of(src, fmt) if row is not None else None
        if own is None or row is None:
            continue
        values: dict[str, float] | None = None
        for name in groups.get((row["instance"], row["formulation"]), []):
            other = colmap_of(name, fmt) if name != src else None
            if other is None or _layout(other) != _layout(own):
                continue
            if values is None:
                values = read_solution_file(root / str(a["point_file"])).values
            file = inside(root / "models", root / by_name[name][fmt]["file"],
                          "manifest.csv: file")
            feasible, value, check = score_point(file, other, values)
            if feasible and value is not None:
                out.setdefault(name, []).append({
                    "name": name, "solver": f"{a['solver']} on {src}", "status": SHARED,
                    "file_format": fmt, "bound": None, "feasible": True,
                    "objective_rescored": value, "check": check,
                    "point_file": a["point_file"], "point_sha256": a.get("point_sha256")})
    return out
