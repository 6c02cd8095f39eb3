"""Runners: the contract over every runner x formulation, limits, crashes, lies, warm starts."""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

import fake_runners  # noqa: F401  (registers the test doubles)
import numpy as np
import pytest

from bendbench.ground.errors import FormatError
from bendbench.ground.instance import Instance
from bendbench.harness.solve import run_method as run
from bendbench.models import FORMULATIONS
from bendbench.runners import RUNNERS, Status
from conftest import brute_force_once, fake_runner_env, tiny

TESTS = Path(__file__).resolve().parent


def two() -> Instance:
    return tiny(2, 2, [(0, 0, 0.4, 1.0), (1, 1, 2.2, 1.0)], name="two")


REAL = sorted(n for n in RUNNERS if not n.startswith("fake_"))
#: The exact solvers (the heuristic ``lns`` and the baselines have tests of their own).
CELLS = [(r, f) for r in REAL for f in FORMULATIONS
         if RUNNERS[r].model_classes and RUNNERS[r].is_global_for(FORMULATIONS[f])
         and RUNNERS[r].refuses(FORMULATIONS[f]) is None
         and FORMULATIONS[f].model_class not in RUNNERS[r].relaxes]


@pytest.fixture(scope="module")
def optimum() -> object:
    return brute_force_once(two())


#: SCIP on the cubic MINLP of the 2x2 grid: 31 s here, a slow test (make test-slow).
SLOW_CELLS = {("scip", "minlp_cubic")}


@pytest.mark.parametrize("solver,formulation", [
    pytest.param(r, f, marks=pytest.mark.slow) if (r, f) in SLOW_CELLS else (r, f)
    for r, f in CELLS])
def test_contract_on_a_tiny_instance(solver: str, formulation: str, optimum: object) -> None:
    inst = two()
    if RUNNERS[solver].available():
        pytest.skip(RUNNERS[solver].available())
    start = (optimum.alpha, optimum.beta, optimum.p_right, optimum.p_up)
    out = run(inst, solver, formulation, {"jump_bounds": "tight"}
              if "jump_bounds" in FORMULATIONS[formulation].options else {},
              time_limit=60, start=start if FORMULATIONS[formulation].fixed_jumps else None)
    rec = out.record
    assert rec["status"] == "optimal", rec["message"]
    assert out.solution is not None
    best = optimum.energy
    pol = rec["polished"]["E_angle"]
    assert pol >= best - 1e-7  # nobody beats the global optimum of E_angle
    assert rec["polished"]["E_angle"] <= rec["raw"]["E_angle"] + 1e-9  # polish never worsens
    if FORMULATIONS[formulation].exact_for_e_angle:
        assert pol == pytest.approx(best, rel=1e-5)
    if rec["bound_of"] == "min E_angle":
        assert rec["bound"] <= best + 1e-5
    assert rec["bound"] is None or rec["bound"] <= rec["objective"] + 1e-6
    if rec["bound"] is not None:  # optimal to the requested gap (1e-4), up to tolerances
        assert rec["gap"] == pytest.approx((rec["objective"] - rec["bound"])
                                           / max(abs(rec["objective"]), 1e-10))
        assert rec["objective"] - rec["bound"] <= 1e-4 * abs(rec["objective"]) + 1e-5
    assert rec["build_s"] > 0 and rec["solve_s"] >= 0 and rec["polish_s"] >= 0


def test_hanging_solver_is_killed_within_limit_and_default_grace() -> None:
    """A child still running at its limit plus the default grace (5 s + 10%) is killed: no
    earlier than the limit, no later than limit + grace + 2 s."""
    from bendbench.runners.run import GRACE_FRACTION, GRACE_S

    limit = 1.0
    t = time.perf_counter()
    out = run(two(), "fake_hang", "miqp_exact", time_limit=limit)
    wall = time.perf_counter() - t
    assert out.record["status"] == Status.TIME_LIMIT_KILLED.value
    assert out.solution is None
    grace = GRACE_S + GRACE_FRACTION * limit
    assert limit + grace - 0.5 <= out.record["wall_s"] <= limit + grace + 2
    assert limit <= wall <= limit + grace + 2


