"""A bound is believed only with its proof: every bound of a best-known store, and every value
of its ``models`` entries, traced back to the record that states it before it counts.

A store entry names the record behind its bound (``bound_by``) and a model entry the record
behind its value (``by``): its run id, its cell and the records file (``file``, relative to the
store's folder; an older entry without one is looked for among the store folder's
``**/records/*-RUNID.jsonl``). The record is read inside the store's folder through the bounded
reader, and the entry counts only when

- the record is of the same instance (by name or alias), of a prover (a registered exact
  runner or ``bendbench bound``), with a status that proves a bound (optimal, or stopped by a
  limit with its dual bound: ``feasible``), under the seed's stroke rule
  (:func:`~bendbench.harness.store_checks.proves_e_angle_bound`, what merging a record asks
  too), and states a bound of min E_angle at least as high as the entry's (an entry's bound
  may be lower: cut to its verified point);
- a bound of ``bendbench bound`` is recomputed where it can be: its fold bound (one sparse
  solve) again on the instance, and its stated bound the largest of the parts it states (fold,
  plain blocks, split, Lagrangian blocks). A record that keeps its blocks' evidence (every
  block's bound and status, and the split's shares lambda) has its plain and best block bounds
  summed again and its split bound computed again at those shares (F(lambda) bounds min
  E_angle at every lambda in [0, 1]^K: one weighted fold solve). A ``lift`` bound has its
  B_sing computed again and its bound at most min(B_sing, R_0), R_0 at most the upper value
  it was searched against; R_0 itself is the search's claim, its nodes not replayed. Each
  block's own bound is the block solver's claim, lowered by its margin: that is trusted, as
  docs/reliability.md says;
- a model entry's objective is the one its record states, of the same formulation and options,
  from a record that states a model value and, for ``opt``, proves it (the same predicates as
  merging: :func:`~bendbench.harness.store_checks.states_model_value`, ``proves_model_value``).

:func:`check_bound` and :func:`check_model` say why an entry does not hold (None when it does);
the store drops what does not (:mod:`bendbench.harness.best`).
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from bendbench.algorithms.decompose import block_shape, tile_blocks
from bendbench.algorithms.foldbound import fold_bound, split_value
from bendbench.algorithms.singularities import singular_bound
from bendbench.ground.errors import FormatError
from bendbench.ground.jsonio import is_number
from bendbench.ground.names import inside
from bendbench.harness.records import read_records
from bendbench.harness.rescore import Rescorer
from bendbench.harness.store_checks import (
    BOUND_PRODUCER,
    proves_e_angle_bound,
    proves_model_value,
    states_model_value,
)

#: A run id as bendbench makes them (a records file's name ends with it).
RUN_ID = re.compile(r"\d{8}T\d{6}Z-[0-9a-f]{4}")
#: How far a recomputed bound may differ from the one a record states (relative, from 1 up):
#: the same sparse solve on another machine differs in its last digits.
RECOMPUTE_RTOL = 1e-9
#: The parts of a bound record's ``bound_method`` its bound is the largest of.
BOUND_PARTS = ("fold_bound", "plain_bound", "split_bound", "block_bound", "lift_bound")
#: What a block solve may end as (runners/blocks.BlockAnswer).
BLOCK_STATUSES = frozenset({"optimal", "stopped", "failed"})
#: The fold bound and B_sing of each instance computed in this process, by content digest.
_FOLDS: dict[str, float] = {}
_SINGULAR: dict[str, float] = {}
#: Records files read in this process, by file identity (path, inode, size, mtime, ctime):
#: a process reads a file once however often it opens a store (a bench merges after every
#: cell); at most _PARSED_MAX of them are kept.
_PARSED: dict[tuple[Any, ...], list[dict[str, Any]] | str] = {}
_PARSED_MAX = 256


def _parsed(path: Path) -> list[dict[str, Any]] | str:
    """The whole records of the file at ``path``, or why it cannot be read."""
    try:
        st = path.stat()
        key: tuple[Any, ...] | None = (str(path), st.st_ino, st.st_size, st.st_mtime_ns,
                                       st.st_ctime_ns)
    except OSError:
        key = None
    if key is not None and key in _PARSED:
        return _PARSED[key]
    try:
        out: list[dict[str, Any]] | str = read_records(path)[0]
    except FormatError as exc:
        out = f"its records file cannot be read ({exc.problem[:80]})"
    if key is not None:
        if len(_PARSED) >= _PARSED_MAX:
            _PARSED.pop(next(iter(_PARSED)))
        _PARSED[key] = out
    return out


class Proofs:
    """The records behind a store's entries, each records file read once, inside the folder
    of the store the entry comes from (:meth:`Rescorer.base_of`)."""

    def __init__(self, rescorer: Rescorer) -> None:
        self.rescorer = rescorer
        self._files: dict[Path, list[dict[str, Any]] | str] = {}
        self._found: dict[Path, list[Path]] = {}

    def _records(self, path: Path) -> list[dict[str, Any]] | str:
        if path not in self._files:
            self._files[path] = _parsed(path)
        return self._files[path]

    def _run_files(self, base: Path, run_id: str) -> list[Path]:
        """``base``'s ``**/records/*-RUN_ID.jsonl`` (sorted), the folder walked once."""
        if base not in self._found:
            self._found[base] = sorted(base.glob("**/records/*.jsonl"))
        tail = f"-{run_id}.jsonl"
        return [p for p in self._found[base] if p.name.endswith(tail)]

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
            files = self._run_files(base, run_id)
        for path in files:
            recs = self._records(path)
            if isinstance(recs, str):
                return None, recs
            for r in recs:
                if r.get("run_id") == run_id and r.get("cell") == cell:
                    return r, ""
        return None, "no record of its run and cell is there"

    def fold(self, entry: Mapping[str, Any], names: list[str]) -> float | None:
        """The fold bound of the entry's instance, computed here (None: the instance is not
        here)."""
        return self._computed(_FOLDS, lambda inst: float(fold_bound(inst).bound), entry, names)

    def singular(self, entry: Mapping[str, Any], names: list[str]) -> float | None:
        """B_sing of the entry's instance, computed here (None: the instance is not here)."""
        return self._computed(_SINGULAR, singular_bound, entry, names)

    def _computed(self, cache: dict[str, float], compute: Any, entry: Mapping[str, Any],
                  names: list[str]) -> float | None:
        sha = entry.get("sha256")
        if not isinstance(sha, str):
            return None
        if sha not in cache:  # an instance's content digest fixes its bounds
            inst = self.rescorer.instance(sha, names)
            if inst is None or inst.content_sha256 != sha:
                return None
            cache[sha] = float(compute(inst))
        return cache[sha]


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
    if not proves_e_angle_bound(r):
        return (f"its record (solver {str(r.get('solver'))[:40]!r}, status "
                f"{str(r.get('status'))[:40]!r}) proves no bound on min E_angle")
    stated = float(r["bound"])
    if float(b) > stated + RECOMPUTE_RTOL * max(1.0, abs(stated)):
        return f"it lies above the bound its record states ({stated!r})"
    if r.get("solver") == BOUND_PRODUCER:
        return _check_bound_record(proofs, entry, r, names)
    return None


