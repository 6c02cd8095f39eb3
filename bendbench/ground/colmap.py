"""Column maps (``bendbench.colmap/2``): the file beside a written model that says which grid
quantity each column of its files is, one map per model shared by its formats.

One module writes, seals, reads, checks and maps back every column map, whoever wrote the model
(the Pyomo writer in :mod:`bendbench.models.common`, the vectorised builder's HiGHS writer in
:mod:`bendbench.models.handover`, which may gzip a file as it writes it, and the collection
export, which gzips Pyomo's after).

A model ``NAME`` written as ``NAME.mps``, ``NAME.lp`` and ``NAME.nl`` (each maybe gzipped) has
one map, ``NAME.map.json`` (:func:`map_path`): the model's own fields (instance, formulation,
options, grid size, instance file, writers' versions) once, and under ``files`` one entry per
format with what belongs to that file (its name, sha256, compression, column order, objective
form, builder, counts, and its columns). Writing one format keeps the others' entries when
the model's fields are the same, and starts the map again when they are not.

Two layouts of a file's columns:

- named columns (Pyomo's files): ``columns`` holds runs (:mod:`bendbench.ground.colruns`) from
  which every column's name, kind, pixel or edge follows, in the file's column order for .nl
  (``order: "file column order"``), by name otherwise;
- blocks (the vectorised builder's files): ``blocks`` lists ``{kind, first, count, over}``;
  column k is ``c{k}`` and the order is the file's.

:func:`read` gives the entry of one file with the model's fields, its columns as a list of
``{name, kind[, edge], x, y}``. A map is sealed: ``writer`` states the writers' versions,
``map_sha256`` the sha256 of its own canonical JSON without that field, so an edited map is
refused by :func:`read`.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
from collections.abc import Mapping
from importlib.metadata import version as package_version
from pathlib import Path
from typing import Any

import numpy as np

from .colruns import decode, encode
from .errors import FormatError
from .gauge import gauge_to_box
from .instance import MAX_CELLS, MAX_SIDE, Instance, read_instance
from .jsonio import gunzipped, is_int, load_json, read_bytes, sha256_of, write_json
from .names import inside

FORMAT = "bendbench.colmap/2"
#: The model file formats a map can describe.
FILE_FORMATS = ("nl", "mps", "lp")
#: ``objective_form`` of a map: the model's own objective, or MINLPLib's epigraph form.
OBJECTIVE_FORMS = ("objective", "epigraph")
#: ``order`` of a map: values by position (.nl, the builder's files) or by name.
BY_POSITION = "file column order"
BY_NAME = "names as in the file"
#: The longest column name a map may state.
MAX_NAME = 256
#: The fields of a map that belong to one of its model's files (the others are the model's).
FILE_FIELDS = ("file", "file_format", "sha256", "compression", "order", "objective_form",
               "builder", "counts", "columns", "blocks", "sequence")
#: More columns per grid cell than any model has (at most 3 a pixel, 10 an edge with two edges
#: a pixel, 3 a stroke pixel and an epigraph a square: under 30), so a block map that states
#: more is refused before its columns are listed.
MAX_COLUMNS_PER_CELL = 32
#: What each block kind of the vectorised builder runs over.
PIXEL_KINDS = ("alpha", "beta", "psi")
#: The column an .mps or .lp file holds its objective's constant in, fixed at 1 (block
#: ``constant`` of a vectorised builder's map, kind ``constant`` of a named one).
CONSTANT_COLUMN = "ONE_VAR_CONSTANT"
STROKE_KINDS = ("q", "y", "gamma")

Point = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]


# ---- the files a map names ---------------------------------------------------------------
def _map_path(mp: Path, field: str, value: Any, folders: tuple[Path, ...]) -> Path:
    """The file a map's ``field`` names, relative to the map's folder, only if it lies inside
    one of ``folders`` (links resolved). A map never makes this program read a file elsewhere
    (an absolute path, ``../..``, a link out)."""
    if not isinstance(value, str) or not value:
        raise FormatError("must be a relative file name", field, str(mp))
    for folder in folders:
        try:
            return inside(folder, mp.parent / value, field)
        except FormatError:
            continue
    raise FormatError(f"{value[:80]!r} lies outside the model's folder and its collection's "
                      "instances/: a map names files of its own collection only", field,
                      str(mp))


def instance_path(colmap: dict[str, Any], mp: Path) -> Path | None:
    """The instance file a map names (beside the model, or in the collection's
    ``instances/``: ``../instances/NAME.json``), or None when it names none."""
    if not colmap.get("instance_file"):
        return None
    return _map_path(mp, "instance_file", colmap["instance_file"],
                     (mp.parent, mp.parent.parent / "instances"))


def jumps_path(colmap: dict[str, Any], mp: Path) -> Path | None:
    """The jumps file a qp_polish map names (beside the model), or None."""
    if not colmap.get("jumps_file"):
        return None
    return _map_path(mp, "jumps_file", colmap["jumps_file"], (mp.parent,))


def find_instance(colmap: dict[str, Any], mp: Path, given: str | None) -> Instance:
    """The instance of the model whose map is ``mp``: the file ``given``, else the one the map
    names (:func:`instance_path`); its name and size must be the map's (else FormatError)."""
    named = instance_path(colmap, mp)
    if given is not None:
        inst = read_instance(given)
    elif named is not None:
        inst = read_instance(named)
    else:
        raise FormatError("the column map names no instance_file: pass --instance", None,
                          str(mp))
    if inst.name != colmap["instance"]:
        raise FormatError(f"instance {inst.name} is not the model's {colmap['instance']}",
                          "--instance")
    size = (colmap.get("width", inst.width), colmap.get("height", inst.height))
    if (inst.width, inst.height) != size:
        raise FormatError(f"instance {inst.name} is {inst.width}x{inst.height}, the column map "
                          f"says {size[0]}x{size[1]}", "--instance")
    return inst


