"""An instance collection for solvers elsewhere, in the spirit of MIPLIB and MINLPLib.

``export_collection`` writes, for every instance of a suite and every formulation variant
(every combination of a formulation's options, or only its defaults), the model in each asked
format with its column map, the instances themselves, and one ``manifest.csv`` describing every
file: what it is, its sha256, its size by variable type, and the best known E_angle and bound
from ``results/best.json``. A model a format cannot hold is a manifest row marked not written,
with the reason. Every file is written atomically; the manifest last.

Names follow MIPLIB's conventions: every model has one shell-safe name, unique in the
collection, ``INSTANCE_FORMULATION_VARIANT`` (:func:`model_name`; the variant is the short
tags of its options, :data:`VARIANT_TAGS`, which the README lists), and its files are that name
with the format's extension. ``collection.solu`` gives, MIPLIB's way, the reference value of
each model's own objective, one line per model name.

Layout of DIR::

    manifest.csv                   one row per (model, format)
    README.md                      the layout, the columns, the tags, how to import a solution
    collection.solu                =opt= / =best= / =bestdual= / =unkn= NAME [VALUE] per model
    instances/INSTANCE.json        bendbench.instance/1
    models/NAME.EXT[.gz]           the model (Pyomo's writers)
    models/NAME.map.json           its column map, one for its formats (instance_file, jumps_file)
    models/NAME.jumps.json         the jumps a qp_polish model is written at (greedy's)
"""

from __future__ import annotations

import itertools
import json
import os
import re
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from bendbench.ground.colmap import (
    FILE_FORMATS,
    map_path,
    seal,
    writer_versions,
)
from bendbench.ground.colmap import read as read_map
from bendbench.ground.errors import FormatError
from bendbench.ground.jsonio import sha256_of, write_text
from bendbench.ground.names import plain_name
from bendbench.ground.options import CONVEX_CLASSES, ModelClass
from bendbench.harness.best import (
    attach_digests,
    entry_for,
    load_best,
    restricted,
    verify_entries,
)
from bendbench.harness.collection_jobs import Written, write_all
from bendbench.harness.collection_sols import (
    greedy_jumps,
    polished_point,
    shipped_point,
    write_sols,
)
from bendbench.harness.identity import Digests
from bendbench.harness.manifest import (
    SOLU_FILE,
    collection_readme,
    write_manifest,
    write_solu,
)
from bendbench.harness.model_values import model_dual_bound, model_reference, scores_seed_energy
from bendbench.harness.rescore import Rescorer, committed_path
from bendbench.harness.suites import load_suite
from bendbench.models.common import FORMULATIONS, get_formulation, resolve_options
from bendbench.models.export import BUILDERS, COUNTS, Built, build
from bendbench.models.writer import refusal

#: The short tag of each option value in a model's name (every choice of every formulation's
#: options has one; a test checks). ``upper_bound`` is ``ua`` (auto) or ``u`` and its number.
VARIANT_TAGS: dict[str, dict[Any, str]] = {
    "mccormick": {"paper": "mcp", "hull": "mch"},
    "jump_bounds": {"free": "jf", "tight": "jt"},
    "strokes": {"first": "sf", "either": "se"},
    "fully_l1": {False: "sq", True: "l1"},
}
#: What a model name may contain: shell-safe, no character a solver or a file system reads
#: specially.
_SAFE = re.compile(r"[A-Za-z0-9][A-Za-z0-9._-]*")
#: The convexity of each model class's continuous relaxation.
CONVEXITY = {c.value: "convex" if c in CONVEX_CLASSES else "nonconvex" for c in ModelClass}
VARIANTS = ("all", "default")
#: The model files written by default, in this order.
DEFAULT_FORMATS = ("mps", "lp", "nl")


def variants(formulation: str, which: str = "all") -> list[dict[str, Any]]:
    """The option sets of ``formulation`` to export: every combination of its options' choices
    (``all``, defaults first; a numeric option at its default) or only the defaults
    (``default``)."""
    if which not in VARIANTS:
        raise FormatError(f"must be one of {', '.join(VARIANTS)}", "--variants")
    f = get_formulation(formulation)
    default = resolve_options(f, {})
    if which == "default" or not f.options:
        return [default]
    names = list(f.options)
    # an option with no finite choices (a number, as miqp_gauge's upper_bound) keeps its default
    combos = [dict(zip(names, vals, strict=True))
              for vals in itertools.product(*(f.options[n].choices or (default[n],)
                                              for n in names))]
    combos.sort(key=lambda o: o != default)
    return combos


