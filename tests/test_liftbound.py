"""The singularity bound (bendbench.algorithms.liftbound): the lifted energy is E_angle at the
unlifted point, B_sing lies below every point with a singular face and R_0's branch and bound
below every point without one (enumerated on grids with faces), min(B_sing, R_0) below every
certified optimum, its node bounds below what they bound, and broken variants caught."""

from __future__ import annotations

import itertools
import json
import math
from pathlib import Path

import numpy as np
import pytest
from test_bounds import certified, certified_instance

from bendbench.algorithms import liftblocks as lbk
from bendbench.algorithms import liftbound as lb
from bendbench.algorithms import singularities as sg
from bendbench.algorithms.polish import polish_exact
from bendbench.ground.energy import energy
from bendbench.ground.instance import Instance
from bendbench.instances import generate
from conftest import tiny

REPO = Path(__file__).resolve().parents[1]
HALF_PI = math.pi / 2


def with_faces() -> list[Instance]:
    """Grids with unit faces small enough to enumerate every jump in {-1, 0, 1}^E."""
    return [
        tiny(3, 2, [(0, 0, 0.2, 1.0), (2, 1, 1.9, 1.0)], name="3x2-turn"),
        tiny(3, 2, [(0, 0, 2.3, 1.0), (2, 0, 0.1, 2.0), (1, 1, -0.6, 1.0)], name="3x2-three"),
        tiny(2, 3, [(0, 0, 0.7, 1.0), (1, 2, 2.2, 0.5), (0, 2, -0.7, 1.0)], name="2x3",
             w_beta=0.05),
        tiny(2, 2, [(0, 0, 0.0, 1.0), (1, 1, 1.2, 3.0)], name="2x2"),
    ]


def enumerate_by_singularity(inst: Instance) -> tuple[float, float]:
    """(least E_angle over jumps in {-1, 0, 1}^E with a singular face, least without one),
    each jump assignment's angles polished exactly (:func:`enumerate_by_indices`): upper
    values of the least E_angle of a point with (without) a singular face."""
    best = enumerate_by_indices(inst)
    return (min((v for k, v in best.items() if any(k)), default=math.inf),
            min((v for k, v in best.items() if not any(k)), default=math.inf))


def random_lifted(inst: Instance, rng: np.random.Generator
                  ) -> tuple[np.ndarray, np.ndarray]:
    n = inst.n_free
    return rng.uniform(-4.0, 5.0, n), rng.uniform(-math.pi / 4, math.pi / 4, n)


@pytest.mark.parametrize("inst", [*with_faces(), generate("spiral", 6, 6, seed=1),
                                  generate("waves", 5, 7, seed=2)], ids=lambda i: i.name)
def test_the_lifted_energy_is_e_angle_at_the_unlifted_point(inst: Instance,
                                                             rng: np.random.Generator) -> None:
    """At random lifted angles, and with a stroke moved to the other period of its edge."""
    for _ in range(20):
        a, b = random_lifted(inst, rng)
        pt = lb.unlift(inst, a, b)
        e = energy(inst, *pt).E_angle
        assert lb.lifted_energy(inst, a, b) == pytest.approx(e, rel=1e-12, abs=1e-12)
        assert (sg.face_indices(inst, pt[0], pt[2], pt[3]) == 0).all()
    s = lb.pixel_index(inst)[inst.stroke_y, inst.stroke_x]
    a[s[0]] = HALF_PI * 3  # on the edge of periods 2 and 3: either may be taken
    k = np.floor(a[s] / HALF_PI).astype(np.int64)
    for kk in (2, 3):
        k[0] = kk
        pt = lb.unlift(inst, a, b, k)
        assert lb.lifted_energy(inst, a, b, k) == pytest.approx(energy(inst, *pt).E_angle,
                                                                rel=1e-12)
    k[0] = 4
    with pytest.raises(ValueError, match="outside its period"):
        lb.unlift(inst, a, b, k)