def test_segfaulting_solver_becomes_an_error_record() -> None:
    out = run(two(), "fake_segfault", "miqp_exact", time_limit=10)
    assert out.record["status"] == "error" and "SIGSEGV" in out.record["message"]


def test_raising_solver_becomes_an_error_record() -> None:
    out = run(two(), "fake_raise", "miqp_exact", time_limit=10)
    assert out.record["status"] == "error" and "license not found" in out.record["message"]


def test_lying_solver_is_flagged() -> None:
    out = run(two(), "fake_liar", "miqp_exact", time_limit=10)
    assert out.record["status"] == "objective_mismatch"
    # an objective above the point's energy is slack auxiliaries: a valid, suboptimal solution
    out = run(two(), "fake_slack", "miqp_exact", time_limit=10)
    assert out.record["status"] == "feasible"
    assert out.record["objective_slack"] == pytest.approx(1.0)
    assert "slack auxiliaries" in out.record["message"]
    # ... unless the solver calls it optimal: its bound then cannot be one
    out = run(two(), "fake_slack_optimal", "miqp_exact", time_limit=10)
    assert out.record["status"] == "objective_mismatch"
    assert "E_angle" in out.record["message"]
    honest = run(two(), "fake_honest", "miqp_exact", time_limit=10)
    assert honest.record["status"] == "feasible"


def test_point_outside_the_box_is_rejected() -> None:
    out = run(two(), "fake_out_of_box", "miqp_exact", time_limit=10)
    assert out.record["status"] == "error" and "alpha" in out.record["message"]
    assert out.solution is None


def test_wrong_class_and_missing_formulation_are_refused() -> None:
    with pytest.raises(FormatError, match="does not accept miqp_exact"):
        run(two(), "highs", "miqp_exact")
    with pytest.raises(FormatError, match="needs --formulation"):
        run(two(), "scip")
    with pytest.raises(FormatError, match="unknown solver"):
        run(two(), "cplexx", "milp")


def test_cli_kill_path_has_no_solution_file(tmp_path: Path) -> None:
    two().write(tmp_path / "i.json")
    env = fake_runner_env()
    res = subprocess.run([sys.executable, "-m", "bendbench", "solve", str(tmp_path / "i.json"),
                          "--solver", "fake_hang", "--formulation", "miqp_exact",
                          "--time-limit", "0.5", "-o", str(tmp_path / "s.json"),
                          "--record", str(tmp_path / "r.jsonl")],
                         capture_output=True, text=True, timeout=120, env=env)
    assert res.returncode == 1, res.stderr
    assert "time_limit_killed" in res.stdout
    assert not (tmp_path / "s.json").exists()
    assert '"status": "time_limit_killed"' in (tmp_path / "r.jsonl").read_text()


