"""The decomposition bound (``bendbench bound``): the identity it rests on (every point maps into
every block within the block's bounds, the block energies summing to E_angle, whatever the
multipliers), the block MIQP equal to the block energy, bounds below brute-force and certified
optima, and deliberately broken variants caught by these checks."""

from __future__ import annotations

import dataclasses
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from test_gauge import cases, small

from bendbench.algorithms import decompose as dc
from bendbench.algorithms.descent import alternate, corner_start
from bendbench.ground.energy import best_jumps, energy
from bendbench.ground.instance import Instance, read_instance
from bendbench.ground.solution import read_solution
from bendbench.ground.subproblem import lower_bound_trivial, sub_energy, violation
from bendbench.harness import bounds
from bendbench.harness.schedulers import Call, LocalScheduler
from bendbench.instances import generate
from bendbench.models import blocks as block_model
from bendbench.models import handover
from bendbench.runners import RUNNERS
from bendbench.runners import blocks as block_runner
from bendbench.runners.base import Ask
from conftest import brute_force_once, random_point

REPO = Path(__file__).resolve().parents[1]
HAS_SOLVER = any(RUNNERS[s].can_run(Ask(method=False, here=True)) is None
                 for s in ("cplex", "scip"))
needs_solver = pytest.mark.skipif(not HAS_SOLVER, reason="neither CPLEX nor SCIP is installed")


def optimum(inst: Instance) -> float:
    """The brute-force optimum of a small instance (enumerated once per test run)."""
    return brute_force_once(inst).energy


def e_angle(inst: Instance, pt: dc.Point) -> float:
    """E_angle of a point with its best jumps (what every block point stands for)."""
    pr, pu = best_jumps(inst, pt[0], pt[1])
    return energy(inst, pt[0], pt[1], pr, pu).E_angle


def blocks_of(dec: dc.Decomposition, mu: np.ndarray | None,
              builder=dc.build_block) -> list[dc.Block]:
    return [builder(dec, k, mu) for k in range(dec.n_blocks)]


def identity_gap(dec: dc.Decomposition, pt: dc.Point, mu: np.ndarray | None,
                 builder=dc.build_block) -> float:
    """|sum of the block energies of pt's images - E_angle(pt)|, after checking every image is
    a point of its block (the two facts the bound's validity rests on)."""
    total = 0.0
    for b in blocks_of(dec, mu, builder):
        sp = dc.to_block(dec, b, pt)
        assert violation(b.sub, sp) is None, (b.index, violation(b.sub, sp))
        total += sub_energy(b.sub, sp)
    return abs(total - e_angle(dec.inst, pt))


def random_multipliers(dec: dc.Decomposition, rng: np.random.Generator) -> np.ndarray:
    return rng.normal(0.0, 0.5, (dec.i.size, 2, 2)) * dec.cut[:, None, None]


@pytest.mark.parametrize("inst", cases(), ids=lambda i: i.name)
def test_every_point_maps_into_every_block_and_the_energies_sum_to_e_angle(
        inst: Instance, rng: np.random.Generator) -> None:
    for size in (1, 2, 3, (3, 1)):
        for offset in ((0, 0), (1, 0), (1, 2)):
            ref = random_point(inst, rng)
            dec = dc.decompose(inst, dc.tile_blocks(inst, size, offset), ref)
            for _ in range(3):
                pt = random_point(inst, rng)
                assert identity_gap(dec, pt, None) < 1e-9
                assert identity_gap(dec, pt, random_multipliers(dec, rng)) < 1e-9
                # with each block's residuals capped by the point's own share of it
                for b in blocks_of(dec, None):
                    share = sub_energy(b.sub, dc.to_block(dec, b, pt))
                    capped = dc.build_block(dec, b.index, upper=share)
                    assert violation(capped.sub, dc.to_block(dec, capped, pt)) is None


