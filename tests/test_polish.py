"""The polish QP: the least-squares system is E_angle, and every method reaches its optimum."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from test_energy import small_instances

from bendbench.algorithms.polish import polish, polish_system, quadratic, unpack
from bendbench.ground.energy import best_stroke_choice, energy
from bendbench.ground.instance import Instance
from conftest import random_point


@settings(max_examples=60, deadline=None)
@given(inst=small_instances(), seed=st.integers(0, 2**32 - 1))
def test_system_residual_is_e_angle(inst: Instance, seed: int) -> None:
    alpha, beta, pr, pu = random_point(inst, np.random.default_rng(seed), p_range=3)
    x = np.concatenate([alpha[inst.mask], beta[inst.mask]])
    for strokes in ("first", "either"):
        q = best_stroke_choice(inst, alpha, beta) if strokes == "either" else None
        A, b = polish_system(inst, pr, pu, q)
        r = A @ x - b
        want = energy(inst, alpha, beta, pr, pu, strokes=strokes).E_angle
        assert float(r @ r) == pytest.approx(want, rel=1e-12, abs=1e-12)
        assert quadratic(inst, pr, pu, q).value(x) == pytest.approx(want, rel=1e-9, abs=1e-9)


@settings(max_examples=30, deadline=None)
@given(inst=small_instances(), seed=st.integers(0, 2**32 - 1))
def test_methods_reach_the_exact_optimum(inst: Instance, seed: int) -> None:
    rng = np.random.default_rng(seed)
    alpha, beta, pr, pu = random_point(inst, rng, p_range=2)
    exact = polish(inst, pr, pu, method="exact")
    start_e = energy(inst, alpha, beta, pr, pu).E_angle
    for method in ("gpcg", "nlopt_lbfgs", "scipy_lbfgsb"):
        r = polish(inst, pr, pu, start=(alpha, beta), method=method)
        assert r.energy <= start_e + 1e-12  # never worse than where it started
        # Every method stops on a gradient tolerance (GPCG: the projected gradient's largest
        # entry at most 1e-8); with curvature as low as w_beta (1e-6 and less) a gradient of
        # 1e-8 still allows an energy error of g^2 / (2 w_beta), about 1e-9 (seen: scipy
        # 1.21e-9 above an exact 0 on a one-pixel instance; GPCG 1.62e-9 at w_beta 1e-8), and
        # never more than that mode can hold, w_beta n (pi/4)^2
        low = min(1e-16 / (2 * inst.w_beta), inst.w_beta * inst.n_free * (np.pi / 4) ** 2) \
            if inst.w_beta > 0 else 0.0
        atol = max(1e-9 if method == "gpcg" else 1e-8, low)
        assert r.energy == pytest.approx(exact.energy, rel=1e-6, abs=atol), method
        assert energy(inst, r.alpha, r.beta, pr, pu).E_angle == pytest.approx(r.energy,
                                                                              rel=1e-9,
                                                                              abs=1e-12)
        box = inst.mask
        assert (r.alpha[box] >= 0).all() and (r.alpha[box] <= np.pi / 2).all()
        assert (np.abs(r.beta[box]) <= np.pi / 4).all()
    g = polish(inst, pr, pu, method="gpcg", tol=1e-10)
    assert g.converged


def testgpcg_kkt_on_a_larger_grid() -> None:
    from bendbench.instances import generate

    inst = generate("waves", 40, seed=3, mask="blob")
    rng = np.random.default_rng(1)
    pr = np.where(inst.right_edges, rng.integers(-1, 2, inst.right_edges.shape), 0)
    pu = np.where(inst.up_edges, rng.integers(-1, 2, inst.up_edges.shape), 0)
    r = polish(inst, pr, pu, method="gpcg", tol=1e-9)
    assert r.converged
    f = quadratic(inst, pr, pu)
    x = np.concatenate([r.alpha[inst.mask], r.beta[inst.mask]])
    assert f.projected_grad_norm(x, f.grad(x)) <= 1e-9
    a, b = unpack(inst, x)
    np.testing.assert_array_equal(a[inst.mask], r.alpha[inst.mask])


def _jumps(inst: Instance, seed: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    pr = np.where(inst.right_edges, rng.integers(-1, 2, inst.right_edges.shape), 0)
    pu = np.where(inst.up_edges, rng.integers(-1, 2, inst.up_edges.shape), 0)
    return pr, pu


@pytest.mark.parametrize("block", [2, 4, 8])
def test_coarse_space_gauge_follows_the_jumps_inside_unfrustrated_blocks(block: int) -> None:
    """Each free pixel lies in one aggregate (a connected part of its block); the beta coarse
    vector satisfies s_j = (-1)^p s_i on every edge inside a block whose unit squares all have
    an even number of odd jumps (no singularity: the sign field is consistent there)."""
    from bendbench.algorithms.polish import coarse_space, edge_lists
    from bendbench.instances import generate

    inst = generate("mixed", 40, seed=2, mask="blob")
    # Jumps of a pure gauge k_j - k_i (consistent everywhere), then a few single odd flips.
    rng = np.random.default_rng(5)
    k = rng.integers(0, 4, inst.mask.shape)
    pr = np.where(inst.right_edges, k[:, 1:] - k[:, :-1], 0)
    pu = np.where(inst.up_edges, k[1:, :] - k[:-1, :], 0)
    for _ in range(2):
        ey, ex = np.nonzero(inst.right_edges)
        e = rng.integers(ey.size)
        pr[ey[e], ex[e]] += 1
    P = coarse_space(inst, pr, pu, block=block, extra=3).tocsr()
    n = inst.n_free
    assert P.shape[0] == 2 * n + 3 and np.all(np.diff(P.indptr)[:2 * n] == 1)
    assert np.diff(P.indptr)[2 * n:].sum() == 0
    na = P.shape[1] // 2
    agg = P.indices[:n]
    gauge = P.data[n:2 * n]
    assert np.array_equal(P.indices[n:2 * n], na + agg) and np.all(np.abs(gauge) == 1)
    i, j, p = edge_lists(inst, pr, pu)
    ys, xs = np.nonzero(inst.mask)
    blk = (ys // block) * 100 + xs // block
    H, W = inst.mask.shape
    sq = np.zeros((H - 1, W - 1), int)  # odd jumps around the unit square (x, y)..(x+1, y+1)
    sq += np.where(inst.right_edges[:-1, :], pr[:-1, :] % 2, 0)
    sq += np.where(inst.right_edges[1:, :], pr[1:, :] % 2, 0)
    sq += np.where(inst.up_edges[:, :-1], pu[:, :-1] % 2, 0)
    sq += np.where(inst.up_edges[:, 1:], pu[:, 1:] % 2, 0)
    frustrated = set()
    for y, x in zip(*np.nonzero(sq % 2), strict=True):
        frustrated.add((y // block) * 100 + x // block)
        frustrated.add(((y + 1) // block) * 100 + (x + 1) // block)
        frustrated.add(((y + 1) // block) * 100 + x // block)
        frustrated.add((y // block) * 100 + (x + 1) // block)
    inside = (blk[i] == blk[j]) & ~np.isin(blk[i], list(frustrated))
    assert inside.any()
    sign = np.where(p % 2 == 0, 1.0, -1.0)
    np.testing.assert_array_equal(gauge[j[inside]], sign[inside] * gauge[i[inside]])
    assert np.all(agg[i[blk[i] == blk[j]]] == agg[j[blk[i] == blk[j]]])
    assert len(np.unique(agg)) == na
    assert not inside.all()  # the flips made some blocks frustrated: those are left out


def test_coarse_preconditionedgpcg_reaches_the_same_kkt_point() -> None:
    """With and without the two-level preconditioner GPCG ends at the optimum: KKT to 1e-9,
    the same energy."""
    from bendbench.algorithms.polish import coarse_space, gpcg
    from bendbench.instances import generate

    inst = generate("spiral", 64, seed=4, mask="disc")
    assert inst.n_free >= 2048  # the size at which polish() turns the coarse space on
    pr, pu = _jumps(inst, 9)
    f = quadratic(inst, pr, pu)
    x0 = np.concatenate([np.full(inst.n_free, np.pi / 4), np.zeros(inst.n_free)])
    x1, _, ok1 = gpcg(f, x0, 1e-9, 500)
    x2, _, ok2 = gpcg(f, x0, 1e-9, 500, coarse=coarse_space(inst, pr, pu))
    assert ok1 and ok2
    assert f.value(x2) == pytest.approx(f.value(x1), rel=1e-10, abs=1e-10)
    assert f.projected_grad_norm(x2, f.grad(x2)) <= 1e-9
    r = polish(inst, pr, pu, tol=1e-9)
    assert r.converged and r.energy == pytest.approx(f.value(x1), rel=1e-10, abs=1e-10)
