"""The results site: ``OUT/site/``, static HTML that opens from disk and on any static host.

``bendbench report`` writes it beside ``summary.md`` from the same tables
(:func:`bendbench.harness.report.tables`):

- ``index.html``: the leaderboard (per method: cells, verified, best on, solved, SGM time,
  median gap; every table sorts by a click), the performance profiles and size plots, the
  real sketches and the instances with their status;
- ``instances/NAME.html``: the instance (mask, strokes coloured by theta), the shear of the
  best field here, every method's field as curvature lines (lowest E_angle first), the records
  table, the status with best known value, bound and where they come from, and, given a model
  collection (``--collection``), links to its model files;
- ``sketches/NAME.html``: for a real sketch, BendFields' ``reference_hatching`` beside the
  curvature lines of greedy's field and of the best field, with their E_angle and time.

Pictures are palette PNGs (:func:`bendbench.harness.render.save_png`); pages use only
relative links, one style sheet and one small script (table sorting). The site is built in a
temporary folder and then swapped in, so a failed report leaves the previous site whole.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

from PIL import Image

from bendbench.ground.errors import FormatError
from bendbench.ground.instance import Instance
from bendbench.ground.names import inside, is_plain
from bendbench.ground.solution import Solution, read_solution
from bendbench.harness.columns import (
    METHOD_COLUMNS,
    RECORD_COLUMNS,
    SITE,
    Column,
    fmt,
    num,
    sort_key,
    where,
)
from bendbench.harness.gaps import gap_text
from bendbench.harness.identity import instance_loaders
from bendbench.harness.manifest import read_manifest
from bendbench.harness.pictures import PALETTE, picture_fields, picture_instance, picture_sketch
from bendbench.harness.records import POINTS
from bendbench.instances.sketch import CREDIT as SKETCH_CREDIT
from bendbench.instances.sketch import (
    parse_sketch_source,
    reference_hatching,
    sketches_dir,
)
from bendbench.runners.base import RUNNERS

TEMPLATES = Path(__file__).with_name("site_files")
#: The documentation's index in the repository, linked from every page.
DOCS = Path(__file__).resolve().parents[2] / "docs" / "README.md"
#: Most fields drawn on an instance page (lowest E_angle first).
MAX_FIELDS = 12
#: What a picture copied from the previous site says of itself.
CARRIED = "drawn by an earlier report of these records: their solution files are not here"


def _env() -> Any:
    import jinja2

    return jinja2.Environment(loader=jinja2.FileSystemLoader(str(TEMPLATES)),
                              autoescape=True, undefined=jinja2.StrictUndefined,
                              keep_trailing_newline=True)


def _cell(v: Any) -> dict[str, Any]:
    """A table cell of a value: its text and the key the sort script orders by."""
    return {"text": fmt(v), "v": sort_key(v), "cls": None}


def _ref_text(ref: dict[str, Any] | None) -> str:
    if not ref:
        return "-"
    bits = [str(ref.get("method", "?"))]
    if ref.get("suite") or ref.get("run_id"):
        bits.append(f"suite {ref.get('suite', '?')}, run {ref.get('run_id', '?')}")
    if ref.get("git_commit"):
        bits.append(f"commit {str(ref['git_commit'])[:12]}")
    if ref.get("file"):
        bits.append(f"record file {ref['file']}")
    return "; ".join(bits)


def _image(src: str, path: Path, alt: str) -> dict[str, Any]:
    with Image.open(path) as im:
        w, h = im.size
    return {"src": src, "alt": alt, "w": w, "h": h}


def record_solution(out: Path, r: dict[str, Any], inst: Instance) -> Solution | None:
    """The record's solution file (inside OUT only), or None when it is gone or unreadable."""
    f = r.get("solution_file")
    if not isinstance(f, str):
        return None
    try:
        p = inside(out, out / f, "solution_file")
        return read_solution(p, inst) if p.is_file() else None
    except (FormatError, OSError, ValueError):
        return None


#: What each plot shows, in words (the site's captions and summary.md's alt text).
PLOT_CAPTIONS = {
    "profile_time": "Performance profile of time: for each method, the share of the instances "
                    "every method ran that it solved (within 1e-4 of the best known) in at most "
                    "tau times the fastest solving method's time.",
    "profile_energy": "Performance profile of energy: for each method, the share of those "
                      "instances on which its E_angle is at most tau times the least E_angle "
                      "found there (plus 1e-6).",
    "size_energy": "E_angle of each verified point against the number of free pixels, one "
                   "colour and marker per method; the lines join each method's medians.",
    "size_time": "Time (build + solve + polish) of each verified point against the number "
                 "of free pixels, one colour and marker per method; lines join the medians.",
}


