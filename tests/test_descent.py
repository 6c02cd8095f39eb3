"""The corner start, alternating descent, window subproblems and the LNS (issue: windowed
improvement): the window's energy change equals the full one, LNS reaches the brute-force
optimum on tiny instances, accepted steps never increase E_angle."""

from __future__ import annotations

import itertools
import math
import time
from functools import partial

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from bendbench.algorithms.descent import (
    Trajectory,
    alternate,
    corner_start,
    gauge,
    unwrapped_polish,
)
from bendbench.algorithms.lns import lns, polish_window, window, window_origins
from bendbench.algorithms.polish import polish
from bendbench.ground.energy import best_jumps, energy, stroke_residuals
from bendbench.ground.errors import FormatError
from bendbench.harness.solve import run_method as run
from bendbench.instances import generate
from bendbench.runners.windows import solve_window_highs, solve_window_scip
from conftest import brute_force_once, random_point, tiny

HAS_SCIP = True
try:
    import pyscipopt  # noqa: F401
except ImportError:
    HAS_SCIP = False


def _random_part(win, rng: np.random.Generator):  # noqa: ANN001, ANN202
    """Random values for the window's free variables (the ring as it is)."""
    sub = win.sub
    a = np.where(win.inner, rng.uniform(0, math.pi / 2, win.alpha.shape), win.alpha)
    b = np.where(win.inner, rng.uniform(-math.pi / 4, math.pi / 4, win.beta.shape), win.beta)
    pr = np.where(sub.right_edges & ~win.fixed_right,
                  rng.integers(-1, 2, win.p_right.shape), win.p_right)
    pu = np.where(sub.up_edges & ~win.fixed_up, rng.integers(-1, 2, win.p_up.shape), win.p_up)
    return a, b, pr, pu


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 10_000), k=st.integers(1, 5), family=st.sampled_from(
    ["mixed", "arcs", "crossing"]), mask=st.sampled_from(["full", "blob"]))
def test_window_energy_change_equals_the_full_change(seed: int, k: int, family: str,
                                                     mask: str) -> None:
    rng = np.random.default_rng(seed)
    inst = generate(family, 7, 6, seed=seed % 5, mask=mask)
    point = random_point(inst, rng)
    x0, y0 = int(rng.integers(0, inst.width)), int(rng.integers(0, inst.height))
    win = window(inst, point, x0, y0, k)
    part = _random_part(win, rng)
    d_sub = (energy(win.sub, *part).E_angle
             - energy(win.sub, win.alpha, win.beta, win.p_right, win.p_up).E_angle)
    new = win.embed(point, part)
    d_full = energy(inst, *new).E_angle - energy(inst, *point).E_angle
    assert d_sub == pytest.approx(d_full, rel=1e-9, abs=1e-9)
    # nothing outside the window moved: angles outside, jumps of edges without a window end
    inside = np.zeros(inst.mask.shape, bool)
    inside[y0:y0 + k, x0:x0 + k] = True
    out = inst.mask & ~inside
    np.testing.assert_array_equal(new[0][out], point[0][out])
    np.testing.assert_array_equal(new[1][out], point[1][out])
    touch_r = inside[:, :-1] | inside[:, 1:]
    touch_u = inside[:-1, :] | inside[1:, :]
    np.testing.assert_array_equal(new[2][~touch_r], np.asarray(point[2])[~touch_r])
    np.testing.assert_array_equal(new[3][~touch_u], np.asarray(point[3])[~touch_u])


def test_polish_window_moves_only_the_window_and_does_not_increase_energy(rng) -> None:
    inst = generate("mixed", 8, seed=2)
    point = random_point(inst, rng)
    win = window(inst, point, 2, 3, 4)
    a, b = polish_window(win, win.p_right, win.p_up, (win.alpha, win.beta))
    ring = win.sub.mask & ~win.inner
    np.testing.assert_array_equal(a[ring], win.alpha[ring])
    e0 = energy(win.sub, win.alpha, win.beta, win.p_right, win.p_up).E_angle
    assert energy(win.sub, a, b, win.p_right, win.p_up).E_angle <= e0 + 1e-12


def test_windows_cover_every_free_pixel() -> None:
    inst = generate("arcs", 11, 9, seed=1, mask="blob")
    for k in (2, 3, 4, 8, 16):
        seen = np.zeros(inst.mask.shape, bool)
        for x, y in window_origins(inst, k):
            seen[y:y + k, x:x + k] = True
        assert seen[inst.mask].all()


def test_corner_start_meets_every_stroke_inside_the_box() -> None:
    inst = generate("mixed", 16, seed=1)
    alpha, beta, pr, pu = corner_start(inst)
    m = inst.mask
    assert np.isin(alpha[m], [0.0, math.pi / 2]).all()
    assert (np.abs(beta[m]) <= math.pi / 4 + 1e-15).all()
    np.testing.assert_allclose(stroke_residuals(inst, alpha, beta), 0.0, atol=1e-12)
    bpr, bpu = best_jumps(inst, alpha, beta)
    np.testing.assert_array_equal(pr, bpr)


