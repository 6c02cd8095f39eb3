"""The vectorised builder's .nl files state Pyomo's model: two readers (SCIP, casadi's AMPL
reader) see the same counts, the same objective at a point and the same optimum in both
writers' files; the map's order takes each column back, and a tampered order is refused."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from scip_files import colmap, scip_solve

from bendbench.ground.colmap import column_names, map_path, point_from_blocks
from bendbench.ground.errors import FormatError
from bendbench.ground.instance import Instance
from bendbench.ground.solution import Solution
from bendbench.harness.feasibility import check_point, load_map, tight_epigraphs
from bendbench.instances import generate
from bendbench.models import export as ex
from bendbench.models.arrays import build
from bendbench.models.nlfile import layout, text
from conftest import random_point, reseal_map

CASES = [("milp", {"mccormick": "hull", "jump_bounds": "tight"}),
         ("milp", {"mccormick": "paper", "strokes": "either"}),
         ("miqp_exact", {"jump_bounds": "tight"}),
         ("miqp_exact", {"mccormick": "paper", "strokes": "either", "jump_bounds": "tight"}),
         ("qp_polish", {}), ("qp_polish", {"strokes": "either"}),
         ("miqp_mccormick", {"mccormick": "hull", "jump_bounds": "tight"}),
         ("miqp_mccormick", {"strokes": "either"}),
         ("minlp_l1", {"jump_bounds": "tight"}),
         ("minlp_l1", {"strokes": "either", "fully_l1": True}),
         ("minlp_cubic", {"jump_bounds": "tight"}), ("minlp_cubic", {"strokes": "either"}),
         ("miqp_gauge", {}), ("miqp_gauge", {"strokes": "either"})]
FORMS = ("objective", "epigraph")


def small() -> Instance:
    return generate("mixed", 3, seed=3)


def both(inst: Instance, name: str, opts: dict, form: str, tmp: Path,
         jumps: Solution | None = None) -> tuple[Path, Path]:
    """The model written by Pyomo's and by the vectorised writer, as .nl in ``form`` (a
    fixed-jump model at ``jumps``)."""
    out = []
    for builder in ("pyomo", "arrays"):
        path = tmp / f"{builder}.nl"
        ex.export(inst, name, "nl", path, opts, jumps, builder=builder, nl_form=form)
        out.append(path)
    return out[0], out[1]


def jumps_for(inst: Instance, name: str, rng: np.random.Generator) -> Solution | None:
    """A random point's jumps (and stroke choices) for a fixed-jump model, else None."""
    if name != "qp_polish":
        return None
    return Solution(inst.name, *random_point(inst, rng))


def file_values(inst: Instance, name: str, opts: dict, builder: str, form: str, path: Path,
                point: tuple, jumps: Solution | None) -> list[float]:
    """The file's columns in its order at ``point`` with every auxiliary (and epigraph)
    tight, as the map names them."""
    b = ex.build(inst, name, opts, jumps, builder)
    if builder == "pyomo" and form == "epigraph":
        from bendbench.models.writer import epigraph_form

        epigraph_form(b.model, True)
    _, values = b.values_at(point)
    return [float(values[n]) for n in column_names(colmap(path))]


