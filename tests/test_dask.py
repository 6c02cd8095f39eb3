"""The bench on a real Dask LocalCluster: the smoke suite with a worker killed mid-cell gives the
record set of a local run; a cell that loses its worker twice is an error; --resume across
schedulers; bad scheduler arguments."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
import time
from collections import Counter
from pathlib import Path

import fake_runners  # noqa: F401  (registers the fake runners in this process too)
import pytest

from bendbench.ground.errors import FormatError
from bendbench.harness.bench import run_suite
from bendbench.harness.records import POINTS, read_records, record_files
from bendbench.harness.suites import cells, load_suite

distributed = pytest.importorskip("distributed")
dask = pytest.importorskip("dask")

TESTS = Path(__file__).resolve().parent
SMOKE_LIMIT = 2.0  # long enough for a scip cell to be seen running, then killed


def _worker_env() -> dict[str, str]:
    return {"BENDBENCH_RUNNER_MODULES": "fake_runners", fake_runners.KILL_ENV: "1",
            "PYTHONPATH": os.pathsep.join(filter(None, [str(TESTS),
                                                        os.environ.get("PYTHONPATH")]))}


@pytest.fixture(scope="module")
def cluster():
    """Two single-slot worker processes on loopback, configured as ``--scheduler dask`` does: a
    lost worker's task is reported at once (bendbench's one retry is the only one) and a worker
    holds only the task it runs."""
    from bendbench.harness.schedulers import LOCAL_CLUSTER_CONFIG

    with dask.config.set(LOCAL_CLUSTER_CONFIG):
        cl = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                      host="127.0.0.1", dashboard_address=None,
                                      env=_worker_env())
    client = distributed.Client(cl)
    yield cl, client
    client.close()
    cl.close()


def _records(out: Path) -> list[dict]:
    files = record_files(out)
    assert len(files) == 1
    recs, torn = read_records(files[0])
    assert not torn
    return recs


def _by_cell(recs: list[dict]) -> dict[str, dict]:
    counts = Counter(r["cell"] for r in recs)
    assert max(counts.values()) == 1, [k for k, n in counts.items() if n > 1]  # no duplicates
    return {r["cell"]: r for r in recs}


def _kill_mid_cell(client, solver: str, killed: list) -> None:  # noqa: ANN001
    """Wait for a task of a ``solver`` cell to have run for a second on a worker, then
    SIGKILL that worker's process; append (worker address, task key) to ``killed``."""
    suite = load_suite("smoke")
    digests = {c.digest for c in cells(suite, time_limit=SMOKE_LIMIT) if c.method.solver == solver}
    deadline = time.time() + 120
    seen: dict[str, float] = {}
    while time.time() < deadline and not killed:
        for addr, keys in client.processing().items():
            for key in keys:
                if not any(d in str(key) for d in digests):
                    continue
                seen.setdefault(str(key), time.time())
                if time.time() - seen[str(key)] > 1.0:
                    pid = client.run(os.getpid, workers=[addr])[addr]
                    os.kill(pid, signal.SIGKILL)
                    killed.append((addr, str(key)))
                    return
        time.sleep(0.05)


#: The smoke suite's methods the comparison runs: two deterministic baselines and the exact
#: solver whose cell is killed (every method would take the smoke suite's whole time twice).
COMPARED = ["greedy", "corner", "scip"]


@pytest.mark.slow  # the smoke suite twice (24 s); resume and tasks on dask stay in make test
def test_smoke_suite_on_dask_with_a_worker_killed_equals_a_local_run(tmp_path: Path,
                                                                     cluster) -> None:
    cl, client = cluster
    suite = load_suite("smoke")
    local = run_suite(suite, tmp_path / "local", jobs=2, solvers=COMPARED,
                      time_limit=SMOKE_LIMIT, quiet=True)
    killed: list = []
    killer = threading.Thread(target=_kill_mid_cell, args=(client, "scip", killed))
    killer.start()
    remote = run_suite(suite, tmp_path / "dask", solvers=COMPARED, time_limit=SMOKE_LIMIT,
                       quiet=True, scheduler=cl.scheduler_address)
    killer.join()
    assert killed, "no scip cell was seen running on a worker"
    assert remote.scheduler == f"dask@{cl.scheduler_address}"
    a, b = _by_cell(_records(tmp_path / "local")), _by_cell(_records(tmp_path / "dask"))
    expected = {c.key for c in cells(suite, COMPARED, time_limit=SMOKE_LIMIT)}
    assert set(a) == set(b) == expected  # same cells, each exactly once
    assert local.to_run == remote.to_run == len(expected)
    retried = [r for r in b.values() if r["attempt"] == 2]
    digest = {c.key: c.digest for c in cells(suite, time_limit=SMOKE_LIMIT)}
    assert [digest[r["cell"]] for r in retried] == [killed[0][1].split("-")[-2]]  # that cell
    assert retried[0]["solver"] == "scip" and killed[0][0] in retried[0]["retried_after"]
    for key, ra in a.items():
        rb = b[key]
        assert rb["scheduler"] == remote.scheduler and ra["scheduler"] == "local"
        assert rb["where"]["worker"].startswith("tcp://127.0.0.1:")
        assert rb["threads"] == ra["threads"] == 1
        assert ra["status"] in POINTS and rb["status"] in POINTS, (ra["message"], rb["message"])
        baseline = ra["formulation"] is None
        if baseline or (ra["status"] == rb["status"] == "optimal"):
            # deterministic: baselines exactly, proven optima to the solvers' gap
            tol = 1e-9 if baseline else 1e-4 * max(1.0, abs(ra["E_angle"]))
            assert abs(ra["E_angle"] - rb["E_angle"]) <= tol, key
        if baseline:
            assert ra["status"] == rb["status"]
    for r in b.values():  # every solution file the records name was written by this process
        assert (tmp_path / "dask" / r["solution_file"]).exists()
    best = json.loads((tmp_path / "dask" / "best.json").read_text())
    names = {a for k, e in best["instances"].items() for a in [k, *e.get("aliases", [])]}
    assert {r["instance"] for r in b.values()} <= names  # beside the committed bests