@settings(max_examples=15, deadline=None)
@given(seed=st.integers(0, 10_000))
def test_alternating_descent_never_increases_and_ends_at_a_fixed_point(seed: int) -> None:
    rng = np.random.default_rng(seed)
    inst = generate("mixed", 8, seed=seed % 7)
    point = random_point(inst, rng)
    traj = Trajectory([], [])
    (a, b, pr, pu), e, rounds = alternate(inst, point, trajectory=traj)
    e0 = energy(inst, *point).E_angle
    assert e <= e0 + 1e-12
    assert all(y <= x + 1e-12 for x, y in zip(traj.energies, traj.energies[1:], strict=False))
    assert e == pytest.approx(energy(inst, a, b, pr, pu).E_angle, rel=1e-12)
    # a fixed point: the best jumps for the final angles do no better
    assert energy(inst, a, b, *best_jumps(inst, a, b)).E_angle >= e - 1e-9 * max(1, e)


T32 = tiny(3, 2, [(0, 0, 0.1, 1.0), (2, 1, 1.3, 1.0)], name="t32")
T23 = tiny(2, 3, [(0, 0, -0.5, 2.0), (1, 2, 2.0, 1.0)], w_beta=0.5, name="t23")


@pytest.mark.skipif(not HAS_SCIP, reason="pyscipopt is not installed")
def test_lns_reaches_the_brute_force_optimum_on_a_tiny_instance() -> None:
    # windows of 2 x 2 on a 3 x 2 grid, exact (miqp_exact on SCIP): with the plain polish in
    # the descent every start is worse than the optimum, LNS closes the gap
    best = brute_force_once(T32).energy
    rec = run(T32, "lns", "miqp_exact", {"window": 2, "window_time": 10, "unwrap": False},
              time_limit=60).record
    assert rec["status"] == "feasible", rec["message"]
    assert min(rec["lns"]["starts"].values()) > best * (1 + 1e-3)
    assert rec["lns"]["accepted"] >= 1
    assert rec["polished"]["E_angle"] == pytest.approx(best, rel=1e-6)
    assert rec["lns"]["stopped"] == "a full sweep improved nothing"
    # the descent over the gauge class (the default) gets there from the corner start alone
    rec = run(T32, "corner", None, {}, time_limit=60).record
    assert rec["polished"]["E_angle"] == pytest.approx(best, rel=1e-6)


@pytest.mark.skipif(not HAS_SCIP, reason="pyscipopt is not installed")
@pytest.mark.parametrize("inst", [pytest.param(T32, marks=pytest.mark.slow), T23],
                         ids=lambda i: i.name)
def test_a_window_over_the_whole_grid_is_the_exact_problem(inst) -> None:  # noqa: ANN001
    best = brute_force_once(inst).energy
    H, W = inst.height, inst.width
    start = (np.where(inst.mask, math.pi / 4, np.nan), np.where(inst.mask, 0.0, np.nan),
             np.zeros((H, W - 1), np.int64), np.zeros((H - 1, W), np.int64))
    traj = Trajectory([], [])
    scip = partial(solve_window_scip, formulation="miqp_exact")
    _, e, stats = lns(inst, start, scip, max(H, W), time.monotonic() + 60, 30.0, "sweep", traj)
    assert e == pytest.approx(best, rel=1e-6, abs=1e-9), stats
    assert stats.proven >= 1


@settings(max_examples=6, deadline=None)
@given(seed=st.integers(0, 10_000), k=st.sampled_from([2, 3, 4]))
def test_lns_accepted_steps_never_increase_energy(seed: int, k: int) -> None:
    rng = np.random.default_rng(seed)
    inst = generate("crossing", 6, seed=seed % 4)
    start = random_point(inst, rng)
    traj = Trajectory([], [])
    highs = partial(solve_window_highs, formulation="milp")
    point, e, stats = lns(inst, start, highs, k, time.monotonic() + 1.5, 0.3, "energy", traj)
    es = traj.energies
    assert es and all(y <= x + 1e-12 for x, y in zip(es, es[1:], strict=False))
    assert e <= energy(inst, *start).E_angle + 1e-12
    assert e == pytest.approx(energy(inst, *point).E_angle, rel=1e-9)


