"""Greedy rounding, step by step on hand-worked instances: the label map, the rounding
candidates, the stitch budget and the update cascade of the faithful mode (BendFields'
``smoothWithIterativeGreedy``), and the faithful run end to end."""

from __future__ import annotations

import math

import numpy as np
import pytest

from bendbench.algorithms import greedy_stitch as g
from bendbench.algorithms import rounding as rnd
from bendbench.algorithms.polish import edge_lists, gpcg, polish
from bendbench.ground.energy import energy
from conftest import tiny

HALF_PI = math.pi / 2


def row(width: int = 4) -> object:
    """A 1-pixel-high row with strokes at both ends: theta 0.2 on the left, 1.2 on the right."""
    return tiny(width, 1, [(0, 0, 0.2, 1.0), (width - 1, 0, 1.2, 1.0)], name="row")


def test_label_map_takes_the_nearest_stroke_pixel() -> None:
    inst = row(5)
    lab = rnd.region_labels(inst)
    # pixels 0, 1 are nearest to the left stroke (0), 3, 4 to the right one (4); pixel 2 is at
    # distance 2 from both: the distance transform's tie goes to one of them
    assert lab[0, :2].tolist() == [0, 0] and lab[0, 3:].tolist() == [4, 4]
    assert lab[0, 2] in (0, 4)
    i, j, _ = edge_lists(inst, np.zeros((1, 4), int), np.zeros((0, 5), int))
    flat = lab[inst.mask]
    assert int((flat[i] != flat[j]).sum()) == 1  # one edge crosses the labels
    *_, stats = g.stitch_greedy(inst)
    assert stats["undecided_edges"] == 1 and stats["edges"] == 4
    no_strokes = tiny(3, 2, [])
    assert (rnd.region_labels(no_strokes) == -1).all()


def test_rounding_candidates_floor_and_ceil_and_the_integral_case() -> None:
    def pick(ai: float, aj: float, bi: float = 0.0, bj: float = 0.0) -> tuple[int, float]:
        best, cost = rnd.best_rounding(np.array([ai]), np.array([aj]), np.array([bi]),
                                     np.array([bj]))
        return int(best[0]), float(cost[0])

    # a = (aj - ai) / (pi/2) = 0.3: floor 0 costs 2 (0.3 pi/2)^2, ceil 1 costs 2 (0.7 pi/2)^2
    p, c = pick(0.0, 0.3 * HALF_PI)
    assert p == 0 and c == pytest.approx(2 * (0.3 * HALF_PI) ** 2)
    p, c = pick(0.0, 0.8 * HALF_PI)
    assert p == 1 and c == pytest.approx(2 * (0.2 * HALF_PI) ** 2)
    # a = -0.6: floor -1 (cost 2 (0.4 pi/2)^2) beats ceil 0
    assert pick(0.6 * HALF_PI, 0.0)[0] == -1
    # a = 0.5 exactly between: equal costs, the floor is kept (BendFields: ceil only if cheaper)
    assert pick(0.0, 0.5 * HALF_PI)[0] == 0
    # integral a = 1 (alpha_j = alpha_i + pi/2): a - 1, a, a + 1 are tried. With both betas
    # 0.3 the odd a = 1 costs 2 (-0.3 - 0.3)^2 and the even 0 and 2 cost 2 (pi/2)^2 each
    p, c = pick(0.0, HALF_PI, 0.3, 0.3)
    assert p == 1 and c == pytest.approx(2 * 0.6 ** 2)
    # with both betas 1 the odd jump costs 2 (-2)^2 = 8 > 2 (pi/2)^2: a - 1 and a + 1 tie, and
    # the first of a - 1, a, a + 1 at the least cost is taken (BendFields' order)
    p, c = pick(0.0, HALF_PI, 1.0, 1.0)
    assert p == 0 and c == pytest.approx(2 * HALF_PI ** 2)
    # the cost is the edge's own energy (4), BendFields' estimateCost
    e = rnd.edge_cost(np.array([0.1]), np.array([0.9]), np.array([0.2]), np.array([-0.1]),
                    np.array([1]))
    assert e[0] == pytest.approx(2 * ((0.1 - 0.9 + HALF_PI) ** 2 + (-0.2 + 0.1) ** 2))


