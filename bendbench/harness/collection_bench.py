"""Reference values of a collection from the solvers run on its files, MIPLIB's way:
``bendbench bench-collection DIR``.

For every model of an exported collection (``DIR/manifest.csv``) and every file solver that
solves its class to global optimality (:data:`bendbench.runners.model_files.FILE_SOLVERS`:
HiGHS on the MILPs and the convex QP, SCIP on every class; the project's own ``lift``
search on the exact ``miqp_gauge`` models, from the instance their map names), the solver
reads the model's file as it is (its preferred format among those written) in a child
process, on one thread, within a node limit (deterministic) and a wall-clock cap, from the
model's own ``.sol`` where the collection has one. Its incumbent is checked against the model
rebuilt from the file's sealed map (bounds, integrality, every row:
:func:`bendbench.harness.feasibility.check_point`) and scored in the model's own objective by
the project's code (an .nl file's epigraph columns left aside: the terms at the point); the
solver's own objective is kept beside it, never used.

What each solve said is one answer file, ``DIR/bench/answers/NAME.SOLVER.json``, and its raw
point ``DIR/bench/points/NAME.SOLVER.sol`` (``=obj=`` the re-scored value, then ``COLUMN
VALUE`` lines); both are written atomically, so a run that is stopped resumes where it was (an
answer whose model file, solver, format and limits are the same is kept, after its point has
been read, hashed, checked and scored again; an answer whose point does not pass is solved
again). Then, for every model, from the answers and the collection's
values at export time (``model_objective``, ``model_status``, ``model_bound`` of the
manifest the export wrote: the best-known store's, re-scored when the collection was written;
kept apart in ``DIR/bench/export_values.json`` when bench-collection first reads that manifest,
so that a later run never takes an earlier run's references for the export's):

- the primal value is the least re-scored objective of a feasible point;
- the dual value is the greatest bound a solver's status proves (optimal, or stopped by a
  limit) that does not lie above the primal value by more than the solver tolerance
  (:func:`bendbench.harness.gaps.max_bound_tolerance`; a bound above it is listed as a
  contradiction, never used);
- the status is ``opt`` when the dual value certifies the primal one
  (:func:`~bendbench.harness.collection_values.proves`), else ``best`` with the dual value
  when there is one.

The manifest's model columns and ``collection.solu`` are written again with them, and each
model file whose columns the best point covers gets its ``.sol`` beside it.
"""

from __future__ import annotations

import csv
import fnmatch
import hashlib
import io
import os
import time
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor, as_completed
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from bendbench.ground.colmap import (
    CONSTANT_COLUMN,
    FILE_FORMATS,
    column_names,
    content_sha256,
    map_path,
)
from bendbench.ground.errors import FormatError
from bendbench.ground.jsonio import load_json, sha256_of, write_json, write_text
from bendbench.ground.names import inside, plain_name
from bendbench.ground.options import ModelClass
from bendbench.harness.collection_shared import SHARED, score_point, shared_points
from bendbench.harness.collection_sols import write_miplib_sol
from bendbench.harness.collection_twins import TWIN_POINT, twin_bounds, twin_points
from bendbench.harness.collection_values import (
    Reference,
    export_values,
    number,
    reference,
    save_export_values,
)
from bendbench.harness.external import find_instance, map_jumps
from bendbench.harness.feasibility import load_map, tight_epigraphs
from bendbench.harness.manifest import SOLU_FILE, manifest_text, read_manifest, write_solu
from bendbench.harness.schedulers import ended_on_interrupt
from bendbench.harness.solution_files import read_solution_file
from bendbench.runners.base import ModelSize
from bendbench.runners.model_files import FILE_SOLVERS, FileAnswer, FileLimits
from bendbench.runners.run import call_in_child, stopping

#: Where the answers and raw points live inside the collection folder.
ANSWERS, POINTS = Path("bench") / "answers", Path("bench") / "points"
ANSWER_FORMAT = "bendbench.collection-answer/1"
#: The table of every answer (one row per solve), beside the manifest.
ANSWERS_TABLE = Path("bench") / "answers.csv"
ANSWER_COLUMNS = ("name", "solver", "file_format", "status", "message", "objective",
                  "objective_rescored", "feasible", "bound", "nodes", "seconds", "hit_wall",
                  "started_from_sol", "version")
#: The default limits: nodes per solve and the wall-clock cap (seconds).
DEFAULT_NODES, DEFAULT_SECONDS = 20000, 120.0


@dataclass
class Task:
    """One solve: model ``name`` (its manifest row for ``fmt``), by ``solver``, of ``file``."""

    name: str
    solver: str
    fmt: str
    file: Path
    row: dict[str, str]


