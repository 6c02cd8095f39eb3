"""The best-known store (``best.json``, ``bendbench.best/3``): per instance the best verified
E_angle and the best proven bound on min E_angle, with the records that gave them and a status
in the way MIPLIB labels its collection; per model (instance, formulation, options) the best
known value of that model's own objective.

Identity. An instance is its content, not its name: every entry holds the instance's
``sha256`` (:attr:`bendbench.ground.instance.Instance.content_sha256`) and a record joins the
entry of its digest (:class:`bendbench.harness.identity.Digests`), whatever name it ran under
(other names are listed in ``aliases``). Entries score the seed's energy: E_angle with the
stroke rule ``first`` (5); a record of another rule (``strokes=either``) never changes an
instance's point or bound, only the values of its own models. A record with no digest enters
nothing.

The committed store. ``results/best.json`` of the repository (:func:`committed_path`) is the
reference every command starts from: a store elsewhere is merged with it when it is opened for
an update (:func:`open_store`), so a new results folder never forgets a certified optimum.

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
- ``status``: ``certified`` when (E_angle - max(bound, 0)) / max(|E_angle|, 1e-6) <= 1e-4,
  else ``open``. E_angle is a sum of squares, so 0 bounds every instance
  (:data:`TRIVIAL_BOUND_BY`, the bound when no solver proved more) and E_angle 0 is
  certified; ``gap``, ``gap_kind``: :func:`gap_of` of E_angle and the bound (absolute when the
  best is 0).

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
import math
import os
import stat
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

from bendbench.ground.energy import energy
from bendbench.ground.errors import FormatError, shorten
from bendbench.ground.instance import MAX_CELLS, Instance
from bendbench.ground.jsonio import is_number, load_json, write_json
from bendbench.ground.names import inside
from bendbench.ground.solution import Solution, read_solution
from bendbench.harness.identity import Digests
from bendbench.harness.records import POINTS, VERIFIED
from bendbench.models.common import FORMULATIONS, resolve_options
from bendbench.runners.base import RUNNERS, Kind

BEST_FORMAT = "bendbench.best/3"
#: Earlier files this module reads (and rewrites in the current format; their entries have no
#: digest until :func:`attach_digests` gives them one).
READS = (BEST_FORMAT, "bendbench.best/2", "bendbench.best/1")
#: The stroke rule of the energy the instance entries score (the seed's (5)).
SEED_RULE = "first"
#: The repository's committed store (absent in an installation without the repository).
COMMITTED = Path(__file__).resolve().parents[2] / "results" / "best.json"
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


def gap_of(value: float, ref: float, scale: float) -> tuple[float, str]:
    """How far ``value`` lies above ``ref``, as (gap, kind): ``relative``, (value - ref) /
    |scale|, when |scale| >= 1e-6; ``absolute``, value - ref, when the scale is 0 (a best known
    0: a ratio to it means nothing). A difference below 0 (a bound above a point within the
    solver's tolerance) or within rounding (1e-12 of the scale) is 0."""
    d = value - ref
    if abs(scale) < GAP_FLOOR:
        return (d if d > 1e-15 else 0.0), "absolute"
    return (d / abs(scale) if d > 1e-12 * abs(scale) else 0.0), "relative"


def gap_text(g: float | None, kind: str | None = "relative") -> str:
    """A gap for the tables: a percentage with three significant digits (whole percents from
    1000% up, ``0%`` exactly at 0), or ``X (abs)`` for an absolute one; ``-`` when
    missing."""
    if g is None or (isinstance(g, float) and math.isnan(g)):
        return "-"
    if kind == "absolute":
        return "0 (abs)" if g == 0 else f"{g:.3g} (abs)"
    if math.isinf(g):
        return "inf"
    if g == 0:
        return "0%"
    return f"{100 * g:,.0f}%" if abs(g) >= 10 else f"{100 * g:.3g}%"


#: The bound every instance has: E_angle is a sum of squares, so min E_angle >= 0.
TRIVIAL_BOUND_BY = {"method": "E_angle >= 0", "note": "every term of E_angle is a square"}


def max_bound_tolerance(e: float, free_pixels: Any) -> float:
    """The most a bound may lie above a verified E_angle ``e`` on a grid of ``free_pixels``:
    the verification's absolute tolerance with every term counted (2|E| + |S| + |I| <= 6|I|),
    plus BOUND_RTOL relative. Computed here, never read from a file."""
    n = float(free_pixels) if is_number(free_pixels) and 0 < free_pixels <= MAX_CELLS else 1.0
    return BOUND_ATOL + 6e-6 * n + BOUND_RTOL * abs(e)


def bound_tolerance(e: float, rec: Mapping[str, Any] | None = None) -> float:
    """How far above a verified E_angle ``e`` a proven bound may lie before it contradicts the
    point: the record's absolute objective tolerance (per term, as verified) or BOUND_ATOL,
    plus BOUND_RTOL relative, at most :func:`max_bound_tolerance` of the record's grid."""
    rec = rec or {}
    tol = rec.get("tolerances") or {}
    stated = tol.get("objective_abs", BOUND_ATOL) if isinstance(tol, dict) else BOUND_ATOL
    stated = float(stated) if is_number(stated) and stated >= 0 else BOUND_ATOL
    return min(stated + BOUND_RTOL * abs(e), max_bound_tolerance(e, rec.get("free_pixels")))


#: Who may prove a bound on min E_angle: a registered runner of the exact kind, or the
#: project's own bound producer (``bendbench bound``); a record naming anyone else proves
#: nothing, whatever it says.
BOUND_PRODUCER = "bound"


def proves_bounds(solver: Any) -> bool:
    """Whether records of ``solver`` may carry a bound on min E_angle (capabilities as data:
    the runner's declared kind)."""
    runner = RUNNERS.get(str(solver))
    return solver == BOUND_PRODUCER or (runner is not None and runner.kind is Kind.EXACT)


def ref(r: Mapping[str, Any], file: str | None = None, base: str = "") -> dict[str, Any]:
    """The provenance of a record, as best.json stores it; ``solution_file`` is the record's
    point relative to the store's folder (``base``: the folder the record's own
    ``solution_file`` is relative to, relative to the store's)."""
    out = {k: r.get(k) for k in ("method", "solver", "suite", "run_id", "cell", "git_commit",
                                 "finished_at", "total_s")}
    if file:
        out["file"] = file
    sol = r.get("solution_file")
    if isinstance(sol, str) and sol and not os.path.isabs(sol):
        out["solution_file"] = os.path.normpath(os.path.join(base, sol)) if base else sol
    return out


def record_rule(r: Mapping[str, Any]) -> str:
    """The stroke rule of the energy a record's E_angle was scored with."""
    rule = r.get("stroke_rule") or (r.get("options") or {}).get("strokes") or SEED_RULE
    return str(rule)


#: How close (relative to max(1, |E|)) a re-scored E_angle must be to the value stated for it.
POINT_RTOL = 1e-9


def same_energy(value: float, e: float) -> bool:
    """Whether a re-scored E_angle ``value`` is the stated ``e`` (within POINT_RTOL)."""
    return abs(value - e) <= POINT_RTOL * max(1.0, abs(e))


def score_point(path: str | os.PathLike[str], inst: Instance) -> tuple[Solution, float]:
    """The solution file at ``path`` (gzipped or not) on ``inst`` and its E_angle (radians
    squared, the seed's energy), re-scored by the energy code after the solution reader's
    checks (box, integers, shapes, bounded reads)."""
    sol = read_solution(path, inst)
    return sol, float(energy(inst, sol.alpha, sol.beta, sol.p_right, sol.p_up).E_angle)


#: (file identity, instance digest) -> the E_angle re-scored there: a process scores a file
#: once however often it opens the store (a bench merges after every cell).
_SCORED: dict[tuple[Any, ...], float] = {}

#: (content digest, names it may go by) -> the instance of that digest, or None.
InstanceOf = Callable[[str, list[str]], Instance | None]


class Rescorer:
    """Re-scores the points behind a store's values with the energy code before they count.

    ``folder`` is the store's folder: every path a store entry or a record gives is read
    inside it (a ``best_file`` ref inside the committed store's folder, and only when it names
    the committed store), through the bounded readers; ``instance(sha, names)`` rebuilds the
    instance of a content digest (None when it cannot). ``notes`` collects what did not count
    and why.
    """

    def __init__(self, folder: str | os.PathLike[str], instance: InstanceOf) -> None:
        self.folder = Path(folder)
        self.instance = instance
        self.notes: list[str] = []

    def base_of(self, src: Mapping[str, Any]) -> Path | None:
        """The folder a ref's paths are relative to: the committed store's for a ref merged
        from it, the store's own otherwise; None for a ref from any other store."""
        label = src.get("best_file")
        if label is None:
            return self.folder
        ref_path = committed_path()  # merge_stores marks refs with its path
        return ref_path.parent if ref_path is not None and label == str(ref_path) else None

    def score(self, rel: Any, base: Path | None, sha: Any, names: list[str]) -> float | None:
        """The E_angle of the solution file ``rel`` (inside ``base``) on the instance of
        digest ``sha``: None when the file or the instance is not here (or the path leaves
        ``base``), a FormatError when the file is there but is no solution of it."""
        if base is None or not isinstance(rel, str) or not rel or os.path.isabs(rel) \
                or not isinstance(sha, str):
            return None
        try:
            path = inside(base, base / rel, "solution_file")
            st = path.stat()
        except (FormatError, OSError, ValueError):
            return None
        if not stat.S_ISREG(st.st_mode):
            return None
        key = (str(path), st.st_ino, st.st_size, st.st_mtime_ns, sha)
        if key not in _SCORED:
            inst = self.instance(sha, names)
            if inst is None or inst.content_sha256 != sha:
                return None
            _SCORED[key] = score_point(path, inst)[1]
        return _SCORED[key]

    def check(self, rel: Any, base: Path | None, sha: Any, names: list[str], stated: float,
              where: str, path: str | None, whose: str) -> bool:
        """Whether the point ``rel`` (inside ``base``, on the instance of ``sha``) re-scores
        to the E_angle ``stated``: True; False when it cannot be re-scored here; a
        FormatError naming ``where`` in ``path`` when it is no solution of the instance or
        scores another E_angle than ``whose`` (``the entry``, ``the record``) says."""
        try:
            value = self.score(rel, base, sha, names)
        except FormatError as exc:
            raise FormatError(f"its point {str(rel)[:80]!r} is no solution of the instance "
                              f"({exc})", where, path) from None
        if value is None:
            return False
        if not same_energy(value, stated):
            raise FormatError(f"its point scores E_angle {value!r}, {whose} says {stated!r}",
                              where, path)
        return True

    def entry_point(self, entry: Mapping[str, Any]) -> tuple[Any, Path | None]:
        """(path, folder) of the point behind an entry's E_angle: its shipped point, else the
        solution file of the record that found it."""
        pt = entry.get("point")
        if isinstance(pt, dict) and pt.get("file"):
            return pt["file"], self.base_of(pt)
        by = entry.get("found_by")
        by = by if isinstance(by, dict) else {}
        return by.get("solution_file"), self.base_of(by)


def drop_value(entry: dict[str, Any]) -> None:
    """Take an entry's E_angle out (its point could not be re-scored): bounds stay."""
    for k in ("E_angle", "found_by", "point"):
        entry.pop(k, None)
    _settle(entry)


def verify_entry(key: str, entry: dict[str, Any], rescorer: Rescorer, path: str) -> bool:
    """Re-score one instance entry's E_angle from its point (:meth:`Rescorer.entry_point`):
    True when it holds (or the entry has none); an entry whose point is not here is dropped
    (its bounds stay) with a note and False; a point that is no solution of the instance, or
    scores another E_angle, is a FormatError naming the entry (a tampered store)."""
    e = entry.get("E_angle")
    if e is None:
        return True
    rel, base = rescorer.entry_point(entry)
    names = [key, *[a for a in entry.get("aliases", []) if isinstance(a, str)]]
    if rescorer.check(rel, base, entry.get("sha256"), names, float(e), f"instances.{key}",
                      path, "the entry"):
        return True
    drop_value(entry)
    rescorer.notes.append(f"{path}: {key}'s E_angle {e!r} dropped: its point "
                          f"{str(rel)[:80]!r} cannot be re-scored here")
    return False


def verify_entries(best: dict[str, Any], rescorer: Rescorer, path: str) -> list[str]:
    """:func:`verify_entry` on every instance entry of ``best``; returns the keys dropped."""
    return [key for key, entry in best["instances"].items()
            if not verify_entry(key, entry, rescorer, path)]


def committed_path() -> Path | None:
    """The repository's ``results/best.json``, or None when it is not there."""
    return COMMITTED if COMMITTED.is_file() else None


def model_key(instance: str, formulation: str, options: Mapping[str, Any]) -> str:
    """``INSTANCE|FORMULATION|OPTIONS``: the instance's key in the store, the formulation's
    options resolved, sorted JSON."""
    f = FORMULATIONS[formulation]
    opts = dict(resolve_options(f, {k: v for k, v in options.items() if k in f.options}))
    return f"{instance}|{formulation}|{json.dumps(opts, sort_keys=True)}"


def empty_store() -> dict[str, Any]:
    """A store with nothing in it."""
    return {"format": BEST_FORMAT, "instances": {}, "models": {}}


def load_best(path: str | os.PathLike[str] | None, must_exist: bool = False
              ) -> dict[str, Any]:
    """A best-known file (an empty store for None or, unless ``must_exist``, a missing file:
    then a FormatError); an unknown format or a malformed entry is a FormatError."""
    if path is None:
        return empty_store()
    if not Path(path).exists():
        if must_exist:
            raise FormatError("no such best-known file", "--best", str(path))
        return empty_store()
    obj = load_json(path)
    if not isinstance(obj, dict) or obj.get("format") not in READS:
        raise FormatError(f"not one of {', '.join(READS)}", "format", str(path))
    _check_store(obj, str(path))
    best = {"format": BEST_FORMAT, "instances": dict(obj.get("instances") or {}),
            "models": dict(obj.get("models") or {})}
    for entry in best["instances"].values():  # statuses as this version decides them
        _settle(entry)
    return best


def open_store(path: str | os.PathLike[str], digest: Callable[[str], str | None] | None = None,
               rescorer: Rescorer | None = None) -> tuple[dict[str, Any], list[str]]:
    """The store at ``path`` merged with the committed one (unless it is that file), and the
    sources it was made from (for the tables to name). ``digest`` (instance name -> content
    digest) gives old entries without one their digest. With ``rescorer`` (whose folder is
    ``path``'s), every entry of both stores is re-scored from its point first
    (:func:`verify_entries`: nothing read back is believed)."""
    best = load_best(path)
    used = [str(path)] if Path(path).exists() else []
    if digest is not None:
        attach_digests(best, digest)
    if rescorer is not None:
        verify_entries(best, rescorer, str(path))
    ref = committed_path()
    if ref is not None and (not Path(path).exists() or not Path(path).samefile(ref)):
        src = load_best(ref)
        if digest is not None:
            attach_digests(src, digest)
        if rescorer is not None:
            verify_entries(src, Rescorer(ref.parent, rescorer.instance), str(ref))
        merge_stores(best, src, str(ref))
        used.append(f"{ref} (the committed bests)")
    return best, used


def attach_digests(best: dict[str, Any], digest: Callable[[str], str | None]) -> int:
    """Give each instance entry without a ``sha256`` the digest of the instance its name
    resolves to (an old file's entries); return how many are still without one (they match
    no record)."""
    left = 0
    for name, entry in best["instances"].items():
        if not entry.get("sha256"):
            sha = digest(name)
            if sha:
                entry["sha256"] = sha
                entry.setdefault("stroke_rule", SEED_RULE)
            else:
                left += 1
    _rekey_models(best)
    return left


def entry_for(best: Mapping[str, Any], sha256: str | None) -> tuple[str | None, dict[str, Any]]:
    """(key, entry) of the instance with this content digest, or (None, {})."""
    if sha256:
        for key, entry in (best.get("instances") or {}).items():
            if entry.get("sha256") == sha256:
                return key, entry
    return None, {}


def by_digest(best: Mapping[str, Any]) -> dict[str, dict[str, Any]]:
    """Content digest -> instance entry (entries with a digest only)."""
    return {e["sha256"]: e for e in (best.get("instances") or {}).values() if e.get("sha256")}


def _key_for(table: dict[str, Any], index: dict[str, str], name: str, sha: str,
             free_pixels: Any) -> str:
    """The key of the entry of digest ``sha`` (created under ``name`` if new; under
    ``name@SHA8`` if that name belongs to other content); ``name`` joins its aliases."""
    key = index.get(sha)
    if key is None:
        key = name if name not in table else f"{name}@{sha[:8]}"
        table[key] = {"sha256": sha, "stroke_rule": SEED_RULE, "free_pixels": free_pixels}
        index[sha] = key
    entry = table[key]
    if name != key and name not in entry.get("aliases", []):
        entry["aliases"] = sorted(entry.get("aliases", []) + [name])
    return key


def _rekey_models(best: dict[str, Any]) -> None:
    """Model entries keyed by the key of their instance's entry (an alias's models join the
    entry's); of two entries for one model the better is kept."""
    alias = {a: k for k, e in best["instances"].items() for a in e.get("aliases", [])}
    models: dict[str, Any] = {}
    for m in best["models"].values():
        inst = alias.get(m["instance"], m["instance"])
        key = model_key(inst, m["formulation"], m.get("options") or {})
        m = dict(m, instance=inst)
        old = models.get(key)
        if old is None or _better_model(m["objective"], m["status"] == "opt", old):
            models[key] = m
    best["models"] = dict(sorted(models.items()))


def _better_model(value: float, proven: bool, old: Mapping[str, Any] | None) -> bool:
    return old is None or (proven and old["status"] != "opt") or (
        proven == (old["status"] == "opt") and value < old["objective"])


def merge_stores(best: dict[str, Any], other: Mapping[str, Any], label: str) -> dict[str, Any]:
    """Merge the store ``other`` (read from ``label``) into ``best`` (in place, and returned):
    per digest the better point and every bound, each ref marked with ``best_file`` =
    ``label``; entries of ``other`` without a digest are left out."""
    def mark(r: Any) -> Any:
        return dict(r, best_file=r.get("best_file", label)) if isinstance(r, dict) else r

    table = best["instances"]
    index = {e["sha256"]: k for k, e in table.items() if e.get("sha256")}
    keys: dict[str, str] = {}
    for name, src in (other.get("instances") or {}).items():
        sha = src.get("sha256")
        if not sha or src.get("stroke_rule", SEED_RULE) != SEED_RULE:
            continue
        key = _key_for(table, index, name, sha, src.get("free_pixels"))
        keys[name] = key
        for a in src.get("aliases", []):
            keys[a] = _key_for(table, index, a, sha, src.get("free_pixels"))
        entry = table[key]
        e, old = src.get("E_angle"), entry.get("E_angle")
        if e is not None and (old is None or e < old - TIE * max(1.0, abs(old))):
            entry["E_angle"], entry["found_by"] = e, mark(src.get("found_by"))
            entry.pop("point", None)
            if src.get("point"):
                entry["point"] = mark(src["point"])
        if src.get("bound") is not None:
            entry.setdefault("candidates", []).append(
                {"bound": float(src["bound"]), "by": mark(src.get("bound_by")),
                 "tolerance": src.get("bound_tolerance", bound_tolerance(float(e or 0.0)))})
        entry["flags"] = entry.get("flags", []) + [dict(f, by=mark(f.get("by")))
                                                   for f in src.get("flags", [])]
    for m in (other.get("models") or {}).values():
        if m.get("instance") not in keys:
            continue
        inst = keys[m["instance"]]
        key = model_key(inst, m["formulation"], m.get("options") or {})
        if _better_model(float(m["objective"]), m["status"] == "opt", best["models"].get(key)):
            best["models"][key] = dict(m, instance=inst, by=mark(m.get("by")))
    for entry in table.values():
        _settle(entry)
    best["instances"] = dict(sorted(table.items()))
    best["models"] = dict(sorted(best["models"].items()))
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
            _check_entry(entry, where, path)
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


def _check_entry(entry: Mapping[str, Any], where: str, path: str) -> None:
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


def merge(best: dict[str, Any], recs: list[dict[str, Any]], file: str | None = None,
          digest: Callable[[dict[str, Any]], str | None] | None = None,
          rescorer: Rescorer | None = None, base: str = "") -> dict[str, Any]:
    """Merge records into ``best`` (in place, and returned): better points and bounds replace
    the stored ones with their provenance; statuses and flags are recomputed. A record joins
    the entry of its instance's digest (``digest(record)``, default its ``instance_sha256``);
    one without a digest is left out, one scored under another stroke rule reaches only its
    model's entry.

    With ``rescorer``, a record's E_angle replaces the entry's only after its solution file
    (relative to ``rescorer.folder / base``) is re-scored to it: a record whose point is not
    here does not enter (a note says so), one whose point scores another value is a
    FormatError naming the record."""
    table, models = best["instances"], best["models"]
    index = {e["sha256"]: k for k, e in table.items() if e.get("sha256")}
    for r in recs:
        name = r.get("instance")
        sha = digest(r) if digest is not None else r.get("instance_sha256")
        if not name or not isinstance(sha, str) or not sha:
            continue
        _check_record(r, file)
        key = _key_for(table, index, str(name), sha, r.get("free_pixels"))
        if record_rule(r) == SEED_RULE:
            entry = table[key]
            st = r.get("status")
            e = r.get("E_angle")
            if st in POINTS and e is not None:
                old = entry.get("E_angle")
                if (old is None or e < old - TIE * max(1.0, abs(old))) \
                        and _rescored(r, sha, file, rescorer, base):  # a tie keeps its finder
                    entry["E_angle"] = e
                    entry["found_by"] = ref(r, file, base)
                    entry.pop("point", None)  # the shipped point was of the old best
            if st in VERIFIED and r.get("bound") is not None \
                    and r.get("bound_of") == "min E_angle" and proves_bounds(r.get("solver")):
                entry.setdefault("candidates", []).append(
                    {"bound": float(r["bound"]), "by": ref(r, file),
                     "tolerance": bound_tolerance(float(e if e is not None else r["bound"]), r)})
        _merge_model(models, r, key, file)
    for entry in table.values():
        _settle(entry)
    best["instances"] = dict(sorted(table.items()))
    best["models"] = dict(sorted(models.items()))
    return best


def _rescored(r: Mapping[str, Any], sha: str, file: str | None, rescorer: Rescorer | None,
              base: str) -> bool:
    """Whether a record's E_angle may enter: its point re-scores to it (always, without a
    rescorer); a FormatError naming the record when its point scores another value."""
    if rescorer is None:
        return True
    where = f"cell {str(r.get('cell'))[:120]}"
    root = rescorer.folder / base if base else rescorer.folder
    if rescorer.check(r.get("solution_file"), root, sha, [str(r.get("instance"))],
                      float(r["E_angle"]), where, file, "the record"):
        return True
    rescorer.notes.append(f"{file or 'a record'}: {where[:80]}: E_angle {r['E_angle']!r} "
                          "not counted: its point cannot be re-scored here")
    return False


def scores_seed_energy(f: Any, options: Mapping[str, Any]) -> bool:
    """Whether formulation ``f``'s objective with ``options`` is the seed's E_angle exactly at
    every point it holds (no relaxation, jumps free to move, the stroke rule ``first``): then
    its optimum is min E_angle and the instance's values are the model's."""
    opts = resolve_options(f, {k: v for k, v in options.items() if k in f.options})
    return (f.energy_of_objective(opts) == "E_angle" and not f.is_relaxation(opts)
            and not f.fixed_jumps and opts.get("strokes", SEED_RULE) == SEED_RULE)


def model_reference(best: Mapping[str, Any], sha256: str, formulation: str,
                    options: Mapping[str, Any]) -> tuple[float | None, str]:
    """The best known value of a model's objective and its status, ``.solu``-style, for the
    instance of content digest ``sha256``: (value, ``opt``) when it is proven, (value,
    ``best``) when a solver found it, (None, ``unknown``) when nothing ran. A model whose
    objective is the seed's E_angle exactly (:func:`scores_seed_energy`) takes its instance's
    best E_angle: ``opt`` when certified, else ``best`` when no better value of the model is
    known."""
    f = FORMULATIONS[formulation]
    key, inst = entry_for(best, sha256)
    if key is None:
        return None, "unknown"
    m = (best.get("models") or {}).get(model_key(key, formulation, options))
    if scores_seed_energy(f, options) and inst.get("E_angle") is not None:
        # every verified point is a point of this model (its jumps within {-1, 0, 1}, the
        # bounded-jumps fact) of the same value, unless a given upper_bound leaves it out
        e = float(inst["E_angle"])
        cap = options.get(f.bound_valid_below) if f.bound_valid_below else None
        if inst.get("status") == "certified":
            return e, "opt"
        if not is_number(cap) or e <= float(cap):
            if m is None or m["status"] != "opt" and e <= float(m["objective"]):
                return e, "best"
    if m is not None:
        return float(m["objective"]), str(m["status"])
    return None, "unknown"


def _check_record(r: Mapping[str, Any], file: str | None) -> None:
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


def model_dual_bound(best: Mapping[str, Any], sha256: str, formulation: str,
                     options: Mapping[str, Any]) -> float | None:
    """A proven lower bound on the optimum of a model's own objective: its instance's bound
    on min E_angle when that objective is the seed's E_angle exactly (as
    :func:`model_reference` decides), else None."""
    _, inst = entry_for(best, sha256)
    return float(inst["bound"]) if scores_seed_energy(FORMULATIONS[formulation], options) \
        and inst.get("bound") is not None else None


def _merge_model(models: dict[str, Any], r: Mapping[str, Any], instance_key: str,
                 file: str | None) -> None:
    """A solver's objective at its verified point, as a value of the model it solved (its
    instance named by the store's key)."""
    form = r.get("formulation")
    if form not in FORMULATIONS or r.get("status") not in VERIFIED \
            or r.get("objective") is None or FORMULATIONS[form].fixed_jumps:
        return
    key = model_key(instance_key, str(form), r.get("options") or {})
    proven = r.get("status") == "optimal" and r.get("bound_of") is not None
    value = float(r["objective"])
    if _better_model(value, proven, models.get(key)):
        opts = json.loads(key.split("|", 2)[2])
        models[key] = {"instance": instance_key, "formulation": form, "options": opts,
                       "objective": value, "status": "opt" if proven else "best",
                       "by": ref(r, file)}


def _settle(entry: dict[str, Any]) -> None:
    """The entry's bound, status, gap and flags from its point and every bound it has."""
    e = entry.get("E_angle")
    cands = entry.pop("candidates", [])
    cap = max_bound_tolerance(float(e or 0.0), entry.get("free_pixels"))
    if entry.get("bound") is not None:
        cands.append({"bound": entry["bound"], "by": entry.get("bound_by"),
                      "tolerance": min(float(entry.get("bound_tolerance", cap)), cap)})
    cands.append({"bound": 0.0, "by": TRIVIAL_BOUND_BY, "tolerance": 0.0})  # last: ties lose
    flags = list(entry.get("flags", []))  # a flagged bound stays flagged: E_angle only drops
    valid = []
    for c in cands:
        if e is not None and c["bound"] > e + c["tolerance"]:
            flags.append({"kind": "bound above a point", "bound": c["bound"], "by": c["by"],
                          "E_angle": e, "excess": c["bound"] - e})
        else:
            valid.append(c)
    best = max(valid, key=lambda c: c["bound"], default=None)
    for k in ("bound", "bound_by", "bound_tolerance", "gap", "gap_kind"):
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
    certified = False
    if e is not None and best is not None:
        certified = relative_gap(e, best["bound"]) <= CERTIFY_GAP
        entry["gap"], entry["gap_kind"] = gap_of(e, max(best["bound"], 0.0), e)
    entry["status"] = "certified" if certified else "open"


def update_best(path: str | os.PathLike[str], recs: list[dict[str, Any]],
                file: str | None = None, digests: Any = None, base: str = "") -> dict[str, Any]:
    """Merge ``recs`` (from the record file ``file``, if known) into the best-known file at
    ``path`` (opened with :func:`open_store`: the committed bests merged in) and rewrite it
    atomically; return its contents. Every value is re-scored from its point first, the
    stored entries' and the records' (solution files relative to ``path``'s folder /
    ``base``): what cannot be re-scored is left out. ``digests`` (a
    :class:`bendbench.harness.identity.Digests`, by default one over ``recs`` and the
    store's folder) rebuilds instances and resolves records and entries written before they
    carried their instance's digest."""
    d = digests if digests is not None else Digests(recs, folders=[Path(path).parent])
    rescorer = Rescorer(Path(path).parent, d.instance_of)
    best, _ = open_store(path, d.of_name, rescorer)
    best = merge(best, recs, file, d, rescorer, base)
    write_json(path, best)
    return best