def variant_tag(options: dict[str, Any]) -> str:
    """The short tags of a variant's options in sorted option order, joined by ``-``:
    ``jt-mch-sf`` for jump_bounds=tight, mccormick=hull, strokes=first."""
    tags = []
    for k, v in sorted(options.items()):
        if k == "upper_bound":
            tags.append("ua" if v == "auto" else f"u{float(v):g}")
        elif k in VARIANT_TAGS and v in VARIANT_TAGS[k] \
                and isinstance(v, bool) == isinstance(next(iter(VARIANT_TAGS[k])), bool):
            tags.append(VARIANT_TAGS[k][v])
        else:
            raise FormatError(f"no variant tag for {k}={v!r}", "options")
    return "-".join(tags)


def model_name(instance: str, formulation: str, options: dict[str, Any]) -> str:
    """``INSTANCE_FORMULATION_VARIANT``: the model's name in a collection, shell-safe (an
    instance name with other characters is a FormatError)."""
    tag = variant_tag(options)
    name = f"{instance}_{formulation}" + (f"_{tag}" if tag else "")
    if not _SAFE.fullmatch(name):
        raise FormatError(f"{name!r} is not shell-safe (letters, digits, . _ - only)",
                          "instance name")
    return name


@dataclass
class CollectionSummary:
    """What an export wrote."""

    directory: Path
    rows: int
    written: int
    refused: int
    seconds: float
    best_file: str | None = None
    #: values of the best-known file left out because their point cannot be re-scored here
    notes: list[str] = field(default_factory=list)
    #: model files an earlier export wrote, kept (``resume``)
    kept: int = 0


#: The files an export writes into DIR under fixed names.
FIXED_OUTPUTS = ("manifest.csv", SOLU_FILE, "README.md")


def export_collection(suite: str, out_dir: str | os.PathLike[str],
                      formulations: list[str] | None = None,
                      formats: tuple[str, ...] = DEFAULT_FORMATS, gzip_files: bool = False,
                      which: str = "all", best: str | os.PathLike[str] | None = None,
                      max_free_pixels: int | None = None,
                      progress: Callable[[str], None] | None = None,
                      builder: str = "pyomo", resume: bool = False, jobs: int = 1
                      ) -> CollectionSummary:
    """Write the collection of ``suite`` into ``out_dir`` (see the module doc).

    Args:
        suite: a suite name or file (``bendbench.suite/1``).
        out_dir: the collection folder (created).
        formulations: only these (default: every registered formulation).
        formats: model file formats among ``nl``, ``mps``, ``lp``.
        gzip_files: compress the model files (``.gz``; sha256 of the compressed bytes).
        which: ``all`` option combinations or only the ``default`` ones.
        best: a best-known file for the reference columns and ``.solu`` (default: the
            repository's committed ``results/best.json``; a file given that does not exist
            is a FormatError).
        max_free_pixels: leave out larger instances (Pyomo builds them slowly).
        progress: called with one line per model (its count, elapsed seconds and an
            estimate of the seconds left).
        resume: keep a model file an earlier export wrote into ``out_dir`` when its sealed map
            states the same fields, builder, writers and counts and the file hashes to it.
        builder: ``pyomo``, or ``arrays``: the vectorised builder writes the files of the
            formulations that declare it (block-form maps, columns ``c0, c1, ...``; an .nl
            file's order in the map's ``sequence``), Pyomo every other file.
        jobs: models written at a time, each by a worker process (the files and the
            manifest are the same for every number of jobs).
    """
    t0 = time.perf_counter()
    if builder not in BUILDERS:
        raise FormatError(f"must be one of {', '.join(BUILDERS)}", "--builder")
    for fmt in formats:
        if fmt not in FILE_FORMATS:
            raise FormatError(f"unknown format {fmt!r}; known: {', '.join(FILE_FORMATS)}",
                              "--formats")
    forms = [get_formulation(n) for n in (list(formulations) if formulations else FORMULATIONS)]
    plan = {f.name: variants(f.name, which) for f in forms}
    s = load_suite(suite)
    best_file = committed_path() if best is None else Path(best)
    loaded, known, rescorer = _load(s, best_file, best is not None, max_free_pixels)
    per_instance = sum(len(v) for v in plan.values())
    w = _Writer(Path(out_dir), formats, gzip_files, builder, resume)
    models = [t for spec, inst in loaded
              for t in w.instance(spec, inst, forms, plan, known, rescorer)]
    assert len(models) == len(loaded) * per_instance
    # an instance's fixed-jump models share their jumps: one task, first (the longest)
    fixed = [k for k, t in enumerate(models) if get_formulation(t.formulation).fixed_jumps]
    tasks = [[k for k in fixed if models[k].inst is inst] for _, inst in loaded]
    tasks = [g for g in tasks if g] + [[k] for k in sorted(set(range(len(models))) - set(fixed))]
    done, kept = write_all(w, models, tasks, jobs, progress, t0)
    rows = [r for d in done for r in d.rows]
    write_solu(w.root / SOLU_FILE, rows)
    write_manifest(w.root / "manifest.csv", rows)
    write_text(w.root / "README.md", collection_readme(s.name, formats, gzip_files, which,
                                                         VARIANT_TAGS))
    n_written = sum(1 for r in rows if r["written"])
    return CollectionSummary(w.root, len(rows), n_written, len(rows) - n_written,
                             time.perf_counter() - t0,
                             str(best_file) if best_file is not None else None,
                             rescorer.notes if rescorer is not None else [], kept)