@pytest.mark.parametrize("inst", cases(), ids=lambda i: i.name)
def test_block_model_objective_is_the_block_energy(inst: Instance,
                                                   rng: np.random.Generator) -> None:
    ref = random_point(inst, rng)
    dec = dc.decompose(inst, dc.tile_blocks(inst, 2, (1, 1)), ref)
    mu = random_multipliers(dec, rng)
    for b in blocks_of(dec, mu):
        model = block_model.build(b.sub)
        for _ in range(4):
            sp = dc.to_block(dec, b, random_point(inst, rng))
            x = block_model.columns(model, b.sub, sp)
            assert block_model.row_violation(model, x) < 1e-9
            assert model.objective(x) == pytest.approx(sub_energy(b.sub, sp), abs=1e-9)
            back = block_model.point(model, b.sub, x)
            assert np.array_equal(back.p, sp.p) and np.array_equal(back.q, sp.q)


def test_one_block_maps_back_to_the_same_energies(rng: np.random.Generator) -> None:
    for inst in cases():
        ref = random_point(inst, rng)
        dec = dc.decompose(inst, np.zeros(inst.n_free, np.int64), ref)
        b = dc.build_block(dec, 0)
        pt = random_point(inst, rng)
        back = dc.from_block(dec, b, dc.to_block(dec, b, pt))
        assert energy(inst, *back).E_angle == pytest.approx(e_angle(inst, pt), abs=1e-12)


def test_an_edge_counted_twice_breaks_the_identity(rng: np.random.Generator) -> None:
    inst = cases()[-1]

    def twice(dec: dc.Decomposition, k: int, mu: np.ndarray | None = None,
              upper: float | None = None) -> dc.Block:
        b = dc.build_block(dec, k, mu, upper)
        object.__setattr__(b.sub, "edge_weight", np.full_like(b.sub.edge_weight, 2.0))
        return b

    dec = dc.decompose(inst, dc.tile_blocks(inst, 2), random_point(inst, rng))
    pt = random_point(inst, rng)
    assert identity_gap(dec, pt, None) < 1e-9
    assert identity_gap(dec, pt, None, twice) > 1e-3


def plain_bound(inst: Instance, size: int | tuple[int, int], mu_scale: float = 0.0,
                rng: np.random.Generator | None = None, limit: float = 60.0) -> float:
    """The decomposition bound with blocks of ``size``, in process: each block capped by the
    reference's share (no multipliers), or with random multipliers of scale ``mu_scale``."""
    ref, _, _ = alternate(inst, corner_start(inst))
    dec = dc.decompose(inst, dc.tile_blocks(inst, size), ref)
    total = 0.0
    for k in range(dec.n_blocks):
        if mu_scale:
            assert rng is not None
            b = dc.build_block(dec, k, mu_scale * random_multipliers(dec, rng))
        else:
            b0 = dc.build_block(dec, k)
            b = dc.build_block(dec, k, upper=sub_energy(b0.sub, dc.to_block(dec, b0, ref)))
        a = block_runner.solve_block(b.sub, block_runner.choose(b.sub), limit,
                                     start=dc.to_block(dec, b, ref))
        total += a.bound
    return total


@needs_solver
@pytest.mark.parametrize("inst", small(), ids=lambda i: i.name)
def test_bound_is_at_most_the_brute_force_optimum(inst: Instance,
                                                  rng: np.random.Generator) -> None:
    opt = optimum(inst)
    for size in (1, 2, (2, 1), (1, 3)):  # square and oblong blocks
        assert plain_bound(inst, size) <= opt + 1e-7
        assert plain_bound(inst, size, 0.5, rng) <= opt + 1e-7
    whole = plain_bound(inst, max(inst.width, inst.height))
    assert whole <= opt + 1e-7
    assert whole >= opt - 1e-4 * max(opt, 1.0)  # one block is the exact problem


