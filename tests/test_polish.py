"""The polish QP: the least-squares system is E_angle, and every method reaches its optimum."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from test_energy import small_instances

from bendbench.energy import best_stroke_choice, energy
from bendbench.instance import Instance
from bendbench.polish import polish, polish_system, quadratic, unpack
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
        assert r.energy == pytest.approx(exact.energy, rel=1e-6, abs=1e-9), method
        assert energy(inst, r.alpha, r.beta, pr, pu).E_angle == pytest.approx(r.energy,
                                                                              rel=1e-9,
                                                                              abs=1e-12)
        box = inst.mask
        assert (r.alpha[box] >= 0).all() and (r.alpha[box] <= np.pi / 2).all()
        assert (np.abs(r.beta[box]) <= np.pi / 4).all()
    g = polish(inst, pr, pu, method="gpcg", tol=1e-10)
    assert g.converged


def test_gpcg_kkt_on_a_larger_grid() -> None:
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
