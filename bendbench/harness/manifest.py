"""A model collection's tables: ``manifest.csv`` (one row per model file, its columns declared
here) and ``collection.solu`` (MIPLIB's reference values); the bounded reader of the manifest
that the report and the site use.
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


def write_manifest(path: Path, rows: list[dict[str, Any]]) -> None:
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=list(MANIFEST_COLUMNS), lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({k: ("" if r.get(k) is None else r.get(k)) for k in MANIFEST_COLUMNS})
    write_text(path, buf.getvalue())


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
