"""The best-known store (``best.json``, ``bendbench.best/2``): per instance the best verified
E_angle and the best proven bound on min E_angle, with the records that gave them and a status
in the way MIPLIB labels its collection; per model (instance, formulation, options) the best
known value of that model's own objective.

Every kind of run merges into it through :func:`update_best`: bench cells, ``solve --record``,
the benchmarks' scripts (which write records) and imported external solutions (``bendbench
report`` merges every record file it reads).

Instances:

- ``E_angle``, ``found_by``: the least polished E_angle of a verified point (statuses
  optimal, feasible, objective_mismatch: the point was checked and re-scored) and its record;
- ``bound``, ``bound_by``: the greatest bound on min E_angle proven by a global solver whose
  claims held (optimal or feasible) that does not lie above ``E_angle``; a bound above it by
  more than the solver's tolerance (:func:`bound_tolerance`) contradicts a verified point, is
  never used and is listed in ``flags`` with its record;
- ``status``: ``certified`` when (E_angle - max(bound, 0)) / max(|E_angle|, 1e-6) <= 1e-4
  (E_angle is a sum of squares: 0 bounds it too), else ``open``; ``gap`` that ratio.

Models (key ``INSTANCE|FORMULATION|OPTIONS``, the formulation's options as sorted JSON): the
best known value of the model's objective (E_L1 for ``milp``, the relaxed objective for the
paper's McCormick, E_angle for the exact MIQP) from the solvers that ran that model: ``opt``
when a global solver proved it optimal, else ``best``; for a model whose objective is E_angle
exactly, a certified instance gives ``opt`` at its certified E_angle (tight jump bounds keep the
optimum, models/FORMULATIONS.md; :func:`model_reference`).

A ref names the record: ``method``, ``solver``, ``suite``, ``run_id``, ``cell``,
``git_commit``, ``finished_at``, ``total_s`` and the record ``file`` when known.
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from bendbench.ground.errors import FormatError
from bendbench.ground.jsonio import is_number, load_json, write_json
from bendbench.harness.records import POINTS, VERIFIED
from bendbench.models.common import FORMULATIONS, resolve_options

BEST_FORMAT = "bendbench.best/2"
#: Earlier files this module reads (and rewrites in the current format).
READS = (BEST_FORMAT, "bendbench.best/1")
#: Relative gap (to max(|E|, GAP_FLOOR)) within which a bound certifies a point.
CERTIFY_GAP = 1e-4
GAP_FLOOR = 1e-6
#: A point improves on the best known only by more than this (relative to max(1, |E|)): the
#: same field re-scored by another run differs in the last bits and keeps its first finder.
TIE = 1e-12
#: A bound may exceed a verified point by a solver's objective tolerance: absolute, plus this
#: much relative (the verification's own, bendbench.harness.verify).
BOUND_ATOL, BOUND_RTOL = 1e-5, 1e-5


def relative_gap(e: float, b: float) -> float:
    """(e - max(b, 0)) / max(|e|, 1e-6): how far a bound leaves a point from proven optimal."""
    return (e - max(b, 0.0)) / max(abs(e), GAP_FLOOR)


def bound_tolerance(e: float, rec: Mapping[str, Any] | None = None) -> float:
    """How far above a verified E_angle ``e`` a proven bound may lie before it contradicts the
    point: the record's absolute objective tolerance (per term, as verified) or BOUND_ATOL,
    plus BOUND_RTOL relative."""
    tol = (rec or {}).get("tolerances") or {}
    return float(tol.get("objective_abs", BOUND_ATOL)) + BOUND_RTOL * abs(e)


def ref(r: Mapping[str, Any], file: str | None = None) -> dict[str, Any]:
    """The provenance of a record, as best.json stores it."""
    out = {k: r.get(k) for k in ("method", "solver", "suite", "run_id", "cell", "git_commit",
                                 "finished_at", "total_s")}
    if file:
        out["file"] = file
    return out


def model_key(instance: str, formulation: str, options: Mapping[str, Any]) -> str:
    """``INSTANCE|FORMULATION|OPTIONS``: the formulation's options resolved, sorted JSON."""
    f = FORMULATIONS[formulation]
    opts = dict(resolve_options(f, {k: v for k, v in options.items() if k in f.options}))
    return f"{instance}|{formulation}|{json.dumps(opts, sort_keys=True)}"


