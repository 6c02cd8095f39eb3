"""``bendbench bench``: run every cell of a suite, append one record per finished cell.

Records are JSON lines in ``OUT/records/SUITE-RUNID.jsonl``, one run per file, never rewritten
but to drop a torn last line (:mod:`bendbench.harness.records`): each finished cell is appended
with a single ``write`` and flushed to disk, so a run killed at any moment (SIGKILL included)
loses only the cells still running. ``--resume`` continues the newest run of the suite in
``OUT``: it reads the finished cells, runs only the missing ones and appends to the same file.
After each cell ``OUT/best.json`` is updated (:mod:`bendbench.harness.best`).
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
import os
import sys
import threading
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from bendbench.ground.errors import FormatError
from bendbench.ground.names import plain_name
from bendbench.harness.best import update_best
from bendbench.harness.cells import CellResult, CellTask
from bendbench.harness.identity import Digests
from bendbench.harness.provenance import is_run_id, new_run_id
from bendbench.harness.records import (
    POINTS,
    RecordFile,
    keep_instance,
    read_records,
    record_files,
    repair,
)
from bendbench.harness.report import guard_report_outputs
from bendbench.harness.schedulers import open_scheduler
from bendbench.harness.suites import Suite, cells, check_filters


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


#: The lock file a bench run holds in its output folder.
LOCK_FILE = ".bench.lock"


def latest_run(out_dir: Path, suite: str) -> tuple[Path, str] | None:
    """The newest run of ``suite`` in ``out_dir`` (its record file and run id), found by the
    suite name and run id its records state, never by a file name's prefix (suite ``certify``
    and suite ``certify-small`` share one); None if there is none."""
    runs = []
    for p in record_files(out_dir):
        recs, _ = read_records(p)
        if recs and recs[0].get("suite") == suite and recs[0].get("run_id"):
            run_id = recs[0]["run_id"]
            if not is_run_id(run_id):  # it names the run's solution folder: never a path
                raise FormatError(f"run_id {str(run_id)[:60]!r} is not a run id this program "
                                  "writes; move the file away or start a new run", "run_id",
                                  str(p))
            runs.append((str(run_id), p))
    if not runs:
        return None
    run_id, path = max(runs)
    return path, run_id


def run_suite(suite: Suite, out_dir: str | os.PathLike[str], jobs: int = 1,
              solvers: list[str] | None = None, formulations: list[str] | None = None,
              time_limit: float | None = None, resume: bool = False, quiet: bool = False,
              progress: Callable[..., Any] | None = None, command: str | None = None,
              scheduler: str = "local", threads: int = 1) -> RunSummary:
    """Run the missing cells of ``suite``; return a summary.

    ``scheduler`` says where cells run (:mod:`bendbench.harness.schedulers`): ``local`` (``jobs``
    cells at a time on this machine), ``dask`` (a Dask ``LocalCluster`` of ``jobs``
    single-task workers) or the address of a running Dask scheduler. Each cell runs through
    :func:`bendbench.harness.solve.run` (a child process with limits, verification and
    polish) with ``threads`` solver threads. Only this process writes the results store: as
    each cell finishes, its record (:func:`bendbench.harness.cells.cell_record`) is appended
    to the run's file and its verified solution written under ``OUT/solutions/RUNID/``.
    ``command`` (the command line) is stored in every record. ``--resume`` (``resume``) works
    whichever scheduler ran the earlier cells: it matches records by cell key.
    """
    if threads < 1:
        raise FormatError("must be >= 1", "--threads")
    guard_report_outputs(out_dir, dict(suite.inputs()))  # nothing written over an input
    out = Path(out_dir).absolute()
    check_filters(solvers, formulations)  # refused before --out is made
    with output_lock(out):
        return _run_suite(suite, out, jobs, solvers, formulations, time_limit, resume, quiet,
                          progress, command, scheduler, threads)


@contextlib.contextmanager
def output_lock(out: Path) -> Iterator[None]:
    """Hold ``OUT/.bench.lock`` (an exclusive ``flock``) for a run: a second bench on the same
    folder is refused at once (FormatError naming ``--out``) instead of running the same
    missing cells twice. The lock dies with its process, so a killed run leaves none held."""
    out.mkdir(parents=True, exist_ok=True)
    try:  # never through a link (the lock file is truncated and written)
        fd = os.open(out / LOCK_FILE, os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW, 0o644)
    except OSError as exc:
        if exc.errno == errno.ELOOP:
            raise FormatError(f"{str(out / LOCK_FILE)!r} is a symbolic link: refusing to "
                              "write through it", "--out") from None
        raise
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = os.pread(fd, 64, 0).decode(errors="replace").strip() or "?"
            raise FormatError(f"another bendbench bench (pid {holder}) is writing {out}; wait "
                              "for it or use another folder", "--out") from None
        os.ftruncate(fd, 0)
        os.pwrite(fd, str(os.getpid()).encode(), 0)
        yield
    finally:
        os.close(fd)


def _run_suite(suite: Suite, out: Path, jobs: int, solvers: list[str] | None,
               formulations: list[str] | None, time_limit: float | None, resume: bool,
               quiet: bool, progress: Callable[..., Any] | None, command: str | None,
               scheduler: str, threads: int) -> RunSummary:
    """:func:`run_suite` once its folder is locked."""
    todo = cells(suite, solvers, formulations, time_limit)
    found = latest_run(out, suite.name) if resume else None
    finished: set[str] = set()
    if found is not None:
        path, run_id = found
        recs = repair(path)  # without a torn last line, before appending to it
        stated = {r.get("suite_sha256") for r in recs} - {None}
        if suite.digest and stated != {suite.digest}:  # unstated: which suite is unknown
            why = ("its records do not state the sha256 of the suite they ran" if not stated
                   else "the suite file changed since (its sha256 is not the run's)")
            raise FormatError(f"run {run_id}: {why}: start a new run, without --resume",
                              "--resume")
        finished = {r["cell"] for r in recs if r.get("run_id") == run_id}
    else:
        run_id = new_run_id()
        path = out / "records" / f"{plain_name(suite.name, 'name')}-{run_id}.jsonl"
    missing = [c for c in todo if c.key not in finished]
    summary = RunSummary(run_id, path, resumed=len(todo) - len(missing), to_run=len(missing),
                         scheduler=scheduler)
    if not missing:
        return summary
    records = RecordFile(path)
    sol_dir = out / "solutions" / run_id
    bar = _progress_bar(len(todo), summary.resumed, quiet) if progress is None else progress

    digests = Digests([], folders=[out])  # the store's values are re-scored on these

    def finish(res: CellResult) -> None:
        rec = res.record
        if suite.digest:
            rec["suite_sha256"] = suite.digest
        if res.instance is not None:  # kept by digest: the point is re-scored on it later
            keep_instance(out, res.instance)
            digests.add(res.instance)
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
        update_best(out / "best.json", [rec], os.path.relpath(path, out), digests)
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
    """Progress on stderr: on a terminal a tqdm bar (the cell running, done / skipped counts,
    time left); to a file or a CI log, one plain line per finished cell (:func:`_progress_lines`)
    instead of carriage-return redraws."""
    if quiet:
        return lambda *a: None
    if not sys.stderr.isatty():
        return _progress_lines(total, already, sys.stderr)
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


def _progress_lines(total: int, already: int, out: Any) -> Callable[..., Any]:
    """One line per finished cell on ``out``: ``[k/N] INSTANCE METHOD: STATUS E_angle E in
    S s (elapsed T, about L left)``, the estimate from the mean time per finished cell."""
    t0 = time.monotonic()
    state = {"done": already, "new": 0}
    lock = threading.Lock()

    def update(event: str, what: Any) -> None:
        if event != "done":
            return
        with lock:
            state["done"] += 1
            state["new"] += 1
            elapsed = time.monotonic() - t0
            left = elapsed / state["new"] * (total - state["done"])
            e = what.get("E_angle")
            energy = f" E_angle {e:.6g}" if isinstance(e, int | float) else ""
            secs = what.get("total_s")
            took = f" in {secs:.1f} s" if isinstance(secs, int | float) else ""
            print(f"[{state['done']}/{total}] {what.get('instance')} {what.get('method')}: "
                  f"{what.get('status')}{energy}{took} (elapsed {_clock(elapsed)}, about "
                  f"{_clock(left)} left)", file=out, flush=True)

    return update


def _clock(seconds: float) -> str:
    """``seconds`` as ``M:SS`` (or ``H:MM:SS``)."""
    s = int(round(seconds))
    h, rest = divmod(s, 3600)
    return f"{h}:{rest // 60:02d}:{rest % 60:02d}" if h else f"{rest // 60}:{rest % 60:02d}"
