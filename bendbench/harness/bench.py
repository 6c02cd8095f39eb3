"""``bendbench bench``: run every cell of a suite, append one record per finished cell.

A suite (``instances/suites/NAME.json``, format ``bendbench.suite/1``, see
instances/FORMATS.md) lists instances and methods; a cell is one (instance, method) pair, a
method one (solver, formulation, options, time limit). Cells whose solver is not available
here become ``skipped`` records with the reason; cells the suite's size caps exclude are not
cells at all.

Records are JSON lines in ``OUT/records/SUITE-RUNID.jsonl``, one run per file, never
rewritten: each finished cell is appended with a single ``write`` and flushed to disk, so a
run killed at any moment (SIGKILL included) loses only the cells still running. ``--resume``
continues the newest run of the suite in ``OUT``: it reads the finished cells (dropping a torn
last line), runs only the missing ones and appends to the same file. After each cell
``OUT/best.json`` is updated: per instance the best verified E_angle with the record that found
it and the best proven lower bound.
"""

from __future__ import annotations

import dataclasses
import datetime as dt
import functools
import hashlib
import json
import os
import platform
import secrets
import socket
import subprocess
import sys
import threading
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import bendbench.instances as _instances
from bendbench.ground.errors import FormatError
from bendbench.ground.instance import Instance, read_instance
from bendbench.ground.jsonio import atomic_open, is_number, load_json, write_json

SUITE_FORMAT = "bendbench.suite/1"
BEST_FORMAT = "bendbench.best/1"
SUITES_DIR = Path(_instances.__file__).resolve().parent / "suites"
REPO = Path(__file__).resolve().parents[2]
#: Statuses whose solver claims were checked and held: their points and bounds count.
VERIFIED = ("optimal", "feasible")
#: Statuses with a point checked (box, integrality) and re-scored by the energy code: their
#: energies count (a solver whose objective disagreed with its point's energy still returned a
#: valid point; only its claims, the bound included, are set aside).
POINTS = ("optimal", "feasible", "objective_mismatch")


@dataclass(frozen=True)
class Method:
    """One way of solving: a solver (or baseline), its formulation and options.

    Attributes:
        solver: runner name.
        formulation: formulation name (None for baselines).
        options: formulation options, or a baseline's own options.
        max_free_pixels: instances with more free pixels are not cells of this method.
        time_limit: seconds (None: the suite's).
    """

    solver: str
    formulation: str | None = None
    options: dict[str, Any] = field(default_factory=dict)
    max_free_pixels: int | None = None
    time_limit: float | None = None

    @property
    def label(self) -> str:
        """A short name for tables: solver/formulation[opt=val,...]."""
        name = self.solver + (f"/{self.formulation}" if self.formulation else "")
        if self.options:
            name += "[" + ",".join(f"{k}={v}" for k, v in sorted(self.options.items())) + "]"
        return name


@dataclass(frozen=True)
class InstanceSpec:
    """Where one suite instance comes from, resolved lazily (``load``)."""

    name: str
    load: Callable[[], Instance]
    source: str
    free_pixels: int | None = None


@dataclass(frozen=True)
class Suite:
    """A parsed suite file."""

    name: str
    description: str
    time_limit: float
    instances: tuple[InstanceSpec, ...]
    methods: tuple[Method, ...]
    path: Path


@dataclass(frozen=True)
class Cell:
    """One (instance, method) pair of a suite, with its stable key."""

    instance: InstanceSpec
    method: Method
    time_limit: float

    @property
    def key(self) -> str:
        """Stable identity of the cell across runs (what ``--resume`` matches on)."""
        opts = json.dumps(self.method.options, sort_keys=True)
        return (f"{self.instance.name}|{self.method.solver}|{self.method.formulation or '-'}|"
                f"{opts}|{self.time_limit:g}")

    @property
    def digest(self) -> str:
        """A short hash of the key, for file names."""
        return hashlib.sha256(self.key.encode()).hexdigest()[:16]


