"""A model collection's tables: ``manifest.csv`` (one row per model file, its columns declared
here) and ``collection.solu`` (MIPLIB's reference values); the bounded reader of the manifest
that the report and the site use; the collection's README (:func:`collection_readme`).
"""

from __future__ import annotations

import csv
import io
import os
from pathlib import Path
from typing import Any

from bendbench.ground.errors import FormatError
from bendbench.ground.jsonio import read_text, write_text

MANIFEST_COLUMNS = (
    "name", "instance", "instance_sha256", "family", "mask", "noise", "w_beta", "free_pixels",
    "formulation", "variant", "model_class", "convexity", "objective_energy",
    "exact_for_e_angle", "options", "format", "written", "reason", "file", "map_file",
    "sha256", "bytes", "continuous", "binary", "integer", "constraints", "nonzeros",
    "best_E_angle", "best_bound", "best_gap", "best_gap_kind", "status", "model_objective",
    "model_status", "model_bound", "sol_file")
#: The reference values file beside the manifest, MIPLIB's ``.solu`` (:func:`solu_lines`).
SOLU_FILE = "collection.solu"


def solu_lines(rows: list[dict[str, Any]]) -> list[str]:
    """MIPLIB's ``.solu`` lines of the models of ``rows`` (one per model name, whatever its
    formats): ``=opt= NAME VALUE`` when proven; ``=best= NAME VALUE`` when found, followed by
    ``=bestdual= NAME BOUND`` when a bound above 0 on that objective is proven; ``=unkn= NAME``
    when nothing is known. Values in full precision (``repr``)."""
    out, seen = [], set()
    for r in rows:
        if r["name"] in seen:
            continue
        seen.add(r["name"])
        st, v, d = r["model_status"], r["model_objective"], r.get("model_bound")
        if st == "opt":
            out.append(f"=opt=  {r['name']}  {v!r}")
            continue
        if st == "best":
            out.append(f"=best=  {r['name']}  {v!r}")
        if d is not None and d > 0:
            out.append(f"=bestdual=  {r['name']}  {d!r}")
        if st != "best" and not (d is not None and d > 0):
            out.append(f"=unkn=  {r['name']}")
    return out


def write_solu(path: Path, rows: list[dict[str, Any]]) -> None:
    write_text(path, "\n".join(solu_lines(rows)) + "\n")


def manifest_text(rows: list[dict[str, Any]]) -> str:
    """The text of ``manifest.csv`` holding ``rows`` (:data:`MANIFEST_COLUMNS`; None as an
    empty field)."""
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=list(MANIFEST_COLUMNS), lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({k: ("" if r.get(k) is None else r.get(k)) for k in MANIFEST_COLUMNS})
    return buf.getvalue()


def write_manifest(path: Path, rows: list[dict[str, Any]]) -> None:
    write_text(path, manifest_text(rows))


#: The longest field a manifest may hold (characters): Python's csv limit, said in one line.
MAX_MANIFEST_FIELD = 1 << 16


def read_manifest(path: str | os.PathLike[str]) -> list[dict[str, str]]:
    """The rows of a collection's ``manifest.csv`` (strings, as written): read through the
    bounded reader (UTF-8, a regular file); a field longer than MAX_MANIFEST_FIELD, a row
    with more or fewer fields than the header, or other columns than the manifest's are a
    FormatError naming the line."""
    text = read_text(path)
    reader = csv.DictReader(io.StringIO(text, newline=""))
    rows = []
    old = csv.field_size_limit(MAX_MANIFEST_FIELD)
    try:
        if reader.fieldnames is None or set(reader.fieldnames) != set(MANIFEST_COLUMNS):
            raise FormatError("not a bendbench collection manifest (columns differ)", None,
                              str(path))
        for row in reader:
            if None in row or None in row.values():
                more = "more" if None in row else "fewer"
                raise FormatError(f"line {reader.line_num} has {more} fields than the header",
                                  None, str(path))
            rows.append(row)
    except csv.Error as exc:
        raise FormatError(f"line {reader.line_num}: {str(exc)[:100]}", None,
                          str(path)) from None
    finally:
        csv.field_size_limit(old)
    return rows