def _descendants(pid: int) -> set[int]:
    """Every live process below ``pid`` (Linux /proc)."""
    parent: dict[int, int] = {}
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                parent[int(d.name)] = int((d / "stat").read_text().rsplit(")", 1)[1].split()[1])
            except (OSError, IndexError, ValueError):
                pass
    out, frontier = set(), {pid}
    while frontier:
        frontier = {c for c, p in parent.items() if p in frontier} - out
        out |= frontier
    return out


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs Linux /proc")
def test_a_solver_child_dies_with_the_process_that_started_it(tmp_path: Path) -> None:
    # The solver child runs in its own process group, so killing its starter (a bench run, a
    # Dask worker) alone does not reach it: its orphan watch must end it.
    two().write(tmp_path / "i.json")
    env = fake_runner_env()
    proc = subprocess.Popen([sys.executable, "-m", "bendbench", "solve", str(tmp_path / "i.json"),
                             "--solver", "fake_hang", "--formulation", "miqp_exact",
                             "--time-limit", "300", "-o", str(tmp_path / "s.json")],
                            env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline, below = time.time() + 60, set()
    while time.time() < deadline and len(below) < 2:  # the fork server and the solver child
        below = _descendants(proc.pid)
        time.sleep(0.1)
    assert len(below) >= 2
    proc.kill()
    proc.wait()
    deadline = time.time() + 10
    while time.time() < deadline and any(_alive(p) for p in below):
        time.sleep(0.1)
    assert not [p for p in below if _alive(p)]


STARTERS = sorted(n for n in REAL if RUNNERS[n].accepts_start and RUNNERS[n].is_global
                  and FORMULATIONS["miqp_exact"].model_class in RUNNERS[n].model_classes
                  and FORMULATIONS["miqp_exact"].model_class not in RUNNERS[n].relaxes)


@pytest.mark.parametrize("solver", STARTERS)
def test_solver_accepts_a_start(solver: str, optimum: object) -> None:
    if RUNNERS[solver].available():
        pytest.skip(RUNNERS[solver].available())
    start = (optimum.alpha, optimum.beta, optimum.p_right, optimum.p_up)
    out = run(two(), solver, "miqp_exact", {"jump_bounds": "tight"}, time_limit=30, start=start)
    rec = out.record
    assert rec["status"] == "optimal", rec["message"]
    assert rec["start_objective"] == pytest.approx(optimum.energy, rel=1e-6)
    assert rec["first_incumbent"] <= rec["start_objective"] + 1e-7
    # The final point may trade the start for one within the requested gap (COPT does).
    assert rec["objective"] <= rec["start_objective"] * (1 + 1e-4) + 1e-7
    assert rec.get("start_accepted", True)


def test_highs_accepts_a_start(optimum: object) -> None:
    start = (optimum.alpha, optimum.beta, optimum.p_right, optimum.p_up)
    inst = two()
    from bendbench.ground.energy import energy

    e_l1 = energy(inst, *start).E_L1
    out = run(inst, "highs", "milp", {"jump_bounds": "tight", "mccormick": "hull"},
              time_limit=30, start=start)
    rec = out.record
    assert rec["start_objective"] == pytest.approx(e_l1, rel=1e-9)  # hull: objective = E_L1
    assert rec["first_incumbent"] <= rec["start_objective"] + 1e-7
    assert rec["objective"] <= e_l1 + 1e-7


@pytest.mark.parametrize("formulation", ["milp", "miqp_exact"])
def test_lns_keeps_a_start_it_cannot_improve(formulation: str, optimum: object) -> None:
    start = (optimum.alpha, optimum.beta, optimum.p_right, optimum.p_up)
    if formulation == "miqp_exact":
        pytest.importorskip("pyscipopt")
    rec = run(two(), "lns", formulation, {"window": 2}, time_limit=30, start=start).record
    assert rec["status"] == "feasible", rec["message"]
    assert rec["polished"]["E_angle"] == pytest.approx(optimum.energy, rel=1e-7, abs=1e-12)
    assert rec["lns"]["start"] == "the given start"
    assert rec["bound"] is None and rec["bound_of"] is None
    with pytest.raises(FormatError, match="accepts milp, miqp_exact"):
        run(two(), "lns", "miqp_mccormick", time_limit=5)
    with pytest.raises(FormatError, match="milp windows are solved by highs, not scip"):
        run(two(), "lns", "milp", {"sub_solver": "scip"}, time_limit=5)


@pytest.mark.parametrize("baseline,opts", [("greedy", {}), ("greedy", {"regions": False}),
                                           ("smooth_complex", {}), ("corner", {}),
                                           ("alternate", {})])
def test_baselines_give_verified_fields(baseline: str, opts: dict, optimum: object) -> None:
    out = run(two(), baseline, options=opts, time_limit=30)
    rec = out.record
    assert rec["status"] == "feasible", rec["message"]
    assert rec["polished"]["E_angle"] >= optimum.energy - 1e-9
    assert rec["polished"]["E_angle"] <= rec["raw"]["E_angle"] + 1e-9
    assert rec["bound"] is None and rec["bound_of"] is None
    with pytest.raises(FormatError, match="takes no formulation"):
        run(two(), baseline, "milp")


def test_greedy_regions_fix_edges_inside_labels() -> None:
    from bendbench.algorithms.greedy import greedy
    from bendbench.algorithms.rounding import region_labels
    from bendbench.instances import generate

    inst = generate("lines", 16, seed=3)
    lab = region_labels(inst)
    sx, sy = inst.stroke_x, inst.stroke_y
    assert (lab[sy, sx] == sy * inst.width + sx).all()  # a stroke pixel labels itself
    *_, stats = greedy(inst)
    assert 0 < stats["undecided_edges"] < stats["edges"]


def test_smooth_complex_aligns_parallel_strokes() -> None:
    from bendbench.algorithms.complex_field import complex_field
    from bendbench.instances import generate

    inst = generate("lines", 24, seed=5)
    u = complex_field(inst)
    ang = np.angle(u) / 4
    target = inst.theta[0]
    d = np.abs(np.mod(ang - target + np.pi / 4, np.pi / 2) - np.pi / 4)
    assert d.max() < 1e-6  # a constant field at the strokes' angle mod pi/2


def test_complex_field_minimises_its_quadratic() -> None:
    """u is the minimiser of the module doc's quadratic, written here from the mask's
    neighbour pairs: the quadratic is convex, so f(u + h v) - f(u) is h^2 f(v)'s quadratic part
    alone (no first-order term) for every direction v."""
    from bendbench.algorithms.complex_field import EPS, complex_field
    from bendbench.instances import generate

    inst = generate("mixed", 20, seed=3)
    idx = -np.ones(inst.mask.shape, dtype=int)
    idx[inst.mask] = np.arange(inst.n_free)
    a = np.concatenate([idx[:, :-1].ravel(), idx[:-1, :].ravel()])
    b = np.concatenate([idx[:, 1:].ravel(), idx[1:, :].ravel()])
    keep = (a >= 0) & (b >= 0)  # both ends free
    a, b = a[keep], b[keep]
    s = idx[inst.stroke_y, inst.stroke_x]
    g = np.exp(4j * inst.theta)

    def f(u: np.ndarray, target: bool = True) -> float:
        fit = u[s] - (g if target else 0.0)
        return float(2 * np.sum(np.abs(u[a] - u[b]) ** 2) + np.sum(inst.weight * np.abs(fit) ** 2)
                     + EPS * np.sum(np.abs(u) ** 2))

    u = complex_field(inst)
    rng = np.random.default_rng(0)
    for _ in range(5):
        v = rng.normal(size=u.size) + 1j * rng.normal(size=u.size)
        for h in (1e-3, 1.0):
            second = h * h * f(v, target=False)  # the quadratic part along v
            assert f(u + h * v) - f(u) == pytest.approx(second, rel=1e-6, abs=1e-9)


@pytest.mark.parametrize("solver,package", [("cbc", "pulp"), ("glpk", "swiglpk")])
def test_a_missing_solver_is_skipped_with_reason(solver: str, package: str,
                                                 monkeypatch: pytest.MonkeyPatch,
                                                 tmp_path: Path) -> None:
    """No program on PATH and no wheel: a skipped record saying what to install."""
    import importlib.util

    monkeypatch.setenv("PATH", str(tmp_path))
    monkeypatch.setitem(sys.modules, package, None)  # its import fails
    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec",
                        lambda name, *a: None if name == package else real(name, *a))
    out = run(two(), solver, "milp", time_limit=5)
    assert out.record["status"] == "skipped" and package in out.record["message"]
    assert out.solution is None