@pytest.mark.parametrize("name,opts", CASES)
@pytest.mark.parametrize("form", FORMS)
def test_casadi_reads_the_same_model_from_both_writers(name: str, opts: dict, form: str,
                                                      tmp_path: Path,
                                                      rng: np.random.Generator) -> None:
    """casadi's AMPL reader: the same numbers of columns and rows, and at a random point laid
    out by each map the same objective and the same rows' slacks (g - lo, hi - g) as a
    multiset (a row may be stated either way round, its constant on either side)."""
    casadi = pytest.importorskip("casadi")
    inst = small()
    jumps = jumps_for(inst, name, rng)
    pyomo_nl, arrays_nl = both(inst, name, opts, form, tmp_path, jumps)
    point = random_point(inst, rng)
    seen = []
    for builder, path in (("pyomo", pyomo_nl), ("arrays", arrays_nl)):
        nl = casadi.NlpBuilder()
        nl.import_nl(str(path), {"verbose": False})
        x = casadi.vertcat(*nl.x)
        fg = casadi.Function("fg", [x], [nl.f, casadi.vertcat(*nl.g)])
        v = file_values(inst, name, opts, builder, form, path, point, jumps)
        f, g = fg(v)
        g = np.asarray(g, float).ravel()
        slack = np.sort(np.stack([g - np.asarray(nl.g_lb, float),
                                  np.asarray(nl.g_ub, float) - g], axis=1), axis=1)
        slack = slack[np.lexsort((slack[:, 1], np.round(slack[:, 0], 9)))]
        seen.append((len(nl.x), len(nl.g), float(f), slack))
    (n1, m1, f1, s1), (n2, m2, f2, s2) = seen
    assert (n1, m1) == (n2, m2)
    assert f2 == pytest.approx(f1, rel=1e-12, abs=1e-12)
    np.testing.assert_allclose(s2, s1, rtol=1e-9, atol=1e-9)


@pytest.mark.parametrize("name,opts", [CASES[k] for k in (0, 2, 4, 5, 6, 8, 12)])
@pytest.mark.parametrize("form", FORMS)
def test_scip_finds_the_same_optimum_in_both_writers_files(name: str, opts: dict, form: str,
                                                           tmp_path: Path,
                                                           rng: np.random.Generator) -> None:
    """SCIP reads both files into the same numbers of variables and constraints and proves
    the same optimum; the arrays file's optimal point, taken back through its map, is
    feasible and scores that optimum as the model's own objective."""
    inst = generate("mixed", 2, seed=3)
    jumps = jumps_for(inst, name, rng)
    pyomo_nl, arrays_nl = both(inst, name, opts, form, tmp_path, jumps)
    got = []
    for path in (pyomo_nl, arrays_nl):
        status, obj, dual, values = scip_solve(path, time_limit=60)
        assert status == "optimal", path
        got.append((obj, values))
    assert got[1][0] == pytest.approx(got[0][0], rel=1e-6, abs=1e-6)
    cm = load_map(arrays_nl)
    values = tight_epigraphs(inst, cm, got[1][1], jumps)
    chk = check_point(inst, cm, values, jumps)
    assert chk.feasible, chk.summary()
    assert chk.own_objective == pytest.approx(got[0][0], rel=1e-5, abs=1e-5)


@pytest.mark.parametrize("name,opts", CASES)
def test_the_maps_order_takes_every_column_back(name: str, opts: dict,
                                                rng: np.random.Generator) -> None:
    """The file's order is a permutation of the model's columns and its epigraphs in AMPL's
    groups: nonlinear in rows and objective, in rows only, in the objective only (each
    continuous, then integer), then linear continuous, binary, integer; runs of it give it
    back; the epigraph form has one column a square."""
    inst = generate("arcs", 6, 5, seed=2, mask="blob")
    model = build(inst, name, None, opts)
    for form in FORMS:
        lay = layout(model, form)
        N, K = model.n_cols, lay.epigraphs
        assert sorted(lay.order.tolist()) == list(range(N + K))
        assert np.array_equal(lay.order[lay.position], np.arange(N + K))
        runs = np.concatenate([np.arange(f, f + c) for f, c in lay.runs()])
        assert np.array_equal(runs, lay.order)
        integer = np.concatenate([model.integer, np.zeros(K, bool)])
        binary = integer & np.concatenate([(model.lb >= 0) & (model.ub <= 1), np.zeros(K, bool)])
        squared = np.zeros(N + K, bool)  # in a square or a polynomial block
        if model.squares is not None:
            R0, _, w = model.squares
            squared[R0[np.flatnonzero(w != 0)].indices] = True
        if model.polys is not None:
            cols = model.polys[2]
            squared[cols[cols >= 0]] = True
        in_rows = squared & (form == "epigraph")
        if model.products is not None:
            in_rows[model.products[1]] = in_rows[model.products[2]] = True
        in_obj = squared & (form == "objective")
        group = np.select([in_rows & in_obj, in_rows, in_obj, ~integer, binary],
                          [0 + integer, 2 + integer, 4 + integer, 6, 7], 8)[lay.order]
        assert np.all(np.diff(group) >= 0)
        terms = (int((model.squares[2] != 0).sum()) if model.squares is not None else 0) + (
            model.polys[3].size if model.polys is not None else 0)
        assert K == (terms if form == "epigraph" else 0)
    # the header's counts are the layout's
    body, lay = text(model, "epigraph")
    head = body.splitlines()
    assert head[1].split()[:2] == [str(model.n_cols + lay.epigraphs),
                                   str(model.A.shape[0] + lay.epigraphs)]


