"""A collection's reference values from evidence: the export's values of every model kept
apart from what bench-collection writes (:func:`export_values`), and one model's value, bound
and status from them and its solvers' answers (:func:`reference`, :func:`proves`); see
:mod:`bendbench.harness.collection_bench`."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from bendbench.ground.errors import FormatError
from bendbench.ground.jsonio import load_json, sha256_of, write_json
from bendbench.harness.gaps import CERTIFY_GAP, max_bound_tolerance

#: The export's values of every model, saved from the manifest the export wrote
#: (:func:`export_values`).
EXPORT_VALUES = Path("bench") / "export_values.json"
EXPORT_VALUES_FORMAT = "bendbench.collection-export-values/1"
EXPORT_FIELDS = ("model_objective", "model_status", "model_bound")
#: The status of an answer that carries a bound proven on an exact twin of the model, one of
#: the same optimum (:func:`bendbench.harness.collection_twins.twin_bounds`).
TWIN_BOUND = "twin bound"
#: The statuses of a solve whose bound is proven: optimal, or stopped by a limit.
SOLVED = frozenset({"optimal", "stopped"})
#: The statuses of an answer whose bound is proven: a solve's on the model, or a twin's.
PROVING = SOLVED | {TWIN_BOUND}


@dataclass
class Reference:
    """A model's reference value from evidence: ``value`` (the least verified objective) with
    ``status`` ``opt``/``best``/``unknown``, ``bound`` (the greatest uncontradicted proven
    bound), where they come from, and the best point's answer (None: the export's value)."""

    value: float | None = None
    status: str = "unknown"
    bound: float | None = None
    point: dict[str, Any] | None = None
    contradictions: list[str] = field(default_factory=list)


def number(text: str) -> float | None:
    """A manifest field as a finite float (None: empty, not a number, or not finite)."""
    try:
        x = float(text)
    except ValueError:
        return None
    return x if x == x and abs(x) != float("inf") else None


def export_values(root: Path, rows: list[dict[str, str]]) -> dict[str, dict[str, str]]:
    """The collection's values at export time by model name (:data:`EXPORT_FIELDS`): read
    from :data:`EXPORT_VALUES` while ``manifest.csv`` is the one bench-collection last wrote
    (its sha256 saved there), else taken from the manifest's ``rows`` (the export wrote it) and
    saved. A saved file that is unreadable or of another form counts as absent."""
    path, digest = root / EXPORT_VALUES, sha256_of(root / "manifest.csv")
    saved = None
    if path.is_file():
        try:
            saved = load_json(path)
        except FormatError:
            saved = None
    if isinstance(saved, dict) and saved.get("format") == EXPORT_VALUES_FORMAT \
            and saved.get("written_sha256") == digest and isinstance(saved.get("models"), dict):
        models = saved["models"]
        if all(isinstance(r.get("name"), str) and isinstance(models.get(r["name"]), dict)
               and all(isinstance(models[r["name"]].get(k), str) for k in EXPORT_FIELDS)
               for r in rows):
            return {r["name"]: {k: models[r["name"]][k] for k in EXPORT_FIELDS} for r in rows}
    values = {r["name"]: {k: r[k] for k in EXPORT_FIELDS} for r in rows}
    save_export_values(root, values, None)
    return values


def save_export_values(root: Path, values: dict[str, dict[str, str]],
                       written_sha256: str | None) -> None:
    """The export's ``values`` into :data:`EXPORT_VALUES`, with the digest of the manifest
    bench-collection is about to write (None: the manifest there is the export's)."""
    (root / EXPORT_VALUES).parent.mkdir(parents=True, exist_ok=True)
    write_json(root / EXPORT_VALUES, {"format": EXPORT_VALUES_FORMAT,
                                      "written_sha256": written_sha256, "models": values})


def reference(row: dict[str, str], answers: list[dict[str, Any]],
              export: dict[str, str] | None = None) -> Reference:
    """The reference value of one model (see the module doc) from the export's values
    (``export``; default: its manifest ``row``'s) and the answers of the solvers that ran on
    its files, its siblings' and its twins' (a twin's bound is one proven on another exact
    model of the same optimum). A bound of an answer marked ``distrusted`` (its solver's
    claims were seen undercut: :data:`bendbench.runners.model_files.DISTRUSTED`) is listed
    when a point contradicts it and otherwise not used."""
    ref = Reference()
    export = export if export is not None else row
    old_value, old_status = number(export["model_objective"]), export["model_status"]
    if old_value is not None and old_status in ("opt", "best"):
        ref.value = old_value
    for a in answers:
        v = a.get("objective_rescored")
        if a.get("feasible") and v is not None and (ref.value is None or v < ref.value):
            ref.value, ref.point = float(v), a
    bounds = [(b, "export", True) for b in (number(export["model_bound"]),) if b is not None]
    if old_value is not None and old_status == "opt":
        bounds.append((old_value, "export", True))
    bounds += [(float(a["bound"]), str(a["solver"]), not a.get("distrusted")) for a in answers
               if a.get("status") in PROVING and a.get("bound") is not None]
    tol = max_bound_tolerance(abs(ref.value or 0.0), number(row["free_pixels"]))
    for b, by, used in sorted(bounds, key=lambda x: -x[0]):
        if ref.value is not None and b > ref.value + tol:
            ref.contradictions.append(f"{row['name']}: {by}'s bound {b!r} lies above the "
                                      f"verified value {ref.value!r}")
            continue
        if used and (ref.bound is None or b > ref.bound):
            ref.bound = min(b, ref.value) if ref.value is not None else b
    if ref.value is not None:
        ref.status = "opt" if ref.bound is not None and proves(ref.value, ref.bound) else "best"
    return ref


def proves(value: float, bound: float) -> bool:
    """Whether a proven ``bound`` makes ``value`` the optimum for the ``.solu``: it lies within
    CERTIFY_GAP * max(1, |value|) below it (relative from 1 up, absolute below: a solver
    proves its bound up to its feasibility tolerances, and a model whose optimum is near 0 has
    no meaningful relative gap)."""
    return value - bound <= CERTIFY_GAP * max(1.0, abs(value))