def test_stitch_budget_fixes_the_edge_that_crosses_it() -> None:
    assert rnd.stitch_count(np.array([0.2, 0.3, 0.4, 0.5])) == 4  # 0.2, 0.5, 0.9 < 1: 1.4 too
    assert rnd.stitch_count(np.array([0.2, 0.3, 0.5, 0.9])) == 3  # 0.2, 0.5 < 1; 1.0 is fixed
    assert rnd.stitch_count(np.array([1.5, 0.1])) == 1           # at least one a round
    assert rnd.stitch_count(np.array([0.1, 0.2])) == 2           # all, when they fit
    assert rnd.STITCH_BUDGET == 1.0
    assert rnd.stitch_count(np.array([0.2, 0.3, 0.5, 0.9]), 0.6) == 3  # 0.2, 0.5 < 0.6: 1.0 too


def test_a_budget_above_every_cost_stitches_all_in_the_first_round() -> None:
    """One round stitches every undecided edge: the same jumps as rounding them all at once
    from the label map's solve (what a spent time limit does); budget 0 is refused."""
    inst = tiny(6, 5, [(0, 0, 0.3, 1.0), (5, 4, 2.1, 1.0), (2, 1, 1.0, 0.5), (4, 0, 0.2, 1.0)])
    *_, st1 = g.stitch_greedy(inst)
    *_, pr, pu, st = g.stitch_greedy(inst, budget=1e9)
    *_, prt, put, stt = g.stitch_greedy(inst, time_limit=0.0)
    assert st1["rounds"] > 1 and st["rounds"] == 1 and not st["rushed"] and stt["rushed"]
    assert np.array_equal(pr, prt) and np.array_equal(pu, put)
    with pytest.raises(ValueError, match="budget"):
        g.stitch_greedy(inst, budget=0.0)


def _system(inst: object, decided: np.ndarray, p: np.ndarray) -> g.StitchSystem:
    H, W = inst.height, inst.width
    i, j, _ = edge_lists(inst, np.zeros((H, W - 1), int), np.zeros((H - 1, W), int))
    s = g.StitchSystem(inst, i, j)
    s.decide(np.flatnonzero(decided), p[decided])
    return s


def test_stitch_system_is_e_angle_of_the_decided_edges() -> None:
    """With every edge decided, the system is the polish QP: equal values at random points."""
    rng = np.random.default_rng(3)
    inst = tiny(3, 3, [(0, 0, 0.4, 1.0), (2, 2, 2.0, 0.7)], w_beta=0.01)
    H, W = 3, 3
    i, j, _ = edge_lists(inst, np.zeros((H, W - 1), int), np.zeros((H - 1, W), int))
    p = rng.integers(-1, 2, i.size)
    s = _system(inst, np.ones(i.size, bool), p)
    pr = p[:H * (W - 1)].reshape(H, W - 1)
    pu = p[H * (W - 1):].reshape(H - 1, W)
    for _ in range(5):
        a = rng.uniform(0, HALF_PI, (H, W))
        b = rng.uniform(-HALF_PI / 2, HALF_PI / 2, (H, W))
        x = np.concatenate([a.ravel(), b.ravel()])
        assert s.quadratic().value(x) == pytest.approx(energy(inst, a, b, pr, pu).E_angle)


def test_gauss_seidel_is_exact_coordinate_descent_in_the_box() -> None:
    inst = row(2)  # two pixels, one edge
    s = _system(inst, np.array([True]), np.array([0]))
    x = np.array([0.2, 1.2, 0.0, 0.0])  # alpha0, alpha1, beta0, beta1: the strokes' angles
    # nothing queued: converged at once, x as it was
    out = g.local_gauss_seidel(s, x, [])
    assert out is not None and np.array_equal(out, x)
    r = s.residual(x)
    k = 0  # alpha0: A_00 = 2 (stroke) + 4 (edge); one step solves its coordinate exactly
    out = g.local_gauss_seidel(s, x, [k])
    q00 = 2.0 * s.Q[k, k]
    expect = min(max(x[k] - r[k] / q00, 0.0), HALF_PI)
    assert out is not None
    if abs(r[k]) > g.GS_THRESHOLD:
        assert out[k] == pytest.approx(expect)
    # a residual below the threshold moves nothing
    small = x.copy()
    small[0] = expect
    out2 = g.local_gauss_seidel(s, small, [0])
    assert out2 is not None and out2[0] == small[0]


