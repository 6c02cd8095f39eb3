"""The vectorised builder builds the Pyomo path's models: same counts, objective, constraints."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pyomo.environ as pyo
import pytest

from bendbench.algorithms.polish import pixel_index
from bendbench.ground.colmap import map_path, point_from_blocks
from bendbench.ground.instance import Instance
from bendbench.ground.solution import Solution
from bendbench.instances import generate
from bendbench.models import get_formulation
from bendbench.models.arrays import build
from bendbench.models.arrays_point import tight_point
from bendbench.models.common import make
from bendbench.models.handover import to_highs, write
from bendbench.models.writer import model_stats, set_point
from conftest import random_point

CASES = [("milp", {"mccormick": "hull", "jump_bounds": "tight"}),
         ("milp", {"mccormick": "paper", "jump_bounds": "free", "strokes": "either"}),
         ("miqp_exact", {"jump_bounds": "tight"}),
         ("miqp_exact", {"mccormick": "paper", "strokes": "either"}),
         ("miqp_mccormick", {"mccormick": "hull", "jump_bounds": "tight"}),
         ("miqp_mccormick", {"mccormick": "paper", "strokes": "either"}),
         ("minlp_l1", {"jump_bounds": "tight"}),
         ("minlp_l1", {"strokes": "either", "fully_l1": True}),
         ("minlp_cubic", {"jump_bounds": "tight"}), ("minlp_cubic", {"strokes": "either"}),
         ("qp_polish", {}), ("qp_polish", {"strokes": "either"}),
         ("miqp_gauge", {}), ("miqp_gauge", {"strokes": "either", "upper_bound": 3.0})]


def instances() -> list[Instance]:
    none = np.zeros(0)
    no_strokes = Instance("no-strokes", 4, 3, np.ones((3, 4), bool), none.astype(int),
                          none.astype(int), none, none)  # a window far from every stroke
    return [generate("mixed", 7, seed=3), generate("arcs", 9, 6, seed=2, mask="blob"),
            no_strokes]


def columns_of(inst: Instance, model: object, m: pyo.ConcreteModel
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The Pyomo model's variable values, bounds and integrality laid out as the array
    model's columns."""
    pix = pixel_index(inst)
    ey, ex = np.nonzero(inst.right_edges)
    fy, fx = np.nonzero(inst.up_edges)
    edge = {("right", int(x), int(y)): k for k, (y, x) in enumerate(zip(ey, ex, strict=True))}
    edge.update({("up", int(x), int(y)): ey.size + k
                 for k, (y, x) in enumerate(zip(fy, fx, strict=True))})
    stroke = {(int(x), int(y)): k for k, (x, y) in enumerate(zip(inst.stroke_x, inst.stroke_y,
                                                                  strict=True))}
    if model.jump_edges is not None:  # the jump blocks over these edges only
        at = {int(e): k for k, e in enumerate(model.jump_edges)}
        jump = {e: at[k] for e, k in edge.items() if k in at}
    x = np.full(model.n_cols, np.nan)
    lb, ub = np.full(model.n_cols, np.nan), np.full(model.n_cols, np.nan)
    isint = np.zeros(model.n_cols, bool)
    for v in m.component_data_objects(pyo.Var):
        kind = v.parent_component().local_name
        idx = v.index()
        first, _ = model.blocks[kind]
        if kind in ("alpha", "beta", "psi"):
            k = pix[idx[1], idx[0]]
        elif kind in ("q", "y", "gamma"):
            k = stroke[idx]
        elif kind in ("p1", "p2", "z") and model.jump_edges is not None:
            k = jump[idx]
        else:
            k = edge[idx]
        x[first + k] = v.value
        lb[first + k] = -math.inf if v.lb is None else v.lb
        ub[first + k] = math.inf if v.ub is None else v.ub
        isint[first + k] = v.is_integer() or v.is_binary()
    return x, lb, ub, isint


