"""The checks of what the best-known store reads back: a store's fields and each entry's
numbers, provenance and bounds (a bound credited to anyone but an exact runner or the project's
bound producer proves nothing), and a record's numbers before they are merged. A file that
fails is a FormatError naming the entry or the cell.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from bendbench.ground.errors import FormatError, shorten
from bendbench.ground.jsonio import is_number
from bendbench.harness.gaps import (
    TRIVIAL_BOUND_BY,
    max_bound_tolerance,
)
from bendbench.harness.records import POINTS, VERIFIED
from bendbench.models.common import FORMULATIONS
from bendbench.runners.base import RUNNERS, Kind

#: Who may prove a bound on min E_angle: a registered runner of the exact kind, or the
#: project's own bound producer (``bendbench bound``); a record naming anyone else proves
#: nothing, whatever it says.
BOUND_PRODUCER = "bound"


def proves_bounds(solver: Any) -> bool:
    """Whether records of ``solver`` may carry a bound on min E_angle (capabilities as data:
    the runner's declared kind)."""
    runner = RUNNERS.get(str(solver))
    return solver == BOUND_PRODUCER or (runner is not None and runner.kind is Kind.EXACT)


#: The stroke rule of the energy the instance entries score (the seed's (5)).
SEED_RULE = "first"


def record_rule(r: Mapping[str, Any]) -> str:
    """The stroke rule of the energy a record's E_angle was scored with."""
    rule = r.get("stroke_rule") or (r.get("options") or {}).get("strokes") or SEED_RULE
    return str(rule)


def proves_e_angle_bound(r: Mapping[str, Any]) -> bool:
    """Whether record ``r`` proves its ``bound`` on min E_angle (the seed's stroke rule): a
    prover's (:func:`proves_bounds`) with a status that proves a bound (optimal, or stopped by
    a limit: ``feasible``) and a bound of ``min E_angle``. What merging a record into a store
    and tracing a stored bound back to its record (harness/proofs) both ask."""
    return (record_rule(r) == SEED_RULE and r.get("status") in VERIFIED
            and is_number(r.get("bound")) and r.get("bound_of") == "min E_angle"
            and proves_bounds(r.get("solver")))


def states_model_value(r: Mapping[str, Any]) -> bool:
    """Whether record ``r``'s objective is a value of the model it solved: a verified point of
    a registered formulation with free jumps, and for an import a model file that was written
    again from its map and compared (``model_regenerated`` not false: otherwise the map's
    formulation and options are only its own word)."""
    form = r.get("formulation")
    return (form in FORMULATIONS and r.get("status") in VERIFIED
            and r.get("objective") is not None and not FORMULATIONS[form].fixed_jumps
            and r.get("model_regenerated") is not False)


def proves_model_value(r: Mapping[str, Any]) -> bool:
    """Whether record ``r`` proves its model value optimal (optimal, with a bound)."""
    return r.get("status") == "optimal" and r.get("bound_of") is not None


#: Numeric fields of an instance entry (finite or null) and of a model entry.
_ENTRY_NUMBERS = ("free_pixels", "E_angle", "bound", "bound_tolerance", "bound_excess", "gap")
#: An entry's provenance objects (an object or null), their text and number fields.
_REFS = ("found_by", "bound_by")
_REF_TEXT = ("method", "solver", "suite", "run_id", "cell", "git_commit", "finished_at",
             "file", "solution_file", "note", "base")
_REF_NUMBERS = ("total_s",)
#: An entry's text fields (a string or null).
_ENTRY_TEXT = ("status", "sha256", "stroke_rule", "gap_kind")


def check_types(entry: Mapping[str, Any], where: str, path: str) -> None:
    """Every field an instance entry may have, of its type (a FormatError naming the field):
    provenance objects with text and number fields, the point object, text fields."""
    def fail(field: str, what: str) -> None:
        raise FormatError(f"must be {what}", f"{where}.{field}", path)

    for k in _ENTRY_TEXT:
        if entry.get(k) is not None and not isinstance(entry[k], str):
            fail(k, "a string or null")
    for k in _REFS:
        ref = entry.get(k)
        if ref is None:
            continue
        if not isinstance(ref, dict):
            fail(k, "an object or null")
        for f in _REF_TEXT:
            if ref.get(f) is not None and not isinstance(ref[f], str):
                fail(f"{k}.{f}", "a string or null")
        for f in _REF_NUMBERS:
            if ref.get(f) is not None and not (is_number(ref[f]) and ref[f] >= 0):
                fail(f"{k}.{f}", "a finite number >= 0 or null")
    point = entry.get("point")
    if point is not None:
        if not isinstance(point, dict):
            fail("point", "an object or null")
        for f in ("file", "sha256", "best_file"):
            if point.get(f) is not None and not isinstance(point[f], str):
                fail(f"point.{f}", "a string")
        if point.get("E_angle") is not None and not is_number(point["E_angle"]):
            fail("point.E_angle", "a finite number")
        if point.get("from") is not None and not isinstance(point["from"], dict):
            fail("point.from", "an object")


def check_store(obj: Mapping[str, Any], path: str) -> None:
    """The shape :func:`merge` relies on: objects of objects, finite numbers, flags with a
    bound, model statuses ``opt`` or ``best``; anything else is a FormatError."""
    def number(v: object, where: str, null: bool = True) -> None:
        if (v is None and null) or is_number(v):
            return
        raise FormatError("must be a finite number" + (" or null" if null else ""), where, path)

    extra = sorted(set(obj) - {"format", "instances", "models"})
    if extra:
        raise FormatError(f"not a field of a best-known file (format, instances, models): "
                          f"{shorten(str(extra[0]), 40)}", None, path)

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
            check_types(entry, where, path)
            check_entry(entry, where, path)
            sha = entry.get("sha256")
            if sha is not None and not (isinstance(sha, str) and len(sha) == 64
                                        and all(c in "0123456789abcdef" for c in sha)):
                raise FormatError("must be a hex sha256", f"{where}.sha256", path)
            aliases = entry.get("aliases", [])
            if not isinstance(aliases, list) or not all(isinstance(a, str) for a in aliases):
                raise FormatError("must be a list of names", f"{where}.aliases", path)
            flags = entry.get("flags", [])
            if not isinstance(flags, list) or not all(
                    isinstance(f, dict) and is_number(f.get("bound")) for f in flags):
                raise FormatError("must be a list of objects with a finite bound",
                                  f"{where}.flags", path)
            if "candidates" in entry:
                raise FormatError("is not a stored field", f"{where}.candidates", path)


def check_entry(entry: Mapping[str, Any], where: str, path: str) -> None:
    """What no store this program wrote holds, a FormatError naming the entry: an E_angle
    below 0, a bound credited to no prover (a runner that proves nothing, a method that does
    not exist), a bound tolerance above what the project allows, a bound above the point
    beyond its tolerance that is not flagged."""
    e, b = entry.get("E_angle"), entry.get("bound")
    if e is not None and e < 0:
        raise FormatError(f"E_angle {e!r} is below 0: E_angle is a sum of squares",
                          f"{where}.E_angle", path)
    by = entry.get("found_by")
    known = isinstance(by, dict) and (by.get("solver") in RUNNERS
                                      or by.get("solver") == BOUND_PRODUCER
                                      or by.get("suite") == "external")  # import-solution's
    if e is not None and not known:
        raise FormatError("a best E_angle with no record of a known method behind it",
                          f"{where}.found_by", path)
    if b is None:
        return
    by = entry.get("bound_by") or {}
    trivial = b == 0 and by.get("method") == TRIVIAL_BOUND_BY["method"]
    if not trivial and not (isinstance(by, dict) and proves_bounds(by.get("solver"))):
        raise FormatError(f"a bound credited to {str(by.get('solver'))[:60]!r}, which proves "
                          "no bound on min E_angle", f"{where}.bound_by", path)
    ref_e = float(e) if e is not None else float(b)
    cap = max_bound_tolerance(ref_e, entry.get("free_pixels"))
    tol = entry.get("bound_tolerance", 0.0)
    # a stored tolerance is capped to the project's own when it is used (_settle); one larger
    # than the point itself no version of this program wrote
    if not is_number(tol) or tol < 0 or tol > max(1.0, abs(ref_e)):
        raise FormatError(f"bound_tolerance {tol!r} is not in [0, max(1, |E_angle|)]",
                          f"{where}.bound_tolerance", path)
    if e is not None and b > e + max(cap, min(tol, max(1.0, abs(ref_e)))):
        raise FormatError(f"bound {b!r} lies above the best point {e!r}", f"{where}.bound",
                          path)
    excess = entry.get("bound_excess", 0.0)
    if not is_number(excess) or excess < 0 or excess > max(cap, min(tol, max(1.0, abs(ref_e)))):
        raise FormatError(f"bound_excess {excess!r} is not in [0, the bound's tolerance]",
                          f"{where}.bound_excess", path)


def check_record(r: Mapping[str, Any], file: str | None) -> None:
    """A record's numbers as only a tampered file could have them are a FormatError naming
    the record: E_angle below 0 (a sum of squares) or not a number, a bound that is not a
    number."""
    where = f"cell {str(r.get('cell'))[:120]}"
    for k in ("E_angle", "bound", "objective"):
        v = r.get(k)
        if v is not None and not is_number(v):
            raise FormatError(f"{k} must be a finite number or null", where, file)
    e = r.get("E_angle")
    if e is not None and r.get("status") in POINTS and e < 0:
        raise FormatError(f"E_angle {e!r} is below 0: E_angle is a sum of squares", where, file)