def test_update_cascade_falls_back_gauss_seidel_then_cg_then_exact(
        monkeypatch: pytest.MonkeyPatch) -> None:
    """A chain whose two halves carry different angles: stitching the middle edge perturbs its
    ends. Gauss-Seidel settles it within its 25 updates here (stays local); allowed 2 updates it
    does not, and CG takes over; with CG made to fail, the exact solve does. CG and the exact
    solve end at the box QP's minimiser (to their tolerances)."""
    W = 40
    inst = tiny(W, 1, [(0, 0, 0.1, 1.0), (W - 1, 0, 1.4, 1.0)])
    H = 1
    i, j, _ = edge_lists(inst, np.zeros((H, W - 1), int), np.zeros((0, W), int))
    decided = np.ones(i.size, bool)
    decided[W // 2] = False
    s = _system(inst, decided, np.zeros(i.size, int))
    x = g.exact_solve(inst, s, np.concatenate([np.full(W, 0.7), np.zeros(W)]))
    e = W // 2
    before = np.abs(s.residual(x))
    s.decide(np.array([e]), np.array([0]))
    changed = before - np.abs(s.residual(x))
    mods = [int(i[e]), W + int(i[e]), int(j[e]), W + int(j[e])]
    queue = [k for k in reversed(mods) if abs(changed[k]) > g.GS_THRESHOLD]
    assert queue, "the stitched edge must perturb its ends"
    local = g.local_gauss_seidel(s, x, queue)
    assert local is not None  # settled within 25 updates: only pixels near the edge moved
    moved = np.flatnonzero(np.abs(local - x) > 0)
    assert 0 < moved.size <= g.GS_MAX_UPDATES
    assert set(moved.tolist()) <= set(range(e - 12, e + 14)) | {W + k for k in range(W)}
    out, how = g.cascade(inst, s, x, queue)
    assert how == "gauss-seidel" and np.array_equal(out, local)
    monkeypatch.setattr(g, "GS_MAX_UPDATES", 2)
    assert g.local_gauss_seidel(s, x, queue) is None
    out, how = g.cascade(inst, s, x, queue)
    assert how == "cg"
    best, _, _ = gpcg(s.quadratic(), x, 1e-10, 10000)
    f = s.quadratic()
    assert f.value(out) == pytest.approx(f.value(best), rel=1e-3)
    monkeypatch.setattr(g, "conjugate_gradients", lambda *a: None)
    out, how = g.cascade(inst, s, x, queue)
    assert how == "exact" and f.value(out) == pytest.approx(f.value(best), rel=1e-9, abs=1e-12)


def test_faithful_run_decides_every_edge_inside_the_box() -> None:
    inst = tiny(5, 4, [(0, 0, 0.3, 1.0), (4, 3, 2.1, 1.0), (2, 1, 1.0, 0.5)])
    a, b, pr, pu, st = g.stitch_greedy(inst)
    assert st["update"] == "faithful" and st["rounds"] >= 1 and not st["rushed"]
    assert ((a >= 0) & (a <= HALF_PI)).all() and (np.abs(b) <= HALF_PI / 2 + 1e-12).all()
    assert sum(st["updates_by"].values()) <= st["rounds"]
    e = energy(inst, a, b, pr, pu).E_angle
    assert math.isfinite(e)
    # the same run twice: the same field (deterministic)
    a2, b2, pr2, pu2, _ = g.stitch_greedy(inst)
    assert np.array_equal(pr, pr2) and np.array_equal(pu, pu2) and np.allclose(a, a2)


def test_parts_merge_names_the_touched_parts_and_their_solve_is_the_whole_solve() -> None:
    """Four strokes on a 6x4 grid: the label map cuts it into four parts. Stitching one edge
    between two parts touches exactly those two; solving only them gives the same point as a
    solve of the whole system (the QP separates over the parts), and the untouched parts do
    not move."""
    inst = tiny(6, 4, [(0, 0, 0.3, 1.0), (5, 0, 1.2, 1.0), (0, 3, 0.9, 1.0),
                       (5, 3, 2.0, 1.0)])
    H, W = inst.height, inst.width
    n = inst.n_free
    i, j, _ = edge_lists(inst, np.zeros((H, W - 1), int), np.zeros((H - 1, W), int))
    lab = rnd.region_labels(inst)[inst.mask]
    decided = lab[i] == lab[j]
    s = _system(inst, decided, np.zeros(i.size, int))
    parts = g.Parts(n, i, j, decided)
    assert parts.count == 4
    label0 = parts.label.copy()
    x = g.exact_solve(inst, s, np.concatenate([np.full(n, 0.7), np.zeros(n)]))
    e = int(np.flatnonzero(~decided & (lab[i] != lab[j]))[0])
    s.decide(np.array([e]), np.array([0]))
    touched = parts.merge(i[[e]], j[[e]])
    assert parts.count == 3
    expect = np.isin(label0, [label0[i[e]], label0[j[e]]])
    assert np.array_equal(touched, expect)
    part = g.exact_solve(inst, s, x, touched)
    whole = g.exact_solve(inst, s, x)
    f = s.quadratic()
    assert f.value(part) == pytest.approx(f.value(whole), rel=1e-9, abs=1e-12)
    assert np.allclose(part, whole, atol=1e-6)
    still = np.concatenate([~touched, ~touched])
    assert np.array_equal(part[still], x[still])


def test_exact_solves_keep_their_analysis_and_reach_the_same_points() -> None:
    """Solving the same pixels again after stitching edges inside them reuses the system's
    factor (one symbolic analysis) and gives the point of a fresh analysis; other pixels get a
    new factor; an unknown method is refused."""
    inst = tiny(5, 4, [(0, 0, 0.2, 1.0), (4, 3, 1.3, 1.0), (2, 1, 0.7, 0.5)], name="reuse")
    H, W = inst.height, inst.width
    n = inst.n_free
    i, j, _ = edge_lists(inst, np.zeros((H, W - 1), int), np.zeros((H - 1, W), int))
    s_reuse = _system(inst, np.ones(i.size, bool), np.zeros(i.size, int))
    s_fresh = _system(inst, np.ones(i.size, bool), np.zeros(i.size, int))
    x0 = np.concatenate([np.full(n, 0.7), np.zeros(n)])
    a = g.exact_solve(inst, s_reuse, x0, method="reuse")
    face = s_reuse.face
    assert face is not None
    for s in (s_reuse, s_fresh):
        s.decide(np.array([0, 3]), np.array([1, 2]))  # jumps change values, not the pattern
    a = g.exact_solve(inst, s_reuse, a, method="reuse")
    b = g.exact_solve(inst, s_fresh, x0, method="fresh")
    assert s_reuse.face is face and s_fresh.face is None
    f = s_fresh.quadratic()
    assert f.value(a) == pytest.approx(f.value(b), rel=1e-10, abs=1e-12)
    half = np.zeros(n, bool)
    half[: n // 2] = True
    g.exact_solve(inst, s_reuse, a, half, method="reuse")
    assert s_reuse.face is not face
    with pytest.raises(ValueError, match="exact solve method"):
        g.exact_solve(inst, s_reuse, a, method="direct")


def test_stitch_modes_agree_where_each_update_is_exact() -> None:
    """On a row with one undecided edge, the cascade's Gauss-Seidel settles the round exactly
    and a window of radius 8 covers the row: all three updates decide the same jumps, and
    after the polish the same E_angle; an unknown mode is refused."""
    inst = row(6)
    out = {u: g.stitch_greedy(inst, update=u, radius=8) for u in g.STITCH_UPDATES}
    for u, res in out.items():
        assert res[4]["update"] == u
        assert np.array_equal(res[2], out["faithful"][2])
    a, b, pr, pu, _ = out["faithful"]
    e = energy(inst, a, b, pr, pu).E_angle
    for u in ("cascade", "window"):
        pol = polish(inst, pr, pu, start=out[u][:2])
        assert pol.energy == pytest.approx(e, rel=1e-9, abs=1e-12)
    with pytest.raises(ValueError, match="update"):
        g.stitch_greedy(inst, update="fast")


def test_window_solve_is_exact_on_its_window_and_leaves_the_rest() -> None:
    """A window solve moves only the window's pixels and ends at the minimiser of the QP in
    them with the rest fixed (checked against GPCG run to 1e-12 on that sub-QP)."""
    W = 30
    inst = tiny(W, 1, [(0, 0, 0.1, 1.0), (W - 1, 0, 1.4, 1.0)])
    i, j, _ = edge_lists(inst, np.zeros((1, W - 1), int), np.zeros((0, W), int))
    decided = np.ones(i.size, bool)
    decided[W // 2] = False
    s = _system(inst, decided, np.zeros(i.size, int))
    x = g.exact_solve(inst, s, np.concatenate([np.full(W, 0.7), np.zeros(W)]))
    e = W // 2
    s.decide(np.array([e]), np.array([0]))
    out, size = g.window_solve(inst, s, x, np.array([i[e], j[e]]), 3)
    assert size == 8  # pixels 15 - 3 .. 16 + 3
    win = np.zeros(W, bool)
    win[e - 3:e + 5] = True
    keep = np.concatenate([~win, ~win])
    assert np.array_equal(out[keep], x[keep])
    idx = np.flatnonzero(~keep)
    rows = s.Q[idx]
    q_ss = rows[:, idx].tocsr()
    sub = g.Quadratic(q_ss, s.c[idx] - (rows @ x - q_ss @ x[idx]), 0.0, s.lo[idx], s.hi[idx])
    best, _, _ = gpcg(sub, x[idx], 1e-12, 10000)
    assert sub.value(out[idx]) == pytest.approx(sub.value(best), rel=1e-9, abs=1e-12)