# ---- suites ----------------------------------------------------------------------------------
def suite_path(name_or_path: str) -> Path:
    """The file of a suite given by name (``instances/suites/NAME.json``) or by path."""
    p = Path(name_or_path)
    if p.suffix == ".json" or p.exists():
        return p
    cand = SUITES_DIR / f"{name_or_path}.json"
    if not cand.exists():
        known = ", ".join(sorted(q.stem for q in SUITES_DIR.glob("*.json")))
        raise FormatError(f"unknown suite {name_or_path!r}; known: {known}", "--suite")
    return cand


def _req(obj: dict[str, Any], key: str, kind: type | tuple[type, ...], where: str) -> Any:
    if key not in obj:
        raise FormatError("missing", f"{where}.{key}")
    v = obj[key]
    if not isinstance(v, kind) or (kind is not bool and isinstance(v, bool)):
        raise FormatError(f"must be {getattr(kind, '__name__', kind)}", f"{where}.{key}")
    return v


def _only(obj: dict[str, Any], allowed: set[str], where: str) -> None:
    extra = sorted(set(obj) - allowed)
    if extra:
        raise FormatError(f"unknown field(s) {', '.join(extra)}; allowed: "
                          f"{', '.join(sorted(allowed))}", where)


def load_suite(name_or_path: str) -> Suite:
    """Read and check a suite file; a malformed one raises FormatError naming the field."""
    path = suite_path(name_or_path)
    obj = load_json(path)
    try:
        return _parse_suite(obj, path)
    except FormatError as exc:
        raise exc.at(str(path)) from None


def _parse_suite(obj: Any, path: Path) -> Suite:
    if not isinstance(obj, dict):
        raise FormatError("a suite is a JSON object")
    _only(obj, {"format", "name", "description", "time_limit", "instances", "methods"}, "suite")
    if obj.get("format") != SUITE_FORMAT:
        raise FormatError(f"must be {SUITE_FORMAT!r}", "format")
    name = _req(obj, "name", str, "suite")
    t = _req(obj, "time_limit", (int, float), "suite")
    if not t > 0:
        raise FormatError("must be > 0", "time_limit")
    specs: list[InstanceSpec] = []
    for k, entry in enumerate(_req(obj, "instances", list, "suite")):
        specs.extend(_instance_specs(entry, f"instances[{k}]", path))
    names = [s.name for s in specs]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise FormatError(f"instance(s) listed twice: {', '.join(dup)}", "instances")
    methods = [_method(m, f"methods[{k}]") for k, m in enumerate(_req(obj, "methods", list,
                                                                        "suite"))]
    if not methods:
        raise FormatError("needs at least one method", "methods")
    return Suite(name, str(obj.get("description", "")), float(t), tuple(specs), tuple(methods),
                 path)


def _load_with_w_beta(load: Callable[[], Instance], w: float, name: str) -> Instance:
    return dataclasses.replace(load(), w_beta=w, name=name)


def _with_w_beta(load: Callable[[], Instance], w: float, name: str) -> Callable[[], Instance]:
    # a partial of a module-level function, so that a cell pickles (Dask ships cells)
    return functools.partial(_load_with_w_beta, load, w, name)


