"""Export: refusals, determinism, column maps, real readers (HiGHS, SCIP), global optima."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pyomo.environ as pyo
import pytest
from scip_files import colmap, epigraph_rows, scip_solve

from bendbench.ground.colmap import FILE_FORMATS
from bendbench.ground.errors import FormatError
from bendbench.ground.gauge import forest
from bendbench.ground.instance import Instance
from bendbench.ground.solution import Solution
from bendbench.models import FORMULATIONS, build
from bendbench.models.common import Grid
from bendbench.models.export import export
from bendbench.models.writer import refusal
from conftest import brute_force_once, map_view, run_main, tiny

pytest.importorskip("pyscipopt")

#: SCIP's feasibility tolerance, the slack of its epigraph objective (scip_files.scip_solve).
FEASTOL = 1e-6

WRITABLE = [(f, fmt) for f in FORMULATIONS for fmt in FILE_FORMATS
            if refusal(FORMULATIONS[f], fmt) is None]
# Formulations HiGHS can hold: no quadratic constraints, no cubic terms.
HIGHS_HOLDS = {"milp", "miqp_mccormick", "miqp_exact", "qp_polish"}
HIGHS_SOLVES = {"milp", "qp_polish"}  # MILP and convex QP (no MIQP)


def small() -> Instance:
    mask = np.ones((3, 3), bool)
    mask[2, 2] = False
    return tiny(3, 3, [(0, 0, 0.3, 1.0), (1, 1, 2.2, 0.5), (2, 0, -0.6, 2.0)], mask=mask,
                name="small")




@pytest.mark.parametrize("fmt", ["mps", "lp"])
def test_cubic_refused_in_mps_and_lp(fmt: str, tmp_path: Path) -> None:
    small().write(tmp_path / "i.json")
    out = tmp_path / f"m.{fmt}"
    res = run_main("export", str(tmp_path / "i.json"), "--formulation", "minlp_cubic",
                  "--format", fmt, "-o", str(out))
    assert res.returncode == 2 and "Traceback" not in res.stderr
    line, = res.stderr.strip().splitlines()
    assert "minlp_cubic" in line and f".{fmt}" in line and "trilinear" in line
    assert os.listdir(tmp_path) == ["i.json"]


def test_unknown_formulation_and_wrong_option_are_status_2(tmp_path: Path) -> None:
    small().write(tmp_path / "i.json")
    res = run_main("export", str(tmp_path / "i.json"), "--formulation", "mip", "--format", "lp",
                  "-o", str(tmp_path / "m.lp"))
    assert res.returncode == 2 and "unknown formulation 'mip'" in res.stderr
    res = run_main("export", str(tmp_path / "i.json"), "--formulation", "qp_polish",
                  "--mccormick", "hull", "--format", "lp", "-o", str(tmp_path / "m.lp"))
    assert res.returncode == 2 and "qp_polish has no option 'mccormick'" in res.stderr
    assert os.listdir(tmp_path) == ["i.json"]


def test_failed_write_leaves_no_file(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    def broken(self: pyo.ConcreteModel, filename: str, **kw: object) -> None:
        Path(filename).write_text("\\* half a model")
        raise RuntimeError("writer crashed")

    monkeypatch.setattr(pyo.ConcreteModel, "write", broken)
    with pytest.raises(RuntimeError):
        export(small(), "milp", "lp", tmp_path / "m.lp")
    assert os.listdir(tmp_path) == []


@pytest.mark.parametrize("name,fmt", WRITABLE)
def test_export_is_deterministic_and_mapped(name: str, fmt: str, tmp_path: Path) -> None:
    inst = small()
    a, b = tmp_path / f"a.{fmt}", tmp_path / f"b.{fmt}"
    export(inst, name, fmt, a)
    export(inst, name, fmt, b)
    assert a.read_bytes() == b.read_bytes()
    ma, mb = colmap(a), colmap(b)
    assert ma.pop("file") == a.name and mb.pop("file") == b.name
    # the map's own digest covers its file's name: the rest is equal
    assert ma.pop("map_sha256") != mb.pop("map_sha256") and ma == mb
    cols = ma["columns"]
    kinds = {c["kind"] for c in cols}
    assert {"alpha", "beta"} <= kinds
    alpha = [c for c in cols if c["kind"] == "alpha"]
    assert sorted((c["x"], c["y"]) for c in alpha) == sorted(
        (int(x), int(y)) for y, x in np.argwhere(inst.mask))
    if fmt == "lp":
        text = a.read_text()
        assert " ^ 2" not in text
        assert all(c["name"] in text for c in cols)
    if name != "qp_polish":
        p1 = {(c["edge"], c["x"], c["y"]) for c in cols if c["kind"] == "p1"}
        edges = Grid.of(inst).edges
        if FORMULATIONS[name].gauge_free:  # jumps only off the forest (tree edges p = 0)
            tree = forest(inst).tree
            assert p1 == {e for k, e in enumerate(edges) if not tree[k]}
        else:
            assert p1 == set(edges) and ("right", 0, 0) in p1


def test_export_stats_cli(tmp_path: Path) -> None:
    small().write(tmp_path / "i.json")
    res = run_main("export", str(tmp_path / "i.json"), "--formulation", "milp", "--jump-bounds",
                  "tight", "--format", "mps", "-o", str(tmp_path / "m.mps"), "--stats")
    assert res.returncode == 0, res.stderr
    inst = small()
    e, n, s = inst.n_edges, inst.n_free, inst.n_strokes
    # milp: alpha, beta, psi per pixel; s, t, z per edge; gamma per stroke; p1, p2 per edge.
    assert f"continuous {3 * n + 3 * e + s}, binary {e}, integer {e}" in res.stdout
    # (14), (15), (16), (17), (26)-(29), tight per edge; (22), (23) per stroke; (24), (25)
    assert f"constraints  {9 * e + 2 * s + 2 * n}" in res.stdout
    assert "build_s" in res.stdout and "write_s" in res.stdout


def highs_solve(path: Path) -> tuple[str, float]:
    import highspy

    h = highspy.Highs()
    h.setOptionValue("output_flag", False)
    assert h.readModel(str(path)) == highspy.HighsStatus.kOk
    h.setOptionValue("mip_rel_gap", 0.0)
    h.setOptionValue("time_limit", 60.0)
    h.run()
    return h.modelStatusToString(h.getModelStatus()), h.getInfo().objective_function_value


def in_memory_objective(name: str, inst: Instance, path: Path, values: dict[str, float],
                        **opts: object) -> float:
    """The Pyomo model's objective at a file solution, mapped back through the column map."""
    m = build(name, inst, **opts)
    by_label = {}
    from bendbench.models.writer import label

    for v in m.component_data_objects(pyo.Var):
        by_label[label(v)] = v
    for c in colmap(path)["columns"]:
        if c["kind"] not in ("constant", "epi"):  # epi: an .nl file's epigraph columns
            by_label[c["name"]].set_value(values[c["name"]], skip_validation=True)
    return pyo.value(m.obj)