def _check_bound_record(proofs: Proofs, entry: Mapping[str, Any],
                        r: Mapping[str, Any], names: list[str]) -> str | None:
    """A ``bendbench bound`` record: its bound the largest of its parts, its fold recomputed."""
    bm = r.get("bound_method")
    if not isinstance(bm, Mapping):
        return "its bound record states no method"
    parts = [float(bm[k]) for k in BOUND_PARTS if is_number(bm.get(k))]
    if not parts or not _close(max(parts), float(r["bound"])):
        return "its bound record's bound is not the largest of the parts it states"
    fb = proofs.fold(entry, names)
    if fb is None:
        return "its instance is not here to recompute the fold bound"
    if not is_number(bm.get("fold_bound")) or not _close(float(bm["fold_bound"]), fb):
        return f"its fold bound is {fb!r} computed here, not {bm.get('fold_bound')!r}"
    if "block_bounds" in bm:
        return _check_blocks(proofs, entry, r, bm, names)
    if is_number(bm.get("lift_bound")) and not _close(float(r["bound"]), fb) \
            and float(r["bound"]) > fb:  # the lift carries it (else the fold, checked above)
        return _check_lift(proofs, entry, bm, names)
    return None


def _check_lift(proofs: Proofs, entry: Mapping[str, Any], bm: Mapping[str, Any],
                names: list[str]) -> str | None:
    """A ``lift`` bound: at most min(R_0, the singular classes' bound or B_sing), B_sing computed
    again; R_0 and the classes' bound are the searches' claims (their nodes are not replayed),
    R_0 at most the upper value it searched against."""
    lift, r0, upper = (bm.get(k) for k in ("lift_bound", "lifted_bound", "lift_upper"))
    if not (is_number(r0) and is_number(upper)):
        return "its lift bound states no R_0 and upper value"
    if float(r0) > float(upper) * (1 + RECOMPUTE_RTOL):
        return "its R_0 lies above the upper value it was searched against"
    if "coarse_stride" in bm and (why := _coarse_parts(bm, float(r0))):
        return why
    bs = proofs.singular(entry, names)
    if bs is None:
        return "its instance is not here to recompute B_sing"
    if not _close(float(bm.get("singular_bound", math.nan)), bs):
        return f"its B_sing is {bs!r} computed here, not {bm.get('singular_bound')!r}"
    classes = bm.get("classes_bound")
    singular = max(bs, float(classes) if is_number(classes) else -math.inf)
    if float(lift) > min(singular, float(r0)) + RECOMPUTE_RTOL * max(1.0, abs(float(lift))):
        return "its lift bound lies above min(B_sing, R_0)"
    return None