@pytest.mark.parametrize("inst", with_faces(), ids=lambda i: i.name)
def test_both_bounds_lie_below_the_points_they_bound(inst: Instance) -> None:
    """B_sing below every enumerated point with a singular face, R_0's bound below every one
    without; and R_0's search meets a point at least as good as every enumerated one without
    a singular face (it is the exact minimum over them)."""
    singular, free = enumerate_by_singularity(inst)
    assert sg.singular_bound(inst) <= singular + 1e-9
    r = lb.lifted_bound(inst, free + 1.0)
    assert r.complete
    assert r.bound <= free + 1e-9
    assert r.best <= free + 1e-9
    assert r.bound >= r.best - 1e-7 * max(r.best, 1.0)
    pt = lb.unlift(inst, r.a, r.b, r.k)
    assert energy(inst, *pt).E_angle == pytest.approx(r.best, rel=1e-12, abs=1e-12)


def test_a_face_of_a_singular_point_has_a_nonzero_index() -> None:
    inst = tiny(2, 2, [(0, 0, 0.0, 1.0)])
    alpha = np.zeros((2, 2))
    pr = np.array([[1], [0]])
    pu = np.zeros((1, 2), np.int64)
    assert sg.face_indices(inst, alpha, pr, pu).tolist() == [1]


def test_a_grid_with_a_hole_is_refused() -> None:
    ring = np.array([[1, 1, 1], [1, 0, 1], [1, 1, 1]], bool)
    inst = tiny(3, 3, [(0, 0, 0.3, 1.0)], mask=ring)
    assert not sg.without_holes(inst)
    with pytest.raises(ValueError, match="holes"):
        lb.lifted_bound(inst, 1.0)
    assert sg.without_holes(tiny(3, 3, [(0, 0, 0.3, 1.0)]))


def test_a_part_without_strokes_costs_nothing() -> None:
    mask = np.array([[1, 1, 0, 1], [1, 1, 0, 1]], bool)
    inst = tiny(4, 2, [(0, 0, 0.3, 1.0), (1, 1, 1.4, 1.0)], mask=mask)
    one = tiny(2, 2, [(0, 0, 0.3, 1.0), (1, 1, 1.4, 1.0)])
    assert lb.lifted_bound(inst, 5.0).best == pytest.approx(lb.lifted_bound(one, 5.0).best,
                                                           rel=1e-9)


def certified_up_to_8() -> list[tuple[str, float]]:
    return certified()


@pytest.mark.parametrize("name,value", certified_up_to_8(), ids=lambda v: str(v))
def test_the_bound_is_at_most_every_certified_optimum(name: str, value: float) -> None:
    """min(B_sing, R_0) against the certified value as U: at most it; where B_sing lies above
    it the optimum has no singular face, so R_0's search finds it again."""
    inst = certified_instance(name)
    if inst.n_strokes == 0:
        return
    r = lb.lifted_bound(inst, value * (1 + 1e-6) + 1e-9)
    bs = sg.singular_bound(inst)
    assert min(bs, r.bound) <= value + 1e-7
    if bs > value + 1e-6:
        assert r.best == pytest.approx(value, rel=1e-6, abs=1e-9)


def node_with(inst: Instance, fixed: dict[int, int], upper: float) -> tuple[lb._Lifted,
                                                                          lb._Node]:
    P = lb._Lifted(inst, upper)
    lo, hi = P.k_lo.copy(), P.k_hi.copy()
    for t, k in fixed.items():
        lo[t] = hi[t] = k
    return P, lb._Node(lo, hi, np.zeros(2 * P.n))