@pytest.mark.parametrize("fmt", ["mps", "lp"])
@pytest.mark.parametrize("name", sorted(HIGHS_HOLDS))
def test_highs_reads_and_agrees(name: str, fmt: str, tmp_path: Path) -> None:
    import highspy

    inst = small()
    path = tmp_path / f"m.{fmt}"
    export(inst, name, fmt, path, {"jump_bounds": "tight"} if name != "qp_polish" else {})
    h = highspy.Highs()
    h.setOptionValue("output_flag", False)
    assert h.readModel(str(path)) == highspy.HighsStatus.kOk
    lp = h.getLp()
    assert lp.num_col_ == len(colmap(path)["columns"])
    if name not in HIGHS_SOLVES:
        return
    status, obj = highs_solve(path)
    assert status == "Optimal"
    s_status, s_obj, _, values = scip_solve(path)
    assert s_status == "optimal"
    assert obj == pytest.approx(s_obj, rel=1e-6)
    mem = in_memory_objective(name, inst, path, values,
                              **({"jump_bounds": "tight"} if name != "qp_polish" else {}))
    assert mem == pytest.approx(s_obj, rel=1e-6, abs=FEASTOL)


def test_qp_polish_file_optimum_is_the_polish_optimum(tmp_path: Path) -> None:
    from bendbench.algorithms.polish import polish_exact

    inst = small()
    rng = np.random.default_rng(3)
    pr = np.where(inst.right_edges, rng.integers(-1, 2, (3, 2)), 0)
    pu = np.where(inst.up_edges, rng.integers(-1, 2, (2, 3)), 0)
    alpha, beta, e = polish_exact(inst, pr, pu)
    export(inst, "qp_polish", "mps", tmp_path / "q.mps",
           solution=Solution(inst.name, alpha, beta, pr, pu))
    status, obj = highs_solve(tmp_path / "q.mps")
    assert status == "Optimal" and obj == pytest.approx(e, rel=1e-7)