def _load(s: Any, best_file: Path | None, given: bool, max_free_pixels: int | None
          ) -> tuple[list[tuple[Any, Any]], dict[str, Any], Rescorer | None]:
    """The suite's instances (up to ``max_free_pixels``) with their specs, the best-known
    store's entries of those instances (``given``: a file the user named, which must exist)
    and its rescorer: every value of them re-scored from its point before it is believed."""
    known = load_best(best_file, must_exist=given)
    digests = Digests([])
    attach_digests(known, digests.of_name)  # an older file's entries, by their names
    loaded = []
    for spec in s.instances:
        inst = spec.load()
        if max_free_pixels is None or inst.n_free <= max_free_pixels:
            loaded.append((spec, inst))
            digests.add(inst)
    rescorer = None
    # the entries of the instances exported, each checked again (the others are not read)
    known = restricted(known, {inst.content_sha256 for _, inst in loaded})
    if best_file is not None:
        rescorer = Rescorer(best_file.parent, digests.instance_of)
        verify_entries(known, rescorer, str(best_file))
    return loaded, known, rescorer


def _tags(spec: Any, inst: Any) -> dict[str, Any]:
    """The manifest's columns of an instance: digest, family, mask, noise, w_beta."""
    src = inst.source or {}
    return {"instance_sha256": inst.content_sha256,
            "family": src.get("family") or spec.source.partition(":")[0],
            "mask": src.get("mask") or ("sketch mask" if spec.source.startswith("sketch:")
                                        else "full" if inst.mask.all() else "given"),
            "noise": src.get("noise", 0.0), "w_beta": inst.w_beta}


def _model_columns(f: Any, opts: dict[str, Any], known: dict[str, Any], inst: Any,
                   b: dict[str, Any]) -> dict[str, Any]:
    """The manifest's columns of a model: the formulation's declared data and the instance's
    and the model's reference values (``b``: the instance's best-known entry)."""
    ref_value, ref_status = model_reference(known, inst.content_sha256, f.name, opts)
    return {"formulation": f.name, "variant": variant_tag(opts),
            "model_class": f.model_class.value,
            "convexity": CONVEXITY[f.model_class.value],
            "objective_energy": f.energy_of_objective(opts),
            "exact_for_e_angle": scores_seed_energy(f, opts),
            "options": json.dumps(opts, sort_keys=True),
            "best_E_angle": b.get("E_angle"), "best_bound": b.get("bound"),
            "best_gap": b.get("gap"), "best_gap_kind": b.get("gap_kind"),
            "status": b.get("status", "open"),
            "model_objective": ref_value, "model_status": ref_status,
            "model_bound": model_dual_bound(known, inst.content_sha256, f.name, opts)}