def test_a_node_bound_is_below_the_best_completion_of_its_periods() -> None:
    """At nodes of a small grid: the QP's bound plus each period's Delta below that child's
    QP minimum, and plus the split gain or the joint gain below the least of all completions
    (enumerated)."""
    inst = generate("spiral", 4, 4, seed=1)
    assert inst.n_strokes <= 7
    U = 20.0
    for fixed in ({}, {1: 0}, {1: 1, 2: 0}):
        P, node = node_with(inst, fixed, U)
        base, x, f, fx = lb._node_bound(P, node, 1e-11)
        free = np.flatnonzero(~fx)
        A, B, valid = lb._deltas(P, f, x, node, free)
        gain = lb.split_gain(A, B, valid)
        joint = lb.joint_gain(A, P.w[free], node.M, free, valid)
        assert joint > 0
        least = math.inf
        ranges = [range(node.lo[t], node.hi[t] + 1) for t in free]
        for ks in itertools.product(*ranges):
            lo = node.lo.copy()
            lo[free] = ks
            child = lb._Node(lo, lo.copy(), x)
            least = min(least, lb._node_bound(P, child, 1e-12)[0])
        for q, t in enumerate(free):
            for c, k in enumerate(range(node.lo[t], node.hi[t] + 1)):
                lo, hi = node.lo.copy(), node.hi.copy()
                lo[t] = hi[t] = k
                child = lb._node_bound(P, lb._Node(lo, hi, x), 1e-12)[0]
                assert base + A[q, c] / (1 + B[q, c]) <= child + 1e-9
        assert base + gain <= least + 1e-9
        assert base + joint <= least + 1e-9


@pytest.mark.parametrize("family,size,coupled", [("spiral", 8, True), ("ellipse", 6, False)])
def test_the_joint_gain_is_below_what_the_strokes_add_together(family: str, size: int,
                                                               coupled: bool) -> None:
    """At a node with two strokes fixed, the joint gain lies below the least the unfixed
    strokes add together to the QP's quadratic, r'(W^-1 + E H^-1 E')^-1 r (box relaxed), at
    each option vector tried: each stroke's cheapest, and 300 drawn at random. On the spiral
    the sum of the single strokes' gains lies above it (the coupling the eigenvalue pays
    for)."""
    inst = generate(family, size, seed=1)
    P = lb._Lifted(inst, 50.0)
    lo, hi = P.k_lo.copy(), P.k_hi.copy()
    for t in (1, 3):
        lo[t] = hi[t] = min(hi[t], lo[t] + 1)
    node = lb._Node(lo, hi, np.zeros(2 * P.n))
    _, x, f, fixed = lb._node_bound(P, node, 1e-12)
    free = np.flatnonzero(~fixed)
    A, B, valid = lb._deltas(P, f, x, node, free)
    joint = lb.joint_gain(A, P.w[free], node.M, free, valid)
    with np.errstate(invalid="ignore"):
        single = np.where(valid, A / (1 + B), np.inf)
    S, st = P.s.size, P.s[free]
    rng = np.random.default_rng(0)
    least = math.inf
    for trial in range(301):
        c = np.argmin(single, axis=1) if trial == 0 else \
            np.array([rng.choice(np.flatnonzero(v)) for v in valid])
        sign, cst = P.option(free, node.lo[free] + c)
        r = x[st] + sign * x[P.n + st] - cst
        E = np.zeros((free.size, 2 * S))
        E[np.arange(free.size), free] = 1.0
        E[np.arange(free.size), S + free] = sign
        G = np.linalg.inv(np.diag(1.0 / P.w[free]) + E @ node.M @ E.T)
        least = min(least, float(r @ G @ r))
    assert 0 < joint <= least + 1e-9
    assert (float(single.min(axis=1).sum()) > least) == coupled


def test_a_rough_solve_still_bounds_its_node(monkeypatch: pytest.MonkeyPatch) -> None:
    """With the QP solver stopped after one step, the gap keeps every bound below the
    optimum (without it the search would prune at solves far above their minimum)."""
    real = lb.gpcg

    def rough(f, x, tol, max_iter, **kw):  # type: ignore[no-untyped-def]
        return real(f, x, tol, 1, **kw)

    monkeypatch.setattr(lb, "gpcg", rough)
    for name, value in certified_up_to_8()[:12]:
        inst = certified_instance(name)
        if inst.n_strokes:
            r = lb.lifted_bound(inst, value * (1 + 1e-6) + 1e-9, node_limit=2000)
            assert r.bound <= value + 1e-7, name


