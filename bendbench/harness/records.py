"""Records: the one module that makes, appends, repairs and reads them.

A record is one JSON object on one line of a ``.jsonl`` file, for one finished run of a method
on an instance: a bench cell, a ``solve --record``, an imported external solution. It holds the
verified run record (``bendbench.harness.verify``) and, flattened beside it, what the tables
read: the cell's identity (``cell``, ``run_id``, ``suite``, ``method``), the instance, the
energies, the total time and the provenance (machine, commit, time stamp). Files are
append-only: each record is one ``write`` of one line, then fsync, so a run killed at any moment
loses only the records not yet written; a torn last line (a write cut short) is dropped when the
file is read and removed by :func:`repair`. Format: instances/FORMATS.md, "Bench records".
"""

from __future__ import annotations

import errno
import gzip
import hashlib
import json
import math
import os
import threading
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any, TypedDict, cast

from bendbench.ground.errors import FormatError
from bendbench.ground.instance import Instance
from bendbench.ground.jsonio import atomic_open, atomic_write_with, loads, read_text
from bendbench.harness.provenance import git_commit, machine, now

#: Statuses whose solver claims were checked and held: their points and bounds count.
VERIFIED = ("optimal", "feasible")
#: Statuses with a point checked (box, integrality) and re-scored by the energy code: their
#: energies count (a solver whose objective disagreed with its point's energy still returned a
#: valid point; only its claims, the bound included, are set aside).
POINTS = ("optimal", "feasible", "objective_mismatch")


def _plain(v: Any) -> Any:
    if hasattr(v, "item"):
        return v.item()
    return str(v)


def finite(v: Any) -> Any:
    """NaN and infinities (JSON cannot hold them) become None, recursively."""
    if isinstance(v, float) and not (v == v and abs(v) != float("inf")):
        return None
    if isinstance(v, dict):
        return {k: finite(x) for k, x in v.items()}
    if isinstance(v, list | tuple):
        return [finite(x) for x in v]
    return v


def encode(rec: dict[str, Any]) -> str:
    """One record as one line of JSON (no NaN; numpy scalars become plain numbers)."""
    return json.dumps(rec, allow_nan=False, default=_plain) + "\n"


def method_label(solver: str, formulation: str | None, options: Mapping[str, Any]) -> str:
    """A method's short name for tables: ``solver/formulation[opt=val,...]`` (the options as
    given, sorted)."""
    name = solver + (f"/{formulation}" if formulation else "")
    if options:
        name += "[" + ",".join(f"{k}={v}" for k, v in sorted(options.items())) + "]"
    return name


def cell_key(instance: str, solver: str, formulation: str | None, options: Mapping[str, Any],
             time_limit: float | None) -> str:
    """A cell's stable identity across runs (what ``--resume`` matches on):
    ``INSTANCE|SOLVER|FORMULATION|OPTIONS|LIMIT``, options as sorted JSON, ``-`` for none."""
    opts = json.dumps(dict(options), sort_keys=True)
    limit = "-" if time_limit is None else f"{time_limit:g}"
    return f"{instance}|{solver}|{formulation or '-'}|{opts}|{limit}"


def key_digest(key: str) -> str:
    """A short hash of a cell key, for the file names of its solutions."""
    return hashlib.sha256(key.encode()).hexdigest()[:16]


class RunRecord(TypedDict, total=False):
    """What one run of a method on an instance says (:func:`run_record`): the instance's size,
    the method, the status with its message, and for a run that ended with a point its
    energies (``raw``: the solver's point, ``polished``: after the polish QP), objective,
    bound and times (seconds). Runners and verification add further fields of their own."""

    instance: str
    width: int
    height: int
    free_pixels: int
    edges: int
    w_beta: float
    formulation: str | None
    options: dict[str, Any]
    solver: str
    solver_kind: str
    status: str
    message: str | None
    objective: float | None
    bound: float | None
    raw: dict[str, Any] | None
    polished: dict[str, Any] | None
    build_s: float | None
    solve_s: float | None
    polish_s: float | None
    solver_version: str | None
    time_limit: float | None
    threads: int
    objective_energy: str | None
    gap: float | None
    bound_of: str | None
    nodes: int | None
    wall_s: float | None
    start_objective: float | None
    tolerances: dict[str, float]
    shear: float | None


class Record(RunRecord, total=False):
    """A record as written (:func:`make_record`): the run record with the cell's identity, the
    columns the tables read and provenance."""

    cell: str
    run_id: str
    suite: str
    method: str
    source: str
    instance_sha256: str | None
    stroke_rule: str
    E_angle_raw: float | None
    E_angle: float | None
    E_L1: float | None
    E_L1_raw: float | None
    total_s: float
    finished_at: str
    machine: dict[str, Any]
    git_commit: str | None


