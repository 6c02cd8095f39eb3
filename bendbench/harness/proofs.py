"""A bound is believed only with its proof: every bound of a best-known store, and every value
of its ``models`` entries, traced back to the record that states it before it counts.

A store entry names the record behind its bound (``bound_by``) and a model entry the record
behind its value (``by``): its run id, its cell and the records file (``file``, relative to the
store's folder; an older entry without one is looked for among the store folder's
``**/records/*-RUNID.jsonl``). The record is read inside the store's folder through the bounded
reader, and the entry counts only when

- the record is of the same instance (by name or alias), of a prover (a registered exact
  runner or ``bendbench bound``: :func:`~bendbench.harness.store_checks.proves_bounds`), with a
  status that proves a bound (optimal, or stopped by a limit with its dual bound: ``feasible``),
  under the seed's stroke rule, and states a bound of min E_angle at least as high as the
  entry's (an entry's bound may be lower: cut to its verified point);
- a bound of ``bendbench bound`` is recomputed where it can be: its fold bound (one sparse
  solve) again on the instance, and its stated bound the largest of the parts it states (fold,
  plain blocks, split, Lagrangian blocks). The block parts themselves are as the record states
  them (their blocks' dual bounds are not kept): that is trusted, and docs/reliability.md says so;
- a model entry's objective is the one its record states, of the same formulation and options,
  and ``opt`` only from a record that is ``optimal`` with a bound.

:func:`check_bound` and :func:`check_model` say why an entry does not hold (None when it does);
the store drops what does not (:mod:`bendbench.harness.best`).
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from bendbench.algorithms.foldbound import fold_bound
from bendbench.ground.errors import FormatError
from bendbench.ground.jsonio import is_number
from bendbench.ground.names import inside
from bendbench.harness.records import VERIFIED, read_records
from bendbench.harness.rescore import Rescorer
from bendbench.harness.store_checks import BOUND_PRODUCER, proves_bounds

#: A run id as bendbench makes them (a records file's name ends with it).
RUN_ID = re.compile(r"\d{8}T\d{6}Z-[0-9a-f]{4}")
#: How far a recomputed bound may differ from the one a record states (relative, from 1 up):
#: the same sparse solve on another machine differs in its last digits.
RECOMPUTE_RTOL = 1e-9
#: The parts of a bound record's ``bound_method`` its bound is the largest of.
BOUND_PARTS = ("fold_bound", "plain_bound", "split_bound", "block_bound")
#: The fold bound of each instance computed in this process, by content digest.
_FOLDS: dict[str, float] = {}


class Proofs:
    """The records behind a store's entries, each records file read once, inside the folder
    of the store the entry comes from (:meth:`Rescorer.base_of`)."""

    def __init__(self, rescorer: Rescorer) -> None:
        self.rescorer = rescorer
        self._files: dict[Path, list[dict[str, Any]] | str] = {}

    def _records(self, path: Path) -> list[dict[str, Any]] | str:
        if path not in self._files:
            try:
                self._files[path] = read_records(path)[0]
            except FormatError as exc:
                self._files[path] = f"its records file cannot be read ({exc.problem[:80]})"
        return self._files[path]

    def record(self, by: Any) -> tuple[dict[str, Any] | None, str]:
        """The record a provenance ``by`` names, or (None, why there is none)."""
        if not isinstance(by, Mapping):
            return None, "it names no record"
        base = self.rescorer.base_of(by)
        if base is None:
            return None, "its record is in another store's folder"
        run_id, cell = by.get("run_id"), by.get("cell")
        if not isinstance(run_id, str) or not RUN_ID.fullmatch(run_id) \
                or not isinstance(cell, str):
            return None, "it names no run id and cell"
        if by.get("file"):
            try:
                files = [inside(base, base / str(by["file"]), "file")]
            except FormatError:
                return None, "its records file lies outside the store's folder"
            if not files[0].is_file():
                return None, "its records file is not there"
        else:
            files = sorted(base.glob(f"**/records/*-{run_id}.jsonl"))
        for path in files:
            recs = self._records(path)
            if isinstance(recs, str):
                return None, recs
            for r in recs:
                if r.get("run_id") == run_id and r.get("cell") == cell:
                    return r, ""
        return None, "no record of its run and cell is there"

    def fold(self, key: str, entry: Mapping[str, Any], names: list[str]) -> float | None:
        """The fold bound of the entry's instance, computed here (None: the instance is not
        here)."""
        sha = entry.get("sha256")
        if not isinstance(sha, str):
            return None
        if sha not in _FOLDS:  # an instance's content digest fixes its fold bound
            inst = self.rescorer.instance(sha, names)
            if inst is None or inst.content_sha256 != sha:
                return None
            _FOLDS[sha] = float(fold_bound(inst).bound)
        return _FOLDS[sha]


def _names(key: str, entry: Mapping[str, Any]) -> list[str]:
    return [key, *[a for a in entry.get("aliases", []) if isinstance(a, str)]]


def _close(a: float, b: float) -> bool:
    return abs(a - b) <= RECOMPUTE_RTOL * max(1.0, abs(a), abs(b))


def check_bound(proofs: Proofs, key: str, entry: Mapping[str, Any]) -> str | None:
    """Why the bound of instance entry ``key`` does not hold (see the module doc), or None
    when it does, or the entry has none or one of at most 0."""
    b = entry.get("bound")
    if b is None or float(b) <= 0.0:  # E_angle is a sum of squares: 0 needs no proof
        return None
    r, why = proofs.record(entry.get("bound_by"))
    if r is None:
        return why
    names = _names(key, entry)
    if r.get("instance") not in names:
        return f"its record is of another instance ({str(r.get('instance'))[:60]!r})"
    if not proves_bounds(r.get("solver")):
        return f"its record's solver {str(r.get('solver'))[:40]!r} proves no bound"
    if r.get("status") not in VERIFIED or r.get("bound_of") != "min E_angle":
        return f"its record's status {str(r.get('status'))[:40]!r} proves no bound on min E_angle"
    stated = r.get("bound")
    if not is_number(stated):
        return "its record states no bound"
    if float(b) > float(stated) + RECOMPUTE_RTOL * max(1.0, abs(float(stated))):
        return f"it lies above the bound its record states ({float(stated)!r})"
    if r.get("solver") == BOUND_PRODUCER:
        return _check_bound_record(proofs, key, entry, r, names)
    return None


def _check_bound_record(proofs: Proofs, key: str, entry: Mapping[str, Any],
                        r: Mapping[str, Any], names: list[str]) -> str | None:
    """A ``bendbench bound`` record: its bound the largest of its parts, its fold recomputed."""
    bm = r.get("bound_method")
    if not isinstance(bm, Mapping):
        return "its bound record states no method"
    parts = [float(bm[k]) for k in BOUND_PARTS if is_number(bm.get(k))]
    if not parts or not _close(max(parts), float(r["bound"])):
        return "its bound record's bound is not the largest of the parts it states"
    fb = proofs.fold(key, entry, names)
    if fb is None:
        return "its instance is not here to recompute the fold bound"
    if not is_number(bm.get("fold_bound")) or not _close(float(bm["fold_bound"]), fb):
        return f"its fold bound is {fb!r} computed here, not {bm.get('fold_bound')!r}"
    return None


def check_model(proofs: Proofs, key: str, m: Mapping[str, Any],
                entry: Mapping[str, Any]) -> str | None:
    """Why model entry ``m`` (of instance entry ``key``, ``entry``) does not hold: its record
    must state its objective, formulation and options, and prove it for ``opt``."""
    r, why = proofs.record(m.get("by"))
    if r is None:
        return why
    if r.get("instance") not in _names(key, entry):
        return f"its record is of another instance ({str(r.get('instance'))[:60]!r})"
    if r.get("formulation") != m.get("formulation") or r.get("status") not in VERIFIED:
        return "its record is of another formulation or has no verified point"
    opts = r.get("options") if isinstance(r.get("options"), Mapping) else {}
    given = m.get("options") if isinstance(m.get("options"), Mapping) else {}
    if any(opts.get(k) != v for k, v in given.items() if k in opts):
        return "its record is of other options"
    if not is_number(r.get("objective")) or not _close(float(r["objective"]),
                                                       float(m["objective"])):
        return f"its record states the objective {r.get('objective')!r}"
    if m.get("status") == "opt" and not (r.get("status") == "optimal"
                                         and r.get("bound_of") is not None):
        return "its record does not prove it optimal"
    return None