# ---- writing -----------------------------------------------------------------------------------
def map_path(model_file: str | os.PathLike[str]) -> Path:
    """The column map of a model file, shared by the model's formats: ``NAME.map.json`` for
    ``NAME.EXT`` or ``NAME.EXT.gz`` with EXT one of :data:`FILE_FORMATS` (a file named
    otherwise: its name and ``.map.json``)."""
    p = Path(model_file)
    base = p.with_suffix("") if p.suffix == ".gz" else p
    if base.suffix[1:] in FILE_FORMATS and base.stem:
        base = base.with_suffix("")
    return base.with_name(base.name + ".map.json")


#: The version of bendbench's own amendments to the writers' output (an .mps file's every
#: column declared: models/writer.declare_every_column and models/handover.declare_columns;
#: the products of a row added to HiGHS's .mps and .lp, its .lp's empty ``semi`` section left
#: out and its objective constant held by a column: models/handover.write); raised with each
#: change of them.
AMENDMENTS = "4"


def writer_versions() -> dict[str, str]:
    """The versions of the writers behind a model file (Pyomo's, HiGHS's, and bendbench's
    amendments to them): a model file is regenerated byte for byte only by the same
    writers."""
    return {"pyomo": package_version("pyomo"), "highspy": package_version("highspy"),
            "bendbench": AMENDMENTS}


def digest(colmap: Mapping[str, Any]) -> str:
    """The sha256 of a column map's own content: its canonical JSON (sorted keys, compact)
    without the ``map_sha256`` field."""
    body = {k: v for k, v in colmap.items() if k != "map_sha256"}
    return hashlib.sha256(json.dumps(body, sort_keys=True, separators=(",", ":"),
                                     allow_nan=False).encode()).hexdigest()