def _instance_specs(entry: Any, where: str, suite_file: Path) -> list[InstanceSpec]:
    from bendbench.instances.library import LIBRARY_DIR

    if not isinstance(entry, dict):
        raise FormatError("must be an object", where)
    _only(entry, {"library", "file", "generate", "sketch", "downsample", "w_beta"}, where)
    kinds = [k for k in ("library", "file", "generate", "sketch") if k in entry]
    if len(kinds) != 1:
        raise FormatError("needs exactly one of library, file, generate, sketch", where)
    kind = kinds[0]
    if kind == "library":
        lib = _req(entry, "library", str, where)
        p = LIBRARY_DIR / f"{lib}.json"
        if not p.exists():
            raise FormatError(f"no library instance {lib!r}", f"{where}.library")
        base = InstanceSpec(lib, functools.partial(read_instance, p), f"library:{lib}")
    elif kind == "file":
        p = Path(_req(entry, "file", str, where))
        p = p if p.is_absolute() else (suite_file.parent / p)
        if not p.exists():
            raise FormatError(f"no such file {str(p)!r}", f"{where}.file")
        base = InstanceSpec(p.stem, functools.partial(read_instance, p), f"file:{p}")
    elif kind == "generate":
        from bendbench.instances import generate
        from bendbench.instances.registry import instance_name

        g = _req(entry, "generate", dict, where)
        _only(g, {"family", "size", "width", "height", "seed", "mask", "noise", "gaps"},
              f"{where}.generate")
        w = int(g.get("width", g.get("size", 0)))
        h = int(g.get("height", w))
        kw = {k: g[k] for k in ("seed", "mask", "noise", "gaps") if k in g}
        fam = _req(g, "family", str, f"{where}.generate")
        nm = instance_name(fam, w, h, kw.get("seed", 0), kw.get("mask", "full"),
                           kw.get("noise", 0.0), kw.get("gaps", 0.0))
        base = InstanceSpec(nm, functools.partial(generate, fam, w, h, **kw), f"generate:{nm}")
    else:
        base = _sketch_spec(entry, where)
        if base is None:
            return []
    ws = entry.get("w_beta", [None])
    if not isinstance(ws, list) or not ws or not all(w is None or (is_number(w) and w >= 0)
                                                     for w in ws):
        raise FormatError("must be a non-empty list of weights >= 0", f"{where}.w_beta")
    out = []
    for w in ws:
        if w is None:
            out.append(base)
        else:
            nm = f"{base.name}-wb{w:g}"
            out.append(InstanceSpec(nm, _with_w_beta(base.load, float(w), nm),
                                    f"{base.source} w_beta={w:g}"))
    return out


def _sketch_spec(entry: dict[str, Any], where: str) -> InstanceSpec | None:
    """A real sketch from ``../shared/sketches`` (None when that folder is absent)."""
    from bendbench.instances import sketch

    ref = _req(entry, "sketch", str, where)
    k = entry.get("downsample", 1)
    if not isinstance(k, int) or isinstance(k, bool) or k < 1:
        raise FormatError("must be an integer >= 1", f"{where}.downsample")
    root = sketch.sketches_dir()
    if root is None:
        return None
    strokes, mask = sketch.layer_files(root, ref)
    name = sketch.layer_name(ref, k)
    return InstanceSpec(name, functools.partial(sketch.import_sketch, strokes, mask, k, name),
                        f"sketch:{ref}" + (f" downsample {k}" if k > 1 else ""))


def _method(obj: Any, where: str) -> Method:
    if not isinstance(obj, dict):
        raise FormatError("must be an object", where)
    _only(obj, {"solver", "formulation", "options", "max_free_pixels", "time_limit"}, where)
    solver = _req(obj, "solver", str, where)
    form = obj.get("formulation")
    if form is not None and not isinstance(form, str):
        raise FormatError("must be a string", f"{where}.formulation")
    opts = obj.get("options", {})
    if not isinstance(opts, dict):
        raise FormatError("must be an object", f"{where}.options")
    cap = obj.get("max_free_pixels")
    if cap is not None and (not isinstance(cap, int) or isinstance(cap, bool) or cap < 1):
        raise FormatError("must be an integer >= 1", f"{where}.max_free_pixels")
    t = obj.get("time_limit")
    if t is not None and (not is_number(t) or t <= 0):
        raise FormatError("must be a number > 0", f"{where}.time_limit")
    _check_method(solver, form, opts, where)
    return Method(solver, form, dict(opts), cap, None if t is None else float(t))


def _check_method(solver: str, form: str | None, opts: dict[str, Any], where: str) -> None:
    """Unknown solvers, formulations, options and classes are errors of the suite file."""
    from bendbench.models import get_formulation
    from bendbench.models.common import resolve_choices
    from bendbench.runners.run import get_runner, solver_options

    try:
        r = get_runner(solver)
        if r.is_baseline:
            if form is not None:
                raise FormatError(f"{solver} is a baseline and takes no formulation")
            resolve_choices(r.options, opts, f"baseline {solver}")
        else:
            if form is None:
                raise FormatError(f"solver {solver} needs a formulation")
            f = get_formulation(form)
            why = r.refuses(f)
            if why:
                raise FormatError(why)
            solver_options(r, f, dict(opts))
    except FormatError as exc:
        raise FormatError(exc.problem, where) from None