SCIP_CASES = [  # (formulation, options) whose 3x3 files SCIP solves within seconds
    ("milp", {"jump_bounds": "tight", "mccormick": "hull"}),
    ("milp", {"jump_bounds": "tight", "mccormick": "paper"}),
    ("qp_polish", {}),
]


@pytest.mark.parametrize("name,opts", SCIP_CASES)
def test_scip_reads_all_formats_and_agrees(name: str, opts: dict, tmp_path: Path) -> None:
    inst = small()
    objs = []
    for fmt in FILE_FORMATS:
        path = tmp_path / f"m.{fmt}"
        export(inst, name, fmt, path, opts)
        status, obj, _, values = scip_solve(path)
        assert status == "optimal", fmt
        mem = in_memory_objective(name, inst, path, values, **opts)
        assert mem == pytest.approx(obj, rel=1e-6, abs=FEASTOL * epigraph_rows(path))
        objs.append(obj)
    rows = epigraph_rows(tmp_path / "m.nl")
    assert max(objs) - min(objs) <= 1e-6 * max(1.0, abs(objs[0])) + FEASTOL * rows


def two_by_two() -> Instance:
    return tiny(2, 2, [(0, 0, 0.4, 1.0), (1, 1, 2.2, 1.0)], name="two")


#: The cases SCIP needs 30-135 s for on a 2-core machine (the expanded quadratics of .lp and
#: .mps, the cubic .nl): slow, out of make test's 10 minutes.
SLOW_READS = {("miqp_exact", "lp"), ("miqp_exact", "mps"), ("minlp_cubic", "nl")}


@pytest.mark.parametrize("name,fmt", [pytest.param(n, f, marks=pytest.mark.slow)
                                      if (n, f) in SLOW_READS else (n, f)
                                      for n, f in WRITABLE
                                      if n in ("minlp_l1", "miqp_mccormick", "miqp_exact",
                                               "minlp_cubic")])
def test_scip_reads_every_file_of_the_nonlinear_formulations(name: str, fmt: str,
                                                             tmp_path: Path) -> None:
    inst = two_by_two()
    path = tmp_path / f"m.{fmt}"
    export(inst, name, fmt, path, {"jump_bounds": "tight"})
    # SCIP needs 13-50 s on the expanded .lp/.mps quadratics (README); a loaded machine more.
    status, obj, _, values = scip_solve(path, time_limit=300, gap=1e-6)
    assert status == "optimal"
    mem = in_memory_objective(name, inst, path, values, jump_bounds="tight")
    assert mem == pytest.approx(obj, rel=1e-6, abs=FEASTOL * epigraph_rows(path))