def seal(colmap: dict[str, Any], model_file: str | os.PathLike[str]) -> dict[str, Any]:
    """Stamp ``colmap`` (one file's view: the model's fields and the file's, its columns a
    list) with the writers' versions, put it into the model's map beside ``model_file``
    (:func:`map_path`: the other formats' entries kept when the model's fields are the
    same), seal that (``map_sha256``, :func:`digest`), write it atomically and return
    ``colmap``."""
    colmap.setdefault("writer", writer_versions())
    model = {k: v for k, v in colmap.items()
             if k not in FILE_FIELDS and k not in ("map_sha256", "format")}
    entry = {k: colmap[k] for k in FILE_FIELDS if k in colmap}
    if "columns" in entry:
        entry["columns"] = encode(entry["columns"], int(colmap["width"]),
                                  int(colmap["height"]), colmap.get("order") == BY_NAME)
    mp = map_path(model_file)
    files: dict[str, Any] = {}
    try:
        old = load_json(mp) if mp.is_file() else None
    except FormatError:
        old = None
    if isinstance(old, dict) and isinstance(old.get("files"), dict) and {
            k: v for k, v in old.items() if k not in ("files", "map_sha256", "format")} \
            == model and old.get("format") == FORMAT:
        files = {k: v for k, v in old["files"].items() if k != colmap["file_format"]}
    files[colmap["file_format"]] = entry
    order = sorted(files, key=lambda k: (FILE_FORMATS.index(k) if k in FILE_FORMATS else 9, k))
    whole = {"format": FORMAT, **model, "files": {k: files[k] for k in order}}
    whole["map_sha256"] = digest(whole)
    write_json(mp, whole)
    colmap["map_sha256"] = whole["map_sha256"]
    return colmap


def named(model_file: Path, file_format: str, meta: Mapping[str, Any], objective_form: str,
          columns: list[dict[str, Any]]) -> dict[str, Any]:
    """Write and return the sealed map of a file with named columns (``columns`` in the
    file's order; ``meta``: instance, formulation, options, width, height)."""
    return seal({"file": model_file.name, "file_format": file_format,
                 "sha256": sha256_of(model_file), **meta,
                 "order": BY_POSITION if file_format == "nl" else BY_NAME,
                 "objective_form": objective_form, "columns": columns}, model_file)


def block_entries(blocks: Mapping[str, tuple[int, int]],
                  over: Mapping[str, str] | None = None) -> list[dict[str, Any]]:
    """A map's ``blocks`` from the builder's ``kind -> (first column, count)``; ``over``: what
    a block is over where not its kind's usual set (``cycle edges``)."""
    over = over or {}
    return [{"kind": k, "first": f, "count": n,
             "over": over.get(k) or ("pixels" if k in PIXEL_KINDS else
                                     "strokes" if k in STROKE_KINDS else
                                     "squares" if k == "epi" else
                                     "objective" if k == "constant" else "edges")}
            for k, (f, n) in blocks.items()]


def in_blocks(model_file: Path, file_format: str, meta: Mapping[str, Any],
              blocks: Mapping[str, tuple[int, int]], objective_form: str | None = None,
              sequence: list[list[int]] | None = None,
              over: Mapping[str, str] | None = None) -> dict[str, Any]:
    """Write and return the sealed map of a vectorised builder's file: columns ``c0, c1,
    ...`` numbered in the blocks' order, in the file in that order or in ``sequence``'s (runs
    [first, count] of those numbers: an .nl file's order), the objective in
    ``objective_form`` when one is stated."""
    entry: dict[str, Any] = {"file": model_file.name, "file_format": file_format, **meta,
                             "order": BY_POSITION}
    if objective_form is not None:
        entry["objective_form"] = objective_form
    entry["blocks"] = block_entries(blocks, over)
    if sequence is not None:
        entry["sequence"] = sequence
    entry["sha256"] = sha256_of(model_file)
    return seal(entry, model_file)


def seal_gzipped(colmap: dict[str, Any], model_file: Path) -> dict[str, Any]:
    """Seal ``colmap`` again for its model gzipped into ``model_file`` (``FILE.gz``)."""
    colmap["file"] = model_file.name
    colmap["compression"] = "gzip"
    colmap["sha256"] = sha256_of(model_file)
    return seal(colmap, model_file)


