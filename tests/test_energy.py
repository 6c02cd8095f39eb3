"""The energy: hand-computed values, zero-energy fields, relabelling invariance, a reference."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from bendbench.ground.energy import edge_energies, energy
from bendbench.ground.instance import Instance, wrap_theta
from bendbench.instances.geometry import rasterise
from bendbench.instances.lines import parallel_lines
from conftest import random_point, tiny

PI = math.pi


def test_hand_computed_2x2() -> None:
    # alpha[y][x], beta[y][x]; edges worked out by hand in the comments.
    inst = tiny(2, 2, [(1, 0, 0.5, 2.0)], w_beta=0.5)
    alpha = np.array([[0.0, PI / 4], [PI / 2, 0.0]])
    beta = np.array([[0.1, -0.2], [0.0, 0.3]])
    p_right = np.array([[1], [0]])
    p_up = np.array([[-1, 2]])
    e = energy(inst, alpha, beta, p_right, p_up)
    # right y=0: ra = 0 - pi/4 + pi/2 = pi/4, rb = -0.1 + 0.2 = 0.1
    # right y=1: ra = pi/2, rb = -0.3
    # up x=0:    ra = 0 - pi/2 - pi/2 = -pi, rb = -0.1 - 0 = -0.1
    # up x=1:    ra = pi/4 - 0 + pi = 5pi/4, rb = -0.2 - 0.3 = -0.5
    e_smooth = 2 * (PI**2 * (1 / 16 + 1 / 4 + 1 + 25 / 16) + 0.01 + 0.09 + 0.01 + 0.25)
    e_strokes = 2.0 * (PI / 4 - 0.2 - 0.5) ** 2
    e_beta = 0.01 + 0.04 + 0.0 + 0.09
    assert e.E_smooth == pytest.approx(e_smooth, rel=1e-14)
    assert e.E_strokes == pytest.approx(e_strokes, rel=1e-14)
    assert e.E_beta == pytest.approx(e_beta, rel=1e-14)
    assert e.E_angle == pytest.approx(e_smooth + e_strokes + 0.5 * e_beta, rel=1e-14)
    l1 = 2 * (3 * PI + 1.0) + 2 * abs(PI / 4 - 0.7) + 0.5 * 0.6
    assert e.E_L1 == pytest.approx(l1, rel=1e-14)
    assert e.E_L1_smooth == pytest.approx(6 * PI + 2, rel=1e-14)


def test_hand_computed_3x3_ring_mask() -> None:
    # The centre pixel is not free: 8 edges form a ring; values at (1, 1) and jumps on the
    # missing edges are garbage on purpose and must be ignored.
    mask = np.ones((3, 3), dtype=bool)
    mask[1, 1] = False
    inst = tiny(3, 3, [(0, 2, 0.3, 1.0), (2, 0, -0.5, 0.5)], mask=mask)
    assert inst.n_edges == 8
    alpha = np.full((3, 3), 0.3)
    beta = np.zeros((3, 3))
    alpha[1, 1] = beta[1, 1] = np.nan
    beta[0, 0] = 0.2
    p_right = np.zeros((3, 2), dtype=int)
    p_up = np.zeros((2, 3), dtype=int)
    p_right[1, :] = 7            # edges (0,1)-(1,1), (1,1)-(2,1) do not exist
    p_up[:, 1] = -7              # edges (1,0)-(1,1), (1,1)-(1,2) do not exist
    p_right[2, 1] = 2            # (1,2)-(2,2): ra = pi
    p_up[0, 2] = 1               # (2,0)-(2,1): ra = pi/2, rb = -0 - 0 = 0
    e = energy(inst, alpha, beta, p_right, p_up)
    # beta(0,0) = 0.2 enters (0,0)-(1,0) and (0,0)-(0,1), both with p = 0: rb = 0.2 each.
    assert e.E_smooth == pytest.approx(2 * PI**2 + 2 * (PI / 2) ** 2 + 4 * 0.04, rel=1e-14)
    assert e.E_strokes == pytest.approx(0.5 * 0.8**2, rel=1e-14)
    assert e.E_beta == pytest.approx(0.04, rel=1e-14)
    assert e.E_L1_smooth == pytest.approx(3 * PI + 0.8, rel=1e-14)
    assert e.E_L1_strokes == pytest.approx(0.4, rel=1e-14)
    assert e.E_L1_beta == pytest.approx(0.2, rel=1e-14)


@settings(max_examples=60, deadline=None)
@given(angle=st.floats(0, math.pi, exclude_max=True), offset=st.floats(0, 1))
def test_parallel_lines_constant_aligned_field_has_zero_energy(angle: float,
                                                               offset: float) -> None:
    W = H = 16
    mask = np.ones((H, W), dtype=bool)
    s = rasterise(parallel_lines(W, H, angle, 4.0, offset), W, H, mask)
    assert s.x.size > 0
    inst = Instance("lines", W, H, mask, s.x, s.y, s.theta, np.ones(s.x.size))
    t = float(wrap_theta(angle))
    # Any theta in [-pi/4, 3pi/4) is alpha + beta for a point of the box.
    a = min(max(t, 0.0), PI / 2)
    alpha, beta = np.full((H, W), a), np.full((H, W), t - a)
    e = energy(inst, alpha, beta, np.zeros((H, W - 1), int), np.zeros((H - 1, W), int))
    assert e.E_smooth == 0.0
    assert e.E_strokes < 1e-20  # theta is stored rounded to 12 decimals


@st.composite
def small_instances(draw: st.DrawFn) -> Instance:
    W = draw(st.integers(2, 5))
    H = draw(st.integers(2, 5))
    mask = np.array(draw(st.lists(st.booleans(), min_size=W * H, max_size=W * H)))
    mask = mask.reshape(H, W)
    if not mask.any():
        mask[0, 0] = True
    free = np.argwhere(mask)
    k = draw(st.integers(0, len(free)))
    chosen = free[:k]
    strokes = [(int(x), int(y), draw(st.floats(-PI / 4, 3 * PI / 4, exclude_max=True)),
                draw(st.floats(0.01, 5))) for y, x in chosen]
    return tiny(W, H, strokes, mask=mask, w_beta=draw(st.floats(0, 1)))


@settings(max_examples=150, deadline=None)
@given(inst=small_instances(), seed=st.integers(0, 2**32 - 1), pick=st.integers(0, 10**6))
def test_relabelling_a_cross_leaves_smooth_and_beta_energy_unchanged(inst: Instance, seed: int,
                                                                    pick: int) -> None:
    rng = np.random.default_rng(seed)
    H, W = inst.height, inst.width
    # Any real angles: the energy is defined off the box too.
    alpha = rng.uniform(-4, 4, (H, W))
    beta = rng.uniform(-4, 4, (H, W))
    pr = rng.integers(-3, 4, (H, W - 1))
    pu = rng.integers(-3, 4, (H - 1, W))
    free = np.argwhere(inst.mask)
    y, x = free[pick % len(free)]
    a2, b2, pr2, pu2 = alpha.copy(), beta.copy(), pr.copy(), pu.copy()
    a2[y, x] += PI / 2
    b2[y, x] = -b2[y, x]
    # First end of an edge: -1; second end: +1.
    if x < W - 1:
        pr2[y, x] -= 1
    if x > 0:
        pr2[y, x - 1] += 1
    if y < H - 1:
        pu2[y, x] -= 1
    if y > 0:
        pu2[y - 1, x] += 1
    e1 = energy(inst, alpha, beta, pr, pu)
    e2 = energy(inst, a2, b2, pr2, pu2)
    assert e2.E_smooth == pytest.approx(e1.E_smooth, rel=1e-12, abs=1e-12)
    assert e2.E_beta == pytest.approx(e1.E_beta, rel=1e-12, abs=1e-12)
    er1, eu1 = edge_energies(inst, alpha, beta, pr, pu)
    er2, eu2 = edge_energies(inst, a2, b2, pr2, pu2)
    np.testing.assert_allclose(er2, er1, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(eu2, eu1, rtol=1e-12, atol=1e-12)


def loop_energy(inst: Instance, alpha: np.ndarray, beta: np.ndarray, pr: np.ndarray,
                pu: np.ndarray) -> tuple[float, float]:
    """A deliberately naive reference: E_angle and E_L1 by loops over pixels and neighbours."""
    e2 = e1 = 0.0
    for y in range(inst.height):
        for x in range(inst.width):
            if not inst.mask[y, x]:
                continue
            for (xj, yj), p in (((x + 1, y), pr[y, x] if x + 1 < inst.width else 0),
                                ((x, y + 1), pu[y, x] if y + 1 < inst.height else 0)):
                if xj < inst.width and yj < inst.height and inst.mask[yj, xj]:
                    ra = alpha[y, x] - alpha[yj, xj] + PI / 2 * p
                    rb = (-1) ** int(p) * beta[y, x] - beta[yj, xj]
                    e2 += 2 * (ra * ra + rb * rb)
                    e1 += 2 * (abs(ra) + abs(rb))
            e2 += inst.w_beta * beta[y, x] ** 2
            e1 += inst.w_beta * abs(beta[y, x])
    for x, y, t, w in zip(inst.stroke_x, inst.stroke_y, inst.theta, inst.weight, strict=True):
        r = alpha[y, x] + beta[y, x] - t
        e2 += w * r * r
        e1 += w * abs(r)
    return e2, e1


@settings(max_examples=100, deadline=None)
@given(inst=small_instances(), seed=st.integers(0, 2**32 - 1))
def test_vectorised_energy_equals_loop_reference(inst: Instance, seed: int) -> None:
    alpha, beta, pr, pu = random_point(inst, np.random.default_rng(seed), p_range=3)
    e = energy(inst, alpha, beta, pr, pu)
    e2, e1 = loop_energy(inst, alpha, beta, pr, pu)
    assert e.E_angle == pytest.approx(e2, rel=1e-12, abs=1e-14)
    assert e.E_L1 == pytest.approx(e1, rel=1e-12, abs=1e-14)


def test_either_strokes_take_the_better_direction() -> None:
    # theta = -0.3: the first direction alpha + beta >= -pi/4 can only meet it sheared; an
    # orthogonal cross (beta = 0) with alpha = pi/2 - 0.3 has its second direction
    # alpha + pi/2 = pi - 0.3, the same undirected line.
    inst = tiny(1, 1, [(0, 0, -0.3, 1.0)])
    alpha, beta = np.array([[PI / 2 - 0.3]]), np.zeros((1, 1))
    none_r, none_u = np.zeros((1, 0), int), np.zeros((0, 1), int)
    first = energy(inst, alpha, beta, none_r, none_u)
    either = energy(inst, alpha, beta, none_r, none_u, strokes="either")
    assert first.E_strokes == pytest.approx((PI / 2) ** 2)  # alpha + beta - theta = pi/2
    assert either.E_strokes == pytest.approx(0.0, abs=1e-28)
    # and where the first direction fits better, both agree
    alpha2, beta2 = np.array([[0.0]]), np.array([[-0.3]])
    assert energy(inst, alpha2, beta2, none_r, none_u, strokes="either").E_strokes == 0.0