@pytest.mark.slow
def test_scip_on_a_32x32_grid_returns_a_verified_point_within_its_limit() -> None:
    """The .nl route spent its limit in SCIP's dense curvature check at 1024 free pixels and
    was killed (results/scip_input.md); the default input (arrays) returns a checked point,
    its objective that point's energy, within the limit plus the default grace."""
    if RUNNERS["scip"].available():
        pytest.skip(RUNNERS["scip"].available())
    from bendbench.ground.instance import read_instance
    from bendbench.runners.run import GRACE_FRACTION, GRACE_S

    inst = read_instance(TESTS.parent / "instances" / "library" / "mixed-32-s1.json")
    t = time.perf_counter()
    out = run(inst, "scip", "miqp_exact", {"jump_bounds": "tight"}, time_limit=10)
    wall = time.perf_counter() - t
    rec = out.record
    assert rec["status"] in ("feasible", "optimal"), rec["message"]
    assert out.solution is not None and rec["raw"]["E_angle"] >= 0
    assert rec["wall_s"] <= 10 + GRACE_S + GRACE_FRACTION * 10
    assert wall <= 10 + GRACE_S + GRACE_FRACTION * 10 + 5  # plus verification and polish


EDITIONS = sorted(n for n in REAL if RUNNERS[n].edition is not None)