def certified() -> list[tuple[str, float]]:
    """The certified instances of results/best.json up to 8x8 (their E_angle is a verified
    point's, so any valid bound is at most it)."""
    best = json.loads((REPO / "results" / "best.json").read_text())["instances"]
    return sorted((name, float(v["E_angle"])) for name, v in best.items()
                  if v.get("status") == "certified" and (v.get("free_pixels") or 0) <= 64)


def certified_instance(name: str) -> Instance:
    path = REPO / "instances" / "library" / f"{name}.json"
    if path.exists():
        return read_instance(path)
    family, size, seed = name.split("-")
    return generate(family, int(size), int(size), seed=int(seed[1:]))


def _certified_cases(sizes: tuple[int, ...]) -> list[tuple[str, float]]:
    return [c for c in certified() if int(c[0].split("-")[1]) in sizes]


@needs_solver
@pytest.mark.parametrize("name,value", _certified_cases((4, 8)), ids=lambda v: str(v))
def test_bound_is_at_most_the_certified_optimum(name: str, value: float) -> None:
    assert plain_bound(certified_instance(name), 4) <= value + 1e-7


@pytest.mark.slow
@needs_solver
@pytest.mark.parametrize("name,value", _certified_cases((5, 6, 7)), ids=lambda v: str(v))
def test_bound_is_at_most_the_certified_optimum_5_to_7(name: str, value: float) -> None:
    assert plain_bound(certified_instance(name), 4) <= value + 1e-7


def test_there_are_29_certified_instances_to_check() -> None:
    assert len(certified()) == 29


@needs_solver
def test_an_incumbent_taken_for_a_bound_is_caught(monkeypatch: pytest.MonkeyPatch) -> None:
    """A block stopped by its limit proves only its dual bound; a variant that reports its
    incumbent instead bounds spiral-6-s1 above its certified optimum, which the check above
    catches. The real producer stays below it at the same limit."""
    inst = certified_instance("spiral-6-s1")
    value = dict(certified())["spiral-6-s1"]
    quick = plain_bound(inst, 6, limit=0.05)
    assert quick <= value + 1e-7
    real = block_runner.answer

    def incumbent(sub, model, solver, out, seconds):
        a = real(sub, model, solver, out, seconds)
        if a.status == "stopped" and a.energy is not None:
            a.bound = a.energy
        return a

    monkeypatch.setattr(block_runner, "answer", incumbent)
    assert plain_bound(inst, 6, limit=0.05) > value + 1e-3


def test_local_scheduler_runs_calls() -> None:
    calls = [Call("math", "sqrt", (float(k * k),), f"k{k}") for k in range(5)]
    got = {k: v for k, v, why in LocalScheduler(2).map(calls) if not why}
    assert got == {k: float(k) for k in range(5)}
    bad = list(LocalScheduler(1).map([Call("math", "sqrt", (-1.0,), "bad")]))
    assert bad[0][1] is None and "ValueError" in bad[0][2]


@needs_solver
def test_bound_command_records_and_merges(tmp_path: Path) -> None:
    inst = small()[0]
    f = tmp_path / "inst.json"
    inst.write(f)
    out = tmp_path / "res"
    run = subprocess.run([sys.executable, "-m", "bendbench.cli", "bound", str(f), "--block", "2",
                          "--time-limit", "60", "--out", str(out), "--quiet"],
                         capture_output=True, text=True, check=False)
    assert run.returncode == 0, run.stderr
    recs = [json.loads(line) for p in (out / "records").glob("bounds-*.jsonl")
            for line in p.read_text().splitlines()]
    assert len(recs) == 1 and recs[0]["bound_of"] == "min E_angle"
    assert recs[0]["bound"] <= optimum(inst) + 1e-7
    # the record's point is kept, and the energy code gives its E_angle again
    sol = read_solution(out / recs[0]["solution_file"], inst)
    assert energy(inst, sol.alpha, sol.beta, sol.p_right, sol.p_up).E_angle == \
        pytest.approx(recs[0]["E_angle"], rel=1e-9, abs=1e-12)
    best = json.loads((out / "best.json").read_text())["instances"][inst.name]
    assert best["bound_by"]["method"] == "bound/blocks-2"
    bad = subprocess.run([sys.executable, "-m", "bendbench.cli", "bound", str(f), "--block",
                          "0", "--out", str(out)], capture_output=True, text=True, check=False)
    assert bad.returncode == 2 and bad.stderr.count("\n") == 1 and "--block" in bad.stderr