# ---- reading -----------------------------------------------------------------------------------
def content_sha256(path: str | os.PathLike[str]) -> str:
    """The sha256 of a model file's content: its bytes, decompressed when gzipped (bounded
    reads, the decompressed size capped while decompressing)."""
    return hashlib.sha256(gunzipped(read_bytes(path), str(path))).hexdigest()


def read(model_file: str | os.PathLike[str]) -> dict[str, Any]:
    """The column map of ``model_file``'s model, as that file's view (the model's fields with
    the file's entry, its columns a list), checked: its seal (:func:`digest`), the types and
    ranges its readers rely on, and the model file's name and sha256. Whether its
    formulation and options exist is the caller's check (the registry stands above)."""
    mp = map_path(model_file)
    if not mp.exists():
        raise FormatError(f"no column map beside the model (expected {mp})", None,
                          str(model_file))
    whole = load_json(mp)
    if not isinstance(whole, dict) or whole.get("format") != FORMAT:
        raise FormatError(f"not a {FORMAT} column map (a map written by an older bendbench: "
                          "export the model again)", "format", str(mp))
    try:
        check_seal(whole)
        colmap = file_view(whole, Path(model_file).name)
        check_fields(colmap)
        check_model_file(colmap, Path(model_file))
    except FormatError as exc:
        raise exc.at(str(mp)) from None
    return colmap


def file_view(whole: dict[str, Any], name: str) -> dict[str, Any]:
    """One file's view of a sealed map: the model's fields and the entry under ``files``
    whose ``file`` is ``name``, its columns decoded (:func:`bendbench.ground.colruns.decode`)."""
    files = whole.get("files")
    if not isinstance(files, dict):
        raise FormatError("must be an object of the model's files", "files")
    entry = next((e for e in files.values() if isinstance(e, dict) and e.get("file") == name),
                 None)
    if entry is None:
        raise FormatError(f"the map has no entry for {name[:80]!r}: not this model's map",
                          "files")
    view = {k: v for k, v in whole.items() if k != "files"}
    view.update(entry)
    if "columns" in view:
        W, H = view.get("width"), view.get("height")
        if not (is_int(W) and is_int(H) and 0 < W <= MAX_SIDE and 0 < H <= MAX_SIDE
                and W * H <= MAX_CELLS):
            raise FormatError("must be integers of the grid's size", "width")
        view["columns"] = decode(view["columns"], W, H)
    return view


def check_seal(colmap: dict[str, Any]) -> None:
    """The map is the one written: its ``map_sha256`` is the digest of its own content."""
    stated = colmap.get("map_sha256")
    if not isinstance(stated, str):
        raise FormatError("the map has no map_sha256 (written by an older bendbench, or "
                          "edited): export the model again", "map_sha256")
    try:
        mine = digest(colmap)
    except (TypeError, ValueError):
        mine = ""
    if mine != stated:
        raise FormatError("the map's content is not what was written (its map_sha256 "
                          "differs): it was edited; export the model again", "map_sha256")