@dataclass
class BenchSummary:
    """What a bench-collection run did: solves run, kept from before and left unsolved, models
    with each .solu status, contradictions (a bound above a verified point), wall seconds."""

    ran: int = 0
    kept: int = 0
    unsolved: int = 0
    #: solves left out because the model is over a free edition's size limit
    over_limits: int = 0
    #: models whose best point is a sibling model's (:mod:`bendbench.harness.collection_shared`)
    shared: int = 0
    #: models whose best point is a twin model's (:mod:`bendbench.harness.collection_twins`)
    twins: int = 0
    statuses: dict[str, int] = field(default_factory=dict)
    contradictions: list[str] = field(default_factory=list)
    seconds: float = 0.0


def _models(root: Path) -> tuple[list[dict[str, str]], dict[str, dict[str, dict[str, str]]]]:
    """The manifest's rows and, per model name, its written rows by format."""
    rows = read_manifest(root / "manifest.csv")
    by_name: dict[str, dict[str, dict[str, str]]] = {}
    for k, r in enumerate(rows, start=2):
        _check_row(r, f"manifest.csv: line {k}")
        by_name.setdefault(r["name"], {})
        if r["written"] == "True":
            by_name[r["name"]][r["format"]] = r
    return rows, by_name


_CLASSES = {c.value for s in FILE_SOLVERS.values() for c in s.classes}


def _check_row(r: dict[str, str], where: str) -> None:
    """The fields bench-collection reads, typed: a FormatError naming the line and field."""
    plain_name(r["name"], f"{where}: name")
    checks = {"written": r["written"] in ("True", "False"),
              "format": r["format"] in FILE_FORMATS,
              "free_pixels": r["free_pixels"].isdigit() and len(r["free_pixels"]) <= 12,
              "model_class": r["model_class"] in _CLASSES}
    if r["written"] == "True":
        checks["sha256"] = len(r["sha256"]) == 64 and all(c in HEX for c in r["sha256"])
        checks["file"] = bool(r["file"])
    for name, ok in checks.items():
        if not ok:
            raise FormatError(f"{r[name][:60]!r} is not a valid {name}", f"{where}: {name}")


HEX = frozenset("0123456789abcdef")


def row_size(row: dict[str, str]) -> ModelSize:
    """What a solver counts in the model file of a manifest row: its columns and rows (the
    manifest's counts are what HiGHS reads), integrality, quadratic terms (every class but
    the MILP has them). A count that is not a number is a FormatError."""
    try:
        cols = sum(int(row[k]) for k in ("continuous", "binary", "integer"))
        ints = int(row["binary"]) + int(row["integer"])
        cons = int(row["constraints"])
    except (KeyError, ValueError) as exc:
        raise FormatError(f"{row.get('name', '?')!r}: the counts are not numbers",
                          "manifest.csv") from exc
    return ModelSize(cols, cons, ints > 0, row["model_class"] != ModelClass.MILP.value)


def plan(root: Path, by_name: dict[str, dict[str, dict[str, str]]], solvers: list[str],
         max_free_pixels: int | None = None, refused: list[str] | None = None,
         formulations: list[str] | None = None, models: list[str] | None = None,
         open_only: bool = False) -> list[Task]:
    """The solves to run: every model (smallest first; of one size, those the manifest
    knows no value of first, so that a run stopped early leaves the fewest unknown) by every
    solver of ``solvers`` that solves its class and takes it, on the first format it reads that the
    collection wrote, unless the file's counts are over the solver's free-edition limits
    (checked before the file is read; each such solve is named in ``refused``); only the
    models of ``formulations`` where given, only those whose name matches one of the
    shell patterns ``models`` where given, and with ``open_only`` only those the manifest
    does not hold proven (status other than ``opt``)."""
    tasks = []

    def order_of(n: str) -> tuple[int, bool, str]:
        row = next(iter(by_name[n].values()), None)
        if row is None:
            return 0, False, n
        return int(row["free_pixels"]), row["model_status"] != "unknown", n

    order = sorted(by_name, key=order_of)
    for name in order:
        files = by_name[name]
        if not files:
            continue
        row = next(iter(files.values()))
        if max_free_pixels is not None and int(row["free_pixels"]) > max_free_pixels:
            continue
        if formulations is not None and row["formulation"] not in formulations:
            continue
        if models is not None and not any(fnmatch.fnmatchcase(name, m) for m in models):
            continue
        if open_only and row["model_status"] == "opt":
            continue
        for s in solvers:
            fs = FILE_SOLVERS[s]
            if not any(c.value == row["model_class"] for c in fs.classes) or (
                    fs.takes is not None and not fs.takes(row)):
                continue
            fmt = next((f for f in fs.reads if f in files), None)
            why = fs.refusal(row_size(files[fmt])) if fmt is not None else None
            if why is not None:
                if refused is not None:
                    refused.append(f"{name} {s}: {why}")
            elif fmt is not None:
                path = inside(root / "models", root / files[fmt]["file"], "manifest.csv: file")
                tasks.append(Task(name, s, fmt, path, files[fmt]))
    return tasks