def _point_value(rows: list[dict[str, Any]], stem: str, value: float) -> None:
    """The shipped point's objective ``value`` in model ``stem`` as its reference (the rows
    of ``stem``: the last ones of ``rows``) where nothing better is known: ``best``, unless
    the model is proven or a value at most as high is known."""
    for r in reversed(rows):
        if r["name"] != stem:
            return
        v = r["model_objective"]
        if r["model_status"] == "opt" or (r["model_status"] == "best" and v is not None
                                          and v <= value):
            continue
        r["model_objective"], r["model_status"] = value, "best"


@dataclass
class _Model:
    """One model to write: formulation ``formulation`` with ``opts`` of ``inst`` (the jumps of
    a fixed-jump model in ``jumps``, None until :meth:`_Writer.group` makes them), named
    ``stem``, its manifest columns ``base``, its map's further fields ``meta``, the
    instance's shipped best point (None without one)."""

    inst: Any
    formulation: str
    opts: dict[str, Any]
    jumps: Any
    stem: str
    base: dict[str, Any]
    meta: dict[str, Any]
    point: Any


@dataclass
class _Done:
    """What writing one model did: its manifest rows, the files kept from an earlier export,
    whether one was written, its wall seconds, its free pixels."""

    rows: list[dict[str, Any]]
    kept: int
    wrote: bool
    seconds: float
    pixels: int


