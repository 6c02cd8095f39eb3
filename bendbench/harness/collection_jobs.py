"""How a collection's models are written to disk: in order or on worker processes with a
progress line (:func:`write_all`), for :mod:`bendbench.harness.collection`."""

from __future__ import annotations

import concurrent.futures as cf
import multiprocessing as mp
import os
import signal
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from bendbench.ground.jsonio import clean_stale
from bendbench.models.export import Built


@dataclass
class Written:
    """A model file of the collection: its manifest row, its column map, its path (before any
    gzip) and the built model it is written from (built when first asked: a file an earlier
    export wrote is kept without building its model)."""

    row: dict[str, Any]
    colmap: dict[str, Any]
    path: Path
    built: Callable[[], Built]


def worker_start() -> None:
    """A worker process of a parallel export: Ctrl-C is the parent's to handle (it ends the
    workers with SIGTERM), SIGTERM ends a write as Ctrl-C does (its temporary file removed),
    and an interrupted worker prints no traceback (a task's error comes back to the parent)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, _raise_interrupt)
    null = os.open(os.devnull, os.O_WRONLY)
    os.dup2(null, 2)
    os.close(null)


def _raise_interrupt(signum: int, frame: Any) -> None:
    raise KeyboardInterrupt


def _clean(folders: list[Path]) -> None:
    """After an interrupt, with no writer left open (the workers ended): remove every
    temporary file in ``folders``, the workers' and this process's (an interrupt between a
    temporary file's creation and its writer's cleanup leaves one)."""
    for d in folders:
        clean_stale(d, mine=True)


def write_all(w: Any, models: list[Any], tasks: list[list[int]], jobs: int,
              progress: Callable[[str], None] | None, t0: float) -> tuple[list[Any], int]:
    """Write ``models``, ``tasks`` at a time (each the indices of models written together by
    ``w.group``, every model in one task), in order or on ``jobs`` worker processes, one
    progress line a model with an estimate of the time left (the written models' seconds
    per free pixel times the pixels left, over the jobs); return what each did, in
    ``models``' order, and the files kept. On Ctrl-C or SIGTERM the workers are ended (each
    removes its temporary file)."""
    if sorted(k for g in tasks for k in g) != list(range(len(models))):
        raise ValueError("the tasks do not hold every model once")
    done: list[Any] = [None] * len(models)
    left = sum(t.inst.n_free for t in models)
    spent = px = 0.0
    kept = 0

    def report(k: int, d: Any) -> None:
        nonlocal left, spent, px, kept
        done[k] = d
        kept += d.kept
        left -= d.pixels
        if d.wrote:  # a model's time grows with its pixels; kept models take next to none
            spent, px = spent + d.seconds, px + d.pixels
        if progress is None:
            return
        n = sum(x is not None for x in done)
        el = time.perf_counter() - t0
        est = spent / px * left / jobs if px else el / n * (len(models) - n)
        how = f"{len([r for r in d.rows if r['written']])} files" \
            + (f", {d.kept} kept" if d.kept else "")
        progress(f"[{n}/{len(models)}] {models[k].stem}: {how} (elapsed {el:.0f} s, about "
                 f"{est:.0f} s left)")

    if jobs <= 1:
        try:
            for g in tasks:
                for k, d in zip(g, w.group([models[k] for k in g]), strict=True):
                    report(k, d)
        except BaseException:
            _clean(w.folders)
            raise
    else:
        pool = cf.ProcessPoolExecutor(jobs, mp.get_context("fork"), initializer=worker_start)
        try:
            futures = {pool.submit(w.group, [models[k] for k in g]): g for g in tasks}
            for fut in cf.as_completed(futures):
                for k, d in zip(futures[fut], fut.result(), strict=True):
                    report(k, d)
        except BaseException:
            for proc in list(getattr(pool, "_processes", {}).values()):
                proc.terminate()  # SIGTERM: the worker's write cleans up after itself
            pool.shutdown(wait=True, cancel_futures=True)
            _clean(w.folders)
            raise
        pool.shutdown(wait=True)
    assert all(d is not None for d in done)
    return [d for d in done if d is not None], kept
