"""The singular classes searched at one level (bendbench.algorithms.classsearch): the bound is
min(top, every class's bound) whatever the searches do, the level's bisection finds the
highest level every class reaches, and the searches on two processes beside R_0 give spiral-10
its certified optimum."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from bendbench.algorithms import classsearch as cs
from bendbench.algorithms import faceindex as fi
from bendbench.algorithms.liftbound import LiftResult
from bendbench.ground.instance import read_instance

REPO = Path(__file__).resolve().parents[1]


def fake_search(reach: list[float], calls: list[tuple[int, float]]):
    """A stand-in for one class's search: class c (its jumps hold c) closes at every level
    up to reach[c] and stays open above it with the bound (level + cheap) / 2 (cheap 0)."""
    def search(inst, level, share, q, strokes, node_limit):  # noqa: ANN001, ANN202
        c = int(q[0])
        calls.append((c, level))
        if level <= reach[c]:
            return LiftResult(level, math.inf, None, None, None, True, 1, 0, 1, 0.0, level)
        return LiftResult(0.5 * level, math.inf, None, None, None, False, 1, 0, 1, 0.0, level)
    return search


def test_the_level_rises_to_the_least_class_reach(monkeypatch: pytest.MonkeyPatch) -> None:
    """Classes that close up to 5.0, 6.0, 7.0 (cheap bounds 1, 2, 3) against a top of 10:
    the bound is the least reach, 5.0, to the bisection's tolerance, and never above it; a
    class whose cheap bound is at the top is never searched."""
    calls: list[tuple[int, float]] = []
    monkeypatch.setattr(cs, "_search", fake_search([5.0, 6.0, 7.0, 0.0], calls))
    jumps = [np.array([c]) for c in range(4)]
    out = cs.search_levels(None, [1.0, 2.0, 3.0, 10.0], jumps, 10.0, 100.0)  # type: ignore
    assert out.bound <= 5.0 and out.bound == pytest.approx(5.0, rel=2 * cs.LEVEL_RTOL)
    assert out.level == out.bound and out.held[3] == 10.0
    assert all(c != 3 for c, _ in calls) and out.searched == len(calls)
    assert out.closed == sum(level <= [5.0, 6.0, 7.0][c] for c, level in calls)


def test_an_open_class_holds_the_bound_at_what_it_reached(monkeypatch: pytest.MonkeyPatch
                                                           ) -> None:
    """A class that closes at no level (reach 0) keeps the bound at the most its searches
    proved, however long the others are searched; with no time no class is searched and
    the bound is the least cheap bound."""
    calls: list[tuple[int, float]] = []
    monkeypatch.setattr(cs, "_search", fake_search([5.0, -1.0], calls))
    jumps = [np.array([c]) for c in range(2)]
    out = cs.search_levels(None, [1.0, 2.0], jumps, 10.0, 100.0)  # type: ignore
    proved = max([2.0] + [0.5 * level for c, level in calls if c == 1])
    assert out.bound == min(proved, out.held[0]) and out.held[1] == proved
    assert out.level == -math.inf or out.level <= proved
    none = cs.search_levels(None, [1.0, 2.0], jumps, 10.0, 0.0)  # type: ignore
    assert none.searched == 0 and none.bound == 1.0


def test_a_point_below_the_level_caps_it(monkeypatch: pytest.MonkeyPatch) -> None:
    """A search that closes below its level met its class's least energy: the bound is at
    most it, and the level goes straight there."""
    def search(inst, level, share, q, strokes, node_limit):  # noqa: ANN001, ANN202
        b = 4.0 if int(q[0]) == 0 else level
        return LiftResult(b, 4.0 if b < level else math.inf, None, None, None, True, 1, 1, 1,
                          0.0, level)
    monkeypatch.setattr(cs, "_search", search)
    out = cs.search_levels(None, [1.0, 2.0], [np.array([0]), np.array([1])], 10.0,  # type: ignore
                           100.0)
    assert out.bound == out.level == 4.0 and out.searched == 2


def test_two_processes_beside_r0_give_spiral10_its_optimum(monkeypatch: pytest.MonkeyPatch
                                                            ) -> None:
    """On two processes, R_0 and the classes at once: spiral-10's bound is its certified
    optimum (results/best.json), with the windows around lone faces (they put every class
    at the target there) and without them (every class then searched on the workers)."""
    entry = json.loads((REPO / "results" / "best.json").read_text())["instances"][
        "spiral-10-s1"]
    assert entry["status"] == "certified"
    value = float(entry["E_angle"])
    inst = read_instance(REPO / "instances" / "library" / "spiral-10-s1.json")
    out = fi.lift_bound(inst, value * (1 + 1e-6), 0.0, 600.0, jobs=2)
    assert out.figures["classes_windowed"] == out.figures["classes"] > 0
    assert out.bound == pytest.approx(value, rel=1e-5) and out.bound <= value * (1 + 1e-6)
    monkeypatch.setattr(fi, "WINDOW_SHARE", 0.0)
    out = fi.lift_bound(inst, value * (1 + 1e-6), 0.0, 600.0, jobs=2)
    assert out.figures["lift_jobs"] == 2 and out.figures["classes_searched"] > 0
    assert out.figures["classes_windowed"] == 0
    assert out.bound == pytest.approx(value, rel=1e-5) and out.bound <= value * (1 + 1e-6)
    assert out.figures["classes_level"] <= out.figures["classes_bound"] + 1e-12


def test_the_side_task_gets_the_time_the_windows_leave(monkeypatch: pytest.MonkeyPatch
                                                       ) -> None:
    """R_0 beside the classes is handed the time left after the windows, not the whole
    limit: with windows that take 0.3 s of a 5 s limit, the side task is given at most
    4.7 s."""
    import time

    given: list[float] = []

    def slow_windows(*args: object, **kw: object) -> dict:
        time.sleep(0.3)
        return {}

    def side(time_limit: float) -> float:
        given.append(time_limit)
        return math.inf

    monkeypatch.setattr(fi, "window_bounds", slow_windows)
    monkeypatch.setattr(cs, "_search", fake_search([0.0] * 1000, []))
    inst = read_instance(REPO / "instances" / "library" / "spiral-8-s1.json")
    fi.classes_bound(inst, 100.0, 5.0, side=side, side_cap=lambda out: out)
    assert len(given) == 1 and 0 < given[0] <= 4.7


def test_the_bound_command_records_its_processes(tmp_path: Path) -> None:
    """``bendbench bound --method lift --jobs 2``: the record keeps ``jobs`` 2 in its options
    and as its threads, and its bound is below its point's E_angle; with one process the
    options have no ``jobs`` (older records' --resume keys match); a count out of range is
    refused."""
    from bendbench.cli import main
    from bendbench.ground.errors import FormatError
    from bendbench.harness import bounds

    f = REPO / "instances" / "library" / "spiral-8-s1.json"
    out = tmp_path / "res"
    assert main(["bound", str(f), "--method", "lift", "--jobs", "2", "--time-limit", "60",
                 "--out", str(out), "--quiet"]) == 0
    rec = json.loads(next((out / "records").glob("bounds-*.jsonl")).read_text())
    assert rec["options"]["jobs"] == 2 == rec["threads"]
    assert rec["bound"] <= rec["E_angle"] * (1 + 1e-9)
    assert "jobs" not in bounds.BoundOptions(method="lift").as_dict()
    with pytest.raises(FormatError, match="--jobs"):
        bounds.BoundOptions(method="lift", jobs=0).check()


def test_a_level_found_open_for_want_of_time_is_tried_again() -> None:
    """Once the level meets the least level found open, it rises towards the top again where
    that search ran out of time (more time may close it), not where it ran out of nodes; and
    it never rises past the top."""
    st = cs._State(10.0)
    st.fail(8.0, 6.0, timed=True)  # X a quarter of the way down: 7.5
    assert st.X == pytest.approx(7.5) and st.high == 8.0
    while st.high - st.X > 2 * cs.LEVEL_RTOL * 10.0:
        assert st.rise(st.X)
    assert st.rise(st.X) and st.high == 10.0 and 8.0 < st.X < 10.0
    nodes = cs._State(10.0)
    nodes.fail(8.0, 6.0, timed=False)
    while nodes.high - nodes.X > 2 * cs.LEVEL_RTOL * 10.0:
        assert nodes.rise(nodes.X)
    assert not nodes.rise(nodes.X) and nodes.level <= 8.0
    top = cs._State(10.0)
    assert not top.rise(10.0) and top.level == 10.0


def test_a_window_bound_lies_below_its_class_least_energy(monkeypatch: pytest.MonkeyPatch
                                                          ) -> None:
    """On spiral-10, the window bound of a lone face's class (windows: the window's exact
    class energy plus the fold outside), against U = 6.5, lies below min(U, that class's
    least energy), the whole grid's search with the face's cut closed against U, and above
    the fold bound; a window whose terms the fold counts again lies above it on some class
    (the test sees a double count)."""
    from bendbench.algorithms import windows
    from bendbench.algorithms.liftbound import cut, lifted_bound

    inst = read_instance(REPO / "instances" / "library" / "spiral-10-s1.json")
    U, picks = 6.5, [4, 22, 80]
    least = {}
    for f in picks:
        for s in (1, -1):
            r = lifted_bound(inst, U, q=cut(inst, f, s), time_limit=120)
            assert r.complete
            least[(f, s)] = r.bound
    assert min(least.values()) < U  # some class's least energy is below U: a real check
    wb = windows.window_bounds(inst, picks, U, 600.0, search_limit=120.0)
    assert set(wb) == set(least) and all(wb[k] <= least[k] + 1e-9 for k in least)
    assert all(wb[k] > windows.fold_bound(inst).bound for k in least)
    real = windows.fold_bound
    monkeypatch.setattr(windows, "fold_bound",
                        lambda inst, ew, sw: real(inst, np.ones_like(ew), np.ones_like(sw)))
    twice = windows.window_bounds(inst, picks, U, 600.0, search_limit=120.0)
    assert any(twice[k] > least[k] + 1e-6 for k in least)