def run_record(inst: Instance | None, *, solver: str, formulation: str | None,
               options: Mapping[str, Any], status: str, **fields: Any) -> RunRecord:
    """The one constructor of a run record: the instance's fields (name, width, height,
    free_pixels, edges, w_beta; when it was loaded), the method (formulation, options,
    solver), the status, then ``fields`` (message, solver_kind, energies, times, ...) in
    their order. Verification, a skipped or failed cell and an imported solution all build
    theirs here."""
    rec: dict[str, Any] = {}
    if inst is not None:
        rec.update(instance=inst.name, width=inst.width, height=inst.height,
                   free_pixels=inst.n_free, edges=inst.n_edges, w_beta=inst.w_beta)
    rec.update(formulation=formulation, options=dict(options), solver=solver, status=status)
    rec.update(fields)
    return cast(RunRecord, rec)


def make_record(run: RunRecord, *, cell: str, run_id: str, suite: str, method: str,
                instance: str, source: str, time_limit: float | None,
                inst: Instance | None = None, **extra: Any) -> Record:
    """A record: the run record ``run`` (:class:`bendbench.harness.verify.RunOutcome`'s)
    with the identity and the columns the tables read flattened beside it, and provenance.

    Args:
        run: the verified run record (raw and polished energies, times, status, ...).
        cell: the cell key (what ``--resume`` and the report match on).
        run_id: the run the record belongs to.
        suite: the suite's name (``solve`` for ``bendbench solve``, ``external`` for imports).
        method: the method label (``Method.label``).
        instance: the instance's name.
        source: where the instance came from.
        time_limit: the run's limit in seconds (None: none, as an external solve).
        inst: the instance (its size fields), when it was loaded.
        extra: further fields, set last.
    """
    raw = run.get("raw") or {}
    pol = run.get("polished") or {}
    out = dict(run)
    out.update({
        "cell": cell, "run_id": run_id, "suite": suite, "method": method,
        "instance": instance, "source": source,
        "free_pixels": inst.n_free if inst is not None else run.get("free_pixels"),
        "width": inst.width if inst is not None else run.get("width"),
        "height": inst.height if inst is not None else run.get("height"),
        "w_beta": inst.w_beta if inst is not None else run.get("w_beta"),
        "instance_sha256": inst.content_sha256 if inst is not None
        else run.get("instance_sha256"),
        "stroke_rule": str((run.get("options") or {}).get("strokes", "first")),
        "time_limit": time_limit,
        "E_angle_raw": raw.get("E_angle"), "E_angle": pol.get("E_angle"),
        "E_L1": pol.get("E_L1"), "E_L1_raw": raw.get("E_L1"),
        "total_s": sum(float(run.get(k) or 0.0) for k in ("build_s", "solve_s", "polish_s")),
        "finished_at": now(), "machine": machine(), "git_commit": git_commit(),
    })
    out.update(extra)
    return cast(Record, finite(out))


class RecordFile:
    """An append-only JSON-lines file; each record one ``write`` of one line, then fsync."""

    def __init__(self, path: str | os.PathLike[str]) -> None:
        self.path = Path(path)
        self._lock = threading.Lock()
        self.path.parent.mkdir(parents=True, exist_ok=True)

    def append(self, rec: dict[str, Any]) -> None:
        """Append ``rec`` as one line. A file whose last line lacks its newline (a write cut
        short) gets one first, so the new record starts a line of its own."""
        line = encode(rec).encode("utf-8")
        with self._lock:
            try:  # never through a link: it would write into the file it points at
                fd = os.open(self.path, os.O_RDWR | os.O_APPEND | os.O_CREAT | os.O_NOFOLLOW,
                             0o644)
            except OSError as exc:
                if exc.errno == errno.ELOOP:
                    raise FormatError("is a symbolic link: refusing to append through it",
                                      None, str(self.path)) from None
                raise
            try:
                size = os.fstat(fd).st_size
                if size and os.pread(fd, 1, size - 1) != b"\n":
                    line = b"\n" + line
                os.write(fd, line)
                os.fsync(fd)
            finally:
                os.close(fd)


#: Fields every reader of records relies on: name -> what it must be (``str``: a string of at
#: most 2000 characters; ``number``: a finite number or null).
_SHAPE = {"cell": "str", "instance": "str", "method": "str", "status": "str?",
          "suite": "str?", "run_id": "str?", "solver": "str?", "E_angle": "number",
          "E_angle_raw": "number", "bound": "number", "total_s": "number+",
          "free_pixels": "number+", "time_limit": "number+", "w_beta": "number+",
          "solve_s": "number+", "build_s": "number+", "polish_s": "number+",
          "options": "object?", "polished": "object?", "raw": "object?",
          "solution_file": "str?", "source": "str?", "formulation": "str?"}