def _answer_path(root: Path, t: Task) -> Path:
    return root / ANSWERS / f"{t.name}.{t.solver}.json"


def _point_path(root: Path, t: Task) -> Path:
    return root / POINTS / f"{t.name}.{t.solver}.sol"


def _start(root: Path, t: Task, colmap: dict[str, Any]) -> dict[str, float] | None:
    """The model's own ``.sol`` of the collection as column values (None without one)."""
    sol = t.row.get("sol_file") or ""
    if not sol:
        return None
    path = inside(root / "models", root / sol, "manifest.csv: sol_file")
    values = read_solution_file(path).values
    names = set(column_names(colmap))
    return {k: float(v) for k, v in (values or {}).items() if k in names}


def run_task(root: Path, t: Task, limits: FileLimits) -> dict[str, Any] | None:
    """Run one solve in a child process, check and score its point, write its point and answer
    files; return the answer (None: the command was interrupted, nothing written)."""
    colmap = load_map(t.file)
    start = _start(root, t, colmap)
    ans, wall, why = call_in_child("bendbench.runners.model_files", "solve_file",
                                   (t.solver, str(t.file), column_names(colmap), limits, start),
                                   limits.seconds)
    if ans is None and stopping():
        return None  # killed by Ctrl-C or SIGTERM: no answer, solved again on resume
    if ans is None:
        ans = FileAnswer("error", why, seconds=wall)
    feasible, value, check = score_point(t.file, colmap, ans.values)
    out = {"format": ANSWER_FORMAT, "name": t.name, "solver": t.solver, "file_format": t.fmt,
           "file": t.row["file"], "file_sha256": t.row["sha256"],
           "content_sha256": content_sha256(t.file), "limits": asdict(limits),
           "started_from_sol": start is not None, **{k: v for k, v in asdict(ans).items()
                                                     if k != "values"},
           "feasible": feasible, "objective_rescored": value, "check": check,
           "point_file": None, "point_sha256": None}
    if feasible:
        p = _point_path(root, t)
        p.parent.mkdir(parents=True, exist_ok=True)
        assert value is not None and ans.values is not None
        out["point_sha256"] = write_miplib_sol(p, value, ans.values)
        out["point_file"] = p.relative_to(root).as_posix()
    a = _answer_path(root, t)
    a.parent.mkdir(parents=True, exist_ok=True)
    write_json(a, out)
    return out


def _kept(root: Path, t: Task, limits: FileLimits | None) -> dict[str, Any] | None:
    """The answer of an earlier run of the same solve (model file, solver, format, and the
    same ``limits`` unless None: any), with its point checked and re-scored again; None when
    there is none or it differs. The model file is the same when its bytes hash to the
    answer's ``file_sha256`` or its content (decompressed) to its ``content_sha256``: the
    same model gzipped at another level."""
    a = _answer_path(root, t)
    if not a.is_file():
        return None
    try:
        ans = load_json(a)
    except FormatError:
        return None
    same = (isinstance(ans, dict) and ans.get("format") == ANSWER_FORMAT
            and ans.get("solver") == t.solver and ans.get("file_format") == t.fmt
            and (limits is None or ans.get("limits") == asdict(limits)))
    if not same or (ans.get("file_sha256") != t.row["sha256"] and (
            not ans.get("content_sha256") or ans["content_sha256"] != content_sha256(t.file))):
        return None
    again = recheck(root, t, ans)
    if ans.get("point_file") and not again["point_file"]:
        return None  # its point is gone, altered or no longer feasible: solve it again
    return again