@pytest.mark.slow  # two workers killed in turn (17 s)
def test_a_cell_that_loses_its_worker_twice_is_an_error(tmp_path: Path, cluster) -> None:
    cl, _ = cluster
    suite_file = tmp_path / "s.json"
    suite_file.write_text(json.dumps({
        "format": "bendbench.suite/1", "name": "kill", "time_limit": 20,
        "instances": [{"generate": {"family": "arcs", "size": 4, "seed": s}} for s in (1, 2)],
        "methods": [{"solver": "fake_kill_worker"}, {"solver": "fake_slow"}]}))
    suite = load_suite(str(suite_file))
    s = run_suite(suite, tmp_path / "out", quiet=True, scheduler=cl.scheduler_address)
    recs = _by_cell(_records(tmp_path / "out"))
    assert set(recs) == {c.key for c in cells(suite)}
    assert (s.done, s.failed) == (2, 2)
    for r in recs.values():
        if r["solver"] == "fake_kill_worker":
            assert r["status"] == "error" and r["attempt"] == 2
            assert "worker lost on 2 attempts" in r["message"]
        else:  # a slow cell may lose its worker once too (seen with the machine busy:
            # its worker taken for lost as well), and is then retried
            assert r["status"] == "feasible" and r["attempt"] in (1, 2)


def test_resume_continues_a_local_run_on_dask(tmp_path: Path, cluster) -> None:
    cl, _ = cluster
    suite = load_suite("smoke")
    out = tmp_path / "out"
    first = run_suite(suite, out, solvers=["greedy"], quiet=True)
    second = run_suite(suite, out, resume=True, quiet=True, solvers=["greedy", "smooth_complex"],
                       scheduler=cl.scheduler_address)
    assert (first.run_id, first.records_path) == (second.run_id, second.records_path)
    recs = _by_cell(_records(out))
    assert set(recs) == {c.key for c in cells(suite, solvers=["greedy", "smooth_complex"])}
    assert {r["scheduler"] for r in recs.values() if r["solver"] == "greedy"} == {"local"}
    assert {r["scheduler"] for r in recs.values() if r["solver"] == "smooth_complex"} == {
        f"dask@{cl.scheduler_address}"}
    assert second.resumed == first.to_run and second.to_run == first.to_run


def test_bad_scheduler_arguments_name_the_option(tmp_path: Path, monkeypatch) -> None:
    from bendbench.harness import schedulers

    suite = load_suite("smoke")
    with pytest.raises(FormatError, match="--scheduler: unknown scheduler 'slurm'"):
        run_suite(suite, tmp_path, solvers=["greedy"], scheduler="slurm", quiet=True)
    monkeypatch.setattr(schedulers, "CONNECT_TIMEOUT_S", 2)
    with pytest.raises(FormatError, match="--scheduler: cannot reach the Dask scheduler"):
        run_suite(suite, tmp_path, solvers=["greedy"], scheduler="tcp://127.0.0.1:9",
                  quiet=True)
    with pytest.raises(FormatError, match="--threads"):
        run_suite(suite, tmp_path, solvers=["greedy"], threads=0, quiet=True)
    assert not (tmp_path / "records").exists() or not any((tmp_path / "records").iterdir())


@pytest.mark.slow  # a cluster of its own from the command line: 19 s; the others share one
def test_cli_scheduler_dask_starts_its_own_local_cluster(tmp_path: Path) -> None:
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "bendbench.cli", "bench", "--suite", "smoke", "--solvers",
           "greedy", "--scheduler", "dask", "--jobs", "2", "--threads", "1", "--out", str(out),
           "--quiet", "--no-plots"]
    res = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr
    assert "on dask-local" in res.stdout
    recs = _by_cell(_records(out))
    assert len(recs) == 4
    assert {r["scheduler"] for r in recs.values()} == {"dask-local"}
    assert {r["where"]["allowed_failures"] for r in recs.values()} == {0}
    assert len({r["where"]["worker"] for r in recs.values()}) <= 2


def test_calls_run_as_dask_tasks(cluster) -> None:
    """What bendbench bound hands a scheduler: calls, here a block solve of the decomposition
    bound on a worker, with the same answer as in this process."""
    import numpy as np

    from bendbench.algorithms import decompose as dc
    from bendbench.harness.schedulers import Call, DaskScheduler
    from bendbench.runners import blocks as block_runner
    from conftest import tiny

    cl, _ = cluster
    sched = DaskScheduler(cl.scheduler_address, 2, 1)
    try:
        calls = [Call("math", "sqrt", (float(k * k),), f"test-sqrt-{k}") for k in range(4)]
        assert {k: v for k, v, _ in sched.map(calls)} == {k: float(k) for k in range(4)}
        inst = tiny(3, 2, [(0, 0, 0.3, 1.0), (2, 1, 1.2, 1.0)], name="3x2")
        dec = dc.decompose(inst, np.zeros(inst.n_free, np.int64))
        sub = dc.build_block(dec, 0).sub
        solver = block_runner.choose(sub)
        [(_, ans, why)] = list(sched.map([Call("bendbench.runners.blocks", "solve_in_child",
                                               (sub, solver, 30.0, 1, None), "test-block")]))
        here = block_runner.solve_block(sub, solver, 30.0)
        assert why == "" and ans.status == "optimal"
        assert ans.bound == pytest.approx(here.bound, abs=1e-6)
    finally:
        sched.close()