@dataclass(frozen=True)
class _Writer:
    """How the collection's models are written (what a worker process is handed)."""

    root: Path
    formats: tuple[str, ...]
    gzip_files: bool
    builder: str = "pyomo"
    resume: bool = False

    @property
    def models(self) -> Path:
        """The models' folder."""
        return self.root / "models"

    @property
    def folders(self) -> list[Path]:
        """The folders it writes files into."""
        return [self.root, self.root / "instances", self.models]

    def instance(self, spec: Any, inst: Any, forms: list[Any],
                 plan: dict[str, list[dict[str, Any]]], known: dict[str, Any],
                 rescorer: Rescorer | None) -> list[_Model]:
        """Write the instance itself; return its models to write, each with the instance's
        shipped best point (a fixed-jump model's jumps are made where it is written)."""
        name = plain_name(inst.name, f"{spec.source}: name")
        inst_rel = Path("instances") / f"{name}.json"
        (self.root / inst_rel).parent.mkdir(parents=True, exist_ok=True)
        inst.write(self.root / inst_rel)
        self.models.mkdir(parents=True, exist_ok=True)
        _, b = entry_for(known, inst.content_sha256)
        point = shipped_point(b, rescorer, inst)
        out = []
        for f in forms:
            for opts in plan[f.name]:
                stem = model_name(name, f.name, opts)
                base = {"name": stem, "instance": inst.name, "free_pixels": inst.n_free,
                        **_tags(spec, inst), **_model_columns(f, opts, known, inst, b)}
                # the map's further fields (Built.write states the model's own first)
                meta = {"instance_file": os.path.relpath(self.root / inst_rel, self.models),
                        "model_name": stem}
                if f.fixed_jumps:
                    meta["jumps_file"] = f"{stem}.jumps.json"
                out.append(_Model(inst, f.name, opts, None, stem, base, meta, point))
        return out

    def group(self, ts: list[_Model]) -> list[_Done]:
        """:meth:`model` of each of ``ts`` (models of one instance), the jumps of the
        fixed-jump ones (greedy rounding's) made once."""
        jumps = None
        out = []
        for t in ts:
            if get_formulation(t.formulation).fixed_jumps:
                jumps = greedy_jumps(t.inst) if jumps is None else jumps
                t = replace(t, jumps=jumps)
            out.append(self.model(t))
        return out

    def model(self, t: _Model) -> _Done:
        """Write one model in every format that holds it, with the .sol files of the shipped
        point beside it (a model with free jumps), that point's value its reference where
        nothing better is known; a fixed-jump model with its jumps (``t.jumps``, made by
        :meth:`group`) beside it."""
        t0 = time.perf_counter()
        f = get_formulation(t.formulation)
        jumps = t.jumps
        if f.fixed_jumps:
            jumps.write(self.models / t.meta["jumps_file"], t.inst)
        rows: list[dict[str, Any]] = []
        written, kept = self.variant(t.inst, f, t.opts, jumps, t.stem, t.base, t.meta, rows)
        point = polished_point(t.inst, jumps, t.opts) if f.fixed_jumps and written \
            else t.point
        value = write_sols(t.inst, f, t.opts, point, written, self.root) \
            if written and point is not None else None
        if value is not None:
            _point_value(rows, t.stem, value)
        return _Done(rows, kept, len(written) > kept, time.perf_counter() - t0, t.inst.n_free)

    def builder_for(self, f: Any, fmt: str) -> str:
        """The builder of formulation ``f``'s ``fmt`` file: the vectorised builder when asked
        for, where the formulation declares it and it writes the format; else Pyomo."""
        if self.builder == "arrays" and "arrays" in f.builders and fmt in f.arrays_formats:
            return "arrays"
        return "pyomo"

    def variant(self, inst: Any, f: Any, opts: dict[str, Any], jumps: Any, stem: str,
                base: dict[str, Any], meta: dict[str, Any], rows: list[dict[str, Any]]
                ) -> tuple[list[Written], int]:
        """Write one model (formulation ``f`` with ``opts``) in every format that holds it,
        each builder's model built once (:func:`bendbench.models.export.build`), one manifest
        row per format into ``rows``; return each file written with its row, map and model,
        and how many of them were kept from an earlier export."""
        built: dict[str, tuple[Built, dict[str, int]]] = {}
        written: list[Written] = []
        kept = 0

        def built_by(builder: str) -> tuple[Built, dict[str, int]]:
            if builder not in built:
                b = build(inst, f.name, opts, jumps, builder)
                built[builder] = (b, b.stats())
            return built[builder]

        for fmt in self.formats:
            row = dict(base, format=fmt)
            why = refusal(f, fmt)
            if why:
                rows.append(dict(row, written=False, reason=why))
                continue
            builder = self.builder_for(f, fmt)
            path = self.models / f"{stem}.{fmt}"
            final = path.with_name(path.name + ".gz") if self.gzip_files else path
            colmap = self._kept(final, meta, builder) if self.resume else None
            if colmap is None:
                b, stats = built_by(builder)
                colmap = b.write(fmt, path, {**meta, "builder": builder},
                                 gzip_file=self.gzip_files)
                colmap["counts"] = b.counts(colmap, stats)  # what a resumed export states again
                seal(colmap, final)
                # as a resumed export reads it: a named map's columns in the order its runs
                # give (the writer's own order may differ; an .mps or .lp names its columns)
                colmap = read_map(final)
            else:
                kept += 1
            rows.append(dict(row, written=True, reason="",
                             file=final.relative_to(self.root).as_posix(),
                             map_file=map_path(path).relative_to(self.root).as_posix(),
                             sha256=sha256_of(final), bytes=final.stat().st_size,
                             **colmap["counts"]))
            written.append(Written(rows[-1], colmap, path,
                                   lambda builder=builder: built_by(builder)[0]))
        return written, kept

    def _kept(self, final: Path, meta: dict[str, Any], builder: str) -> dict[str, Any] | None:
        """The sealed map of a model file an earlier export wrote with the same fields and
        builder, whose file hashes to it (None: write it again)."""
        if not final.is_file():
            return None
        try:
            colmap = read_map(final)
        except FormatError:
            return None
        same = all(colmap.get(k) == v for k, v in meta.items()) \
            and colmap.get("builder") == builder and colmap.get("writer") == writer_versions() \
            and isinstance(colmap.get("counts"), dict) \
            and set(colmap["counts"]) == set(COUNTS) \
            and all(isinstance(v, int) and v >= 0 for v in colmap["counts"].values())
        return colmap if same else None