def test_size_limits_name_the_tier_exceeded() -> None:
    from bendbench.runners.base import Limits, ModelSize, SizeLimits

    ed = SizeLimits("free", Limits(variables=10, constraints=10),
                    quadratic=Limits(variables=3), integer=Limits(rows_plus_columns=12))
    assert ed.refusal(ModelSize(10, 10, False, False)) is None
    assert "11 variables > 10" in ed.refusal(ModelSize(11, 1, False, False))
    assert ed.refusal(ModelSize(4, 1, False, False)) is None
    why = ed.refusal(ModelSize(4, 1, False, True))
    assert "quadratic" in why and "4 variables > 3" in why
    assert "13 rows + columns > 12" in ed.refusal(ModelSize(7, 6, True, False))


@pytest.mark.parametrize("solver", EDITIONS)
def test_declared_edition_limits_are_the_installed_ones(solver: str) -> None:
    """Each declared tier is tight on a size-limited licence: its limit fits, one more not."""
    import importlib

    r = RUNNERS[solver]
    if r.available():
        pytest.skip(r.available())
    if not r.restricted():
        pytest.skip(f"{solver} has a full licence here")
    fits = importlib.import_module(f"bendbench.runners.{solver}").fits
    tiers = [(r.edition.linear, False, False), (r.edition.integer, True, False),
             (r.edition.quadratic, False, True)]
    for tier, integer, quadratic in tiers:
        if tier is None:
            continue
        if tier.variables is not None:
            assert fits(tier.variables, 1, integer, quadratic)
            assert not fits(tier.variables + 1, 1, integer, quadratic)
        if tier.constraints is not None:
            assert fits(1, tier.constraints, integer, quadratic)
            assert not fits(1, tier.constraints + 1, integer, quadratic)
        if tier.rows_plus_columns is not None:
            assert fits(tier.rows_plus_columns - 1, 1, integer, quadratic)
            assert not fits(tier.rows_plus_columns, 1, integer, quadratic)


@pytest.mark.parametrize("solver", EDITIONS)
def test_model_over_the_free_limit_is_skipped_before_the_solve(solver: str) -> None:
    from bendbench.instances import generate

    r = RUNNERS[solver]
    if r.available():
        pytest.skip(r.available())
    if not r.restricted():
        pytest.skip(f"{solver} has a full licence here")
    inst = generate("lines", 40, seed=1)  # milp: about 12000 columns, over every free edition
    out = run(inst, solver, "milp", {"jump_bounds": "tight"}, time_limit=30)
    rec = out.record
    assert rec["status"] == "skipped", rec["message"]
    assert "size limit" in rec["message"] and out.solution is None
    assert rec["solve_s"] == 0.0  # refused before optimising