# ---- pages --------------------------------------------------------------------------------------
def _col(r: Any, c: Column, cls: str | None = None) -> dict[str, Any]:
    """The cell of column ``c`` in row ``r``: its text, its sort key and its CSS class."""
    return {"text": c.render(r), "v": c.sort_key(r), "cls": cls}


def _headers(columns: list[Column]) -> list[str]:
    return [c.short or c.header for c in columns]


def _model_rows(collection: Path | None, name: str, page_dir: Path, site: Path,
                final: Path) -> list[dict[str, Any]]:
    """The collection's manifest rows of instance ``name``, with links relative to the page
    (as the page will sit at ``final``, the site's published folder)."""
    if collection is None:
        return []
    out = []
    for m in read_manifest(collection / "manifest.csv"):
        if m.get("instance") != name:
            continue
        row = {"formulation": m.get("formulation"), "options": m.get("options"),
               "format": m.get("format"), "file": m.get("file"), "reason": m.get("reason"),
               "href": None, "map_href": None,
               "vars": f"{m.get('continuous') or '-'} / {m.get('binary') or '-'} / "
                       f"{m.get('integer') or '-'}", "constraints": m.get("constraints")}
        for key, col in (("href", "file"), ("map_href", "map_file")):
            f = m.get(col)
            if m.get("written") in ("True", "true", "1") and f:
                try:
                    p = inside(collection, collection / f, "manifest.file")
                except FormatError:
                    continue
                if p.is_file():
                    where = final / page_dir.relative_to(site)
                    row[key] = Path(os.path.relpath(p, where)).as_posix()
        out.append(row)
    return out


def write_site(out_dir: str | os.PathLike[str], records: list[dict[str, Any]], cells_df: Any,
               methods_df: Any, best_map: dict[str, dict[str, Any]], plots: list[Path],
               collection: str | os.PathLike[str] | None = None,
               pictures: bool = True, best_sources: tuple[str, ...] = ()) -> Path:
    """Write ``OUT/site/`` (the module doc) and return its index page. ``records`` are the
    latest record of each cell (what ``cells_df`` was made from); ``plots`` are the
    report's profile and size PNGs (copied in); ``collection`` a model collection folder
    (``bendbench export-collection``) to link model files from; ``pictures=False`` writes the
    pages without field pictures; ``best_sources`` the best-known files the values came from
    (the leaderboard names them)."""
    out = Path(out_dir)
    final = (out / "site").absolute()
    coll = Path(collection).absolute() if collection is not None else None
    env = _env()
    out.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=".site-", dir=out))
    tmp.chmod(0o755)  # mkdtemp makes it private; a site is for reading
    try:
        _build(tmp, final, out, env, records, cells_df, methods_df, best_map, plots, coll,
               pictures, best_sources)
        old = None
        if final.exists():
            old = Path(tempfile.mkdtemp(prefix=".site-old-", dir=out))
            final.rename(old / "site")
        tmp.rename(final)
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return final / "index.html"


