"""Shared helpers: tiny hand-built instances and random points on them."""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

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


def built_once(tmp_path_factory: pytest.TempPathFactory, key: str,
               build: Callable[[Path], Path]) -> Path:
    """What ``build(folder)`` returns, built once per test run by whichever pytest-xdist
    worker asks first (the others wait on a lock and take the same folder; without xdist,
    once per session). For module fixtures that only read what they built: under xdist each
    worker that runs one of the module's tests would otherwise build it again."""
    import fcntl
    import os

    base = tmp_path_factory.getbasetemp()
    shared = base.parent if os.environ.get("PYTEST_XDIST_WORKER") else base
    folder, done = shared / f"once-{key}", shared / f"once-{key}.done"
    with open(shared / f"once-{key}.lock", "a") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if not done.exists():
            if folder.exists():  # a build that raised: start again
                import shutil

                shutil.rmtree(folder)
            folder.mkdir()
            done.write_text(str(build(folder).relative_to(folder)))
    return folder / done.read_text()


def sigint_as_in_a_terminal() -> None:
    """A ``preexec_fn`` that gives a child the default SIGINT, as a shell in a terminal does.
    A child inherits an ignored signal through exec, and a Python started with SIGINT ignored
    never raises KeyboardInterrupt: the tests that press Ctrl-C on a command would fail
    whenever the test run itself ignores SIGINT, as a run started in the background by a
    non-interactive shell (``make test &`` in a script) does."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_DFL)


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