def test_runners_corner_alternate_lns_through_the_framework() -> None:
    inst = generate("mixed", 8, seed=1)
    greedy = run(inst, "greedy", time_limit=30).record["polished"]["E_angle"]
    corner = run(inst, "corner", time_limit=30).record
    assert corner["status"] == "feasible"
    out = run(inst, "lns", "milp", {"window": 3, "window_time": 0.5}, time_limit=8)
    rec = out.record
    assert rec["status"] == "feasible", rec["message"]
    assert rec["lns"]["sub_solver"] == "highs"
    assert set(rec["lns"]["starts"]) == {"greedy", "smooth_complex", "corner"}
    start_e = min(rec["lns"]["starts"].values())
    assert rec["polished"]["E_angle"] <= start_e + 1e-9
    assert rec["polished"]["E_angle"] <= min(greedy, corner["polished"]["E_angle"]) + 1e-9
    t, e = rec["trajectory"]["t"], rec["trajectory"]["E_angle"]
    assert len(t) == len(e) >= 1 and all(y <= x + 1e-12 for x, y in zip(e, e[1:],
                                                                           strict=False))
    for bad in (1, 2.5, 100):  # the window's domain: an integer side of 2 to 64 pixels
        with pytest.raises(FormatError, match="window"):
            run(inst, "lns", "milp", {"window": bad}, time_limit=5)


# ---- the polish over the jumps' gauge class ----------------------------------------------------
@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 10_000), family=st.sampled_from(["mixed", "arcs", "waves"]),
       mask=st.sampled_from(["full", "blob"]))
def test_a_gauge_move_off_the_strokes_keeps_every_energy(seed: int, family: str,
                                                       mask: str) -> None:
    rng = np.random.default_rng(seed)
    inst = generate(family, 6, 5, seed=seed % 5, mask=mask)
    point = random_point(inst, rng)
    k = np.where(inst.stroke_mask, 0, rng.integers(-2, 3, inst.mask.shape))
    moved = gauge(inst, point, k)
    e0, e1 = energy(inst, *point), energy(inst, *moved)
    for part in ("E_smooth", "E_strokes", "E_beta", "E_angle"):
        assert getattr(e1, part) == pytest.approx(getattr(e0, part), rel=1e-12, abs=1e-12)
    assert np.array_equal(gauge(inst, moved, -k)[2], point[2])  # the inverse move
    # at a stroke pixel an odd k swaps the stroke's direction: the term is not kept in general
    if inst.n_strokes:
        k2 = np.zeros(inst.mask.shape, dtype=np.int64)
        k2[inst.stroke_y[0], inst.stroke_x[0]] = 1
        a, b = point[0].copy(), point[1].copy()
        b[inst.stroke_y[0], inst.stroke_x[0]] = 0.3  # alpha + beta != alpha + pi/2 - beta
        e_s = energy(inst, *gauge(inst, (a, b, point[2], point[3]), k2)).E_strokes
        assert e_s != pytest.approx(energy(inst, a, b, point[2], point[3]).E_strokes)


def test_unwrapped_polish_is_the_least_polish_over_the_gauge_class() -> None:
    # 3 x 2 grid, one stroke: five pixels off the stroke, each in branch -1, 0, 1 or 2
    inst = tiny(3, 2, [(0, 0, 1.3, 1.0)])
    rng = np.random.default_rng(7)
    for _ in range(3):
        point = random_point(inst, rng)
        (a, b, pr, pu), e = unwrapped_polish(inst, point)
        assert e == pytest.approx(energy(inst, a, b, pr, pu).E_angle, abs=1e-12)
        assert np.all((a[inst.mask] >= 0) & (a[inst.mask] <= math.pi / 2))
        assert np.all(np.abs(b[inst.mask]) <= math.pi / 4)
        plain = polish(inst, point[2], point[3], method="exact").energy
        assert e <= plain + 1e-9
        off = [(y, x) for y in range(2) for x in range(3) if (x, y) != (0, 0)]
        least = math.inf
        for ks in itertools.product((-1, 0, 1, 2), repeat=len(off)):
            k = np.zeros((2, 3), dtype=np.int64)
            for (y, x), v in zip(off, ks, strict=True):
                k[y, x] = v
            g = gauge(inst, point, k)
            least = min(least, polish(inst, g[2], g[3], method="exact").energy)
        assert e == pytest.approx(least, rel=1e-7, abs=1e-9)


def test_unwrapping_frees_a_field_the_box_held() -> None:
    # mixed-16-s1 from the corner start: the plain descent stops with pixels held at alpha = 0
    # or pi/2 that the gauge-class polish rotates on
    inst = generate("mixed", 16, 16, seed=1)
    _, e_plain, _ = alternate(inst, corner_start(inst), unwrap=False)
    (a, b, pr, pu), e, _ = alternate(inst, corner_start(inst))
    assert e < e_plain * (1 - 1e-3)
    assert e == pytest.approx(energy(inst, a, b, pr, pu).E_angle, rel=1e-12)
    assert np.all((a[inst.mask] >= 0) & (a[inst.mask] <= math.pi / 2))