def cells(suite: Suite, solvers: list[str] | None = None,
          formulations: list[str] | None = None, time_limit: float | None = None
          ) -> list[Cell]:
    """Every (instance, method) cell of ``suite``, filtered by solver and formulation names
    (``--solvers``, ``--formulations``; baselines pass a formulation filter), with the
    methods' size caps applied (which loads each capped instance once to count its pixels)."""
    out = []
    sizes: dict[str, int] = {}
    for m in suite.methods:
        if solvers and m.solver not in solvers:
            continue
        if formulations and m.formulation is not None and m.formulation not in formulations:
            continue
        t = time_limit if time_limit is not None else (m.time_limit or suite.time_limit)
        for spec in suite.instances:
            if m.max_free_pixels is not None:
                if spec.name not in sizes:
                    sizes[spec.name] = spec.load().n_free
                if sizes[spec.name] > m.max_free_pixels:
                    continue
            out.append(Cell(spec, m, float(t)))
    return out


# ---- provenance ------------------------------------------------------------------------------
@functools.cache
def machine() -> dict[str, Any]:
    """What the records say about the machine: OS, CPU, cores, memory, Python."""
    mem = None
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemTotal:"):
                mem = round(int(line.split()[1]) / 2**20, 1)
    except OSError:
        pass
    cpu = platform.processor() or ""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return {"system": platform.platform(), "cpu": cpu, "cores": os.cpu_count(),
            "memory_gib": mem, "python": platform.python_version()}


@functools.cache
def git_commit() -> str:
    """The project's git commit (``+dirty`` when the tree has changes), or ``unknown``."""
    try:
        head = subprocess.run(["git", "rev-parse", "HEAD"], cwd=REPO, capture_output=True,
                              text=True, timeout=10, check=True).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"],
                               cwd=REPO, capture_output=True, text=True, timeout=10).stdout
        return head + ("+dirty" if dirty.strip() else "")
    except (OSError, subprocess.SubprocessError):
        return "unknown"


# ---- records ---------------------------------------------------------------------------------
def read_records(path: str | os.PathLike[str]) -> tuple[list[dict[str, Any]], bool]:
    """The records of one JSON-lines file, and whether its last line was torn (a write cut
    short by a kill; it is dropped). A malformed line elsewhere raises FormatError."""
    text = Path(path).read_text(encoding="utf-8")
    lines = text.split("\n")
    out, torn = [], False
    for k, line in enumerate(lines):
        if not line.strip():
            continue
        try:
            rec = json.loads(line)
        except json.JSONDecodeError:
            if k >= len(lines) - 2 and not text.endswith("\n"):
                torn = True
                continue
            raise FormatError(f"line {k + 1} is not JSON", str(path)) from None
        if not isinstance(rec, dict) or "cell" not in rec:
            raise FormatError(f"line {k + 1} is not a bench record", str(path))
        out.append(rec)
    return out, torn


def record_files(out_dir: str | os.PathLike[str]) -> list[Path]:
    """Every record file under ``OUT/records``, oldest run first."""
    d = Path(out_dir) / "records"
    return sorted(d.glob("*.jsonl"), key=lambda p: (p.stat().st_mtime, p.name))


def all_records(paths: list[Path]) -> list[dict[str, Any]]:
    """Records of several files merged: duplicates (same run and cell) kept once."""
    seen: set[tuple[str, str]] = set()
    out = []
    for p in paths:
        recs, _ = read_records(p)
        for r in recs:
            k = (str(r.get("run_id")), str(r["cell"]))
            if k not in seen:
                seen.add(k)
                out.append(r)
    return out