def check_fields(colmap: dict[str, Any]) -> None:
    """The map's fields have the types and ranges its readers rely on (a tampered map is a
    FormatError, never a KeyError or an IndexError later)."""
    for key, kind in (("instance", str), ("formulation", str), ("options", dict),
                      ("file_format", str), ("order", str), ("sha256", str)):
        if not isinstance(colmap.get(key), kind):
            raise FormatError(f"missing or not a {kind.__name__} (a map written by an older "
                              "bendbench, or edited: export the model again)", key)
    if colmap["file_format"] not in FILE_FORMATS:
        raise FormatError(f"must be one of {', '.join(FILE_FORMATS)}", "file_format")
    if colmap.get("objective_form", "objective") not in OBJECTIVE_FORMS:
        raise FormatError(f"must be one of {', '.join(OBJECTIVE_FORMS)}", "objective_form")
    W, H = colmap.get("width"), colmap.get("height")
    if not (is_int(W) and is_int(H) and 0 < W <= MAX_SIDE and 0 < H <= MAX_SIDE):
        raise FormatError("must be integers of the grid's size", "width")
    if "columns" in colmap:
        _check_columns(colmap["columns"], W, H)
    elif isinstance(colmap.get("blocks"), list):
        for k, b in enumerate(colmap["blocks"]):
            if not (isinstance(b, dict) and isinstance(b.get("kind"), str)
                    and is_int(b.get("first")) and is_int(b.get("count"))
                    and b["first"] >= 0 and 0 <= b["count"] <= 8 * MAX_CELLS):
                raise FormatError(f"entry {k} needs kind, first and count", "blocks")
        total = sum(b["count"] for b in colmap["blocks"])
        if total > MAX_COLUMNS_PER_CELL * W * H + 16:
            raise FormatError(f"the blocks count {total} columns, more than a model of a "
                              f"{W} x {H} grid has", "blocks")
        if "sequence" in colmap:
            _check_sequence(colmap["sequence"], total)
    else:
        raise FormatError("needs columns or blocks", "columns")


def _check_sequence(seq: Any, total: int) -> None:
    """A map's ``sequence`` is runs [first, count] that take every column 0..total-1 once."""
    if not (isinstance(seq, list) and len(seq) <= total and all(
            isinstance(r, list) and len(r) == 2 and is_int(r[0]) and is_int(r[1])
            and r[0] >= 0 and r[1] > 0 for r in seq)):
        raise FormatError("must be a list of runs [first, count] of the blocks' columns",
                          "sequence")
    at = 0
    for first, count in sorted(seq):
        if first != at:
            raise FormatError(f"takes column {min(first, at)} twice or never: the runs must "
                              "take every column once", "sequence")
        at = first + count
    if at != total:
        raise FormatError(f"takes {at} columns, the blocks have {total}", "sequence")


def _check_columns(cols: Any, W: int, H: int) -> None:
    if not isinstance(cols, list):
        raise FormatError("must be a list", "columns")
    for k, c in enumerate(cols):
        if not (isinstance(c, dict) and isinstance(c.get("name"), str)
                and len(c["name"]) <= MAX_NAME and isinstance(c.get("kind"), str)):
            raise FormatError(f"entry {k} needs a name and a kind", "columns")
        if "x" in c or "y" in c:
            if not (is_int(c.get("x")) and is_int(c.get("y")) and 0 <= c["x"] < W
                    and 0 <= c["y"] < H):
                raise FormatError(f"entry {k} ({c['name'][:40]}) lies outside the grid",
                                  "columns")
        if "edge" in c and c["edge"] not in ("right", "up"):
            raise FormatError(f"entry {k} has edge {str(c['edge'])[:20]!r}", "columns")


def check_model_file(colmap: dict[str, Any], model_file: Path) -> None:
    """The model file is the one the map was written with: its format by its name, its bytes
    by the map's sha256 (a model replaced after its map, or a map from another export, is
    refused)."""
    base = model_file.with_suffix("") if model_file.suffix == ".gz" else model_file
    if base.suffix != f".{colmap['file_format']}":
        raise FormatError(f"the map is for a .{colmap['file_format']} file, not "
                          f"{model_file.name!r}", "file_format")
    if not model_file.exists():
        raise FormatError(f"no model file {str(model_file)!r}", "file")
    mine = sha256_of(model_file)
    if mine != colmap["sha256"]:
        raise FormatError(f"{model_file.name}'s sha256 is {mine[:12]}..., the map was "
                          f"written with {colmap['sha256'][:12]}...: not this model's map",
                          "sha256")