def load_best(path: str | os.PathLike[str] | None) -> dict[str, Any]:
    """A best-known file (an empty store for None or a missing file); an unknown format is a
    FormatError."""
    if path is None or not Path(path).exists():
        return {"format": BEST_FORMAT, "instances": {}, "models": {}}
    obj = load_json(path)
    if not isinstance(obj, dict) or obj.get("format") not in READS:
        raise FormatError(f"not one of {', '.join(READS)}", "format", str(path))
    _check_store(obj, str(path))
    best = {"format": BEST_FORMAT, "instances": dict(obj.get("instances") or {}),
            "models": dict(obj.get("models") or {})}
    for entry in best["instances"].values():  # statuses as this version decides them
        _settle(entry)
    return best


#: Numeric fields of an instance entry (finite or null) and of a model entry.
_ENTRY_NUMBERS = ("free_pixels", "E_angle", "bound", "bound_tolerance", "gap")


def _check_store(obj: Mapping[str, Any], path: str) -> None:
    """The shape :func:`merge` relies on: objects of objects, finite numbers, flags with a
    bound, model statuses ``opt`` or ``best``; anything else is a FormatError."""
    def number(v: object, where: str, null: bool = True) -> None:
        if (v is None and null) or is_number(v):
            return
        raise FormatError("must be a finite number" + (" or null" if null else ""), where, path)

    for part in ("instances", "models"):
        table = obj.get(part, {})
        if table is None:
            continue
        if not isinstance(table, dict):
            raise FormatError("must be an object", part, path)
        for name, entry in table.items():
            where = f"{part}.{name}"
            if not isinstance(entry, dict):
                raise FormatError("must be an object", where, path)
            if part == "models":
                number(entry.get("objective"), f"{where}.objective", null=False)
                if entry.get("status") not in ("opt", "best"):
                    raise FormatError("must be 'opt' or 'best'", f"{where}.status", path)
                continue
            for k in _ENTRY_NUMBERS:
                number(entry.get(k), f"{where}.{k}")
            flags = entry.get("flags", [])
            if not isinstance(flags, list) or not all(
                    isinstance(f, dict) and is_number(f.get("bound")) for f in flags):
                raise FormatError("must be a list of objects with a finite bound",
                                  f"{where}.flags", path)
            if "candidates" in entry:
                raise FormatError("is not a stored field", f"{where}.candidates", path)


def merge(best: dict[str, Any], recs: list[dict[str, Any]], file: str | None = None
          ) -> dict[str, Any]:
    """Merge records into ``best`` (in place, and returned): better points and bounds replace
    the stored ones with their provenance; statuses and flags are recomputed."""
    table, models = best["instances"], best["models"]
    for r in recs:
        name = r.get("instance")
        if not name:
            continue
        st = r.get("status")
        e = r.get("E_angle")
        if st in POINTS and e is not None:
            entry = table.setdefault(name, {"free_pixels": r.get("free_pixels")})
            old = entry.get("E_angle")
            if old is None or e < old - TIE * max(1.0, abs(old)):  # a tie keeps its finder
                entry["E_angle"] = e
                entry["found_by"] = ref(r, file)
        if st in VERIFIED and r.get("bound") is not None and r.get("bound_of") == "min E_angle":
            entry = table.setdefault(name, {"free_pixels": r.get("free_pixels")})
            entry.setdefault("candidates", []).append(
                {"bound": float(r["bound"]), "by": ref(r, file),
                 "tolerance": bound_tolerance(float(e if e is not None else r["bound"]), r)})
        _merge_model(models, r, file)
    for entry in table.values():
        _settle(entry)
    best["instances"] = dict(sorted(table.items()))
    best["models"] = dict(sorted(models.items()))
    return best


