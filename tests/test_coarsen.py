"""R_0 through coarse grids (bendbench.algorithms.coarsen): inequality (C) at random points of
full and masked grids under both stroke rules, a broken factor caught, restrictions of
singularity-free points singularity-free, and the coarse bound below R_0 where R_0 is known."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from test_bounds import certified, certified_instance

from bendbench.algorithms import coarsen as cs
from bendbench.algorithms import liftbound as lb
from bendbench.algorithms import singularities as sg
from bendbench.ground.energy import energy
from bendbench.ground.errors import FormatError
from bendbench.ground.instance import Instance
from bendbench.harness.bounds import start_from
from bendbench.instances import generate
from conftest import tiny

REPO = Path(__file__).resolve().parents[1]


def holed() -> Instance:
    """A 7x6 grid with two pixels not free, strokes around them."""
    mask = np.ones((6, 7), dtype=bool)
    mask[2, 3] = mask[4, 1] = False
    return tiny(7, 6, [(0, 0, 0.2, 1.0), (6, 5, 2.0, 2.0), (2, 2, -0.5, 1.0),
                       (5, 1, 1.1, 0.5), (3, 4, 0.9, 1.0)], mask=mask, w_beta=0.3)


def random_point(inst: Instance, rng: np.random.Generator, ramp: bool = False
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """A random point (alpha, beta, p_right, p_up), or a slow ramp of alpha without jumps."""
    H, W = inst.height, inst.width
    if ramp:
        alpha = np.add.outer(np.arange(H), np.arange(W)) * 0.5 / (H + W)
        return (alpha, np.zeros((H, W)), np.zeros((H, W - 1), np.int64),
                np.zeros((H - 1, W), np.int64))
    return (rng.uniform(0.0, math.pi / 2, (H, W)), rng.uniform(-math.pi / 4, math.pi / 4, (H, W)),
            rng.integers(-2, 3, (H, W - 1)), rng.integers(-2, 3, (H - 1, W)))


def coarse_sum(inst: Instance, point: tuple[np.ndarray, ...], s: int, strokes: str = "first",
               edge_factor: float | None = None) -> float:
    """(1 / s^2) sum_o E_o(restriction); with ``edge_factor``, the coarse edge terms times it
    in place of 1 / s^2 (a broken variant), the rest as before."""
    edges = rest = 0.0
    for py in range(s):
        for px in range(s):
            sub = cs.coarse_instance(inst, s, px, py)
            e = energy(sub, *cs.restrict(point, sub, s, px, py), strokes=strokes)
            edges += e.E_smooth
            rest += e.E_angle - e.E_smooth
    return (edges * (1 / s**2 if edge_factor is None else edge_factor)) + rest / s**2


CASES = [generate("spiral", 7, 6, seed=1), generate("waves", 8, 8, seed=2), holed()]


@pytest.mark.parametrize("inst", CASES, ids=lambda i: i.name)
@pytest.mark.parametrize("strokes", ["first", "either"])
def test_the_fine_energy_is_at_least_the_coarse_sum(inst: Instance, strokes: str,
                                                    rng: np.random.Generator) -> None:
    """(C) at random points (any jumps) and at a ramp, strides 2 and 3."""
    for s in (2, 3):
        for t in range(30):
            pt = random_point(inst, rng, ramp=t == 0)
            fine = energy(inst, *pt, strokes=strokes).E_angle
            assert coarse_sum(inst, pt, s, strokes) <= fine * (1 + 1e-12) + 1e-12


@pytest.mark.parametrize("inst", CASES[:2], ids=lambda i: i.name)
def test_a_factor_of_s_in_place_of_s_squared_is_caught(inst: Instance,
                                                       rng: np.random.Generator) -> None:
    """The paths' Cauchy-Schwarz factor is needed: with the coarse edge terms over s, not
    s^2, the coarse sum passes the fine energy at a ramp (and (C) holds there)."""
    pt = random_point(inst, rng, ramp=True)
    fine = energy(inst, *pt).E_angle
    assert coarse_sum(inst, pt, 2, edge_factor=0.5) > fine >= coarse_sum(inst, pt, 2)


def test_a_path_off_the_free_pixels_drops_its_end() -> None:
    """Stride 2 on the holed grid: the coarse pixels past a pixel that is not free go, and
    every coarse edge left has a free path."""
    inst = holed()
    for py in range(2):
        for px in range(2):
            keep = cs.coarse_mask(inst.mask, 2, px, py)
            h, w = keep.shape
            for cy in range(h):
                for cx in range(w):
                    y, x = py + 2 * cy, px + 2 * cx
                    assert not keep[cy, cx] or inst.mask[y, x]
                    if cx + 1 < w and keep[cy, cx] and keep[cy, cx + 1]:
                        assert inst.mask[y, x:x + 3].all()
                    if cy + 1 < h and keep[cy, cx] and keep[cy + 1, cx]:
                        assert inst.mask[y:y + 3, x].all()
    # (1, 4) is not free: the path from (0, 4) to (2, 4) at offset (0, 0) crosses it
    assert inst.mask[4, 2] and not cs.coarse_mask(inst.mask, 2, 0, 0)[2, 1]


def test_a_point_without_singular_faces_restricts_to_one(rng: np.random.Generator) -> None:
    inst = generate("spiral", 9, 8, seed=3)
    for _ in range(10):
        n = inst.n_free
        pt = lb.unlift(inst, rng.uniform(-4.0, 5.0, n), rng.uniform(-math.pi / 4, math.pi / 4, n))
        for s in (2, 3):
            for py in range(s):
                for px in range(s):
                    sub = cs.coarse_instance(inst, s, px, py)
                    a, _, pr, pu = cs.restrict(pt, sub, s, px, py)
                    assert (sg.face_indices(sub, a, pr, pu) == 0).all()


def unsingular_optima() -> list[tuple[str, float]]:
    """Certified instances up to 8x8 whose B_sing lies above their optimum: R_0 is it."""
    out = []
    for name, value in certified():
        inst = certified_instance(name)
        if inst.n_strokes and inst.width >= 6 and sg.singular_bound(inst) > value + 1e-6:
            out.append((name, value))
    return out[:4]


@pytest.mark.parametrize("name,value", unsingular_optima(), ids=lambda v: str(v))
def test_the_coarse_bound_is_at_most_r0(name: str, value: float) -> None:
    """On certified instances whose optimum has no singular face R_0 is that optimum; the
    coarse bound, from R_0's minimiser as the reference, lies below it at strides 2 and 3."""
    inst = certified_instance(name)
    r = lb.lifted_bound(inst, value * (1 + 1e-6) + 1e-9)
    assert r.complete and r.a is not None and r.b is not None
    assert r.best == pytest.approx(value, rel=1e-6, abs=1e-9)
    ref = lb.unlift(inst, r.a, r.b, r.k)
    for s in (2, 3):
        out, parts = cs.coarse_lifted_bound(inst, ref, s, time_limit=30.0)
        assert out.bound <= value + 1e-7 * max(1.0, value)
        assert out.upper <= value * (1 + 1e-9) + 1e-12
        assert all(p.bound <= p.upper + 1e-12 for p in parts)
        assert len(parts) == s * s