def test_trivial_bound_is_below_every_point(rng: np.random.Generator) -> None:
    from bendbench.ground.subproblem import lower_bound_trivial

    inst = cases()[-1]
    dec = dc.decompose(inst, dc.tile_blocks(inst, 2), random_point(inst, rng))
    mu = random_multipliers(dec, rng)
    for b in blocks_of(dec, mu):
        for _ in range(5):
            sp = dc.to_block(dec, b, random_point(inst, rng))
            assert lower_bound_trivial(b.sub) <= sub_energy(b.sub, sp) + 1e-12
        assert math.isfinite(lower_bound_trivial(b.sub))


# ---- the fold bound ------------------------------------------------------------------------
def seam_points(inst: Instance, rng: np.random.Generator) -> list[dc.Point]:
    """Random points, and points on the box's ends (the seam alpha = 0 ~ pi/2, the band's
    edges beta = +-pi/4), each with random jumps in +-2."""
    out = []
    for k in range(6):
        a, b, pr, pu = random_point(inst, rng, p_range=2)
        if k % 3 == 1:
            a = np.where(rng.random(a.shape) < 0.5, 0.0, math.pi / 2)
        if k % 3 == 2:
            b = np.where(rng.random(b.shape) < 0.5, -math.pi / 4, math.pi / 4)
        out.append((np.where(inst.mask, a, np.nan), np.where(inst.mask, b, np.nan), pr, pu))
    return out


@pytest.mark.parametrize("inst", cases(), ids=lambda i: i.name)
def test_every_term_is_above_its_fold_term(inst: Instance, rng: np.random.Generator) -> None:
    from bendbench.algorithms.foldbound import fold_terms, point_terms
    from bendbench.ground.energy import edge_energies, stroke_residuals

    for pt in seam_points(inst, rng):
        er, eu = edge_energies(inst, *pt)
        ys, xs = np.nonzero(inst.right_edges)
        yu, xu = np.nonzero(inst.up_edges)
        edge = np.concatenate([er[ys, xs], eu[yu, xu]])  # gauge.edge_ends' order
        tau = point_terms(inst, pt[0], pt[1])
        fe, fs = fold_terms(inst, tau)
        assert (edge >= fe - 1e-12).all()
        stroke = inst.weight * stroke_residuals(inst, pt[0], pt[1]) ** 2
        assert (stroke >= fs - 1e-12).all()


@pytest.mark.parametrize("inst", cases(), ids=lambda i: i.name)
def test_fold_bound_is_the_minimum_of_its_quadratic(inst: Instance,
                                                    rng: np.random.Generator) -> None:
    from bendbench.algorithms.foldbound import fold_bound, fold_terms

    fb = fold_bound(inst)
    fe, fs = fold_terms(inst, fb.tau)
    assert fb.bound == pytest.approx(fe.sum() + fs.sum(), abs=1e-9)
    for _ in range(5):  # no other tau is lower
        t = fb.tau + rng.normal(0, 0.1, fb.tau.size)
        fe, fs = fold_terms(inst, t)
        assert fb.bound <= fe.sum() + fs.sum() + 1e-12


@pytest.mark.parametrize("inst", small(), ids=lambda i: i.name)
def test_fold_bound_is_at_most_the_brute_force_optimum(inst: Instance) -> None:
    from bendbench.algorithms.foldbound import fold_bound

    assert fold_bound(inst).bound <= optimum(inst) + 1e-9