def recheck(root: Path, t: Task, ans: dict[str, Any]) -> dict[str, Any]:
    """``ans`` with its point read again from its file (which must hash to the answer's
    digest) and checked and scored again: a point that is missing, altered or no longer
    feasible leaves the answer without one."""
    ans = dict(ans)
    ans["feasible"] = ans["objective_rescored"] = None
    p = _point_path(root, t)
    if ans.get("point_file") and p.is_file() and sha256_of(p) == ans.get("point_sha256"):
        values = read_solution_file(p).values
        try:
            colmap = load_map(t.file)
        except FormatError as exc:
            feasible, value, check = False, None, f"not checked: {exc}"
        else:
            feasible, value, check = score_point(t.file, colmap, values)
        ans.update(feasible=feasible, objective_rescored=value, check=check)
    if not ans["feasible"]:
        ans["point_file"] = None
    return ans


def _sol_beside(root: Path, rows: dict[str, dict[str, str]], ref: Reference) -> None:
    """The best point as MIPLIB's ``.sol`` beside each file of the model whose columns it
    covers (by name; an objective-constant column at 1; an .nl file's epigraph columns at
    their terms, so that its objective there is the value), named in the row's
    ``sol_file``."""
    assert ref.point is not None and ref.value is not None
    src = root / str(ref.point["point_file"])
    values = read_solution_file(src).values or {}
    for r in rows.values():
        path = inside(root / "models", root / r["file"], "manifest.csv: file")
        colmap = load_map(path)
        names = column_names(colmap)
        got = {n: values.get(n, 1.0 if n == CONSTANT_COLUMN else None) for n in names}
        if all(v is not None for v in got.values()):  # the file's objective is the value
            mp = map_path(path)
            inst = find_instance(colmap, mp, None)
            got = tight_epigraphs(inst, colmap, got, map_jumps(colmap, mp, inst))
        if any(v is None for v in got.values()):
            continue
        sol = path.with_name(path.name.removesuffix(".gz") + ".sol")
        write_miplib_sol(sol, ref.value, {n: float(v) for n, v in got.items() if v is not None})
        r["sol_file"] = sol.relative_to(root).as_posix()


def write_references(root: Path, rows: list[dict[str, str]],
                     by_name: dict[str, dict[str, dict[str, str]]],
                     answers: dict[str, list[dict[str, Any]]], summary: BenchSummary,
                     export: dict[str, dict[str, str]]) -> None:
    """Every model's reference value (from the ``export``'s values and the answers) into its
    manifest rows, ``.sol`` files beside the models whose best point a solver here found, then
    manifest.csv and collection.solu again (the export's values saved first with the new
    manifest's digest)."""
    distrusted = {n for n, s in FILE_SOLVERS.items() if s.distrusted is not None}
    marked = {name: [dict(a, distrusted=True) if a.get("solver") in distrusted else a
                     for a in got] for name, got in answers.items()}
    shared = shared_points(root, by_name, marked)
    own = {name: marked.get(name, []) + shared.get(name, []) for name in by_name}
    first = {name: reference(next(iter(files.values())), own[name], export.get(name))
             for name, files in by_name.items() if files}
    twins = twin_points(root, by_name, own, lambda n: first[n].value if n in first else None)
    bounds = twin_bounds(by_name, marked)
    refs = {}
    for name, files in by_name.items():
        if not files:
            continue
        ref = reference(next(iter(files.values())),
                        own[name] + twins.get(name, []) + bounds.get(name, []),
                        export.get(name))
        refs[name] = ref
        summary.shared += ref.point is not None and ref.point.get("status") == SHARED
        summary.twins += ref.point is not None and ref.point.get("status") == TWIN_POINT
        summary.contradictions += ref.contradictions
        if ref.point is not None:
            _sol_beside(root, files, ref)
    for r in rows:
        ref = refs.get(r["name"])
        if ref is None:
            continue
        r["model_objective"] = "" if ref.value is None else repr(ref.value)
        r["model_status"] = ref.status
        r["model_bound"] = "" if ref.bound is None else repr(ref.bound)
    typed = [dict(r, model_objective=number(r["model_objective"]),
                  model_bound=number(r["model_bound"])) for r in rows]
    write_solu(root / SOLU_FILE, typed)
    text = manifest_text(rows)
    save_export_values(root, export, hashlib.sha256(text.encode()).hexdigest())
    write_text(root / "manifest.csv", text)
    write_answers_table(root / ANSWERS_TABLE, answers)
    summary.statuses = {}
    for ref in refs.values():
        summary.statuses[ref.status] = summary.statuses.get(ref.status, 0) + 1


