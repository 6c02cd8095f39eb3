"""Seeded multi-start descent (issue: best known values that a plain multi-start cannot beat):
it reaches known optima its base fields miss, never ends above its base fields, makes the same
run for the same seed and count, and its window moves change only their window."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest

from bendbench.algorithms.descent import alternate, corner_start
from bendbench.algorithms.multistart import CYCLE, multistart, random_point, window_move
from bendbench.ground.energy import best_jumps, energy
from bendbench.ground.instance import read_instance
from bendbench.harness.solve import run_method as run
from bendbench.instances import generate
from bendbench.instances.library import LIBRARY_DIR
from conftest import brute_force_once, committed_e_angle, tiny

#: The 3 x 2 grid on which every base field's plain descent ends above the optimum.
T32 = tiny(3, 2, [(0, 0, 0.1, 1.0), (2, 1, 1.3, 1.0)], name="t32")


def _far() -> float:
    return time.monotonic() + 120.0


def test_it_reaches_the_brute_force_optimum_its_base_fields_miss() -> None:
    best = brute_force_once(T32).energy
    _, e, st = multistart(T32, _far(), starts=60, seed=0, unwrap=False)
    assert min(st.bases.values()) > best * (1 + 1e-3)  # no base field's descent is optimal
    assert e == pytest.approx(best, rel=1e-9)
    assert sum(st.improved.values()) >= 1 and st.found_by in CYCLE


def test_it_reaches_a_certified_optimum_the_descents_of_corner_and_greedy_miss() -> None:
    inst = read_instance(LIBRARY_DIR / "waves-12-s1.json")
    optimum = committed_e_angle(inst)  # certified: results/best.json's bound meets it
    assert optimum is not None
    _, e, st = multistart(inst, _far(), starts=50, seed=0)
    assert st.bases["corner"] > optimum * (1 + 1e-3) and st.bases["greedy"] > optimum * (1 + 1e-3)
    assert e == pytest.approx(optimum, rel=1e-6)


@pytest.mark.parametrize("family", ["spiral", "crossing", "mixed"])
def test_it_never_ends_above_the_corner_baseline_and_its_energy_is_its_point(family: str
                                                                           ) -> None:
    inst = generate(family, 9, seed=2)
    point, e, st = multistart(inst, _far(), starts=40, seed=3)
    corner = alternate(inst, corner_start(inst))[1]
    assert e <= corner + 1e-12 and e <= min(st.bases.values()) + 1e-12
    assert e == energy(inst, *point).E_angle
    m = inst.mask
    assert (point[0][m] >= 0).all() and (point[0][m] <= math.pi / 2).all()
    assert (np.abs(point[1][m]) <= math.pi / 4).all()
    assert st.starts == 40 and st.stopped == "starts"
    assert sum(st.tried.values()) == 40 - len(st.bases)


def test_the_same_seed_and_count_make_the_same_run_and_another_seed_another() -> None:
    inst = generate("spiral", 10, seed=1)
    runs = [multistart(inst, _far(), starts=60, seed=s) for s in (7, 7, 8)]
    (pa, ea, sa), (pb, eb, sb), (_, _, sc) = runs
    assert ea == eb and sa == sb
    for x, y in zip(pa, pb, strict=True):
        np.testing.assert_array_equal(x, y)
    assert sa.tried == sc.tried  # the moves' order is fixed, their windows are the seed's


def test_it_stops_at_zero_energy() -> None:
    inst = generate("lines", 8, seed=1)  # its optimum is E_angle 0
    _, e, st = multistart(inst, _far(), starts=1000, seed=0)
    assert e <= 1e-20 and st.stopped == "E_angle 0" and st.starts < 1000


@pytest.mark.parametrize("move", ["kick", "turn", "graft"])
def test_a_window_move_changes_only_its_window_and_stays_in_the_box(move: str) -> None:
    inst = generate("mixed", 12, 10, seed=4, mask="blob")
    rng = np.random.default_rng(5)
    cur = alternate(inst, corner_start(inst))[0]
    source = random_point(inst, rng)
    for _ in range(20):
        moved, (x0, y0, k) = window_move(inst, move, cur, source, rng)
        inside = np.zeros(inst.mask.shape, bool)
        inside[y0:y0 + k, x0:x0 + k] = True
        out = inst.mask & ~inside
        for a, b in ((moved[0], cur[0]), (moved[1], cur[1])):
            np.testing.assert_array_equal(a[out], b[out])
            assert np.isnan(a[~inst.mask]).all()
        m = inst.mask
        assert (moved[0][m] >= 0).all() and (moved[0][m] <= math.pi / 2).all()
        assert (np.abs(moved[1][m]) <= math.pi / 4).all()
        bpr, bpu = best_jumps(inst, moved[0], moved[1])
        np.testing.assert_array_equal(moved[2], bpr)
        np.testing.assert_array_equal(moved[3], bpu)
        if move == "graft":
            sel = inside & inst.mask
            np.testing.assert_array_equal(moved[0][sel], source[0][sel])


def test_the_runner_through_the_framework() -> None:
    inst = read_instance(LIBRARY_DIR / "waves-12-s1.json")
    rec = run(inst, "multistart", None, {"work_limit": 50}, time_limit=60).record
    assert rec["status"] == "feasible", rec["message"]
    assert rec["polished"]["E_angle"] == pytest.approx(committed_e_angle(inst), rel=1e-6)
    ms = rec["multistart"]
    assert ms["starts"] == 50 and ms["stopped"] == "starts" and ms["seed"] == 0
    es = rec["trajectory"]["E_angle"]
    assert all(y < x for x, y in zip(es, es[1:], strict=False))
    # a given start is one more base field
    start = corner_start(inst)
    rec = run(inst, "multistart", None, {"work_limit": 2}, time_limit=60, start=start).record
    assert set(rec["multistart"]["bases"]) == {"the given start", "corner"}