def _build(site: Path, final: Path, out: Path, env: Any, records: list[dict[str, Any]],
           cells_df: Any, methods_df: Any, best_map: dict[str, dict[str, Any]],
           plots: list[Path], coll: Path | None, pictures: bool,
           best_sources: tuple[str, ...] = ()) -> None:
    for d in ("img", "instances", "sketches"):
        (site / d).mkdir()
    for f in ("site.css", "site.js"):
        shutil.copyfile(TEMPLATES / f, site / f)
    runs = sorted({str(r.get("run_id")) for r in records})
    commits = sorted({str(r.get("git_commit"))[:12] for r in records})
    suites = sorted({str(r.get("suite")) for r in records})
    made = (f"suite {', '.join(suites)} · run {', '.join(runs)} · commit "
            f"{', '.join(commits)}")
    latest = {(r["instance"], r["method"]): r for r in records}
    loaders = instance_loaders(records) if pictures else {}
    reference = {n for n, runner in RUNNERS.items() if runner.reference}

    # the docs of the repository the site lies in (the committed results/site): a site
    # elsewhere links to nothing outside itself
    docs = DOCS if DOCS.is_file() and DOCS.parents[1] in site.resolve().parents else None

    def page(template: str, path: Path, root: str, **kw: Any) -> None:
        kw.setdefault("credit", None)
        kw["docs"] = None if docs is None else root + os.path.relpath(docs, site).replace(
            os.sep, "/")
        path.write_text(env.get_template(template).render(root=root, made=made, **kw))

    # instance pages
    index_rows, sketch_rows = [], []
    for name, g in cells_df.groupby("instance", sort=False):
        if not is_plain(name):
            continue
        b = best_map.get(name, {})
        recs = [latest[(name, m)] for m in g["method"] if (name, m) in latest]
        inst = None
        if name in loaders:
            try:
                inst = loaders[name]()
            except (FormatError, OSError, ValueError):
                inst = None
        fields = _fields(out, recs, inst)
        pics = _instance_pictures(site, final, name, inst, recs, fields)
        rows = [[_col(r, c, "failed" if c.field == "status" and r["status"] not in POINTS
                      else None) for c in where(RECORD_COLUMNS, SITE)] for _, r in g.iterrows()]
        facts = _facts(g, b, inst)
        pdir = site / "instances"
        page("instance.html", pdir / f"{name}.html", "../", title=name, name=name,
             status=b.get("status", "open"), facts=facts, pictures=pics,
             no_pictures="No pictures: the instance's source is not available here."
             if inst is None else "No verified field of this instance kept its solution file.",
             record_cols=_headers(where(RECORD_COLUMNS, SITE)), records=rows,
             models=_model_rows(coll, name, pdir, site, final),
             credit=SKETCH_CREDIT if str(g["source"].iloc[0]).startswith("sketch:") else None)
        index_rows.append(_index_row(name, g, b))
        src = str(g["source"].iloc[0] or "")
        if parse_sketch_source(src) is not None:
            row = _sketch_page(site, final, page, name, src, int(g["free_pixels"].iloc[0]),
                               recs, inst, fields, reference)
            if row is not None:
                sketch_rows.append(row)
    # the leaderboard
    mrows = [[_col(r, c) for c in where(METHOD_COLUMNS, SITE)]
             for _, r in methods_df.iterrows()]
    plot_imgs = _plots(site, plots)
    skipped = []
    sk = cells_df[cells_df["status"] == "skipped"]
    for (m, msg), g in sk.groupby(["method", "message"]):
        skipped.append(f"{m}: {len(g)} cell(s): {msg}")
    n_cert = sum(1 for r in index_rows if r["status"] == "certified")
    summary = (f"{len(cells_df)} cells of {len(index_rows)} instances and {len(methods_df)} "
               f"methods; {n_cert} instance(s) certified optimal.")
    page("index.html", site / "index.html", "", title="leaderboard", summary=summary,
         method_cols=_headers(where(METHOD_COLUMNS, SITE)), methods=mrows, skipped=skipped,
         plots=plot_imgs,
         sketches=sketch_rows, instances=index_rows,
         best_sources=", ".join(best_sources) or "these records alone",
         credit=SKETCH_CREDIT if sketch_rows else None)


def _fields(out: Path, recs: list[dict[str, Any]], inst: Instance | None
            ) -> list[tuple[dict[str, Any], Solution]]:
    """The records of an instance with a point whose solution file is here, lowest E_angle
    first, each with its solution (none without the instance)."""
    fields: list[tuple[dict[str, Any], Solution]] = []
    if inst is not None:
        for r in sorted((r for r in recs if r.get("status") in POINTS
                         and num(r.get("E_angle")) is not None),
                        key=lambda r: float(r["E_angle"])):
            sol = record_solution(out, r, inst)
            if sol is not None:
                fields.append((r, sol))
    return fields


def _instance_pictures(site: Path, final: Path, name: str, inst: Instance | None,
                       recs: list[dict[str, Any]],
                       fields: list[tuple[dict[str, Any], Solution]]) -> list[dict[str, Any]]:
    """An instance page's pictures: drawn from the fields here, or carried over from the
    previous site when their solution files are gone."""
    pics = []
    carried = _carry(final, site, [f"{name}-instance.png", f"{name}-fields.png"]) \
        if not fields and any(r.get("status") in POINTS for r in recs) else []
    alts = ("the instance and the best field's shear (radians)",
            "curvature lines of each method's field, lowest E_angle first")
    for p, alt in zip(carried, alts[:len(carried)], strict=True):
        pics.append(_image(f"../img/{p.name}", p, f"{alt} ({CARRIED})"))
    if inst is not None and not carried:
        p = site / "img" / f"{name}-instance.png"
        picture_instance(inst, fields[0] if fields else None, p)
        pics.append(_image(f"../img/{p.name}", p, "the instance and the best field's "
                           "shear (radians)"))
        if fields:
            p = site / "img" / f"{name}-fields.png"
            picture_fields(inst, fields[:MAX_FIELDS], p)
            more = len(fields) - MAX_FIELDS
            pics.append(_image(f"../img/{p.name}", p, "curvature lines of each method's "
                               "field, lowest E_angle first"
                               + (f" ({more} more not drawn)" if more > 0 else "")))
    return pics