#: The collection README's objective conventions, tolerances and how its .sol files load
#: (tests/test_collection_bench.py runs the recipe on every .sol).
CONVENTIONS = """\
Objectives. Every file minimises. A constant in a model's objective is, in its .lp file, a
column `ONE_VAR_CONSTANT` fixed at 1 by its bounds (Gurobi's LP reader takes a bare number
there for a column); in the .mps of the vectorised builder (the default export) minus the
objective row's RHS, the MPS convention HiGHS, SCIP, CPLEX, Gurobi, Xpress and COPT read; in
Pyomo's .mps the column `ONE_VAR_CONSTANT` fixed by a row of its own. Every column of an .mps
file is declared in its COLUMNS section (with an objective entry of 0 where it has no other).
The manifest's counts include these columns and rows: they are what HiGHS reads. SCIP adds
one column and one row of its own for a quadratic objective (`qmatrixvar` from .mps,
`quadobjvar` from .lp). An .nl file states the objective in MINLPLib's epigraph form: one
column `epi_k` per square with the row `term_k - epi_k <= 0`, and the linear objective over
them. A solver's point satisfies those
rows only to its feasibility tolerance (1e-6 per row for SCIP), so the objective it reports may
lie below `collection.solu`'s `=opt=` by up to that tolerance times the number of squares
(relative 3e-5 was seen): `bendbench import-solution` and `bendbench bench-collection` score a
point in the model's own objective, the squares at the point.

`=opt=` means a solver proved a bound within 1e-4 * max(1, |value|) of a point checked here;
`=best=` a checked point with no such proof, `=bestdual=` the greatest bound proved (never one
above a checked point: a bound above one is reported as a contradiction and not used). A point
found on one model counts for every model of the same instance and formulation whose file has
the same columns (variants that differ only in bounds or rows), checked and scored there.
`bench/answers.csv`, where bench-collection ran, lists every solve.

`models/NAME.EXT.sol` (where a point is known) is MIPLIB's format: `=obj= VALUE`, then one
`COLUMN VALUE` line per column of that file (an .nl file's in its column order, named as the
map names them; its epigraphs tight, so the file's objective there is VALUE). HiGHS reads it
as it is (`Highs.readSolution(path, 0)`). SCIP reads the .mps and .lp ones with
`readSolFile`, but then lacks the column it added; this loads any of them in pyscipopt:

```python
import sys

import pyscipopt

model, sol_file = sys.argv[1], sys.argv[2]   # a plain (not gzipped) model file and its .sol
lines = open(sol_file).read().splitlines()
objective = float(lines[0].split()[1])          # =obj= VALUE
values = dict((n, float(v)) for n, v in (line.split() for line in lines[1:]))
m = pyscipopt.Model()
m.hideOutput()
m.readProblem(model)
s = m.createSol()
if model.endswith(".nl"):  # SCIP names the K-th column xK, bK or iK: the K-th line's
    cols = [line.split()[0] for line in lines[1:]]
    named = {v.name: cols[int(v.name[1:])] for v in m.getVars() if v.name[1:].isdigit()}
else:
    named = {v.name: v.name for v in m.getVars() if v.name in values}
for v in m.getVars():
    if v.name in named:
        m.setSolVal(s, v, values[named[v.name]])
added = [v for v in m.getVars() if v.name not in named]  # qmatrixvar (.mps), quadobjvar (.lp)
if added:  # SCIP's own objective column: the objective less its linear part
    m.setSolVal(s, added[0], 0.0)
    m.setSolVal(s, added[0], objective - m.getSolObjVal(s))
print(f"objective {m.getSolObjVal(s)!r} (the .sol says {objective!r}); "
      f"feasible: {m.checkSol(s)}")
```
"""


def collection_readme(suite: str, formats: tuple[str, ...], gz: bool, which: str,
                      variant_tags: dict[str, dict[Any, str]]) -> str:
    """The README.md of a collection of ``suite`` (its ``which`` variants in ``formats``,
    gzipped when ``gz``; ``variant_tags``: each option value's tag in a model's name)."""
    ext = ".gz" if gz else ""
    tags = "\n".join(f"  - `{k}`: " + ", ".join(f"`{t}` = {str(v).lower()}"
                                               for v, t in vals.items())
                     for k, vals in variant_tags.items())
    return f"""# bendbench collection: suite `{suite}`

Cross-field models of "extrapolating curvature lines in rough concept sketches" (bendbench),
one model per instance, formulation and option set ({which} variants), as
{", ".join("." + f + ext for f in formats)}.

Every model has one name, `INSTANCE_FORMULATION_VARIANT`, unique and shell-safe (letters,
digits, `.`, `_`, `-`); its files are `models/NAME.EXT`. The variant is the short tags of the
model's options in their sorted order, joined by `-`:

{tags}
  - `upper_bound` (miqp_gauge): `ua` = auto (the jumps-0 polish's E_angle), `uX` = X

- `manifest.csv`: one row per (model, format): `name`; the instance with its `instance_sha256`
  (of its content), `family`, `mask`, `noise`, `w_beta`, `free_pixels`; `formulation`,
  `variant`, `model_class`, `convexity` (of the continuous relaxation), `objective_energy`
  (what the objective equals at a point with tight auxiliaries), `exact_for_e_angle` (whether
  this model's optimum is min E_angle: false for a relaxation, `strokes=either`, `qp_polish`),
  `options` (JSON); `written` false with the `reason` when the format cannot hold the model;
  `file`, `map_file`, `sha256` (of the file as stored), `bytes`; `continuous`, `binary`,
  `integer` variables, `constraints`, `nonzeros`; `best_E_angle`, `best_bound` (on min E_angle;
  0 at least: E_angle is a sum of squares), `best_gap` with `best_gap_kind` (relative, or
  absolute when the best is 0) and the instance's `status` (`certified`: a bound within 1e-4
  of the best E_angle; `open`) from bendbench's results at export time; `model_objective`,
  `model_status` and `model_bound`: the best known value of *this model's* objective (E_L1
  for `milp`, the relaxed objective for the paper's McCormick) with `opt` (proven), `best`
  (found) or `unknown`, and a proven bound on it when one is known.
- `collection.solu`: the same reference values, MIPLIB's way, one line per model name:
  `=opt= NAME VALUE`, `=best= NAME VALUE`, `=bestdual= NAME BOUND`, `=unkn= NAME`.
- `instances/INSTANCE.json`: the instances (`bendbench.instance/1`).
- `models/NAME.EXT{ext}` with `models/NAME.map.json` beside it: the model and the map of
  its columns to pixels and edges, one for all its formats (`bendbench.colmap/2`: each
  file's columns as runs of one kind over a bit mask of the grid, by the name rule
  `KIND_X_Y`, `KIND_EDGE_X_Y`); `qp_polish` models are written at greedy rounding's jumps
  (`models/NAME.jumps.json`).

{CONVENTIONS}
Solve a model anywhere, write its solution (MIPLIB-style `NAME VALUE` lines, HiGHS's solution
file, or AMPL's text `.sol` for `.nl`), then check, polish and record it with

    bendbench import-solution models/NAME.EXT{ext} SOLUTION --solver NAME -o polished.json

and `bendbench report` puts it in the tables.
"""
