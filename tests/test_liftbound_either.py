"""The lift search under the stroke rule "either" (bendbench.algorithms.liftbound, faceindex):
its lifted energy is E_either at the unlifted point, R_0 is the least E_either over every
enumerated point without a singular face, the classes lie below every enumerated singular
one (with the fold, which bounds only the first direction's strokes, they would not), and the
bound lies below min E_angle wherever that is certified."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from test_bounds import certified, certified_instance
from test_liftbound import enumerate_by_indices, random_lifted, with_faces

from bendbench.algorithms import faceindex as fi
from bendbench.algorithms import liftbound as lb
from bendbench.algorithms import singularities as sg
from bendbench.algorithms.foldbound import fold_bound
from bendbench.algorithms.polish import polish_exact
from bendbench.ground.energy import best_stroke_choice, energy
from bendbench.ground.instance import Instance
from bendbench.instances import generate
from conftest import tiny


def enumerate_either(inst: Instance) -> dict[tuple[int, ...], float]:
    """The least E_either of each vector of face indices (:func:`enumerate_by_indices`)."""
    return enumerate_by_indices(inst, "either")


@pytest.mark.parametrize("inst", [*with_faces(), generate("spiral", 6, 6, seed=1),
                                  generate("crossing", 5, 7, seed=2)], ids=lambda i: i.name)
def test_the_lifted_energy_is_e_either_at_the_unlifted_point(inst: Instance,
                                                              rng: np.random.Generator) -> None:
    """At random lifted angles (either period of a stroke on a period's edge), and each
    option's term is the stroke's residual in one of its box's two periods."""
    P = lb._Lifted(inst, 10.0, strokes="either")
    for _ in range(20):
        a, b = random_lifted(inst, rng)
        pt = lb.unlift(inst, a, b)
        e = energy(inst, *pt, strokes="either").E_angle
        assert lb.lifted_energy(inst, a, b, strokes="either") == pytest.approx(
            e, rel=1e-12, abs=1e-12)
        t = np.arange(inst.n_strokes)
        s = P.s0
        for m in range(-6, 6):
            sign, c = P.option(t, np.full(t.size, m))
            lo, hi = P.box(t, np.full(t.size, m))
            x = rng.uniform(lo, hi)
            aa = a.copy()
            aa[s] = x
            k = P.periods_at(np.full(t.size, m), x)
            al = aa[s] - lb.HALF_PI * k
            assert ((al >= -1e-12) & (al <= lb.HALF_PI + 1e-12)).all()
            be = np.where(k % 2 == 0, b[s], -b[s])
            second = np.abs(sign - np.where(k % 2 == 0, -1.0, 1.0)) < 0.5
            theta2 = np.where(inst.theta < math.pi / 4, inst.theta + math.pi, inst.theta)
            resid = np.where(second, al + lb.HALF_PI - be - theta2, al + be - inst.theta)
            assert np.allclose(x + sign * b[s] - c, resid, atol=1e-12)


@pytest.mark.parametrize("inst", [pytest.param(with_faces()[0], marks=pytest.mark.slow),
                                  with_faces()[3]], ids=lambda i: i.name)
def test_r0_and_the_classes_are_the_enumerated_least_e_either(inst: Instance) -> None:
    """R_0's search under "either" closes at the least enumerated E_either without a singular
    face and meets a point of that value; the classes' bound lies below every enumerated
    singular point, where the fold's (FoldDrops) lies above one on the first grid."""
    best = enumerate_either(inst)
    free = min(v for k, v in best.items() if not any(k))
    singular = min(v for k, v in best.items() if any(k))
    r = lb.lifted_bound(inst, free + 1.0, strokes="either")
    assert r.complete and r.bound <= free + 1e-9
    assert r.best == pytest.approx(free, rel=1e-7, abs=1e-9)
    pt = lb.unlift(inst, r.a, r.b, r.k)
    assert energy(inst, *pt, strokes="either").E_angle == pytest.approx(r.best, rel=1e-12,
                                                                         abs=1e-12)
    c = fi.classes_bound(inst, 50.0, 600.0, strokes="either")
    assert c.searched == c.closed == c.classes and c.bound <= singular + 1e-9
    out = fi.lift_bound(inst, free + 1.0, 0.0, 600.0, strokes="either")
    assert out.bound <= min(free, singular) + 1e-9


def test_the_fold_does_not_bound_e_either_so_the_classes_leave_it_out() -> None:
    """On crossing strokes a field with both directions on the strokes has E_either near 0
    where the fold (first directions) is far above it: B_sing under "either" is FACE_COST
    alone (NoFold), and the either bound meets such a point."""
    inst = generate("crossing", 6, 6, seed=1)
    out = fi.lift_bound(inst, 0.01, 0.0, 60.0, strokes="either")
    assert out.point is not None and out.energy < 1e-5
    assert fold_bound(inst).bound > 1.0 > out.energy
    assert out.figures["singular_bound"] == sg.FACE_COST
    assert out.bound <= out.energy + 1e-9


@pytest.mark.parametrize("name,value", [
    c if "-8-" not in c[0] else pytest.param(*c, marks=pytest.mark.slow)
    for c in certified() if "-8-" in c[0] or "-6-" in c[0]], ids=lambda v: str(v))
def test_the_either_bound_is_at_most_each_certified_e_angle(name: str, value: float) -> None:
    """min E_either <= min E_angle (the lesser of two residuals at every point), so the
    either bound lies below every certified E_angle optimum; the point it meets scores its
    value under "either" (the lesser residual at each stroke), at least the bound."""
    inst = certified_instance(name)
    if inst.n_strokes == 0:
        return
    out = fi.lift_bound(inst, value * (1 + 1e-6) + 1e-9, 0.0, 60.0, strokes="either")
    assert out.bound <= value + 1e-7
    if out.point is not None:
        e = energy(inst, *out.point, strokes="either")
        assert e.E_angle == pytest.approx(out.energy, rel=1e-9, abs=1e-12)
        assert out.bound <= out.energy + 1e-9
        assert best_stroke_choice(inst, out.point[0], out.point[1]).shape == (inst.n_strokes,)


def test_an_unknown_stroke_rule_is_refused() -> None:
    inst = with_faces()[3]
    with pytest.raises(ValueError, match="strokes must be one of"):
        lb.lifted_bound(inst, 1.0, strokes="second")
    with pytest.raises(ValueError, match="strokes must be one of"):
        lb.lifted_energy(inst, np.zeros(inst.n_free), np.zeros(inst.n_free), strokes="x")


def _least_edge_energy(C: np.ndarray, sub: tuple[int, ...], t: tuple[int, ...]) -> float:
    """2 ||r||^2 least over residuals r whose face sums are pi/2 t on the faces ``sub``."""
    Cs = C[list(sub)]
    tt = np.array(t, dtype=float) * math.pi / 2
    return float(2 * tt @ np.linalg.solve(Cs @ Cs.T, tt))


def test_the_constants_of_three_and_four_faces_are_their_least_edge_energies() -> None:
    """Over every 3 and 4 faces of a 5x5 grid and every sign: the least edge energy of an
    alternating chain of three is THREE_COST, of any other three THREE_COST_OTHER, of four
    FOUR_COST (the least-norm residuals with those face sums)."""
    inst = generate("lines", 5, 5, seed=1)
    F = sg.faces(inst)
    C = np.zeros((F.shape[0], inst.n_edges))
    for f, e in enumerate(F):
        np.add.at(C[f], e, [1.0, -1.0, -1.0, 1.0])  # face_indices' signs
    adj = (np.abs(C @ C.T) > 0.5) & ~np.eye(F.shape[0], dtype=bool)
    chain, other = math.inf, math.inf
    for sub in itertools.combinations(range(F.shape[0]), 3):
        A = adj[np.ix_(sub, sub)]
        for t in itertools.product((1, -1), repeat=3):
            mid = int(np.argmax(A.sum(axis=1)))
            alt = A.sum() == 4 and all(t[k] == -t[mid] for k in range(3) if k != mid)
            e = _least_edge_energy(C, sub, t)
            chain, other = (min(chain, e), other) if alt else (chain, min(other, e))
    four = min(_least_edge_energy(C, sub, (1, *t))
               for sub in itertools.combinations(range(F.shape[0]), 4)
               for t in itertools.product((1, -1), repeat=3))
    assert chain == pytest.approx(fi.THREE_COST, rel=1e-12)
    assert other == pytest.approx(fi.THREE_COST_OTHER, rel=1e-12)
    assert four == pytest.approx(fi.FOUR_COST, rel=1e-12)
    assert fi.THREE_COST < fi.THREE_COST_OTHER <= fi.FOUR_COST


def test_each_pair_and_chain_class_is_what_it_stands_for_and_its_bounds_hold() -> None:
    """The jumps of every apart pair and alternating chain give exactly that index vector;
    its cheap bound lies below the least E_either at those jumps (the polish, every stroke
    choice) and below each class search's points, and the search's bound below them; the
    rings are the ones that fit the grid and leave the other face out."""
    inst = tiny(5, 5, [(0, 0, 0.3, 1e-3), (4, 4, 2.0, 1e-3)], name="5x5-weak")
    nf = sg.faces(inst).shape[0]
    rng = np.random.default_rng(5)
    apart = fi.apart_pairs(inst, math.inf)
    assert apart is not None
    runs = apart + fi.alternating_chains(inst, math.inf)
    assert len(runs) == 2 * (nf * (nf - 1) // 2 - 24) + 52  # 24 shared edges, 52 chains
    for low, spec in runs[::13]:
        q = fi.class_jumps(inst, spec)
        for sign in (1, -1):
            a, b = rng.uniform(-3, 3, inst.n_free), rng.uniform(-0.7, 0.7, inst.n_free)
            pt = lb.unlift(inst, a, b, None, sign * q)
            k = sg.face_indices(inst, pt[0], pt[2], pt[3])
            assert set(np.flatnonzero(k).tolist()) and set(np.abs(k).tolist()) <= {0, 1}
            e = min(polish_exact(inst, pt[2], pt[3], np.array(c))[2]
                    for c in itertools.product((0, 1), repeat=inst.n_strokes))
            assert low <= e + 1e-9
            r = lb.lifted_bound(inst, e + 1.0, q=sign * q, strokes="either")
            assert r.complete and low <= r.best + 1e-9 and r.bound <= e + 1e-9


def test_the_pairs_rings_are_the_ones_that_fit_and_leave_the_other_face_out() -> None:
    """On an 11x11 grid (10x10 faces): a face with three rings in the grid gets them beside
    a face six away, one beside a face three away, none beside one two away; two corner
    faces none; past MAX_PAIR_CLASSES the pairs are not listed."""
    inst = tiny(11, 11, [(0, 0, 0.3, 1.0)], name="11x11")
    got = {spec: low for low, spec in fi.apart_pairs(inst, math.inf) or []}
    rings = [math.pi ** 2 / (16 * r + 8) for r in (1, 2, 3)]
    W = inst.width - 1

    def low(f: tuple[int, int], g: tuple[int, int]) -> float:
        a, b = sorted((f[1] * W + f[0], g[1] * W + g[0]))
        return got[(("cut", a, 1), ("cut", b, 1))]

    assert low((3, 3), (9, 9)) == pytest.approx(2 * sg.FACE_COST + sum(rings))
    assert low((3, 3), (5, 3)) == pytest.approx(2 * sg.FACE_COST)
    assert low((3, 3), (6, 3)) == pytest.approx(2 * sg.FACE_COST + rings[0])
    assert low((0, 0), (9, 9)) == pytest.approx(2 * sg.FACE_COST)
    limit = fi.MAX_PAIR_CLASSES
    try:
        fi.MAX_PAIR_CLASSES = 10
        assert fi.apart_pairs(inst, math.inf) is None
    finally:
        fi.MAX_PAIR_CLASSES = limit