def point_of(inst: Instance, path: Path, values: dict[str, float]
             ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """alpha, beta (clipped to the box) and the rounded jumps of a file solution."""
    H, W = inst.height, inst.width
    alpha, beta = np.full((H, W), np.nan), np.full((H, W), np.nan)
    pr, pu = np.zeros((H, W - 1), int), np.zeros((H - 1, W), int)
    for c in colmap(path)["columns"]:
        v = values.get(c["name"])
        if c["kind"] == "alpha":
            alpha[c["y"], c["x"]] = min(max(v, 0.0), np.pi / 2)
        elif c["kind"] == "beta":
            beta[c["y"], c["x"]] = min(max(v, -np.pi / 4), np.pi / 4)
        elif c["kind"] in ("p1", "p2"):
            arr = pr if c["edge"] == "right" else pu
            arr[c["y"], c["x"]] += round(v) * (1 if c["kind"] == "p1" else 2)
    return alpha, beta, pr, pu


GLOBAL_VARIANTS = [("minlp_cubic", "tight"), ("minlp_cubic", "free"), ("miqp_exact", "tight"),
                   ("miqp_exact", "free")]


def check_global_optimum(inst: Instance, name: str, jb: str, tmp_path: Path,
                         time_limit: float, gap: float = 1e-7,
                         may_fall_short: str | None = None) -> None:
    """SCIP's optimum of ``name`` with jump bounds ``jb`` (from .nl) equals the brute-force
    minimum of E_angle, and so does the energy code at SCIP's point; SCIP proves it to
    relative ``gap`` and its bound is valid. With ``may_fall_short`` (the measured reason), a
    run that stops short of a proof is an expected failure, but only after its bound and its
    point were found valid: a bound above the optimum, or a point below it, still fails."""
    from bendbench.ground.energy import energy

    best = brute_force_once(inst)
    assert best.assignments == 3 ** inst.n_edges
    path = tmp_path / f"{name}-{jb}.nl"
    export(inst, name, "nl", path, {"jump_bounds": jb})
    status, obj, bound, values = scip_solve(path, time_limit=time_limit, gap=gap)
    assert bound <= best.energy + FEASTOL
    if values:
        e = energy(inst, *point_of(inst, path, values)).E_angle
        assert e >= best.energy - 1e-9, (name, jb, e, best.energy)
    if may_fall_short and status != "optimal":
        pytest.xfail(may_fall_short)
    assert status == "optimal", (name, jb, status, obj, bound, best.energy)
    # each epigraph row of the .nl (one per square) may sit SCIP's feasibility tolerance
    # below its term, and the objective with it
    rows = epigraph_rows(path)
    assert obj == pytest.approx(best.energy, rel=1e-6, abs=FEASTOL * rows), (name, jb)
    e = energy(inst, *point_of(inst, path, values)).E_angle
    assert best.energy - 1e-9 <= e <= best.energy * (1 + 1e-6) + FEASTOL * rows, (name, jb)


# SCIP on the cubic MINLP takes 35-55 s here even at 2x2: slow (make test-slow); the exact MIQP
# runs in the default tests.
@pytest.mark.parametrize("name,jb", [pytest.param(n, j, marks=pytest.mark.slow)
                                     if n == "minlp_cubic" else (n, j)
                                     for n, j in GLOBAL_VARIANTS])
def test_global_optima_agree_2x2(name: str, jb: str, tmp_path: Path) -> None:
    check_global_optimum(two_by_two(), name, jb, tmp_path, 120)


def masked_instances() -> list[Instance]:
    l_shape = np.array([[1, 1, 1], [1, 0, 0]], bool)
    ring = np.array([[1, 1, 1], [1, 0, 1], [1, 1, 1]], bool)
    return [
        tiny(3, 2, [(0, 0, 0.1, 1.0), (2, 1, 1.9, 1.0), (1, 0, -0.5, 0.5)], name="2x3"),
        tiny(3, 2, [(0, 1, 2.0, 1.0), (2, 0, 0.2, 1.0)], mask=l_shape, name="L"),
        tiny(3, 3, [(0, 0, 0.3, 1.0), (2, 2, 1.2, 1.0), (2, 0, 2.3, 1.0)], mask=ring,
             name="ring"),
    ]


# Measured with SCIP 10 (pyscipopt 6.3), 900 s limit, gap 1e-4: on these cases SCIP's
# minlp_cubic neither found the optimum nor closed its bound: 2x3, free jumps: incumbent
# 0.11249 against the brute-force 0.10734, dual bound -38.6; ring, tight: 0.51347 against
# 0.50473, dual -11.8; ring, free: 1.16350 against 0.50473, dual -84.1. The 2x3 with tight
# jumps took 540 s. miqp_exact, the same optimum as a convex MIQP, is proven in under 5 s.
CUBIC_OUT_OF_REACH = {("2x3", "minlp_cubic", "free"), ("ring", "minlp_cubic", "tight"),
                      ("ring", "minlp_cubic", "free")}


def _global_cases() -> list[Any]:
    """Every masked instance and variant; the cubic MINLP's are slow (minutes each: the
    default run keeps the exact MIQP's, proven in under 5 s each, so CI runs them)."""
    cases = []
    for idx, inst in enumerate(masked_instances()):
        for name, jb in GLOBAL_VARIANTS:
            marks = [pytest.mark.slow] if name == "minlp_cubic" else []
            cases.append(pytest.param(idx, name, jb, id=f"{inst.name}-{name}-{jb}",
                                      marks=marks))
    return cases


@pytest.mark.parametrize("idx,name,jb", _global_cases())
def test_global_optima_agree_up_to_8_edges(idx: int, name: str, jb: str,
                                           tmp_path: Path) -> None:
    inst = masked_instances()[idx]
    assert inst.n_edges <= 8
    out_of_reach = (inst.name, name, jb) in CUBIC_OUT_OF_REACH
    # Proven to gap 1e-4 (the 2x3 cubic with tight jumps took 540 s); the cases known to be
    # out of reach still run, for 300 s: a valid bound and point, then an expected failure to
    # prove (a better SCIP passes them outright).
    check_global_optimum(inst, name, jb, tmp_path, 300 if out_of_reach else 900, gap=1e-4,
                         may_fall_short="SCIP does not solve minlp_cubic here within 900 s "
                         "(measured, see CUBIC_OUT_OF_REACH)" if out_of_reach else None)


def test_export_map_is_json_with_meta(tmp_path: Path) -> None:
    export(small(), "miqp_exact", "nl", tmp_path / "m.nl", {"strokes": "either"})
    m = json.loads((tmp_path / "m.map.json").read_text())
    assert m["format"] == "bendbench.colmap/2" and m["formulation"] == "miqp_exact"
    assert m["options"]["strokes"] == "either" and m["instance"] == "small"
    assert list(m["files"]) == ["nl"] and m["files"]["nl"]["file"] == "m.nl"
    assert {"q", "y"} <= {c["kind"] for c in map_view(tmp_path / "m.nl")["columns"]}
    assert sorted(os.listdir(tmp_path)) == ["m.map.json", "m.nl"]


def test_solution_only_for_qp_polish(tmp_path: Path) -> None:
    inst = small()
    sol = Solution(inst.name, np.zeros((3, 3)), np.zeros((3, 3)), np.zeros((3, 2), int),
                   np.zeros((2, 3), int))
    with pytest.raises(FormatError, match="only qp_polish"):
        export(inst, "milp", "lp", tmp_path / "m.lp", solution=sol)


@pytest.mark.parametrize("fmt", [f if f == "nl" else pytest.param(f, marks=pytest.mark.slow)
                                 for f in FILE_FORMATS])
def test_same_call_same_bytes_across_processes(fmt: str, tmp_path: Path) -> None:
    small().write(tmp_path / "i.json")
    outs = []
    for seed in ("1", "2"):
        out = tmp_path / f"m{seed}.{fmt}"
        res = subprocess.run([sys.executable, "-m", "bendbench", "export", str(tmp_path / "i.json"),
                              "--formulation", "miqp_mccormick", "--strokes", "either",
                              "--format", fmt, "-o", str(out)], capture_output=True, text=True,
                             timeout=300, env={**os.environ, "PYTHONHASHSEED": seed})
        assert res.returncode == 0, res.stderr
        outs.append((out.read_bytes(), colmap(out)["columns"]))
    assert outs[0] == outs[1]


@pytest.mark.parametrize("name", [n for n, f in WRITABLE if f == "nl"])
def test_nl_files_carry_no_labels_and_casadi_reads_them(name: str, tmp_path: Path) -> None:
    path = tmp_path / "m.nl"
    export(small(), name, "nl", path, {})
    text = path.read_text()
    # labels put AMPL comments ("#x[1]") after the ten header lines, which casadi rejects
    assert not any("#" in line for line in text.splitlines()[10:])
    n_cols = int(text.splitlines()[1].split()[0])
    assert len(colmap(path)["columns"]) == n_cols
    casadi = pytest.importorskip("casadi")
    nl = casadi.NlpBuilder()
    nl.import_nl(str(path), {"verbose": False})
    assert len(nl.x) == n_cols


@pytest.mark.parametrize("name", sorted(n for n in FORMULATIONS if not FORMULATIONS[n].fixed_jumps))
def test_nl_epigraph_form_states_the_same_model(name: str, tmp_path: Path) -> None:
    """The .nl file's epigraph form: at a random integer point with tight auxiliaries, every
    epigraph row holds with equality and the linear objective equals the model's own (so the
    minimum is the same: each epi_k only bounds its term from above, with coefficient > 0);
    the file's columns are the model's plus one ``epi`` per nonlinear term, and the map says
    so."""
    from bendbench.models.writer import active_objective, epigraph_form, set_point

    inst = small()
    rng = np.random.default_rng(7)
    H, W = inst.height, inst.width
    point = (rng.uniform(0, np.pi / 2, (H, W)), rng.uniform(-np.pi / 4, np.pi / 4, (H, W)),
             rng.integers(-1, 1, (H, W - 1)), rng.integers(-1, 1, (H - 1, W)))
    m = build(name, inst)
    set_point(m, inst, *point)
    own = pyo.value(m.obj)
    path = tmp_path / "m.nl"
    export(inst, name, "nl", path)
    cmap = colmap(path)
    assert cmap["objective_form"] == "epigraph"
    epigraph_form(m, True)
    set_point(m, inst, *point)
    assert pyo.value(active_objective(m).expr) == pytest.approx(own, rel=1e-12, abs=1e-12)
    for k in m.EPI:
        assert pyo.value(m.epidef[k].body) == pytest.approx(0.0, abs=1e-12)
    assert sum(c["kind"] == "epi" for c in cmap["columns"]) == len(m.EPI)
    assert (len(m.EPI) == 0) == (FORMULATIONS[name].model_class.value == "MILP")
    epigraph_form(m, False)  # back to its own objective, as the .lp writer wants it
    assert m.obj.active and not m.epi_obj.active and not m.epidef.active


def _mps_sections(path: Path) -> dict[str, set[str]]:
    """The column names each section of a free MPS file names (COLUMNS, BOUNDS, QUADOBJ,
    QMATRIX, QCMATRIX)."""
    out: dict[str, set[str]] = {}
    section = None
    for line in path.read_text().splitlines():
        if not line.strip() or line.startswith("*"):
            continue
        if not line[0].isspace():
            section = line.split()[0]
            out.setdefault(section, set())
            continue
        tok = line.split()
        if section == "COLUMNS" and "'MARKER'" not in tok:
            out[section].add(tok[0])
        elif section == "BOUNDS" and len(tok) >= 3:
            out[section].add(tok[2])
        elif section in ("QUADOBJ", "QMATRIX", "QCMATRIX") and len(tok) == 3:
            out[section] |= {tok[0], tok[1]}
    return out


@pytest.mark.parametrize("name", [f for f in FORMULATIONS
                                  if refusal(FORMULATIONS[f], "mps") is None])
def test_every_mps_column_is_declared_in_its_columns_section(name: str, tmp_path: Path
                                                              ) -> None:
    """The MPS format declares every column in COLUMNS before BOUNDS or a quadratic section
    names it (Pyomo leaves out a column in no row and without a linear objective coefficient;
    Gurobi then refuses the file): every variant, and Gurobi reads each file where it is
    installed."""
    from bendbench.harness.collection import variants

    inst = small()
    sol = None
    if FORMULATIONS[name].fixed_jumps:
        from bendbench.algorithms.greedy import greedy

        a, b, pr, pu, _ = greedy(inst)
        sol = Solution(inst.name, a, b, pr, pu, solver="greedy")
    for k, opts in enumerate(variants(name)):
        out = tmp_path / f"m{k}.mps"
        export(inst, name, "mps", out, options=opts, solution=sol)
        sections = _mps_sections(out)
        used = set().union(*(v for s, v in sections.items() if s != "COLUMNS"))
        assert used <= sections["COLUMNS"], (opts, sorted(used - sections["COLUMNS"])[:5])
        try:
            import gurobipy as gp
        except ImportError:
            continue
        env = gp.Env(empty=True)
        env.setParam("OutputFlag", 0)
        env.start()
        try:
            m = gp.read(str(out), env)
            assert m.NumVars == len(sections["COLUMNS"]), opts
        finally:
            env.dispose()