def test_fold_bound_is_at_most_every_certified_optimum() -> None:
    """Every one of the 29; and a fold bound that claims twice the edge terms (2 (tau_i -
    tau_j)^2, as if tau were 1-Lipschitz without the sqrt(2)) lies above some of them: the
    check catches it."""
    from bendbench.algorithms.foldbound import fold_bound

    over = 0
    for name, value in certified():
        inst = certified_instance(name)
        assert fold_bound(inst).bound <= value + 1e-9, name
        twice = fold_bound(inst, edge_weight=np.full(inst.n_edges, 2.0)).bound
        over += twice > value + 1e-6
    assert over > 0


def test_fold_and_block_shares_add_up_to_every_term(rng: np.random.Generator) -> None:
    """For every lambda, the fold's share of each term plus the blocks' shares (block k holds
    its terms at weight (1 - lambda_k) times its subproblem's weight over the term's own)
    make exactly the term: the identity the combined bound rests on."""
    from bendbench.algorithms.foldbound import fold_shares

    for inst in cases():
        dec = dc.decompose(inst, dc.tile_blocks(inst, 2, (1, 0)), random_point(inst, rng))
        lam = rng.random(dec.n_blocks)
        ew, sw = fold_shares(inst, dec.block, lam)
        edge = ew.copy()
        stroke = sw.copy()
        index = np.full(inst.mask.shape, -1, dtype=np.int64)
        index[inst.mask] = np.arange(inst.n_free)
        where = {int(p): k for k, p in enumerate(index[inst.stroke_y, inst.stroke_x])}
        for b in blocks_of(dec, None):
            edge[b.edges] += (1 - lam[b.index]) * b.sub.edge_weight / 2.0
            for q in b.sub.stroke.tolist():
                stroke[where[int(b.pixels[q])]] += 1 - lam[b.index]
        assert np.allclose(edge, 1.0) and np.allclose(stroke, 1.0)


def _combined_cases(slow: bool) -> list[tuple[Instance, float]]:
    if slow:
        return [(certified_instance(n), v) for n, v in _certified_cases((8,))]
    return [(i, optimum(i)) for i in small()]


@needs_solver
@pytest.mark.parametrize("slow", [False, pytest.param(True, marks=pytest.mark.slow)])
def test_combined_bound_is_at_most_the_optimum(slow: bool) -> None:
    from bendbench.algorithms.foldbound import fold_bound, split_bound, split_value

    for inst, opt in _combined_cases(slow):
        ref, _, _ = alternate(inst, corner_start(inst))
        dec = dc.decompose(inst, dc.tile_blocks(inst, 4 if inst.n_free > 16 else 2), ref)
        L = []
        for k in range(dec.n_blocks):
            b0 = dc.build_block(dec, k)
            b = dc.build_block(dec, k, upper=sub_energy(b0.sub, dc.to_block(dec, b0, ref)))
            L.append(block_runner.solve_block(b.sub, block_runner.choose(b.sub), 60).bound)
        sb = split_bound(inst, dec.block, np.array(L))
        assert sb.bound <= opt + 1e-7, inst.name
        assert sb.bound >= max(fold_bound(inst).bound, sum(L)) - 1e-9
        # F(lambda) bounds the optimum at every lambda (what a store checks a record by)
        assert split_value(inst, dec.block, np.array(L), sb.lam) == pytest.approx(sb.bound)
        rng = np.random.default_rng(7)
        for lam in rng.uniform(0.0, 1.0, (5, dec.n_blocks)):
            assert split_value(inst, dec.block, np.array(L), lam) <= opt + 1e-7, inst.name


def test_oblong_blocks_tile_as_asked() -> None:
    inst = generate("waves", 6, 4, seed=1)
    blk = dc.tile_blocks(inst, (3, 2))
    ys, xs = np.nonzero(inst.mask)
    assert blk.max() + 1 == 4  # 2 x 2 tiles, 3 wide and 2 high
    for k in range(4):
        assert np.ptp(xs[blk == k]) == 2 and np.ptp(ys[blk == k]) == 1
    assert bounds.BoundOptions(block="3x2").shape() == (3, 2)
    assert bounds.BoundOptions(block="3x2").label == "3x2"
    assert bounds.BoundOptions(block=5).label == "5"


