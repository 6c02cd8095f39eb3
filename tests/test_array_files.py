"""The vectorised builder's .mps and .lp files (``minlp_l1``'s: HiGHS's linear rows with the
products p1 beta_i added, ``handover.with_products``; ``miqp_gauge``'s: its jumps on the cycle
edges only) state Pyomo's model: SCIP reads both writers' files into the same counts and
proves the same optimum, the array file's optimal point checks feasible in the model, and
the products are where the rows are."""

from __future__ import annotations

import gzip
import hashlib
from pathlib import Path

import numpy as np
import pytest
from scip_files import scip_solve

from bendbench.ground.colmap import read as read_map
from bendbench.ground.errors import FormatError
from bendbench.ground.stdio import silent_stdout
from bendbench.harness.feasibility import check_point, load_map
from bendbench.instances import generate
from bendbench.models import export as ex
from bendbench.models.arrays import build
from bendbench.models.common import FORMULATIONS, resolve_options
from bendbench.models.handover import (
    declare_columns,
    to_highs,
    undeclared_columns,
    with_products,
)
from bendbench.models.writer import CONSTANT_COLUMN

pyscipopt = pytest.importorskip("pyscipopt")

CASES = [("milp", {"mccormick": "hull", "jump_bounds": "tight"}),
         ("milp", {"strokes": "either"}),
         ("miqp_mccormick", {"mccormick": "hull"}),
         ("minlp_l1", {"jump_bounds": "tight"}),
         ("minlp_l1", {"strokes": "either", "fully_l1": True}),
         ("miqp_gauge", {}), ("miqp_gauge", {"upper_bound": 2.0})]
# (SCIP from the .lp or .mps of miqp_exact, and of miqp_gauge with strokes "either", on this
# 2x2 grid: no proof within 60 s from Pyomo's file; tests/test_nlfile.py covers them in .nl)


@pytest.mark.parametrize("name,opts", CASES)
@pytest.mark.parametrize("fmt", ["mps", "lp"])
def test_scip_reads_the_same_model_from_both_writers(name: str, opts: dict, fmt: str,
                                                     tmp_path: Path) -> None:
    inst = generate("mixed", 2, seed=3)
    got = []
    for builder in ("pyomo", "arrays"):
        path = tmp_path / f"{builder}.{fmt}"
        ex.export(inst, name, fmt, path, opts, None, builder=builder)
        m = pyscipopt.Model()
        m.hideOutput()
        m.readProblem(str(path))
        # an objective constant: a column fixed at 1 in both writers' .lp (in Pyomo's .mps
        # too, by a row of its own), minus the objective row's RHS in the arrays .mps
        constant = CONSTANT_COLUMN in path.read_text()
        counts = (m.getNVars() - constant, m.getNConss() - (constant and fmt == "mps"))
        status, obj, _, values = scip_solve(path, time_limit=60)
        assert status == "optimal", path
        got.append((counts, obj, values, path))
    (c0, o0, _, _), (c1, o1, v1, p1) = got
    assert c0 == c1
    assert o1 == pytest.approx(o0, rel=1e-6, abs=1e-6)
    chk = check_point(inst, load_map(p1), v1, None)
    assert chk.feasible, chk.summary()
    assert chk.own_objective == pytest.approx(o0, rel=1e-5, abs=1e-5)


def test_each_row_gets_its_own_products_in_both_formats(tmp_path: Path) -> None:
    """Every product of the array model appears once, in its row, with its coefficient: in a
    QCMATRIX section of the .mps as two halves, in the .lp row before its relation."""
    inst = generate("mixed", 3, seed=1)
    a = build(inst, "minlp_l1", jump_bounds="tight")
    assert a.products is not None
    r, ca, cb, v = a.products
    ex.export(inst, "minlp_l1", "mps", tmp_path / "m.mps", {"jump_bounds": "tight"}, None,
              builder="arrays")
    mps = (tmp_path / "m.mps").read_text()
    sections = mps.split("QCMATRIX")[1:]
    assert len(sections) == len(set(r.tolist()))
    seen = {}
    for sec in sections:
        lines = sec.strip().split("\n")
        row = lines[0].strip()
        entries = [ln.split() for ln in lines[1:] if ln.startswith("    ")]
        seen[row] = sorted((e[0], e[1], float(e[2])) for e in entries)
    for k in range(r.size):
        half = float(v[k]) / 2
        assert (f"c{ca[k]}", f"c{cb[k]}", half) in seen[f"r{r[k]}"]
        assert (f"c{cb[k]}", f"c{ca[k]}", half) in seen[f"r{r[k]}"]
    ex.export(inst, "minlp_l1", "lp", tmp_path / "m.lp", {"jump_bounds": "tight"}, None,
              builder="arrays")
    rows = {ln.split(":")[0].strip(): ln for ln in (tmp_path / "m.lp").read_text().split("\n")
            if ln.startswith(" r")}
    for k in range(r.size):
        line = rows[f"r{r[k]}"]
        quad = line[line.index("[") + 1:line.index("]")]
        assert f"{float(v[k]):+.17g} c{ca[k]} * c{cb[k]}" in quad
        assert line.index("]") < line.index(">=")
    assert sum("[" in ln for ln in rows.values()) == len(set(r.tolist()))