def test_a_stride_below_two_is_refused() -> None:
    with pytest.raises(ValueError, match="stride"):
        cs.coarse_instance(holed(), 1, 0, 0)


def _class_point(inst: Instance, q: np.ndarray, rng: np.random.Generator
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    n = inst.n_free
    return lb.unlift(inst, rng.uniform(-4.0, 5.0, n), rng.uniform(-math.pi / 4, math.pi / 4, n),
                     None, q)


def test_a_class_restricts_to_the_coarse_class_of_its_faces(rng: np.random.Generator) -> None:
    """At random points of classes of one, two and three faces, each coarse grid's face
    indices (strides 2 and 3) are coarse_indices'; a map that leaves the offset out differs."""
    from bendbench.algorithms.faceindex import class_jumps
    inst = generate("spiral", 9, 8, seed=3)
    F = sg.faces(inst).shape[0]
    ignored = 0
    for _ in range(12):
        f = rng.choice(F, size=3, replace=False)
        spec = tuple(("cut", int(g), int(rng.choice([-1, 1, 2]))) for g in f[:rng.integers(1, 4)])
        q = class_jumps(inst, spec)
        pt = _class_point(inst, q, rng)
        want = np.zeros(F, np.int64)
        for _, g, k in spec:
            want[g] += k
        assert (sg.face_indices(inst, pt[0], pt[2], pt[3]) == want).all()
        for s in (2, 3):
            for py in range(s):
                for px in range(s):
                    sub = cs.coarse_instance(inst, s, px, py)
                    a, _, pr, pu = cs.restrict(pt, sub, s, px, py)
                    got = sg.face_indices(sub, a, pr, pu)
                    assert (got == cs.coarse_indices(inst, q, sub, s, px, py)).all()
                    ignored += int((got != cs.coarse_indices(inst, q, sub, s, 0, 0)).any())
    assert ignored > 0


def test_a_class_through_coarse_grids_is_below_its_least_energy() -> None:
    """On spiral-8-s1 (certified), classes of one lone face and of a dipole: the coarse
    bound, against 1.5 times their least energy (a point met in 500 nodes, then a search
    closed just above it), at most that, at strides 2 and 3."""
    from bendbench.algorithms.faceindex import class_jumps
    value = dict(certified())["spiral-8-s1"]
    inst = certified_instance("spiral-8-s1")
    r = lb.lifted_bound(inst, value * (1 + 1e-6) + 1e-9)
    assert r.a is not None and r.b is not None
    ref = lb.unlift(inst, r.a, r.b, r.k)
    for spec in [(("cut", 24, -1),), (("cut", 10, 1), ("cut", 11, -1))]:
        q = class_jumps(inst, spec)
        met = lb.lifted_bound(inst, 6.0 * value, q=q, node_limit=500).best
        fine = lb.lifted_bound(inst, met * (1 + 1e-6), q=q, time_limit=60.0)
        assert fine.complete and fine.best < math.inf
        U = 1.5 * fine.best
        for s in (2, 3):
            got, made, _ = cs.coarse_class_bounds(inst, ref, s, [q], [0.0], U, 60.0)
            assert made > 0 and 0.0 < got[0] <= fine.best * (1 + 1e-7)


def test_the_classes_through_coarse_grids_stay_below_a_singular_point() -> None:
    """spiral-10-s1 (certified by the lift search), its singular classes through coarse
    grids of stride 2 first, against 1.5 times the energy of a point with a singular face:
    coarse searches made, the classes' bound at most that energy; --coarse-classes outside
    the lift or its strides refused, the method named after it."""
    from bendbench.algorithms import faceindex as fi
    from bendbench.harness import bounds
    best = json.loads((REPO / "results" / "best.json").read_text())["instances"]
    value = float(best["spiral-10-s1"]["E_angle"])
    inst = certified_instance("spiral-10-s1")
    ref = start_from(inst, None, str(REPO / "results" / "best-points"))  # the optimum
    assert ref is not None
    singular = lb.lifted_bound(inst, 6.0 * value, q=fi.class_jumps(inst, (("cut", 40, 1),)),
                               node_limit=500).best  # a point with one singular face
    out = fi.classes_bound(inst, 1.5 * singular, 3.0, coarse=2, ref=ref)
    assert out.coarse_searches > 0
    assert out.bound <= singular * (1 + 1e-7)
    opts = bounds.BoundOptions(method="lift", coarse_classes=2).check()
    assert opts.as_dict()["coarse_classes"] == 2
    assert bounds.method_name(opts) == "bound/lift-classes-2"
    assert bounds.method_name(bounds.BoundOptions(method="lift", coarse=2, coarse_classes=3)
                              ) == "bound/lift-coarse-2-classes-3"
    assert "coarse_classes" not in bounds.BoundOptions(method="lift", coarse=2).as_dict()
    for bad in (bounds.BoundOptions(method="fold", coarse_classes=2),
                bounds.BoundOptions(method="lift", coarse_classes=9)):
        with pytest.raises(FormatError, match="--coarse-classes"):
            bad.check()