def _coarse_parts(bm: Mapping[str, Any], r0: float) -> str | None:
    """R_0 through coarse grids: one part for each of the stride^2 offsets, each bound at most
    its upper value, and R_0 their sum."""
    S, parts = bm.get("coarse_stride"), bm.get("coarse_parts")
    if not (isinstance(S, int) and 2 <= S <= 8 and isinstance(parts, list)
            and len(parts) == S * S and all(isinstance(p, list) and len(p) == 6
                                            and all(type(v) is int for v in p[:2])
                                            and all(is_number(v) for v in p[2:4])
                                            for p in parts)):
        return "its coarse grids are not one part for each offset of its stride"
    if sorted((p[0], p[1]) for p in parts) != [(x, y) for x in range(S) for y in range(S)]:
        return "its coarse grids' offsets are not each offset of its stride once"
    if any(float(p[2]) > float(p[3]) * (1 + RECOMPUTE_RTOL) + 1e-12 for p in parts):
        return "a coarse grid's bound lies above the upper value it was searched against"
    if not _close(sum(float(p[2]) for p in parts), r0):
        return "its R_0 is not the sum of its coarse grids' bounds"
    return None


def _check_blocks(proofs: Proofs, entry: Mapping[str, Any], r: Mapping[str, Any],
                  bm: Mapping[str, Any], names: list[str]) -> str | None:
    """A block bound's evidence (records since it is kept): every block's bound and status,
    the plain and best sums, and the split bound's F at its stated shares computed again."""
    K = bm.get("blocks")
    lists = [bm.get(k) for k in ("plain_block_bounds", "block_bounds", "split_lambda")]
    statuses = bm.get("block_status_list")
    if not isinstance(K, int) or not all(isinstance(x, list) and len(x) == K
                                         and all(is_number(v) for v in x) for x in lists) \
            or not isinstance(statuses, list) or len(statuses) != K:
        return "its block evidence is not one bound, status and share per block"
    plain, best, lam = ([float(v) for v in x] for x in lists)
    if not set(statuses) <= BLOCK_STATUSES:
        return f"a block's status is none of {', '.join(sorted(BLOCK_STATUSES))}"
    if bm.get("method") == "blocks" and any(b > 0.0 for b, st in zip(best, statuses, strict=True)
                                            if st == "failed"):
        return "a failed block claims a bound above 0"
    margins = bm.get("block_margins")  # kept since margins came from the solvers' tolerances
    if margins is not None and (not isinstance(margins, list) or len(margins) != K or any(
            (st == "failed") != (m is None) or (m is not None and not (is_number(m) and m >= 0))
            for m, st in zip(margins, statuses, strict=False))):
        return "its block margins are not one per block, each a number >= 0 where not failed"
    for part, values in (("plain_bound", plain), ("block_bound", best)):
        if not is_number(bm.get(part)) or not _close(float(bm[part]), float(sum(values))):
            return f"its {part} is not the sum of its blocks' bounds"
    split = bm.get("split_bound")
    if is_number(split):
        inst = proofs.rescorer.instance(str(entry.get("sha256")), names)
        opts = r.get("options") if isinstance(r.get("options"), Mapping) else {}
        shape = block_shape(opts.get("block"))
        try:
            value = split_value(inst, tile_blocks(inst, shape), np.array(plain),
                                np.array(lam)) if inst is not None and shape else None
        except (ValueError, IndexError):
            return "its split bound's shares do not fit its blocks"
        if value is None:
            return "its instance is not here to recompute the split bound"
        if float(split) > value + RECOMPUTE_RTOL * max(1.0, abs(value)):
            return f"its split bound is {value!r} computed here, not {float(split)!r}"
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
    if r.get("formulation") != m.get("formulation") or not states_model_value(r):
        return ("its record is of another formulation, or states no model value (no verified "
                "point, or an import whose model file was not compared with its map)")
    opts = r.get("options") if isinstance(r.get("options"), Mapping) else {}
    given = m.get("options") if isinstance(m.get("options"), Mapping) else {}
    if any(opts.get(k) != v for k, v in given.items() if k in opts):
        return "its record is of other options"
    if not is_number(r.get("objective")) or not _close(float(r["objective"]),
                                                       float(m["objective"])):
        return f"its record states the objective {r.get('objective')!r}"
    if m.get("status") == "opt" and not proves_model_value(r):
        return "its record does not prove it optimal"
    return None