def test_the_bound_of_an_open_search_is_its_least_open_node() -> None:
    inst = certified_instance("spiral-8-s1")
    best = json.loads((REPO / "results" / "best.json").read_text())["instances"]
    value = float(best["spiral-8-s1"]["E_angle"])
    r = lb.lifted_bound(inst, value, node_limit=3)
    assert not r.complete
    assert r.bound <= value
    full = lb.lifted_bound(inst, value)
    assert full.complete and r.bound <= full.bound + 1e-12


def test_every_point_below_the_upper_value_lies_in_the_ranges() -> None:
    """The points that stretch a stroke's angle furthest from its part's root for their
    energy (the root at an end of its period, the rest the potential of a unit current between
    the two: edge energy 2 delta^2 / R_t) lie within the ranges whenever they lie below U."""
    inst = generate("spiral", 6, 6, seed=1)
    inst = tiny(inst.width, inst.height, [(int(x), int(y), float(t), 1e-9) for x, y, t in
                                          zip(inst.stroke_x, inst.stroke_y, inst.theta,
                                              strict=True)])
    U = 3.0
    P = lb._Lifted(inst, U)
    r = int(P.s[P.roots[0]])
    L = np.zeros((P.n, P.n))  # the grid's Laplacian, unit weights
    np.add.at(L, (np.r_[P.i, P.j, P.i, P.j], np.r_[P.i, P.j, P.j, P.i]),
              np.r_[np.ones(P.i.size), np.ones(P.i.size), -np.ones(P.i.size),
                    -np.ones(P.i.size)])
    for t in P.s[1:]:
        phi = np.zeros(P.n)
        keep = np.flatnonzero((np.arange(P.n) != r) & (np.arange(P.n) != t))
        rhs = -L[np.ix_(keep, [t])].ravel()
        phi[t] = 1.0
        phi[keep] = np.linalg.solve(L[np.ix_(keep, keep)], rhs)
        dirichlet = float(phi @ L @ phi)  # 1 / R_t
        delta = 0.999 * math.sqrt(U / (2.0 * dirichlet))
        for a in (HALF_PI + delta * phi, -delta * phi):
            assert lb.lifted_energy(inst, a, np.zeros(P.n)) < U
            assert (a >= P.a_lo).all() and (a <= P.a_hi).all()


@pytest.mark.parametrize("inst", [*with_faces(), generate("spiral", 8, 8, seed=1),
                                  generate("arcs", 9, 6, seed=2),
                                  certified_instance("ellipse-8-s1")], ids=lambda i: i.name)
def test_b_sing_from_one_inverse_is_the_least_of_its_fold_solves(inst: Instance) -> None:
    """The Woodbury drop of every face against one fold solve per face: at most it (its
    margins), and within 1e-8 of it; a part without strokes takes the solves themselves."""
    fast, slow = sg.singular_bound(inst), sg.singular_bound_by_faces(inst)
    assert fast <= slow
    assert fast >= slow - 1e-8 * max(slow, 1.0)
    mask = np.ones((3, 5), bool)
    mask[:, 2] = False
    split = tiny(5, 3, [(0, 0, 0.3, 1.0)], mask=mask)
    assert sg.singular_bound(split) == sg.singular_bound_by_faces(split)


