"""The gauge off the strokes (bendbench.ground.gauge) and the gauge-fixed MIQP (miqp_gauge):
the shifts change no energy term, the forest zeroes every tree edge's jump, and the model's
optimum is the brute-force optimum of E_angle."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pyomo.environ as pyo
import pytest
from test_export import masked_instances, two_by_two
from test_models import max_violation, random_integer_point

from bendbench.ground.colmap import point_from_columns
from bendbench.ground.energy import energy
from bendbench.ground.gauge import (
    box_to_forest,
    flat,
    forest,
    gauge_to_box,
    grid,
    shift,
)
from bendbench.ground.instance import Instance
from bendbench.models import build
from bendbench.models.export import export
from bendbench.models.writer import set_point
from conftest import brute_force_once, tiny

PI = math.pi


def small() -> list[Instance]:
    """Instances of at most 8 edges, which brute force enumerates."""
    return [*masked_instances(), two_by_two()]


def cases() -> list[Instance]:
    ring = np.array([[1, 1, 1, 1], [1, 0, 0, 1], [1, 1, 1, 1]], bool)
    return [*small(),
            tiny(4, 3, [(0, 0, 0.3, 1.0), (3, 2, 1.4, 2.0)], mask=ring, name="ring4"),
            tiny(3, 3, [], name="no-strokes"),
            tiny(5, 4, [(1, 1, 2.2, 1.0), (3, 2, -0.4, 0.7), (4, 0, 1.0, 1.5)],
                 name="5x4", w_beta=0.01)]


def terms(inst: Instance, alpha: np.ndarray, beta: np.ndarray, pr: np.ndarray,
          pu: np.ndarray) -> tuple[float, ...]:
    e = energy(inst, alpha, beta, pr, pu)
    return e.E_angle, e.E_smooth, e.E_strokes, e.E_beta


@pytest.mark.parametrize("inst", cases(), ids=lambda i: i.name)
def test_forest_spans_and_roots_at_the_strokes(inst: Instance) -> None:
    f = forest(inst)
    n = inst.n_free
    assert int(f.tree.sum()) == n - int((f.parent_edge < 0).sum())  # a forest: n - roots
    assert set(np.flatnonzero(f.parent_edge < 0)) >= set(np.flatnonzero(f.stroke))
    assert sorted(f.order.tolist()) == list(range(n))
    # parents come first, one tree edge per non-root, depth one more than the parent's
    seen = np.zeros(n, bool)
    for c in f.order.tolist():
        e = f.parent_edge[c]
        if e >= 0:
            other = f.j[e] if f.i[e] == c else f.i[e]
            assert seen[other] and f.depth[c] == f.depth[other] + 1
        seen[c] = True
    if inst.n_strokes:  # every pixel of a part with strokes hangs from a stroke pixel
        assert (f.depth[f.stroke] == 0).all()


@pytest.mark.parametrize("inst", cases(), ids=lambda i: i.name)
def test_gauge_maps_keep_every_energy_term(inst: Instance) -> None:
    f = forest(inst)
    for seed in range(5):
        alpha, beta, pr, pu = random_integer_point(inst, seed, 2)
        before = terms(inst, alpha, beta, pr, pu)
        # any shift off the strokes
        a, b, p = flat(inst, alpha, beta, pr, pu)
        k = np.random.default_rng(seed).integers(-3, 4, inst.n_free)
        k[f.stroke] = 0
        shifted = grid(inst, *shift(a, b, p, f, k))
        assert terms(inst, *shifted) == pytest.approx(before, rel=1e-12, abs=1e-12)
        # into the forest gauge: tree jumps 0, same terms; and back into the box
        fa, fb, fpr, fpu = box_to_forest(inst, alpha, beta, pr, pu)
        assert (flat(inst, fa, fb, fpr, fpu)[2][f.tree] == 0).all()
        assert terms(inst, fa, fb, fpr, fpu) == pytest.approx(before, rel=1e-12, abs=1e-12)
        ba, bb, bpr, bpu = gauge_to_box(inst, fa, fb, fpr.astype(float), fpu.astype(float))
        assert np.nanmin(ba) >= 0 and np.nanmax(ba) <= PI / 2 + 1e-12
        assert terms(inst, ba, bb, bpr, bpu) == pytest.approx(before, rel=1e-12, abs=1e-12)


@pytest.mark.parametrize("inst", small(), ids=lambda i: i.name)
def test_objective_equals_energy_and_the_optimum_is_feasible(inst: Instance) -> None:
    """At any integer point the objective is E_angle; the brute-force optimum, in the
    model's gauge, meets every bound and cut (it has E_angle <= U)."""
    m = build("miqp_gauge", inst)
    for seed in range(3):
        point = random_integer_point(inst, seed, 1)
        set_point(m, inst, *point)
        assert pyo.value(m.obj) == pytest.approx(energy(inst, *point).E_angle, rel=1e-9,
                                                 abs=1e-12)
    best = brute_force_once(inst)
    set_point(m, inst, best.alpha, best.beta, best.p_right, best.p_up)
    assert pyo.value(m.obj) == pytest.approx(best.energy, rel=1e-9, abs=1e-12)
    assert max_violation(m) <= 1e-9


@pytest.mark.scip
@pytest.mark.parametrize("inst", small(), ids=lambda i: i.name)
def test_scip_optimum_is_the_brute_force_optimum(inst: Instance, tmp_path: Path) -> None:
    pytest.importorskip("pyscipopt")
    from scip_files import colmap, epigraph_rows, scip_solve

    best = brute_force_once(inst)
    path = tmp_path / "m.nl"
    export(inst, "miqp_gauge", "nl", path, {})
    status, obj, bound, values = scip_solve(path, time_limit=300, gap=1e-7)
    assert status == "optimal"
    assert bound <= best.energy + 1e-6
    # each epigraph row of the .nl may sit SCIP's feasibility tolerance (1e-6) off its square
    tol = 1e-6 * epigraph_rows(path)
    assert obj == pytest.approx(best.energy, rel=1e-6, abs=tol)
    alpha, beta, pr, pu = point_from_columns(inst, colmap(path), values, gauge_free=True)
    assert np.nanmin(alpha) >= -1e-7 and np.nanmax(alpha) <= PI / 2 + 1e-7  # mapped back
    assert energy(inst, alpha, beta, np.rint(pr), np.rint(pu)).E_angle == pytest.approx(
        best.energy, rel=1e-6, abs=tol)


@pytest.mark.parametrize("cap_factor,kept", [(2.0, True), (0.5, False)])
def test_a_bound_counts_only_below_the_models_upper_bound(cap_factor: float,
                                                          kept: bool) -> None:
    """miqp_gauge holds only points with E_angle <= upper_bound: when a solver returns a
    point above it (a U given below the optimum), its bound bounds nothing."""
    from bendbench.harness.verify import verify_and_polish
    from bendbench.models import get_formulation
    from bendbench.runners.base import RawResult, Status

    inst = two_by_two()
    best = brute_force_once(inst)
    raw = RawResult(Status.OPTIMAL, objective=best.energy, bound=best.energy,
                    alpha=best.alpha, beta=best.beta, p_right=best.p_right, p_up=best.p_up)
    f = get_formulation("miqp_gauge")
    out = verify_and_polish(inst, raw, solver="scip", kind="exact", f=f,
                            options={"upper_bound": cap_factor * best.energy, "strokes": "first"},
                            bound_of="min E_angle", time_limit=10.0, threads=1, wall=0.1)
    assert (out.record["bound"] is not None) == kept
    assert (out.record["bound_of"] == "min E_angle") == kept