def test_a_point_read_back_from_an_nl_files_columns_is_the_point(tmp_path: Path,
                                                                rng: np.random.Generator
                                                                ) -> None:
    """Values by the map's names in the .nl file's order give back alpha, beta and the jumps
    of the point they were made from, and check_point scores it as the energy."""
    inst = small()
    path = tmp_path / "m.nl"
    ex.export(inst, "miqp_exact", "nl", path, {"jump_bounds": "tight"}, builder="arrays")
    b = ex.build(inst, "miqp_exact", {"jump_bounds": "tight"}, None, "arrays")
    point = random_point(inst, rng)
    objective, values = b.values_at(point)
    cm = load_map(path)
    chk = check_point(inst, cm, values)
    assert chk.feasible, chk.summary()
    assert chk.objective == pytest.approx(objective, rel=1e-12)
    assert chk.own_objective == pytest.approx(objective, rel=1e-12)
    a, bb, pr, pu = chk.point
    np.testing.assert_allclose(a[inst.mask], point[0][inst.mask])
    np.testing.assert_array_equal(pr, point[2])
    x = np.array([values[f"c{k}"] for k in range(b.model.n_cols)])
    np.testing.assert_array_equal(point_from_blocks(inst, b.model.blocks, x)[3], point[3])


@pytest.mark.parametrize("sequence", [[[0, 5]], [[0, 3], [0, 3]], "x", [[1, 10 ** 6]]])
def test_a_tampered_order_is_refused(sequence: object, tmp_path: Path) -> None:
    """A map whose ``sequence`` takes a column twice, never, or is no list of runs (resealed,
    so that only the check can catch it) is one FormatError."""
    inst = small()
    path = tmp_path / "m.nl"
    ex.export(inst, "qp_polish", "nl", path, solution=jumps_for(inst, "qp_polish",
                                                                np.random.default_rng(1)),
              builder="arrays")
    reseal_map(path, sequence=sequence)
    with pytest.raises(FormatError, match="sequence"):
        load_map(path)


def test_an_order_of_another_model_is_refused(tmp_path: Path) -> None:
    """A valid permutation that is not the file's (two runs swapped, resealed) is caught when
    the point is checked against the model rebuilt from the map."""
    inst = small()
    path = tmp_path / "m.nl"
    ex.export(inst, "milp", "nl", path, builder="arrays")
    seq = json.loads(map_path(path).read_text())["files"]["nl"]["sequence"]
    assert len(seq) > 1
    reseal_map(path, sequence=[seq[1], seq[0], *seq[2:]])
    cm = load_map(path)
    values = {n: 0.0 for n in column_names(cm)}
    with pytest.raises(FormatError, match="order"):
        check_point(inst, cm, values)


def test_a_block_map_stating_more_columns_than_its_grid_holds_is_refused(tmp_path: Path
                                                                         ) -> None:
    """Blocks whose counts add up past any model of the grid (resealed) are refused before
    anything lists their columns: a few bytes of map never become millions of names."""
    inst = small()
    path = tmp_path / "m.mps"
    ex.export(inst, "milp", "mps", path, builder="arrays")
    blocks = json.loads(map_path(path).read_text())["files"]["mps"]["blocks"]
    reseal_map(path, blocks=[*blocks, {"kind": "alpha", "first": 0, "count": 10 ** 7,
                                       "over": "pixels"}])
    with pytest.raises(FormatError, match="more than a model"):
        load_map(path)