def test_the_bound_command_takes_each_instance_s_start_from_a_folder(tmp_path: Path) -> None:
    """``bendbench bound --method lift``: its record's point is E_angle's (re-scored), best.json
    names the record; that point, put in a folder as NAME.best.json.gz, is taken by
    ``--start-dir`` (the second run's reference is at least as good); a file is refused."""
    import gzip

    from bendbench.cli import main
    from bendbench.ground.solution import read_solution

    inst = generate("waves", 7, 7, seed=11)
    f = tmp_path / "w.json"
    inst.write(f)
    out = tmp_path / "res"
    assert main(["bound", str(f), "--method", "lift", "--time-limit", "120", "--out",
                 str(out), "--quiet"]) == 0
    rec = json.loads(next((out / "records").glob("bounds-*.jsonl")).read_text())
    assert rec["method"] == "bound/lift" and rec["bound"] <= rec["E_angle"] + 1e-12
    sol = read_solution(out / rec["solution_file"], inst)
    assert energy(inst, sol.alpha, sol.beta, sol.p_right, sol.p_up).E_angle == pytest.approx(
        rec["E_angle"], rel=1e-9)
    entry = json.loads((out / "best.json").read_text())["instances"][inst.name]
    assert entry["bound_by"]["method"] == "bound/lift"
    starts = tmp_path / "starts"
    starts.mkdir()
    (starts / f"{inst.name}.best.json.gz").write_bytes(
        gzip.compress((out / rec["solution_file"]).read_bytes()))
    out2 = tmp_path / "res2"
    assert main(["bound", str(f), "--method", "lift", "--start-dir", str(starts),
                 "--time-limit", "120", "--out", str(out2), "--quiet"]) == 0
    rec2 = json.loads(next((out2 / "records").glob("bounds-*.jsonl")).read_text())
    assert rec2["E_angle"] <= rec["E_angle"] + 1e-12
    assert main(["bound", str(f), "--method", "lift", "--start-dir", str(f),
                 "--out", str(out2)]) == 2


def test_a_search_against_a_lower_target_closes_at_the_target() -> None:
    """Against T = 0.8 of the optimum no leaf lies below T: the bound is T, with fewer nodes
    than the search against the optimum; an attempt cut short lowers T, each bound below it."""
    from bendbench.algorithms import faceindex as fi

    value = dict(certified())["spiral-8-s1"]
    inst = certified_instance("spiral-8-s1")
    full = lb.lifted_bound(inst, value)
    r, runs = fi.targeted_bound(inst, value * (1 + 1e-6), 0.8 * value, 0.0, 600.0)
    assert len(runs) == 2 and runs[0].complete and runs[0].bound == 0.8 * value
    assert runs[0].nodes < full.nodes and runs[0].best == math.inf
    assert r.bound == runs[1].bound and r.best == pytest.approx(value, rel=1e-6)  # found
    r, runs = fi.targeted_bound(inst, value, value, 0.0, 1e-4)
    assert [x.upper for x in runs] == [value] + [value / 2 ** k for k in range(1, len(runs))]
    assert all(x.bound <= x.upper for x in runs) and r.bound <= value


def test_a_goal_stops_the_search_there_and_the_classes_search_against_it() -> None:
    """With goal G = 0.995 of spiral-10's optimum (certified: results/best.json), R_0 is
    searched once, against G (no search for a point after it), the classes (B_sing below G)
    against what R_0 reached, and the bound is G; without a goal it is the optimum. The
    record keeps ``target_ratio`` only when given (older records' --resume keys have none),
    and another method refuses it."""
    from bendbench.algorithms import faceindex as fi
    from bendbench.ground.errors import FormatError
    from bendbench.harness import bounds

    entry = json.loads((REPO / "results" / "best.json").read_text())["instances"][
        "spiral-10-s1"]
    assert entry["status"] == "certified"
    value = float(entry["E_angle"])
    inst = certified_instance("spiral-10-s1")
    upper = value * (1 + 1e-6)
    goal = 0.995 * value
    out = fi.lift_bound(inst, upper, 0.0, 600.0, goal=goal)
    assert len(out.figures["lift_attempts"]) == 1
    assert out.figures["lift_attempts"][0][0] == goal == out.figures["lift_goal"]
    assert out.figures["singular_bound"] < goal <= out.figures["classes_bound"]
    assert out.bound == goal
    full = fi.lift_bound(inst, upper, 0.0, 600.0)
    assert full.bound == pytest.approx(value, rel=1e-5) and "lift_goal" not in full.figures
    assert "target_ratio" not in bounds.BoundOptions(method="lift").as_dict()
    assert bounds.BoundOptions(method="lift", target_ratio=0.9).check().as_dict()[
        "target_ratio"] == 0.9
    for bad in (bounds.BoundOptions(method="fold", target_ratio=0.9),
                bounds.BoundOptions(method="lift", target_ratio=1.5),
                bounds.BoundOptions(method="lift", target_ratio=math.nan)):
        with pytest.raises(FormatError, match="--target-ratio"):
            bad.check()


