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
  claims held (optimal or feasible), never above ``E_angle``: one above it within the
  solver's tolerance (:func:`bound_tolerance`) is cut to it, and ``bound_excess`` says by how
  much its prover stated it above; one above it by more contradicts a verified point, is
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
optimum, models/FORMULATIONS.md; :func:`bendbench.harness.model_values.model_reference`).

A ref names the record: ``method``, ``solver``, ``suite``, ``run_id``, ``cell``,
``git_commit``, ``finished_at``, ``total_s`` and the record ``file`` when known.
"""

from __future__ import annotations

import json
import os
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

from bendbench.ground.errors import FormatError
from bendbench.ground.jsonio import load_json, write_json
from bendbench.harness.gaps import (
    CERTIFY_GAP,
    TIE,
    TRIVIAL_BOUND_BY,
    bound_tolerance,
    gap_of,
    max_bound_tolerance,
    relative_gap,
)
from bendbench.harness.identity import Digests
from bendbench.harness.proofs import Proofs, check_bound, check_model
from bendbench.harness.records import POINTS
from bendbench.harness.rescore import Rescorer, committed_path
from bendbench.harness.store_checks import (  # SEED_RULE, record_rule: of this module too
    SEED_RULE,
    check_record,
    check_store,
    proves_e_angle_bound,
    proves_model_value,
    record_rule,
    states_model_value,
)
from bendbench.models.common import FORMULATIONS, resolve_options

BEST_FORMAT = "bendbench.best/3"
#: Earlier files this module reads (and rewrites in the current format; their entries have no
#: digest until :func:`attach_digests` gives them one).
READS = (BEST_FORMAT, "bendbench.best/2", "bendbench.best/1")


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
    check_store(obj, str(path))
    best = {"format": BEST_FORMAT, "instances": dict(obj.get("instances") or {}),
            "models": dict(obj.get("models") or {})}
    for entry in best["instances"].values():  # statuses as this version decides them
        _settle(entry)
    return best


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
    if not rescorer.is_named_file(entry.get("point"), base):
        # the file there is not the point the entry shipped (its bytes changed since: a
        # newer best shipped over it, or an edit): the entry's value has no point here
        why = "its point file is not the one the entry names (sha256)"
    elif rescorer.check(rel, base, entry.get("sha256"), names, float(e), f"instances.{key}",
                        path, "the entry"):
        return True
    else:
        why = "its point cannot be re-scored here"
    drop_value(entry)
    rescorer.notes.append(f"{path}: {key}'s E_angle {e!r} dropped: {why} ({str(rel)[:80]!r})")
    return False


def drop_bound(entry: dict[str, Any]) -> None:
    """Take an entry's bound out (its proof does not hold): its point stays."""
    for k in ("bound", "bound_by", "bound_excess", "bound_tolerance"):
        entry.pop(k, None)
    _settle(entry)


def verify_entries(best: dict[str, Any], rescorer: Rescorer, path: str) -> list[str]:
    """:func:`verify_entry` on every instance entry of ``best``, then every bound and every
    model entry traced to the record that states it (:mod:`bendbench.harness.proofs`): a bound
    whose proof does not hold is dropped (the entry's point stays), a model entry whose record
    does not state it is dropped, each with a note. Returns the keys whose value was dropped."""
    dropped = [key for key, entry in best["instances"].items()
               if not verify_entry(key, entry, rescorer, path)]
    proofs = Proofs(rescorer)
    for key, entry in best["instances"].items():
        why = check_bound(proofs, key, entry)
        if why:
            rescorer.notes.append(f"{path}: {key}'s bound {entry['bound']!r} dropped: {why}")
            drop_bound(entry)
    for mk, m in list(best["models"].items()):
        why = check_model(proofs, str(m.get("instance")), m,
                          best["instances"].get(str(m.get("instance"))) or {})
        if why:
            rescorer.notes.append(f"{path}: model {mk[:120]}'s {m.get('status')} value "
                                  f"{m.get('objective')!r} dropped: {why}")
            del best["models"][mk]
    return dropped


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


def restricted(best: Mapping[str, Any], digests: set[str]) -> dict[str, Any]:
    """The store holding only the instance entries of these content digests and their model
    entries (what a reader of those instances uses: the rest need not be checked)."""
    keep = {k: e for k, e in (best.get("instances") or {}).items() if e.get("sha256") in digests}
    return {"format": best.get("format", BEST_FORMAT), "instances": keep,
            "models": {mk: m for mk, m in (best.get("models") or {}).items()
                       if m.get("instance") in keep}}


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
                {"bound": float(src["bound"]) + float(src.get("bound_excess", 0.0)),
                 "by": mark(src.get("bound_by")),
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
        check_record(r, file)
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
            if proves_e_angle_bound(r):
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


def _merge_model(models: dict[str, Any], r: Mapping[str, Any], instance_key: str,
                 file: str | None) -> None:
    """A solver's objective at its verified point, as a value of the model it solved (its
    instance named by the store's key), when the record states one
    (:func:`~bendbench.harness.store_checks.states_model_value`)."""
    if not states_model_value(r):
        return
    form = r["formulation"]
    key = model_key(instance_key, str(form), r.get("options") or {})
    proven = proves_model_value(r)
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
    if entry.get("bound") is not None:  # as its prover stated it (the cut undone)
        cands.append({"bound": entry["bound"] + float(entry.get("bound_excess", 0.0)),
                      "by": entry.get("bound_by"),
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
    for k in ("bound", "bound_by", "bound_tolerance", "bound_excess", "gap", "gap_kind"):
        entry.pop(k, None)
    if best is not None:
        # a bound above the point within its prover's tolerance is cut to the point; how far
        # its prover stated it above is kept (bound_excess)
        cut = min(best["bound"], float(e)) if e is not None else best["bound"]
        entry.update(bound=cut, bound_by=best["by"], bound_tolerance=best["tolerance"])
        if cut < best["bound"]:
            entry["bound_excess"] = best["bound"] - cut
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