def test_greedy_relaxed_system_is_the_energy_without_undecided_beta_terms(
        rng: np.random.Generator) -> None:
    """At integer t, f(x) is E_angle minus the beta terms of the undecided edges; a local block
    changes f exactly as the full system does."""
    from bendbench.algorithms.greedy_relaxed import RelaxedSystem
    from bendbench.algorithms.polish import edge_lists
    from bendbench.ground.energy import edge_residuals, energy
    from bendbench.instances import generate
    from conftest import random_point

    inst = generate("mixed", 12, seed=4, mask="blob")
    alpha, beta, pr, pu = random_point(inst, rng, p_range=2)
    i, j, p = edge_lists(inst, pr, pu)
    n, m = inst.n_free, i.size
    system = RelaxedSystem(inst, i, j)
    x = np.concatenate([alpha[inst.mask], beta[inst.mask], p.astype(float)])
    decided = rng.random(m) < 0.6
    system.decide(np.flatnonzero(decided), p[decided], x)
    _, rb_r, _, rb_u = edge_residuals(inst, alpha, beta, pr, pu)
    rb = np.concatenate([rb_r[inst.right_edges], rb_u[inst.up_edges]])
    expected = energy(inst, alpha, beta, pr, pu).E_angle - 2.0 * float((rb[~decided] ** 2).sum())
    f = system.full()
    assert f.value(x) == pytest.approx(expected, rel=1e-12, abs=1e-9)
    pinned = p[decided]
    assert (f.lo[2 * n:][decided] == pinned).all() and (f.hi[2 * n:][decided] == pinned).all()
    idx = np.sort(rng.choice(x.size, 40, replace=False))
    y = x.copy()
    y[idx] += rng.normal(0, 0.1, idx.size)
    loc = system.local(idx, x)
    assert f.value(y) - f.value(x) == pytest.approx(loc.value(y[idx]) - loc.value(x[idx]),
                                                    rel=1e-9, abs=1e-9)


@pytest.mark.parametrize("update", ["local", "full"])
def test_greedy_updates_decide_every_edge_in_range(update: str) -> None:
    from bendbench.algorithms.greedy import greedy
    from bendbench.instances import generate

    inst = generate("crossing", 16, seed=2)
    a, b, pr, pu, stats = greedy(inst, update=update, radius=4)
    assert stats["update"] == update and stats["rounds"] > 1
    assert np.isfinite(a[inst.mask]).all() and np.isfinite(b[inst.mask]).all()
    assert np.abs(pr[inst.right_edges]).max() <= 1 and np.abs(pu[inst.up_edges]).max() <= 1


def test_cli_passes_baseline_options_and_refuses_bad_ones(tmp_path: Path) -> None:
    from bendbench.cli import main

    inst = TESTS.parent / "instances" / "library" / "mixed-8-s1.json"
    out = tmp_path / "g.json"
    assert main([ "solve", str(inst), "--solver", "greedy", "--option", "update=full",
                 "--time-limit", "30", "--json", "-o", str(out)]) == 0
    assert out.exists()
    for bad in ("radius=0", "radius=2.5", "bogus=1", "update", "update=sideways"):
        assert main(["solve", str(inst), "--solver", "greedy", "--option", bad, "--time-limit",
                     "30", "-o", str(tmp_path / "bad.json")]) == 2
    assert not (tmp_path / "bad.json").exists()


def test_option_words_reach_a_formulation_option_without_a_flag() -> None:
    """``--option upper_bound=2.5`` with miqp_gauge resolves into the formulation's options
    (checked by its domain); a bad value, a key neither declares, a word repeating a flag's
    option and formulation words without the formulation are refused."""
    from bendbench.ground.errors import FormatError
    from bendbench.harness.solve import given_options, resolve_method

    given = given_options("scip", {"strokes": None}, ["upper_bound=2.5"], "miqp_gauge")
    assert given == {"upper_bound": 2.5}
    method = resolve_method("scip", "miqp_gauge", given)
    assert method.options["upper_bound"] == 2.5 and "upper_bound" not in method.solver_options
    for flags, words, form in (({}, ["upper_bound=-1"], "miqp_gauge"),
                               ({}, ["bogus=1"], "miqp_gauge"),
                               ({"strokes": "first"}, ["strokes=first"], "miqp_gauge"),
                               ({}, ["upper_bound=2.5"], None)):
        with pytest.raises(FormatError):
            given_options("scip", flags, words, form)


def test_cbc_solves_an_instance_with_a_300_character_name() -> None:
    """CBC 2.10 crashed (SIGSEGV) on an MPS file whose NAME line held the model's full name;
    files state at most MAX_FILE_MODEL_NAME characters of it."""
    import dataclasses

    from bendbench.models.common import MAX_FILE_MODEL_NAME, file_model_name

    if RUNNERS["cbc"].available():
        pytest.skip(RUNNERS["cbc"].available())
    inst = dataclasses.replace(two(), name="n" * 300)
    out = run(inst, "cbc", "milp", time_limit=20)
    assert out.record["status"] in ("optimal", "feasible"), out.record["message"]
    short = file_model_name("milp:" + "n" * 300)
    assert len(short) == MAX_FILE_MODEL_NAME and short != file_model_name("milp:" + "n" * 299)