def column_names(colmap: Mapping[str, Any]) -> list[str]:
    """Column names in the map's order (``c0, c1, ...`` for the vectorised builder's files)."""
    if "columns" in colmap:
        return [str(c["name"]) for c in colmap["columns"]]
    if "sequence" in colmap:
        return [f"c{k}" for first, count in colmap["sequence"]
                for k in range(first, first + count)]
    const = {int(b["first"]) for b in colmap.get("blocks", []) if b["kind"] == "constant"}
    total = sum(int(b["count"]) for b in colmap.get("blocks", []))
    return [CONSTANT_COLUMN if k in const else f"c{k}" for k in range(total)]


# ---- mapping back ------------------------------------------------------------------------------
def point_from_columns(inst: Instance, colmap: Mapping[str, Any], values: Mapping[str, float],
                       fixed_jumps: tuple[np.ndarray, np.ndarray] | None = None,
                       gauge_free: bool = False) -> Point:
    """alpha, beta (H, W, radians) and jumps p = p1 + 2 p2 (float, unrounded; (H, W-1) right,
    (H-1, W) up) from column values by name (a named-column map).

    ``fixed_jumps`` supplies the jumps of models without jump columns (``qp_polish``);
    ``gauge_free`` maps a gauge formulation's point into the box (:func:`gauge_to_box`).
    """
    H, W = inst.height, inst.width
    alpha, beta = np.full((H, W), np.nan), np.full((H, W), np.nan)
    pr, pu = np.zeros((H, W - 1)), np.zeros((H - 1, W))
    for c in colmap["columns"]:
        kind = c["kind"]
        if kind not in ("alpha", "beta", "p1", "p2"):
            continue
        v = values.get(c["name"], math.nan)
        if kind == "alpha":
            alpha[c["y"], c["x"]] = v
        elif kind == "beta":
            beta[c["y"], c["x"]] = v
        else:
            arr = pr if c["edge"] == "right" else pu
            arr[c["y"], c["x"]] += v if kind == "p1" else 2 * v
    if fixed_jumps is not None:
        pr, pu = (np.asarray(a, dtype=float) for a in fixed_jumps)
    if gauge_free:
        alpha, beta, pr, pu = gauge_to_box(inst, alpha, beta, pr, pu)
    return alpha, beta, pr, pu


def point_from_blocks(inst: Instance, blocks: Mapping[str, tuple[int, int]], x: np.ndarray,
                      fixed_jumps: tuple[np.ndarray, np.ndarray] | None = None,
                      jump_edges: np.ndarray | None = None, gauge_free: bool = False) -> Point:
    """alpha, beta (H, W, radians) and the (unrounded) jumps p1 + 2 p2 from an (N,) column
    vector x laid out in ``blocks`` (kind -> (first column, count): free pixels in row-major
    order, right edges then up edges; the jump blocks over the edges ``jump_edges`` only where
    given, the others' jumps 0); ``gauge_free``: alpha in a forest gauge, brought into the box
    (:func:`gauge_to_box`)."""
    H, W = inst.height, inst.width
    n = inst.n_free
    f, _ = blocks["alpha"]
    alpha = np.full((H, W), np.nan)
    beta = np.full((H, W), np.nan)
    alpha[inst.mask] = x[f:f + n]
    fb, _ = blocks["beta"]
    beta[inst.mask] = x[fb:fb + n]
    if fixed_jumps is not None:
        return alpha, beta, *(np.asarray(a, dtype=float) for a in fixed_jumps)
    f1, k = blocks["p1"]
    f2, _ = blocks["p2"]
    ey, ex = np.nonzero(inst.right_edges)
    fy, fx = np.nonzero(inst.up_edges)
    p = np.zeros(ey.size + fy.size)
    p[slice(None) if jump_edges is None else np.asarray(jump_edges)] = \
        x[f1:f1 + k] + 2 * x[f2:f2 + k]
    pr, pu = np.zeros((H, W - 1)), np.zeros((H - 1, W))
    pr[ey, ex] = p[:ey.size]
    pu[fy, fx] = p[ey.size:]
    if gauge_free:
        return gauge_to_box(inst, alpha, beta, pr, pu)
    return alpha, beta, pr, pu