def test_r0_takes_the_whole_time_where_no_class_will_be_searched(
        monkeypatch: pytest.MonkeyPatch) -> None:
    """B_sing above spiral-8's optimum: no class is searched, so R_0's searches get the whole
    time (less what B_sing took); on spiral-10 searched against a cap above its B_sing, half of
    it."""
    from bendbench.algorithms import faceindex as fi

    given: list[float] = []
    real = fi.targeted_bound

    def spy(*args: object, **kw: object) -> object:
        given.append(float(kw["time_limit"]))  # type: ignore[arg-type]
        return real(*args, **kw)  # type: ignore[arg-type]

    monkeypatch.setattr(fi, "targeted_bound", spy)
    value = dict(certified())["spiral-8-s1"]
    inst = certified_instance("spiral-8-s1")
    out = fi.lift_bound(inst, value * (1 + 1e-6), 0.0, 2.0)
    assert out.figures["singular_bound"] > value and 1.9 < given[0] <= 2.0
    inst = certified_instance("spiral-10-s1")
    fi.lift_bound(inst, 0.99 * sg.singular_bound(inst), 0.0, 2.0)
    fi.lift_bound(inst, 1.01 * sg.singular_bound(inst), 0.0, 2.0)
    assert 1.9 < given[1] <= 2.0 and 0.95 < given[2] <= 1.0  # less B_sing's time


_ENUMERATED: dict[tuple[str, str], dict[tuple[int, ...], float]] = {}


def enumerate_by_indices(inst: Instance, strokes: str = "first"
                         ) -> dict[tuple[int, ...], float]:
    """The least E_angle (under ``strokes="either"``: E_either, every stroke choice q in
    {0, 1}^S) of each vector of face indices over jumps in {-1, 0, 1}^E (angles polished
    exactly): upper values of each class's least energy (once per content and rule)."""
    key = (inst.content_sha256, strokes)
    if key in _ENUMERATED:
        return _ENUMERATED[key]
    er, eu = inst.right_edges, inst.up_edges
    nr = int(er.sum())
    F = sg.faces(inst)
    choices = list(itertools.product((0, 1), repeat=inst.n_strokes)) if strokes == "either" \
        else [None]
    best: dict[tuple[int, ...], float] = {}
    for combo in itertools.product((-1, 0, 1), repeat=inst.n_edges):
        p = np.array(combo)
        k = tuple((p[F[:, 0]] + p[F[:, 3]] - p[F[:, 1]] - p[F[:, 2]]).tolist())
        pr = np.zeros(er.shape, np.int64)
        pu = np.zeros(eu.shape, np.int64)
        pr[er], pu[eu] = p[:nr], p[nr:]
        for q in choices:
            e = polish_exact(inst, pr, pu, None if q is None else np.array(q))[2]
            best[k] = min(best.get(k, math.inf), e)
    _ENUMERATED[key] = best
    return best