def test_a_row_that_is_not_where_highs_writes_it_is_refused() -> None:
    products = (np.array([0]), np.array([1]), np.array([2]), np.array([2.0]))
    text = "min\n obj: +1 c0\nst\n r1: +1 c0 >= +0\nbounds\nend\n"
    with pytest.raises(FormatError, match="r0"):
        with_products(text, "lp", products)
    with pytest.raises(FormatError, match="ENDATA"):
        with_products("NAME\nROWS\n", "mps", products)


@pytest.mark.parametrize("name", ["milp", "miqp_exact", "miqp_mccormick", "minlp_l1",
                                  "miqp_gauge"])
@pytest.mark.parametrize("strokes", ["first", "either"])
def test_the_columns_highs_leaves_out_of_an_mps_are_the_empty_ones(name: str, strokes: str,
                                                                   tmp_path: Path) -> None:
    """The writer declares the columns HiGHS's .mps leaves out from HiGHS's own matrix
    (``undeclared_columns``: no entry, no linear cost), without reading the file's COLUMNS
    section: they are the columns that section leaves out, and after declare_columns it
    states every column. miqp_exact's pixel angles are seen by the squares
    only, so there are some to declare."""
    inst = generate("mixed", 4, seed=3)
    m = build(inst, name, None, resolve_options(FORMULATIONS[name], {"strokes": strokes}))
    h = to_highs(m, linear_rows=True)
    path = tmp_path / "x.mps"
    with silent_stdout():
        h.writeModel(str(path))
    text = path.read_text()
    if m.products is not None:
        text = with_products(text, "mps", m.products)
    missing = undeclared_columns(h)
    assert missing.tolist() == [k for k in range(m.n_cols) if f"c{k}" not in _columns_of(text)]
    if name == "miqp_exact":
        assert missing.size > 0 and declare_columns(text, m.integer, missing) != text
    found = _columns_of(declare_columns(text, m.integer, missing))
    assert {f"c{k}" for k in range(m.n_cols)} <= found


def _columns_of(text: str) -> set[str]:
    """The column names an .mps file's COLUMNS section states (its first field, markers
    aside), read line by line up to the next section header."""
    lines = text.split("\n")
    start = lines.index("COLUMNS")
    end = next(i for i in range(start + 1, len(lines)) if lines[i][:1] not in (" ", ""))
    return {ln.split()[0] for ln in lines[start + 1:end] if ln.strip() and "MARKER" not in ln}


@pytest.mark.parametrize("builder", ["arrays", "pyomo"])
def test_a_file_written_gzipped_is_the_plain_file_compressed(builder: str,
                                                             tmp_path: Path) -> None:
    """Each format written gzipped (the vectorised builder's text compressed as it is
    written, Pyomo's file gzipped after) holds the bytes the plain write gives, leaves no
    plain or temporary file, and its sealed map names and hashes the .gz; one model written
    in every format, the .lp first, gives the files of a model built for each (the .mps
    reuses the model HiGHS holds after the .lp took its objective constant out)."""
    inst = generate("mixed", 3, seed=2)
    b = ex.build(inst, "miqp_exact", {}, None, builder)
    for fmt in ("lp", "mps", "nl"):
        plain, packed = tmp_path / "p" / f"m.{fmt}", tmp_path / "g" / f"m.{fmt}"
        plain.parent.mkdir(exist_ok=True)
        packed.parent.mkdir(exist_ok=True)
        ex.build(inst, "miqp_exact", {}, None, builder).write(fmt, plain)  # a model of its own
        colmap = b.write(fmt, packed, gzip_file=True)
        gz = packed.with_name(packed.name + ".gz")
        assert gzip.decompress(gz.read_bytes()) == plain.read_bytes(), fmt
        assert colmap["file"] == gz.name and colmap["compression"] == "gzip"
        assert colmap["sha256"] == hashlib.sha256(gz.read_bytes()).hexdigest()
        assert read_map(gz)["sha256"] == colmap["sha256"]
        if fmt == "lp":
            assert CONSTANT_COLUMN in plain.read_text()
    assert sorted(p.name for p in (tmp_path / "g").iterdir()) == [
        "m.lp.gz", "m.map.json", "m.mps.gz", "m.nl.gz"]