@needs_solver
def test_lagrangian_steps_only_raise_a_valid_bound() -> None:
    inst = small()[0]
    run = bounds.bound(inst, bounds.BoundOptions(block=2, method="lagrange", iterations=6,
                                                 block_time=20, time_limit=300),
                       LocalScheduler(1))
    assert run.plain is not None and len(run.history) > 1  # steps were taken
    block_best = max(v for _, v in run.history)
    # serious steps move, null steps halve: the best L met is at least the plain bound and,
    # like every L(mu), below the optimum
    assert run.plain - 1e-12 <= block_best <= optimum(inst) + 1e-7
    assert run.bound <= optimum(inst) + 1e-7


@pytest.mark.parametrize("inst", cases(), ids=lambda i: i.name)
def test_a_block_model_keeps_every_free_jump_in_its_range(inst: Instance,
                                                          rng: np.random.Generator) -> None:
    """p = p_lo + p1 + 2 p2 never leaves [p_lo, p_hi]: over the integer points (p1, p2) of
    the columns' bounds and the rows on those two columns alone, the largest p1 + 2 p2 is the
    span p_hi - p_lo exactly (odd and even spans)."""
    spans = set()
    for size in (2, 3):
        dec = dc.decompose(inst, dc.tile_blocks(inst, size), random_point(inst, rng))
        for b in blocks_of(dec, None):
            sub, model = b.sub, block_model.build(b.sub)
            free = np.flatnonzero(~sub.fixed)
            span = (sub.p_hi - sub.p_lo)[free]
            wide = np.flatnonzero(span >= 2)
            p1_0, p2_0 = model.blocks["p1"][0], model.blocks["p2"][0]
            A = model.A.tocsc()
            for w, pos in enumerate(wide):
                cols = [p1_0 + pos, p2_0 + w]
                rows = set(A[:, cols].nonzero()[0])
                only = [r for r in rows if set(model.A[r].indices) <= set(cols)]
                best = -1
                for v1 in range(int(model.lb[cols[0]]), int(model.ub[cols[0]]) + 1):
                    for v2 in range(int(model.lb[cols[1]]), int(model.ub[cols[1]]) + 1):
                        x = np.zeros(model.A.shape[1])
                        x[cols] = (v1, v2)
                        ok = all(model.lo[r] - 1e-9 <= (model.A[r] @ x)[0] <= model.hi[r] + 1e-9
                                 for r in only)
                        if ok:
                            best = max(best, v1 + 2 * v2)
                assert best == span[pos], (b.index, pos, span[pos], best)
                spans.add(int(span[pos]) % 2)
    assert spans, "no block edge with three or more jumps"


def test_a_block_bound_is_taken_only_from_a_status_that_proves_it(rng: np.random.Generator
                                                                 ) -> None:
    """A block SCIP or CPLEX calls infeasible (a numerical failure: every block has the
    reference point's image) or unbounded proves nothing: its answer is ``failed`` with the
    trivial bound, whatever dual bound the solver printed; a limit keeps the dual bound."""
    assert block_runner.scip_kind("optimal") == "optimal"
    assert block_runner.scip_kind("timelimit") == block_runner.scip_kind("nodelimit") == \
        "stopped"
    for bad in ("infeasible", "unbounded", "inforunbd", "unknown"):
        assert block_runner.scip_kind(bad) == "failed"
    assert block_runner.cplex_kind("time limit exceeded", False) == "stopped"
    assert block_runner.cplex_kind("integer infeasible", False) == "failed"
    inst = cases()[0]
    dec = dc.decompose(inst, dc.tile_blocks(inst, 2), random_point(inst, rng))
    b = blocks_of(dec, None)[0]
    model = block_model.build(b.sub)
    trivial = lower_bound_trivial(b.sub)
    width = block_runner.column_width(model, "scip")

    def said(status: str, bound: float, tol: float | None = 1e-7) -> block_runner.BlockAnswer:
        out = block_runner.Outcome(status, bound, None, status, 0, tol, width)
        return block_runner.answer(b.sub, model, "scip", out, 0.1)

    bad = said("failed", 1e20)
    assert bad.status == "failed" and bad.bound == trivial and bad.solver_bound == 1e20
    inf = said("failed", math.inf)
    assert inf.bound == trivial and inf.solver_bound is None
    ok = said("stopped", trivial + 1.0)
    assert ok.status == "stopped" and ok.bound == pytest.approx(trivial + 1.0 - 1e-7 * width)
    # no stated tolerance, or one that is not a number: no margin, so no bound
    for tol in (None, math.nan, -1e-7):
        blind = said("optimal", trivial + 1.0, tol)
        assert blind.status == "failed" and blind.bound == trivial