def model_reference(best: Mapping[str, Any], instance: str, formulation: str,
                    options: Mapping[str, Any]) -> tuple[float | None, str]:
    """The best known value of a model's objective and its status, ``.solu``-style:
    (value, ``opt``) when it is proven, (value, ``best``) when a solver found it, (None,
    ``unknown``) when nothing ran. A model whose objective is E_angle exactly (no relaxation,
    jumps free to move) takes its instance's certified E_angle as ``opt``."""
    f = FORMULATIONS[formulation]
    m = (best.get("models") or {}).get(model_key(instance, formulation, options))
    inst = (best.get("instances") or {}).get(instance, {})
    opts = resolve_options(f, {k: v for k, v in options.items() if k in f.options})
    exact = (f.energy_of_objective(opts) == "E_angle" and not f.is_relaxation(opts)
             and not f.fixed_jumps)
    if exact and inst.get("status") == "certified":
        return float(inst["E_angle"]), "opt"
    if m is not None:
        return float(m["objective"]), str(m["status"])
    return None, "unknown"


def _merge_model(models: dict[str, Any], r: Mapping[str, Any], file: str | None) -> None:
    """A solver's objective at its verified point, as a value of the model it solved."""
    form = r.get("formulation")
    if form not in FORMULATIONS or r.get("status") not in VERIFIED \
            or r.get("objective") is None or FORMULATIONS[form].fixed_jumps:
        return
    key = model_key(str(r["instance"]), str(form), r.get("options") or {})
    proven = r.get("status") == "optimal" and r.get("bound_of") is not None
    value = float(r["objective"])
    old = models.get(key)
    better = old is None or (proven and old["status"] != "opt") or (
        proven == (old["status"] == "opt") and value < old["objective"])
    if better:
        opts = json.loads(key.split("|", 2)[2])
        models[key] = {"instance": r["instance"], "formulation": form, "options": opts,
                       "objective": value, "status": "opt" if proven else "best",
                       "by": ref(r, file)}


def _settle(entry: dict[str, Any]) -> None:
    """The entry's bound, status, gap and flags from its point and every bound it has."""
    e = entry.get("E_angle")
    cands = entry.pop("candidates", [])
    if entry.get("bound") is not None:
        cands.append({"bound": entry["bound"], "by": entry.get("bound_by"),
                      "tolerance": entry.get("bound_tolerance",
                                             bound_tolerance(float(e or 0.0)))})
    flags = list(entry.get("flags", []))  # a flagged bound stays flagged: E_angle only drops
    valid = []
    for c in cands:
        if e is not None and c["bound"] > e + c["tolerance"]:
            flags.append({"kind": "bound above a point", "bound": c["bound"], "by": c["by"],
                          "E_angle": e, "excess": c["bound"] - e})
        else:
            valid.append(c)
    best = max(valid, key=lambda c: c["bound"], default=None)
    for k in ("bound", "bound_by", "bound_tolerance", "gap"):
        entry.pop(k, None)
    if best is not None:
        entry.update(bound=best["bound"], bound_by=best["by"],
                     bound_tolerance=best["tolerance"])
    if flags:
        seen, unique = set(), []
        for f in flags:
            k = (f["bound"], json.dumps(f["by"], sort_keys=True))
            if k not in seen:
                seen.add(k)
                unique.append(f)
        entry["flags"] = unique
    else:
        entry.pop("flags", None)
    if e is not None and best is not None:
        entry["gap"] = relative_gap(e, best["bound"])
    entry["status"] = ("certified" if e is not None and best is not None
                       and entry["gap"] <= CERTIFY_GAP else "open")


def update_best(path: str | os.PathLike[str], recs: list[dict[str, Any]],
                file: str | None = None) -> dict[str, Any]:
    """Merge ``recs`` (from the record file ``file``, if known) into the best-known file at
    ``path`` and rewrite it atomically; return its contents."""
    best = merge(load_best(path), recs, file)
    write_json(path, best)
    return best