@pytest.mark.parametrize("inst", with_faces()[:3], ids=lambda i: i.name)
def test_each_index_class_s_search_lies_below_its_enumerated_points(inst: Instance) -> None:
    """The cut below a face and a jump on a shared edge give exactly the index vectors they
    stand for, and each class's search lies below the least enumerated point of its class;
    the classes' bound lies below every enumerated singular point."""
    from bendbench.algorithms import faceindex as fi

    best = enumerate_by_indices(inst)
    nf = sg.faces(inst).shape[0]
    rng = np.random.default_rng(3)
    for f in range(nf):
        for s in (1, -1):
            q = lb.cut(inst, f, s)
            pt = lb.unlift(inst, rng.uniform(-3, 3, inst.n_free), np.zeros(inst.n_free),
                           None, q)
            want = tuple(s if g == f else 0 for g in range(nf))
            assert tuple(sg.face_indices(inst, pt[0], pt[2], pt[3]).tolist()) == want
            r = lb.lifted_bound(inst, 50.0, q=q)
            assert r.complete and r.bound <= best[want] + 1e-9
    shared, _, edge = fi._pairs(inst)
    for k in np.flatnonzero(shared):
        for s in (1, -1):
            q = np.zeros(inst.n_edges, np.int64)
            q[edge[k]] = s
            pt = lb.unlift(inst, rng.uniform(-3, 3, inst.n_free), np.zeros(inst.n_free),
                           None, q)
            kk = tuple(sg.face_indices(inst, pt[0], pt[2], pt[3]).tolist())
            assert sorted(kk) == [-1, 1] and kk in best
            assert lb.lifted_bound(inst, 50.0, q=q).bound <= best[kk] + 1e-9
    singular = min(v for k, v in best.items() if any(k))
    c = fi.classes_bound(inst, 50.0, 600.0)
    # every search closed, each class at most once, at one level: the bound
    assert 0 < c.searched == c.closed <= c.classes and c.level == c.bound
    assert c.bound <= singular + 1e-9
    assert c.pairs <= min(v for k, v in best.items() if sum(x != 0 for x in k) >= 2
                          and (k.count(1) == 2 or k.count(-1) == 2 or nf > 2)) + 1e-9


def test_the_face_and_pair_costs_are_the_least_edge_energies() -> None:
    """Without strokes and w_beta the least E_angle of an index class is its least edge
    energy: one face of index 1 costs FACE_COST and of index 2 FACE_COST_2 exactly; two
    faces sharing an edge cost PAIR_COST_SHARED with indices of two signs and PAIR_COST_SAME
    with one (every constant is the class's minimum: raised at all, a bound would pass it)."""
    from bendbench.algorithms import faceindex as fi

    one = enumerate_by_indices(tiny(2, 2, [], w_beta=0.0))
    assert one[(1,)] == pytest.approx(sg.FACE_COST, rel=1e-9)
    assert one[(2,)] == pytest.approx(fi.FACE_COST_2, rel=1e-9)
    two = enumerate_by_indices(tiny(3, 2, [], w_beta=0.0))
    assert two[(1, -1)] == pytest.approx(fi.PAIR_COST_SHARED, rel=1e-9)
    assert two[(1, 1)] == pytest.approx(fi.PAIR_COST_SAME, rel=1e-9)
    assert two[(1, 0)] >= sg.FACE_COST


def test_every_ring_around_a_lone_singular_face_sums_to_a_quarter_turn() -> None:
    """At a point whose one singular face f has index 1 (the cut below it), the residuals
    around each complete ring of faces about f (bottom and right side minus top and left)
    sum to pi/2, and around a ring that leaves f outside to 0: the rings' edges are those."""
    from bendbench.algorithms import faceindex as fi
    from bendbench.ground.energy import edge_residuals

    inst = generate("spiral", 9, 8, seed=1)
    W = inst.width
    rng = np.random.default_rng(5)
    for f in (3 * (W - 1) + 3, 2 * (W - 1) + 4, 0):
        pt = lb.unlift(inst, rng.uniform(-3, 3, inst.n_free), np.zeros(inst.n_free), None,
                       lb.cut(inst, f, 1))
        ra_r, _, ra_u, _ = edge_residuals(inst, *pt)
        r = np.concatenate([ra_r[inst.right_edges], ra_u[inst.up_edges]])
        for g in range(sg.faces(inst).shape[0]):
            for k in range(3):
                ring = fi.ring_edges(inst, g, k)
                if ring is None:
                    continue
                n = ring.size // 4
                total = r[ring[:n]].sum() + r[ring[3 * n:]].sum() - r[ring[n:2 * n]].sum() \
                    - r[ring[2 * n:3 * n]].sum()
                gx, gy, fx, fy = g % (W - 1), g // (W - 1), f % (W - 1), f // (W - 1)
                inside = abs(gx - fx) <= k and abs(gy - fy) <= k
                assert total == pytest.approx(HALF_PI if inside else 0.0, abs=1e-9), (f, g, k)
        assert fi.ring_edges(inst, 0, 1) is None and fi.ring_edges(inst, f, 0).size == 4