class RecordFile:
    """An append-only JSON-lines file; each record one ``write`` of one line, then fsync."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self._lock = threading.Lock()
        path.parent.mkdir(parents=True, exist_ok=True)

    def append(self, rec: dict[str, Any]) -> None:
        """Append ``rec`` as one line (no NaN; numpy scalars become plain numbers)."""
        line = json.dumps(rec, allow_nan=False, default=_plain) + "\n"
        with self._lock:
            fd = os.open(self.path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
            try:
                os.write(fd, line.encode("utf-8"))
                os.fsync(fd)
            finally:
                os.close(fd)


def _plain(v: Any) -> Any:
    if hasattr(v, "item"):
        return v.item()
    return str(v)


def _finite(v: Any) -> Any:
    """NaN and infinities (JSON cannot hold them) become None, recursively."""
    if isinstance(v, float) and not (v == v and abs(v) != float("inf")):
        return None
    if isinstance(v, dict):
        return {k: _finite(x) for k, x in v.items()}
    if isinstance(v, list | tuple):
        return [_finite(x) for x in v]
    return v


def flat_record(rec: dict[str, Any], cell: Cell, suite: str, run_id: str,
                inst: Instance | None) -> dict[str, Any]:
    """The run record with the bench's provenance and the table's columns flattened."""
    raw = rec.get("raw") or {}
    pol = rec.get("polished") or {}
    out = dict(rec)
    out.update({
        "cell": cell.key, "run_id": run_id, "suite": suite, "method": cell.method.label,
        "instance": cell.instance.name, "source": cell.instance.source,
        "free_pixels": inst.n_free if inst is not None else rec.get("free_pixels"),
        "width": inst.width if inst is not None else rec.get("width"),
        "height": inst.height if inst is not None else rec.get("height"),
        "w_beta": inst.w_beta if inst is not None else rec.get("w_beta"),
        "time_limit": cell.time_limit,
        "E_angle_raw": raw.get("E_angle"), "E_angle": pol.get("E_angle"),
        "E_L1": pol.get("E_L1"), "E_L1_raw": raw.get("E_L1"),
        "total_s": sum(float(rec.get(k) or 0.0) for k in ("build_s", "solve_s", "polish_s")),
        "finished_at": dt.datetime.now(dt.timezone.utc).isoformat(timespec="seconds"),
        "machine": machine(), "git_commit": git_commit(),
    })
    return _finite(out)


# ---- best known values -----------------------------------------------------------------------
def update_best(path: Path, recs: list[dict[str, Any]]) -> dict[str, Any]:
    """Merge ``recs`` into the best-known file at ``path`` (``bendbench.best/1``) and rewrite it
    atomically: per instance the least verified polished E_angle (with the record's run, cell,
    method and time) and the greatest bound proven on min E_angle by a global solver."""
    best: dict[str, Any] = {"format": BEST_FORMAT, "instances": {}}
    if path.exists():
        old = load_json(path)
        if isinstance(old, dict) and old.get("format") == BEST_FORMAT:
            best = old
    table = best["instances"]
    for r in recs:
        if r.get("status") not in POINTS or r.get("E_angle") is None:
            continue
        entry = table.setdefault(r["instance"], {"free_pixels": r.get("free_pixels")})
        ref = {"run_id": r.get("run_id"), "cell": r["cell"], "method": r.get("method"),
               "total_s": r.get("total_s"), "git_commit": r.get("git_commit")}
        if entry.get("E_angle") is None or r["E_angle"] < entry["E_angle"]:
            entry["E_angle"] = r["E_angle"]
            entry["found_by"] = ref
        if r.get("bound_of") == "min E_angle" and r.get("bound") is not None \
                and r.get("status") in VERIFIED:
            b = float(r["bound"])
            if entry.get("bound") is None or b > entry["bound"]:
                entry["bound"] = b
                entry["bound_by"] = ref
    for entry in table.values():
        if entry.get("E_angle") is not None and entry.get("bound") is not None:
            e, b = entry["E_angle"], entry["bound"]
            entry["gap"] = (e - b) / max(abs(e), 1e-6)
    best["instances"] = dict(sorted(table.items()))
    write_json(path, best)
    return best


# ---- running ---------------------------------------------------------------------------------
@dataclass
class RunSummary:
    """What a bench run did."""

    run_id: str
    records_path: Path
    done: int = 0
    skipped: int = 0
    failed: int = 0
    resumed: int = 0
    to_run: int = 0
    scheduler: str = "local"


@dataclass(frozen=True)
class CellTask:
    """Everything one cell needs to run anywhere: a local thread or a Dask worker.

    Attributes:
        cell: the (instance, method) pair and its time limit.
        suite: the suite's name; run_id: the run the record belongs to.
        threads: solver threads (and BLAS threads of the solver's process) for this cell.
        scheduler: where the cell runs, for the record (``local``, ``dask-local``,
            ``dask@ADDRESS``).
        attempt: 1, or 2 when the cell is retried after its worker was lost.
        command: the command line, stored in the record.
        instance: the loaded instance when it travels with the task (Dask: workers need no
            access to the instance files); None loads it from ``cell.instance`` where it runs.
        retried_after: why the previous attempt ended (a lost worker), for the record.
    """

    cell: Cell
    suite: str
    run_id: str
    threads: int = 1
    scheduler: str = "local"
    attempt: int = 1
    command: str | None = None
    instance: Instance | None = None
    retried_after: str | None = None

    @property
    def key(self) -> str:
        """A task name unique to this run, cell and attempt (what Dask calls the task)."""
        return f"bendbench-{self.run_id}-{self.cell.digest}-a{self.attempt}"


@dataclass
class CellResult:
    """A finished cell: its flattened record and, when it found one, its polished solution
    (a :class:`bendbench.ground.solution.Solution`) with the instance it solves."""

    cell: Cell
    record: dict[str, Any]
    solution: Any = None
    instance: Instance | None = None


def execute_cell(task: CellTask, where: dict[str, Any] | None = None) -> CellResult:
    """Run one cell here: load the instance (unless it came with the task), run the method in a
    child process with limits (:func:`bendbench.runners.run.run`), verify, polish, flatten.

    Nothing is written: the caller (the process that owns the results store) appends the
    record and writes the solution. ``where`` (worker address, host, ...) goes into the record;
    by default this host and process.
    """
    from bendbench.runners.run import run

    cell = task.cell
    place = {"scheduler": task.scheduler, "worker": "local", "host": socket.gethostname(),
             "pid": os.getpid(), **(where or {})}
    inst = task.instance
    if inst is None:
        try:
            inst = cell.instance.load()
        except (FormatError, OSError) as exc:
            return CellResult(cell, error_record(task, f"instance not loadable: {exc}", None,
                                                       place))
    try:
        res = run(inst, cell.method.solver, cell.method.formulation, dict(cell.method.options),
                  time_limit=cell.time_limit, threads=task.threads)
    except FormatError as exc:
        return CellResult(cell, error_record(task, str(exc), inst, place), None, inst)
    rec = flat_record(res.record, cell, task.suite, task.run_id, inst)
    rec.update(_task_fields(task, place))
    return CellResult(cell, rec, res.solution, inst)


def error_record(task: CellTask, message: str, inst: Instance | None,
                 where: dict[str, Any] | None = None) -> dict[str, Any]:
    """The record of a cell that ended without a run record (status ``error``)."""
    m = task.cell.method
    rec = {"status": "error", "message": message, "solver": m.solver,
           "formulation": m.formulation, "options": m.options, "threads": task.threads}
    out = flat_record(rec, task.cell, task.suite, task.run_id, inst)
    out.update(_task_fields(task, where or {"scheduler": task.scheduler}))
    return out


def _task_fields(task: CellTask, where: dict[str, Any]) -> dict[str, Any]:
    out: dict[str, Any] = {"where": where, "scheduler": task.scheduler,
                           "attempt": task.attempt}
    if task.retried_after:
        out["retried_after"] = task.retried_after
    if task.command:
        out["command"] = task.command
    return out


def new_run_id() -> str:
    """A sortable, unique run id: UTC time stamp and 4 random hex digits."""
    return dt.datetime.now(dt.timezone.utc).strftime("%Y%m%dT%H%M%SZ") + "-" + secrets.token_hex(2)


def latest_run(out_dir: Path, suite: str) -> Path | None:
    """The newest record file of ``suite`` in ``out_dir`` (None if there is none)."""
    files = sorted((out_dir / "records").glob(f"{suite}-*.jsonl"))
    return files[-1] if files else None


def run_suite(suite: Suite, out_dir: str | os.PathLike[str], jobs: int = 1,
              solvers: list[str] | None = None, formulations: list[str] | None = None,
              time_limit: float | None = None, resume: bool = False, quiet: bool = False,
              progress: Callable[..., Any] | None = None, command: str | None = None,
              scheduler: str = "local", threads: int = 1) -> RunSummary:
    """Run the missing cells of ``suite``; return a summary.

    ``scheduler`` says where cells run (:mod:`bendbench.harness.schedulers`): ``local`` (``jobs``
    cells at a time on this machine), ``dask`` (a Dask ``LocalCluster`` of ``jobs``
    single-task workers) or the address of a running Dask scheduler. Each cell runs through
    :func:`bendbench.runners.run.run` (a child process with limits, verification and polish)
    with ``threads`` solver threads. Only this process writes the results store: as each cell
    finishes, its record, flattened (:func:`flat_record`), is appended to the run's file and its
    verified solution written under ``OUT/solutions/RUNID/``. ``command`` (the command line)
    is stored in every record. ``--resume`` (``resume``) works whichever scheduler ran the
    earlier cells: it matches records by cell key.
    """
    from bendbench.harness.schedulers import open_scheduler

    if threads < 1:
        raise FormatError("must be >= 1", "--threads")
    out = Path(out_dir).absolute()
    todo = cells(suite, solvers, formulations, time_limit)
    path = latest_run(out, suite.name) if resume else None
    finished: set[str] = set()
    if path is not None:
        recs, torn = read_records(path)
        if torn:  # rewrite without the torn line before appending to it
            with atomic_open(path) as fh:
                for r in recs:
                    fh.write(json.dumps(r, allow_nan=False) + "\n")
        finished = {r["cell"] for r in recs}
        run_id = recs[0]["run_id"] if recs else path.stem[len(suite.name) + 1:]
    else:
        run_id = new_run_id()
        path = out / "records" / f"{suite.name}-{run_id}.jsonl"
    missing = [c for c in todo if c.key not in finished]
    summary = RunSummary(run_id, path, resumed=len(todo) - len(missing), to_run=len(missing),
                         scheduler=scheduler)
    if not missing:
        return summary
    records = RecordFile(path)
    sol_dir = out / "solutions" / run_id
    bar = _progress_bar(len(todo), summary.resumed, quiet) if progress is None else progress

    def finish(res: CellResult) -> None:
        rec = res.record
        if res.solution is not None and res.instance is not None:
            p = sol_dir / f"{res.cell.digest}.json"
            res.solution.write(p, res.instance)
            rec["solution_file"] = os.path.relpath(p, out)
        records.append(rec)
        st = rec.get("status")
        if st == "skipped":
            summary.skipped += 1
        elif st in POINTS:
            summary.done += 1
        else:
            summary.failed += 1
        update_best(out / "best.json", [rec])
        bar("done", rec)

    with open_scheduler(scheduler, jobs=jobs, threads=threads) as sched:
        summary.scheduler = sched.label
        tasks = [CellTask(c, suite.name, run_id, threads, sched.label, command=command)
                 for c in missing]
        for res in sched.run(tasks, started=lambda t: bar("start", t.cell)):
            finish(res)
    bar("close", None)
    return summary


def _progress_bar(total: int, already: int, quiet: bool) -> Callable[..., Any]:
    """A tqdm bar over the cells: the cell running, done / skipped counts, time left."""
    if quiet:
        return lambda *a: None
    from tqdm import tqdm

    bar = tqdm(total=total, initial=already, unit="cell", dynamic_ncols=True, file=sys.stderr)
    counts = {"skipped": 0, "failed": 0}
    running: list[str] = []
    lock = threading.Lock()

    def update(event: str, what: Any) -> None:
        with lock:
            if event == "start":
                running.append(f"{what.instance.name} {what.method.label}")
            elif event == "done":
                label = f"{what['instance']} {what['method']}"
                if label in running:
                    running.remove(label)
                if what.get("status") == "skipped":
                    counts["skipped"] += 1
                elif what.get("status") not in POINTS:
                    counts["failed"] += 1
                bar.update(1)
            elif event == "close":
                bar.close()
                return
            bar.set_postfix_str(f"skipped {counts['skipped']}, failed {counts['failed']}"
                                + (f" | {running[-1]}" if running else ""), refresh=True)

    return update
