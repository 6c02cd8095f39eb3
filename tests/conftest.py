"""Shared helpers: tiny hand-built instances and random points on them."""

from __future__ import annotations

import json
import math
import subprocess
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from bendbench.ground.colmap import FILE_FIELDS, digest, file_view, map_path
from bendbench.ground.instance import Instance

TESTS = Path(__file__).resolve().parent


def committed_e_angle(inst: Instance) -> float | None:
    """The committed results/best.json's E_angle of ``inst`` (matched by content), if any."""
    from bendbench.harness.best import entry_for, load_best
    from bendbench.harness.rescore import committed_path

    _, entry = entry_for(load_best(committed_path()), inst.content_sha256)
    return entry.get("E_angle")


def fake_runner_env() -> dict[str, str]:
    """This process's environment plus what makes child processes (bendbench commands, solver
    children, Dask workers) import the test doubles of ``fake_runners``."""
    import os

    return {**os.environ, "BENDBENCH_RUNNER_MODULES": "fake_runners",
            "PYTHONPATH": os.pathsep.join(filter(None, [str(TESTS),
                                                        os.environ.get("PYTHONPATH")]))}


#: The temporary folder this test run's processes share (set by :func:`_shared_folder`):
#: under pytest-xdist the parent of the workers' own folders, else the session's folder.
SHARED: list[Path] = []


@pytest.fixture(scope="session", autouse=True)
def _shared_folder(tmp_path_factory: pytest.TempPathFactory) -> None:
    import os

    base = tmp_path_factory.getbasetemp()
    SHARED[:] = [base.parent if os.environ.get("PYTEST_XDIST_WORKER") else base]


def _once(key: str, build: Callable[[Path], str]) -> Path:
    """``SHARED[0]/once-KEY/`` + what ``build(folder)`` returned (a path inside the folder),
    built once per test run under a lock: whichever process asks first builds it, the others
    wait and take the same path. A build that raised is started again."""
    import fcntl
    import shutil

    shared = SHARED[0]
    folder, done = shared / f"once-{key}", shared / f"once-{key}.done"
    with open(shared / f"once-{key}.lock", "a") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if not done.exists():
            if folder.exists():
                shutil.rmtree(folder)
            folder.mkdir()
            done.write_text(build(folder))
    return folder / done.read_text()


def built_once(key: str, build: Callable[[Path], Path]) -> Path:
    """What ``build(folder)`` returns, built once per test run by whichever pytest-xdist
    worker asks first (without xdist, once per session). For module fixtures that only read
    what they built: under xdist each worker that runs one of the module's tests would
    otherwise build it again."""
    return _once(key, lambda folder: str(build(folder).relative_to(folder)))


#: brute_force_once's results in this process, by instance content digest.
_BRUTE: dict[str, Any] = {}


def brute_force_once(inst: Instance) -> Any:
    """``brute_force(inst)`` (every jump in {-1, 0, 1}^E, each polished), enumerated once per
    test run for each instance content: kept in this process and pickled in the run's shared
    temporary folder (:func:`_once`), so pytest-xdist's workers share it. The enumeration is
    the same whoever runs it; several tests compare with one optimum."""
    import pickle

    from bendbench.algorithms.bruteforce import brute_force

    sha = inst.content_sha256
    if sha not in _BRUTE:
        if not SHARED:  # outside a test (at import): this process only
            _BRUTE[sha] = brute_force(inst)
        else:
            def build(folder: Path) -> str:
                (folder / "optimum.pickle").write_bytes(pickle.dumps(brute_force(inst)))
                return "optimum.pickle"

            # written by this run's own processes
            _BRUTE[sha] = pickle.loads(_once(f"brute-{sha}", build).read_bytes())
    return _BRUTE[sha]


def run_main(*args: str) -> subprocess.CompletedProcess[str]:
    """``bendbench ARGS`` run by ``bendbench.cli.main`` in this process: a
    ``subprocess.CompletedProcess`` with its exit status and what it printed (the command's
    own code path, without a new interpreter's start; what the installed command adds is
    tested by the tests that start it)."""
    import contextlib
    import io

    from bendbench.cli import main

    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = main(list(args))
        except SystemExit as exc:  # argparse's own errors
            code = exc.code if isinstance(exc.code, int) else 2
    return subprocess.CompletedProcess(["bendbench", *args], code, out.getvalue(),
                                       err.getvalue())


def sigint_as_in_a_terminal() -> None:
    """A ``preexec_fn`` that gives a child the default SIGINT, as a shell in a terminal does.
    A child inherits an ignored signal through exec, and a Python started with SIGINT ignored
    never raises KeyboardInterrupt: the tests that press Ctrl-C on a command would fail
    whenever the test run itself ignores SIGINT, as a run started in the background by a
    non-interactive shell (``make test &`` in a script) does."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_DFL)


def map_view(model: Path) -> dict[str, Any]:
    """The column map of model file ``model`` as that file's view (the model's fields with
    its entry, the columns a list: what ``colmap.read`` gives), read without any check: for
    a test to edit and ``seal`` again."""
    return file_view(json.loads(map_path(model).read_text()), model.name)


def reseal_map(model: Path, **fields: Any) -> None:
    """Set ``fields`` in the raw column map of ``model`` (a file's field in its entry, the
    others in the model's part) and seal it again, whatever they hold: a hostile map that
    the writer would not write, with a valid seal."""
    mp = map_path(model)
    whole = json.loads(mp.read_text())
    entry = next(e for e in whole["files"].values() if e["file"] == model.name)
    for k, v in fields.items():
        (entry if k in FILE_FIELDS else whole)[k] = v
    whole["map_sha256"] = digest(whole)
    mp.write_text(json.dumps(whole))


def tiny(width: int, height: int, strokes: list[tuple[int, int, float, float]],
         mask: np.ndarray | None = None, w_beta: float = 1e-6, name: str = "tiny") -> Instance:
    """An instance from a list of (x, y, theta, weight) strokes."""
    if mask is None:
        mask = np.ones((height, width), dtype=bool)
    xs = [s[0] for s in strokes]
    ys = [s[1] for s in strokes]
    return Instance(name=name, width=width, height=height, mask=mask,
                    stroke_x=np.array(xs, dtype=np.int64), stroke_y=np.array(ys, dtype=np.int64),
                    theta=np.array([s[2] for s in strokes], dtype=float),
                    weight=np.array([s[3] for s in strokes], dtype=float), w_beta=w_beta)


def random_point(inst: Instance, rng: np.random.Generator, p_range: int = 1
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """alpha, beta uniform in the box (NaN outside the mask), jumps uniform in +-p_range."""
    H, W = inst.height, inst.width
    alpha = np.where(inst.mask, rng.uniform(0, math.pi / 2, (H, W)), np.nan)
    beta = np.where(inst.mask, rng.uniform(-math.pi / 4, math.pi / 4, (H, W)), np.nan)
    pr = np.where(inst.right_edges, rng.integers(-p_range, p_range + 1, (H, W - 1)), 0)
    pu = np.where(inst.up_edges, rng.integers(-p_range, p_range + 1, (H - 1, W)), 0)
    return alpha, beta, pr, pu


@pytest.fixture
def rng() -> np.random.Generator:
    """A seeded generator, so failures reproduce."""
    return np.random.default_rng(12345)