def _facts(g: Any, b: dict[str, Any], inst: Instance | None) -> dict[str, Any]:
    """An instance page's facts: grid, pixels, w_beta, source, best value and bound, who
    found and proved them, the gap and any flags."""
    return {
        "grid": f"{inst.width} x {inst.height}" if inst is not None else "-",
        "pixels": f"{fmt(g['free_pixels'].iloc[0])} / "
                  f"{inst.n_strokes if inst is not None else '-'}",
        "w_beta": fmt(g["w_beta"].iloc[0]), "source": fmt(g["source"].iloc[0]),
        "best": fmt(b.get("E_angle"), 10), "found": _ref_text(b.get("found_by")),
        "bound": fmt(b.get("bound"), 10), "proved": _ref_text(b.get("bound_by")),
        "gap": gap_text(b.get("gap"), b.get("gap_kind")) if b.get("gap") is not None
        else "-",
        "flags": [f"{_ref_text(fl.get('by'))}: bound {fmt(fl.get('bound'), 8)} lies "
                  f"above a verified point" for fl in b.get("flags", [])],
    }


def _index_row(name: str, g: Any, b: dict[str, Any]) -> dict[str, Any]:
    """An instance's row of the leaderboard's instance table."""
    return {
        "name": name, "href": f"instances/{name}.html",
        "pixels": fmt(g["free_pixels"].iloc[0]), "status": b.get("status", "open"),
        "best": fmt(b.get("E_angle"), 8), "best_v": _cell(b.get("E_angle"))["v"],
        "bound": fmt(b.get("bound"), 8), "bound_v": _cell(b.get("bound"))["v"],
        "gap": fmt(b.get("gap"), 3), "gap_v": _cell(b.get("gap"))["v"],
        "found": (b.get("found_by") or {}).get("method", "-"),
        "proved": (b.get("bound_by") or {}).get("method", "-"),
        "n_solved": int(g["solved"].sum())}


def _plots(site: Path, plots: list[Path]) -> list[dict[str, Any]]:
    """The report's profile and size plots, quantised into the site's images."""
    plot_imgs = []
    for p in plots:
        if p.name.startswith(("profile_", "size_")) and p.is_file():
            dst = site / "img" / p.name
            with Image.open(p) as im:
                im.convert("RGB").quantize(colors=PALETTE, method=Image.Quantize.MEDIANCUT
                                           ).save(dst, format="PNG", optimize=True)
            plot_imgs.append(_image(f"img/{p.name}", dst,
                                    PLOT_CAPTIONS.get(p.stem, p.stem.replace("_", " "))))
    return plot_imgs


def _carry(final: Path, site: Path, names: list[str]) -> list[Path]:
    """Copy pictures ``names`` of the previous site (``final``) into the new one, when every
    one of them is there; the copies (else [])."""
    old = [final / "img" / n for n in names]
    if not all(p.is_file() for p in old):
        return []
    for p in old:
        shutil.copyfile(p, site / "img" / p.name)
    return [site / "img" / n for n in names]


def _sketch_page(site: Path, final: Path, page: Callable[..., None], name: str, src: str,
                 n_free: int, recs: list[dict[str, Any]], inst: Instance | None,
                 fields: list[tuple[dict[str, Any], Solution]], reference_solvers: set[str]
                 ) -> dict[str, Any] | None:
    """The page of a real sketch: its best record's field and greedy's beside BendFields'
    reference (None when no record has a verified point)."""
    ok = sorted((r for r in recs if r.get("status") in POINTS
                 and num(r.get("E_angle")) is not None), key=lambda r: float(r["E_angle"]))
    if not ok:
        return None
    ref, k = parse_sketch_source(src) or ("", 1)
    root = sketches_dir()
    refimg = reference_hatching(root, ref)
    greedy = [r for r in ok if r.get("solver") in reference_solvers]
    shown = [("best", ok[0])] + ([("greedy", greedy[0])] if greedy and greedy[0] is not ok[0]
                                 else [])
    sols = {id(r): s for r, s in fields}
    alt = (("BendFields' reference, " if refimg else "")
           + "the best field and greedy's, as curvature lines")
    p = site / "img" / f"{name}-sketch.png"
    if inst is not None and all(id(r) in sols for _, r in shown):
        picture_sketch(inst, refimg, [(w, r, sols[id(r)]) for w, r in shown], p)
        pictures = [_image(f"../img/{p.name}", p, alt)]
    else:
        pictures = [_image(f"../img/{q.name}", q, f"{alt} ({CARRIED})")
                    for q in _carry(final, site, [p.name])]
    rows = [{"what": w, "method": r["method"], "e": fmt(r.get("E_angle"), 6),
             "t": fmt(r.get("total_s"), 3)} for w, r in shown]
    page("sketch.html", site / "sketches" / f"{name}.html", "../", title=name, name=name,
         layer=ref, downsample=k, pixels=n_free,
         instance_href=f"../instances/{name}.html", has_reference=refimg is not None,
         pictures=pictures, rows=rows, credit=SKETCH_CREDIT)
    return {"name": name, "href": f"sketches/{name}.html", "pixels": n_free}