def test_the_inverse_block_updated_stroke_by_stroke_is_the_one_solved_for() -> None:
    """Fixing one stroke after another (rank-one updates of H^-1 at the strokes) gives the
    block a fresh solve gives, each entry within BLOCK_RTOL of the largest."""
    inst = generate("spiral", 8, 8, seed=1)
    P, node = node_with(inst, {}, 10.0)
    f, fixed = P.quadratic(node.lo, node.hi)
    lb._inverse_block(P, f, node, fixed)
    rng = np.random.default_rng(2)
    for t in rng.permutation(np.flatnonzero(~fixed))[:12]:
        node.lo[t] = node.hi[t] = rng.integers(node.lo[t], node.hi[t] + 1)
        f, fixed = P.quadratic(node.lo, node.hi)
        M = lb._inverse_block(P, f, node, fixed)
        assert node.updates > 0
        fresh = lb._Node(node.lo.copy(), node.hi.copy(), node.x)
        M0 = lb._inverse_block(P, f, fresh, fixed)
        assert fresh.updates == 0
        assert np.abs(M - M0).max() <= lb.BLOCK_RTOL * np.abs(M0).max()


def test_the_blocks_energies_and_the_cut_edges_add_up_to_e_angle(rng: np.random.Generator
                                                                ) -> None:
    """Every block as an instance of its own (sub_instance): at random points its E_angle,
    summed over the blocks, plus the edge terms between blocks is the point's E_angle."""
    from bendbench.algorithms.decompose import tile_blocks
    from bendbench.ground.energy import edge_energies
    from conftest import random_point

    for inst in (generate("spiral", 9, 7, seed=1), certified_instance("arcs-8-s1")):
        block = tile_blocks(inst, (4, 3))
        idx = np.full(inst.mask.shape, -1)
        idx[inst.mask] = block
        for _ in range(5):
            pt = random_point(inst, rng)
            total = 0.0
            for k in range(int(block.max()) + 1):
                sub, (ry, rx) = lbk.sub_instance(inst, block, k)
                sp_ = (pt[0][ry, rx], pt[1][ry, rx], pt[2][ry, rx.start:rx.stop - 1],
                       pt[3][ry.start:ry.stop - 1, rx])
                total += energy(sub, *sp_).E_angle
            er, eu = edge_energies(inst, *pt)
            cut_r = idx[:, :-1] != idx[:, 1:]
            cut_u = idx[:-1, :] != idx[1:, :]
            total += er[cut_r].sum() + eu[cut_u].sum()
            assert total == pytest.approx(energy(inst, *pt).E_angle, rel=1e-12)


@pytest.mark.parametrize("name", ["arcs-8-s1", "spiral-8-s1", "waves-8-s1"])
def test_the_blocks_lift_bound_is_at_most_the_certified_optimum(name: str) -> None:
    from bendbench.ground.solution import read_solution

    value = dict(certified())[name]
    inst = certified_instance(name)
    sol = read_solution(REPO / "results" / "best-points" / f"{name}.best.json.gz", inst) \
        if (REPO / "results" / "best-points" / f"{name}.best.json.gz").is_file() else None
    ref = (sol.alpha, sol.beta, sol.p_right, sol.p_up) if sol is not None else \
        lb.unlift(inst, *_optimum_lift(inst, value))
    out = lbk.lift_blocks(inst, (4, 4), ref, 120.0)
    assert out.plain <= value + 1e-9 and out.split <= value + 1e-9
    assert (out.bounds >= 0).all() and out.plain > 0


def _optimum_lift(inst: Instance, value: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    r = lb.lifted_bound(inst, value * (1 + 1e-6) + 1e-9)
    assert r.a is not None and r.b is not None and r.k is not None
    return r.a, r.b, r.k