def bench_collection(directory: str | os.PathLike[str], solvers: list[str] | None = None,
                     limits: FileLimits | None = None, max_free_pixels: int | None = None,
                     jobs: int = 1, progress: Callable[[str], None] | None = None,
                     solve: bool = True, formulations: list[str] | None = None,
                     models: list[str] | None = None, open_only: bool = False
                     ) -> BenchSummary:
    """Run the file solvers on the collection in ``directory`` and write its reference values
    (see the module doc). ``solvers``: names of :data:`FILE_SOLVERS` (default: every one that
    can run here but the project's own, named only); ``limits``: per solve (default
    DEFAULT_NODES nodes, DEFAULT_SECONDS s);
    ``max_free_pixels``: leave larger models unsolved (their export values stay); ``jobs``
    solves at a time; ``progress`` gets one line per solve; ``solve`` False: run nothing, write
    the reference values from the answers kept under any limits (each checked again);
    ``formulations``, ``models`` (shell patterns of names), ``open_only`` (not proven in the
    manifest): solve those models only (every model keeps its answers)."""
    t0 = time.perf_counter()
    root = Path(directory).resolve()  # inside() answers resolved paths
    if not (root / "manifest.csv").is_file():
        raise FormatError("no manifest.csv in this folder (bendbench export-collection writes "
                          "one)", None, str(root))
    limits = limits or FileLimits(DEFAULT_NODES, DEFAULT_SECONDS)
    names = solvers or [n for n, s in FILE_SOLVERS.items()
                        if s.cannot_run_here() is None and not s.own]
    for n in names:
        if n not in FILE_SOLVERS:
            raise FormatError(f"unknown file solver {n!r}; known: {', '.join(FILE_SOLVERS)}",
                              "--solvers")
        why = FILE_SOLVERS[n].cannot_run_here()
        if why:
            raise FormatError(f"{n} cannot run here: {why}", "--solvers")
    rows, by_name = _models(root)
    export = export_values(root, rows)
    refused: list[str] = []
    tasks = plan(root, by_name, names, max_free_pixels, refused, formulations, models,
                 open_only)
    summary = BenchSummary(over_limits=len(refused) if solve else 0)  # solves left out
    answers: dict[str, list[dict[str, Any]]] = {}
    todo = []
    for t in tasks:  # --kept-only: an answer under any limits is evidence
        kept = _kept(root, t, limits if solve else None)
        if kept is None:
            if solve:
                todo.append(t)
            else:
                summary.unsolved += 1
        else:
            answers.setdefault(t.name, []).append(kept)
            summary.kept += 1
    # the answers of the solves not asked for this time (another solver, size or formulation)
    # are evidence too, under any limits, each checked again
    asked = {(t.name, t.solver) for t in tasks}
    for t in plan(root, by_name, list(FILE_SOLVERS)):
        if (t.name, t.solver) not in asked and _answer_path(root, t).is_file():
            kept = _kept(root, t, None)
            if kept is not None:
                answers.setdefault(t.name, []).append(kept)
                summary.kept += 1

    def one(t: Task) -> tuple[Task, dict[str, Any] | None]:
        return t, run_task(root, t, limits)

    with ThreadPoolExecutor(max_workers=max(1, jobs)) as pool:
        futures = [pool.submit(one, t) for t in todo]
        with ended_on_interrupt(pool):  # Ctrl-C, SIGTERM: children killed, the rest dropped
            for k, fut in enumerate(as_completed(futures), start=1):
                t, a = fut.result()
                if a is None:
                    continue
                answers.setdefault(t.name, []).append(a)
                summary.ran += 1
                _report(progress, k, len(todo), t, a, time.perf_counter() - t0)
    write_references(root, rows, by_name, answers, summary, export)
    summary.seconds = time.perf_counter() - t0
    return summary


def _report(progress: Callable[[str], None] | None, k: int, n: int, t: Task, a: dict[str, Any],
            el: float) -> None:
    """The progress line of a finished solve, with an estimate of the time left."""
    if progress:
        progress(f"[{k}/{n}] {t.name} {t.solver} ({t.fmt}): {a['status']}, objective "
                 f"{a['objective_rescored']!r}, bound {a['bound']!r}, {a['seconds']:.1f} s "
                 f"(elapsed {el:.0f} s, about {el / k * (n - k):.0f} s left)")


def write_answers_table(path: Path, answers: dict[str, list[dict[str, Any]]]) -> None:
    """One CSV row per answer (:data:`ANSWER_COLUMNS`; the solver's ``objective`` beside the
    ``objective_rescored`` that counts), by model name and solver."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(ANSWER_COLUMNS)
    for name in sorted(answers):
        for a in sorted(answers[name], key=lambda a: str(a["solver"])):
            w.writerow(["" if a.get(k) is None else
                        (f"{a[k]:.2f}" if k == "seconds" else a[k]) for k in ANSWER_COLUMNS])
    write_text(path, buf.getvalue())