def test_a_block_margin_is_the_stated_tolerance_times_the_width_of_the_columns(
        rng: np.random.Generator) -> None:
    """The margin (runners/blocks module doc) is the tolerance the solver reports back times
    the summed width of the columns it was given: every block column is boxed (residuals
    capped at pi/2), SCIP's epigraph columns included; CPLEX reports the 1e-9 it was asked for
    and SCIP its own dual feasibility tolerance. A solve's bound is the solver's less it."""
    inst = cases()[0]
    dec = dc.decompose(inst, dc.tile_blocks(inst, 2), random_point(inst, rng))
    b = blocks_of(dec, None)[0]
    model = block_model.build(b.sub)
    assert np.isfinite(model.lb).all() and np.isfinite(model.ub).all()
    plain = float(np.sum(model.ub - model.lb))
    assert block_runner.column_width(model, "cplex") == pytest.approx(plain)
    caps, kept = handover.epigraph_caps(model)
    assert kept.any() and np.isfinite(caps[kept]).all()
    assert block_runner.column_width(model, "scip") == pytest.approx(plain + caps[kept].sum())
    assert block_runner.margin(1e-9, 100.0) == pytest.approx(1e-7)
    assert block_runner.margin(1e-9, math.inf) == block_runner.margin(None, 1.0) == math.inf
    unbounded = dataclasses.replace(model, ub=np.where(np.arange(model.n_cols) == 0, np.inf,
                                                       model.ub))
    assert block_runner.column_width(unbounded, "cplex") == math.inf
    for solver in ("cplex", "scip"):
        if RUNNERS[solver].can_run(Ask(method=False, here=True)) is not None:
            continue
        a = block_runner.solve_block(b.sub, solver, 30.0)
        assert a.status == "optimal" and a.solver_bound is not None, (solver, a.message)
        tol = block_runner.CPLEX_OPTIMALITY if solver == "cplex" else 1e-7
        assert a.tolerance == pytest.approx(tol)
        assert a.margin == pytest.approx(tol * block_runner.column_width(model, solver))
        assert a.bound == pytest.approx(max(a.solver_bound - a.margin, lower_bound_trivial(b.sub)))


def test_a_committed_instance_under_another_name_is_bounded_and_recorded(tmp_path: Path
                                                                        ) -> None:
    """The store matches instances by content: a user's copy of a library instance under its
    own name finds the committed entry, whose shipped point (naming the library's name) is
    re-scored on it, not refused for the name."""
    import dataclasses

    from bendbench.cli import main
    from bendbench.ground.instance import read_instance
    from bendbench.instances import library

    inst = read_instance(library.LIBRARY_DIR / "arcs-8-s1.json")
    dataclasses.replace(inst, name="mine").write(tmp_path / "mine.json")
    assert main(["bound", str(tmp_path / "mine.json"), "--method", "fold", "--out",
                 str(tmp_path / "b"), "--quiet"]) == 0
    assert any((tmp_path / "b" / "records").glob("*.jsonl"))