@pytest.mark.parametrize("formulation,opts", CASES)
def test_same_model_as_pyomo(formulation: str, opts: dict, rng: np.random.Generator) -> None:
    for inst in instances():
        alpha, beta, pr, pu = random_point(inst, rng, p_range=2)
        sol = Solution(inst.name, alpha, beta, pr, pu)
        kw = {"solution": sol} if formulation == "qp_polish" else {}
        m = make(get_formulation(formulation), inst, opts, kw.get("solution"))
        a = build(inst, formulation, **opts, **kw)
        assert a.stats() == model_stats(m)
        if opts.get("jump_bounds") == "tight":
            pr, pu = np.clip(pr, 0, 1), np.clip(pu, 0, 1)  # inside p2 in {-1, 0}
        set_point(m, inst, alpha, beta, pr, pu)
        # move the auxiliaries off their tight values: constraints must agree there too
        for v in m.component_data_objects(pyo.Var):
            if v.parent_component().local_name in ("s", "t", "z", "gamma", "psi", "y"):
                v.set_value(v.value + float(rng.normal(0, 0.3)), skip_validation=True)
        x, lb, ub, isint = columns_of(inst, a, m)
        assert not np.isnan(x).any()
        np.testing.assert_array_equal(lb, a.lb)
        np.testing.assert_array_equal(ub, a.ub)
        np.testing.assert_array_equal(isint, a.integer)
        assert a.objective(x) == pytest.approx(pyo.value(m.obj), rel=1e-10, abs=1e-10)
        # every constraint block: the same multiset of slacks
        Ax = a.row_values(x)
        for name, (first, k) in a.row_blocks.items():
            con = getattr(m, name)
            body = np.array([pyo.value(c.body) for c in con.values()])
            lo = np.array([-math.inf if c.lower is None else pyo.value(c.lower)
                           for c in con.values()])
            hi = np.array([math.inf if c.upper is None else pyo.value(c.upper)
                           for c in con.values()])
            slack_p = np.sort(np.minimum(body - lo, hi - body))
            rows = slice(first, first + k)
            slack_a = np.sort(np.minimum(Ax[rows] - a.lo[rows], a.hi[rows] - Ax[rows]))
            np.testing.assert_allclose(slack_a, slack_p, rtol=1e-10, atol=1e-10)
        assert set(a.row_blocks) == {c.local_name for c in
                                     m.component_objects(pyo.Constraint, active=True)}
        if formulation != "qp_polish":
            set_point(m, inst, alpha, beta, pr, pu)
            x_tight, *_ = columns_of(inst, a, m)
            np.testing.assert_allclose(tight_point(inst, a, alpha, beta, pr, pu), x_tight,
                                       atol=1e-12)
        if a.gauge_free:  # the point of the tight columns, back in the box: the field
            x_tight = tight_point(inst, a, alpha, beta, pr, pu)
            a2, b2, pr2, pu2 = a.point(inst, x_tight)
            np.testing.assert_allclose(a2[inst.mask], alpha[inst.mask], atol=1e-12)
            np.testing.assert_allclose(b2[inst.mask], beta[inst.mask], atol=1e-12)
            np.testing.assert_array_equal(pr2, pr)
            np.testing.assert_array_equal(pu2, pu)
            continue
        alpha2, beta2, *_ = point_from_blocks(inst, a.blocks, x, (pr, pu))
        np.testing.assert_allclose(alpha2[inst.mask], alpha[inst.mask])


def test_highs_solves_the_array_milp_like_the_file(tmp_path: Path) -> None:
    inst = generate("mixed", 5, seed=1)
    a = build(inst, "milp", mccormick="hull", jump_bounds="tight")
    h = to_highs(a)
    h.setOptionValue("time_limit", 60.0)
    h.run()
    obj_arrays = h.getInfo().objective_function_value
    colmap = write(a, inst, "mps", tmp_path / "m.mps")
    assert colmap["order"] == "file column order" and (tmp_path / "m.map.json").exists()
    import highspy

    from bendbench.ground.stdio import silent_stdout

    with silent_stdout():
        h2 = highspy.Highs()
    h2.setOptionValue("output_flag", False)
    assert h2.readModel(str(tmp_path / "m.mps")) == highspy.HighsStatus.kOk
    h2.run()
    assert h2.getInfo().objective_function_value == pytest.approx(obj_arrays, rel=1e-6)
    m = make(get_formulation("milp"), inst, {"mccormick": "hull", "jump_bounds": "tight"})
    assert h2.getNumCol() == model_stats(m)["continuous"] + 2 * inst.n_edges


def test_cli_export_arrays_matches_pyomo_counts(tmp_path: Path,
                                                capsys: pytest.CaptureFixture[str]) -> None:
    from bendbench.cli import main

    inst = Path(__file__).resolve().parents[1] / "instances" / "library" / "arcs-8-s1.json"
    counts = []
    for builder in ("pyomo", "arrays"):
        out = tmp_path / f"{builder}.lp"
        assert main(["export", str(inst), "--formulation", "miqp_exact", "--jump-bounds",
                     "tight", "--format", "lp", "--builder", builder, "-o", str(out),
                     "--stats"]) == 0
        text = capsys.readouterr().out
        counts.append([ln for ln in text.splitlines()
                       if ln.startswith(("variables", "constraints", "nonzeros"))])
        assert out.exists() and map_path(out).exists()
    assert counts[0] == counts[1] and len(counts[0]) == 3
    for bad in (["--formulation", "minlp_cubic", "--format", "lp"],
                ["--formulation", "milp", "--format", "nl"]):
        assert main(["export", str(inst), *bad, "--builder", "arrays", "-o",
                     str(tmp_path / "bad.x")]) == 2
    assert not list(tmp_path.glob("bad*"))


@pytest.mark.parametrize("opts", [{"jump_bounds": "tight"},
                                  {"jump_bounds": "tight", "strokes": "either"}])
def test_scip_has_a_point_before_presolve_with_tight_jumps(opts: dict) -> None:
    """With tight jumps every column is bounded (the products' bounds implied by their
    McCormick rows are stated), so each square's epigraph gets a finite upper bound and SCIP's
    trivial heuristic finds a feasible point before presolving: a 64x64 SCIP cell otherwise spent
    its 10 s in presolve with no point (results/scip_input.md)."""
    pyscipopt = pytest.importorskip("pyscipopt")
    from bendbench.models.handover import to_scip

    inst = generate("spiral", 12, seed=1)
    model = build(inst, "miqp_exact", **opts)
    assert np.isfinite(model.lb).all() and np.isfinite(model.ub).all()
    sm = to_scip(model)
    assert all(e.getUbOriginal() < math.inf for e, _ in sm.epigraphs)
    m = sm.scip
    m.setParam("limits/solutions", 1)  # stop at the first point
    m.optimize()
    assert m.getStatus() == "sollimit" and m.getNNodes() == 0  # found before any node
    x = sm.values(m.getBestSol())
    assert np.all(x >= model.lb - 1e-9) and np.all(x <= model.ub + 1e-9)
    del pyscipopt