def check_shape(rec: dict[str, Any], where: str, path: str) -> None:
    """A record's fields of the types the tables read (:data:`_SHAPE`), else a FormatError
    naming the line and the field: a hand-edited or planted record never reaches them."""
    for key, kind in _SHAPE.items():
        v = rec.get(key)
        if kind.startswith("str"):
            if v is None and kind.endswith("?"):
                continue
            if not isinstance(v, str) or not v or len(v) > 2000:
                raise FormatError("must be a non-empty string"
                                  + (" (the record has none)" if v is None else ""),
                                  f"{where}.{key}", path)
        elif kind == "object?":
            if v is not None and not isinstance(v, dict):
                raise FormatError("must be an object or null", f"{where}.{key}", path)
        elif v is not None and not (isinstance(v, int | float) and not isinstance(v, bool)
                                    and math.isfinite(v)):
            raise FormatError("must be a finite number or null", f"{where}.{key}", path)
        elif v is not None and kind == "number+" and v < 0:
            raise FormatError("must not be negative", f"{where}.{key}", path)


#: Where a results folder keeps the instances its runs used, by content digest
#: (``OUT/instances/SHA.json.gz``): what a record's point is re-scored on when no shipped
#: source rebuilds its instance (a suite file of the user's own).
INSTANCES_DIR = "instances"


def results_root(record_file: str | os.PathLike[str]) -> Path:
    """The results folder a record file belongs to (the folder above ``records/``, or the
    file's own folder): what its records' ``solution_file`` paths are relative to."""
    p = Path(record_file)
    return p.parent.parent if p.parent.name == "records" else p.parent


def instance_file(folder: str | os.PathLike[str], sha: str) -> Path:
    """``folder/instances/SHA.json.gz``: the kept instance of content digest ``sha``."""
    return Path(folder) / INSTANCES_DIR / f"{sha}.json.gz"


def keep_instance(folder: str | os.PathLike[str], inst: Instance) -> Path:
    """Keep ``inst`` in ``folder/instances/`` under its content digest (once: an existing
    file is left as it is; deterministic gzip bytes, written atomically)."""
    path = instance_file(folder, inst.content_sha256)
    if not path.exists():
        path.parent.mkdir(parents=True, exist_ok=True)
        data = gzip.compress(json.dumps(inst.to_json(), sort_keys=True).encode(), mtime=0)
        atomic_write_with(path, lambda tmp: Path(tmp).write_bytes(data))
    return path


def _cut_short(line: str) -> bool:
    """Whether a line that is not a record is a write cut short (its JSON syntax ends too
    early), not a whole line of something else (a number past the caps, a lone surrogate,
    nesting too deep: those are refused, never dropped as torn)."""
    try:
        json.loads(line)
    except json.JSONDecodeError as exc:
        # a whole value followed by more ("Extra data": a complete record and stray bytes)
        # is no write cut short, nor is a syntax error before the line's end
        return exc.msg != "Extra data" and (exc.pos >= len(line.rstrip())
                                            or exc.msg.startswith("Unterminated string"))
    except (ValueError, RecursionError):
        pass
    return False


def read_records(path: str | os.PathLike[str]) -> tuple[list[dict[str, Any]], bool]:
    """The records of one JSON-lines file, and whether its last line was torn (a write cut
    short by a kill, with or without a newline after it; it is dropped). Any other malformed
    line raises FormatError."""
    text = read_text(path)  # a regular file, capped as it is read
    lines = text.split("\n")
    last = max((k for k, line in enumerate(lines) if line.strip()), default=-1)
    out, torn = [], False
    for k, line in enumerate(lines):
        if not line.strip():
            continue
        try:
            rec = loads(line)  # strict, numbers capped (a FormatError for anything else)
        except FormatError as exc:
            if k == last and _cut_short(line):  # by a kill, with or without the newline
                torn = True
                continue
            raise FormatError(f"line {k + 1}: {exc.problem}", None, str(path)) from None
        if not isinstance(rec, dict) or "cell" not in rec:
            raise FormatError(f"line {k + 1} is not a record (no cell key)", None, str(path))
        out.append(rec)
    return out, torn


def repair(path: str | os.PathLike[str]) -> list[dict[str, Any]]:
    """Rewrite a record file without its torn line (atomically); return its records."""
    recs, torn = read_records(path)
    if torn:
        with atomic_open(path) as fh:
            for r in recs:
                fh.write(encode(r))
    return recs


def record_files(out_dir: str | os.PathLike[str]) -> list[Path]:
    """Every record file under ``OUT/records``, oldest run first."""
    d = Path(out_dir) / "records"
    return sorted(d.glob("*.jsonl"), key=lambda p: (p.stat().st_mtime, p.name))


def all_records(paths: list[Path]) -> list[dict[str, Any]]:
    """Records of several files merged: duplicates (same run and cell) kept once."""
    return unique_records(read_records(p)[0] for p in paths)


def unique_records(groups: Iterable[list[dict[str, Any]]]) -> list[dict[str, Any]]:
    """Groups of records (one per file) merged, duplicates (same run and cell) kept once."""
    seen: set[tuple[str, str]] = set()
    out = []
    for recs in groups:
        for r in recs:
            k = (str(r.get("run_id")), str(r["cell"]))
            if k not in seen:
                seen.add(k)
                out.append(r)
    return out