#: A small amount of each unit a work limit counts: the runs stop on it, well before a proof.
WORK_AMOUNT = {"ticks": 5.0, "work units": 0.005, "nodes": 3, "windows": 2, "starts": 20}


@pytest.mark.parametrize("name", [n if n != "lns" else pytest.param(n, marks=pytest.mark.slow)
                                  for n in sorted(n for n, r in RUNNERS.items()
                                                  if r.work is not None)])
def test_a_work_limit_gives_the_same_answer_twice(name: str) -> None:
    """Every runner that declares a work limit: the same cell twice under it (one thread)
    gives the same status, point, objective and bound, and it stopped on the work limit,
    not on the clock."""
    from bendbench.instances import generate

    runner = RUNNERS[name]
    if runner.available():
        pytest.skip(runner.available())
    assert runner.work is not None and "work_limit" in runner.options
    inst = generate("waves", 6, seed=1)
    opts: dict = {"work_limit": WORK_AMOUNT[runner.work.unit]}
    form = None if runner.is_baseline else "milp"
    if form is not None:
        opts["jump_bounds"] = "tight"
    a, b = (run(inst, name, form, opts, time_limit=60) for _ in range(2))
    ra, rb = a.record, b.record
    assert ra["status"] == rb["status"] == "feasible", (ra["status"], ra.get("message"))
    for key in ("objective", "bound", "nodes", "message"):
        assert ra.get(key) == rb.get(key), key
    assert ra["raw"]["E_angle"] == rb["raw"]["E_angle"]
    assert ra["polished"]["E_angle"] == rb["polished"]["E_angle"]
    assert a.solution is not None and b.solution is not None
    assert (a.solution.p_right == b.solution.p_right).all()
    assert (a.solution.p_up == b.solution.p_up).all()
    assert ra["solve_s"] < 30  # the work limit stopped it, not the 60 s clock
    if runner.work.unit == "windows":
        assert "window budget" in ra["message"], ra["message"]
    if runner.work.unit == "starts":
        assert "stopped: starts" in ra["message"] and "20 starts" in ra["message"], \
            ra["message"]


def test_a_seed_or_a_work_limit_is_an_option_only_where_declared() -> None:
    """The options follow from the runner's data: a runner without a work limit refuses
    ``work_limit``, one without a seed refuses ``seed``."""
    from bendbench.harness.solve import resolve_method

    for name, r in RUNNERS.items():
        if name.startswith("fake_") or r.is_baseline:
            continue
        form = "milp" if any(c.value == "MILP" for c in r.model_classes) else None
        if form is None or r.refuses(FORMULATIONS[form]):
            continue
        for opt, declared in (("work_limit", r.work), ("seed", r.seed)):
            if declared is None:
                with pytest.raises(FormatError):
                    resolve_method(name, form, {opt: 3})
            else:
                assert resolve_method(name, form, {opt: 3}).merged[opt] == 3


@pytest.mark.parametrize("name", sorted(n for n, r in RUNNERS.items() if r.edition is not None))
def test_a_model_surely_over_a_free_edition_is_skipped_before_it_is_built(name: str) -> None:
    """From the instance's counts alone (alpha and beta of every free pixel): no model of a
    64x64 grid fits a free edition, so none is built, and the cell is skipped at once."""
    from bendbench.instances import generate

    runner = RUNNERS[name]
    if runner.available() or not runner.restricted():
        pytest.skip(runner.available() or f"{name} has a full licence here")
    inst = generate("mixed", 64, seed=1)
    form = "milp" if any(c.value == "MILP" for c in runner.model_classes) else "miqp_exact"
    if runner.refuses(FORMULATIONS[form]):
        pytest.skip(f"{name} takes neither milp nor miqp_exact")
    rec = run(inst, name, form, time_limit=60).record
    assert rec["status"] == "skipped", rec["message"]
    assert "before the model was built" in rec["message"] and rec["build_s"] == 0
