"""Suites (``bendbench.suite/1``): the file read and checked once, its instances and methods,
and the cells they make.

A suite (``instances/suites/NAME.json``, see instances/FORMATS.md) lists instances and methods;
a cell is one (instance, method) pair, a method one (solver, formulation, options, time limit).
Every method is resolved when the file is read (:func:`bendbench.harness.solve.resolve_method`),
so an unknown solver, formulation or option is an error of the suite file, and a cell carries
its resolved method. Cells the suite's size caps exclude are not cells at all.
"""

from __future__ import annotations

import dataclasses
import functools
import json
import stat
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import bendbench.instances as _instances
from bendbench.ground.errors import FormatError
from bendbench.ground.instance import W_BETA_DEFAULT, Instance, read_instance
from bendbench.ground.jsonio import is_int, is_number, load_json, sha256_of
from bendbench.ground.names import plain_name
from bendbench.ground.options import seconds
from bendbench.harness.records import cell_key, key_digest, method_label
from bendbench.harness.solve import ResolvedMethod, check_start, resolve_method
from bendbench.instances import generate, sketch
from bendbench.instances.library import LIBRARY_DIR
from bendbench.instances.registry import check_parameters, instance_name
from bendbench.models.common import FORMULATIONS
from bendbench.runners.base import RUNNERS

SUITE_FORMAT = "bendbench.suite/1"
SUITES_DIR = Path(_instances.__file__).resolve().parent / "suites"


@dataclass(frozen=True)
class Method:
    """One way of solving: a solver (or baseline), its formulation and options.

    Attributes:
        solver: runner name.
        formulation: formulation name (None for baselines).
        options: the options as the suite gives them (the formulation's and the runner's own;
            what the cell key and the label show).
        max_free_pixels: instances with more free pixels are not cells of this method.
        time_limit: seconds (None: the suite's).
        resolved: the method checked, with every option's value (:meth:`resolve`).
        start: a baseline whose verified, polished field each cell starts from (``bendbench
            solve --start NAME``; the polish QP takes its jumps), run before the cell within
            the cell's limit; None: no start.
    """

    solver: str
    formulation: str | None = None
    options: dict[str, Any] = field(default_factory=dict)
    max_free_pixels: int | None = None
    time_limit: float | None = None
    resolved: ResolvedMethod | None = None
    start: str | None = None

    @property
    def named_options(self) -> dict[str, Any]:
        """The options as given, with the start as ``start`` (what the label and the cell key
        show: a method from another start is another method)."""
        return {**self.options, "start": self.start} if self.start else dict(self.options)

    def resolve(self) -> ResolvedMethod:
        """The method resolved (checked when the suite was read; resolved here otherwise)."""
        return self.resolved or resolve_method(self.solver, self.formulation, self.options)

    @property
    def label(self) -> str:
        """A short name for tables: solver/formulation[opt=val,...]."""
        return method_label(self.solver, self.formulation, self.named_options)


@dataclass(frozen=True)
class InstanceSpec:
    """Where one suite instance comes from, resolved lazily (``load``)."""

    name: str
    load: Callable[[], Instance]
    source: str
    free_pixels: int | None = None
    #: the instance file a ``file`` entry names (resolved), an input no output may overwrite
    file: Path | None = None


@dataclass(frozen=True)
class Suite:
    """A parsed suite file."""

    name: str
    description: str
    time_limit: float
    instances: tuple[InstanceSpec, ...]
    methods: tuple[Method, ...]
    path: Path
    #: sha256 of the suite file's bytes: what ``--resume`` checks a run against.
    digest: str = ""
    #: runs of every cell (MIPLIB's performance-variability repeats); repeat 0 is the cell as
    #: it runs alone, repeat r > 0 sets seed r where the runner takes one.
    repeats: int = 1

    def inputs(self) -> dict[str, Path]:
        """The files a run of this suite reads: the suite file and its ``file`` instances
        (flag-like name -> path), which no output of the run may overwrite."""
        out = {"--suite": self.path}
        for k, spec in enumerate(self.instances):
            if spec.file is not None:
                out[f"instances[{k}].file"] = spec.file
        return out


@dataclass(frozen=True)
class Cell:
    """One (instance, method) pair of a suite, with its stable key; with repeats, one run of
    it (``repeat`` of ``repeats``)."""

    instance: InstanceSpec
    method: Method
    time_limit: float
    repeat: int = 0
    repeats: int = 1

    @property
    def key(self) -> str:
        """Stable identity of the cell across runs (what ``--resume`` matches on); a repeat
        adds ``|rK``."""
        m = self.method
        key = cell_key(self.instance.name, m.solver, m.formulation, m.named_options,
                       self.time_limit)
        return f"{key}|r{self.repeat}" if self.repeats > 1 else key

    @property
    def seed(self) -> int | None:
        """The seed this repeat sets: its number, for repeat r > 0 of a runner that takes a
        seed and a method that does not fix one; else None (the solver's own)."""
        runner = RUNNERS.get(self.method.solver)
        if self.repeat == 0 or runner is None or runner.seed is None \
                or "seed" in self.method.options:
            return None
        return self.repeat

    def run_method(self) -> ResolvedMethod:
        """The method this run resolves to: the suite's, with the repeat's seed."""
        if self.seed is None:
            return self.method.resolve()
        return resolve_method(self.method.solver, self.method.formulation,
                              {**self.method.options, "seed": self.seed})

    @property
    def digest(self) -> str:
        """A short hash of the key, for file names."""
        return key_digest(self.key)


def suite_path(name_or_path: str) -> Path:
    """The file of a suite given by name (``instances/suites/NAME.json``) or by path."""
    p = Path(name_or_path)
    if p.suffix == ".json" or p.exists():
        return p
    cand = SUITES_DIR / f"{name_or_path}.json"
    if not cand.exists():
        known = ", ".join(sorted(q.stem for q in SUITES_DIR.glob("*.json")))
        raise FormatError(f"unknown suite {name_or_path!r}; known: {known}", "--suite")
    return cand


def _req(obj: dict[str, Any], key: str, kind: type | tuple[type, ...], where: str) -> Any:
    if key not in obj:
        raise FormatError("missing", f"{where}.{key}")
    v = obj[key]
    if not isinstance(v, kind) or (kind is not bool and isinstance(v, bool)):
        raise FormatError(f"must be {getattr(kind, '__name__', kind)}", f"{where}.{key}")
    return v


def _only(obj: dict[str, Any], allowed: set[str], where: str) -> None:
    extra = sorted(set(obj) - allowed)
    if extra:
        raise FormatError(f"unknown field(s) {', '.join(extra)}; allowed: "
                          f"{', '.join(sorted(allowed))}", where)


def load_suite(name_or_path: str) -> Suite:
    """Read and check a suite file; a malformed one raises FormatError naming the field."""
    path = suite_path(name_or_path)
    obj = load_json(path)
    try:
        suite = _parse_suite(obj, path)
    except FormatError as exc:
        raise exc.at(str(path)) from None
    return dataclasses.replace(suite, digest=sha256_of(path))


def _parse_suite(obj: Any, path: Path) -> Suite:
    if not isinstance(obj, dict):
        raise FormatError("a suite is a JSON object")
    _only(obj, {"format", "name", "description", "time_limit", "instances", "methods",
                "repeats", "work_limits"}, "suite")
    if obj.get("format") != SUITE_FORMAT:
        raise FormatError(f"must be {SUITE_FORMAT!r}", "format")
    name = plain_name(_req(obj, "name", str, "suite"), "name")
    t = seconds(_req(obj, "time_limit", (int, float), "suite"), "time_limit")
    repeats = obj.get("repeats", 1)
    if not is_int(repeats) or not 1 <= repeats <= MAX_REPEATS:
        raise FormatError(f"must be an integer in [1, {MAX_REPEATS}]", "repeats")
    work = _work_limits(obj.get("work_limits", {}))
    desc = obj.get("description", "")
    if not isinstance(desc, str) or len(desc) > MAX_DESCRIPTION:
        raise FormatError(f"must be a string of at most {MAX_DESCRIPTION} characters",
                          "description")
    specs: list[InstanceSpec] = []
    for k, entry in enumerate(_req(obj, "instances", list, "suite")):
        specs.extend(_instance_specs(entry, f"instances[{k}]", path))
    names = [s.name for s in specs]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise FormatError(f"instance(s) listed twice: {', '.join(dup)}", "instances")
    methods = [_method(_with_work(m, work), f"methods[{k}]")
               for k, m in enumerate(_req(obj, "methods", list, "suite"))]
    if not methods:
        raise FormatError("needs at least one method", "methods")
    seen: dict[tuple[Any, ...], int] = {}
    for k, m in enumerate(methods):
        # compared after the defaults are filled in: an option given at its default value, or
        # a time limit equal to the suite's, is the same method
        r = m.resolve()
        ident = (m.solver, m.formulation, json.dumps(r.merged, sort_keys=True, default=str),
                 m.start, m.max_free_pixels, float(m.time_limit or t))
        if ident in seen:
            raise FormatError(f"the same method as methods[{seen[ident]}] ({m.label})",
                              f"methods[{k}]")
        seen[ident] = k
    return Suite(name, desc, float(t), tuple(specs), tuple(methods),
                 path, repeats=int(repeats))


def _work_limits(obj: Any) -> dict[str, Any]:
    """A suite's ``work_limits``: runner name -> its deterministic limit (in the unit the
    runner declares); only runners that declare one."""
    if not isinstance(obj, dict):
        raise FormatError("must be an object of solver names and amounts", "work_limits")
    for name in obj:
        runner = RUNNERS.get(name)
        if runner is None or runner.work is None:
            have = ", ".join(sorted(n for n, r in RUNNERS.items() if r.work is not None))
            raise FormatError(f"{str(name)[:40]!r} declares no work limit; those that do: "
                              f"{have}", "work_limits")
    return dict(obj)


def _with_work(method: Any, work: dict[str, Any]) -> Any:
    """A method entry with the suite's work limit of its solver, unless it sets its own."""
    if not isinstance(method, dict) or method.get("solver") not in work:
        return method
    opts = method.get("options", {})
    if not isinstance(opts, dict) or "work_limit" in opts:
        return method
    return {**method, "options": {**opts, "work_limit": work[method["solver"]]}}


def _load_with_w_beta(load: Callable[[], Instance], w: float, name: str) -> Instance:
    return dataclasses.replace(load(), w_beta=w, name=name)


def _with_w_beta(load: Callable[[], Instance], w: float, name: str) -> Callable[[], Instance]:
    # a partial of a module-level function, so that a cell pickles (Dask ships cells)
    return functools.partial(_load_with_w_beta, load, w, name)


#: The most repeats a suite may ask for.
MAX_REPEATS = 100
#: The longest suite description (characters).
MAX_DESCRIPTION = 10_000
#: A suite entry's w_beta list: at most this many weights, each at most this large.
MAX_W_BETAS, MAX_W_BETA = 64, 1e6


def _instance_specs(entry: Any, where: str, suite_file: Path) -> list[InstanceSpec]:
    if not isinstance(entry, dict):
        raise FormatError("must be an object", where)
    _only(entry, {"library", "file", "generate", "sketch", "downsample", "w_beta"}, where)
    kinds = [k for k in ("library", "file", "generate", "sketch") if k in entry]
    if len(kinds) != 1:
        raise FormatError("needs exactly one of library, file, generate, sketch", where)
    kind = kinds[0]
    if kind == "library":
        lib = plain_name(_req(entry, "library", str, where), f"{where}.library")
        p = LIBRARY_DIR / f"{lib}.json"
        if not p.exists():
            raise FormatError(f"no library instance {lib!r}", f"{where}.library")
        base = InstanceSpec(lib, functools.partial(read_instance, p), f"library:{lib}")
    elif kind == "file":
        base, own_w_beta = _file_spec(entry, where, suite_file)
    elif kind == "generate":
        g = _req(entry, "generate", dict, where)
        _only(g, {"family", "size", "width", "height", "seed", "mask", "noise", "gaps"},
              f"{where}.generate")
        for key in ("size", "width", "height", "seed"):
            if key in g and not is_int(g[key]):
                raise FormatError(f"must be an integer, got {str(g[key])[:40]!r}",
                                  f"{where}.generate.{key}")
        for key in ("noise", "gaps"):
            if key in g and not is_number(g[key]):
                raise FormatError("must be a finite number", f"{where}.generate.{key}")
        if "mask" in g and not isinstance(g["mask"], str):
            raise FormatError("must be a string", f"{where}.generate.mask")
        if "size" not in g and "width" not in g:
            raise FormatError("needs size (or width and height)", f"{where}.generate")
        w = int(g.get("width", g.get("size", 0)))
        h = int(g.get("height", w))
        kw = {k: g[k] for k in ("seed", "mask", "noise", "gaps") if k in g}
        fam = _req(g, "family", str, f"{where}.generate")
        try:  # generate's own ranges, checked before anything is generated
            check_parameters(fam, w, h, **kw)
        except FormatError as exc:
            key = exc.field.lstrip("-") if exc.field else "size"
            key = key if key in g or key not in ("width", "height") else "size"
            raise FormatError(exc.problem, f"{where}.generate.{key}") from None
        nm = instance_name(fam, w, h, kw.get("seed", 0), kw.get("mask", "full"),
                           kw.get("noise", 0.0), kw.get("gaps", 0.0))
        base = InstanceSpec(nm, functools.partial(generate, fam, w, h, **kw), f"generate:{nm}")
    else:
        base = _sketch_spec(entry, where)
    if "downsample" in entry and kind != "sketch":
        raise FormatError("only a sketch entry is downsampled", f"{where}.downsample")
    ws = entry.get("w_beta", [None])
    if not isinstance(ws, list) or not 0 < len(ws) <= MAX_W_BETAS or not all(
            w is None or (is_number(w) and 0 <= w <= MAX_W_BETA) for w in ws):
        raise FormatError(f"must be a list of 1 to {MAX_W_BETAS} weights in [0, "
                          f"{MAX_W_BETA:g}]", f"{where}.w_beta")
    # the instance's own weight: a w_beta entry that repeats it is the instance itself, under
    # its own name (one instance, one name)
    own = (read_instance(p).w_beta if kind == "library" else own_w_beta if kind == "file"
           else W_BETA_DEFAULT)
    out = []
    for w in ws:
        if w is None or float(w) == own:
            out.append(base)
        else:
            nm = f"{base.name}-wb{w:g}"
            out.append(InstanceSpec(nm, _with_w_beta(base.load, float(w), nm),
                                    f"{base.source} w_beta={w:g}", file=base.file))
    return out


def _file_spec(entry: dict[str, Any], where: str, suite_file: Path
               ) -> tuple[InstanceSpec, float]:
    """A ``file`` entry's instance and its own w_beta: any regular file, wherever the user
    keeps it (relative to the suite's folder, links resolved), never a device, a FIFO or a
    folder; its content is read by the bounded, checked instance reader."""
    given = _req(entry, "file", str, where)
    p = Path(given)
    p = p if p.is_absolute() else (suite_file.parent / p)
    try:
        p = p.resolve(strict=True)
        regular = stat.S_ISREG(p.stat().st_mode)
    except (OSError, RuntimeError):  # missing, unreadable, or a loop of links
        raise FormatError(f"no such file {given[:80]!r}", f"{where}.file") from None
    if not regular:
        raise FormatError(f"{given[:80]!r} is not a regular file", f"{where}.file")
    try:
        own_w_beta = read_instance(p).w_beta
    except (FormatError, ValueError) as exc:
        raise FormatError(f"{given[:80]!r} is not an instance: {exc}"[:300],
                          f"{where}.file") from None
    return (InstanceSpec(p.stem, functools.partial(read_instance, p), f"file:{p}", file=p),
            own_w_beta)


def _sketch_spec(entry: dict[str, Any], where: str) -> InstanceSpec:
    """A real sketch of :func:`sketch.sketches_dir` (the copy in ``instances/sketches``)."""
    ref = _req(entry, "sketch", str, where)
    k = entry.get("downsample", 1)
    if not isinstance(k, int) or isinstance(k, bool) or k < 1:
        raise FormatError("must be an integer >= 1", f"{where}.downsample")
    root = sketch.sketches_dir()
    strokes, mask = sketch.layer_files(root, ref)
    name = sketch.layer_name(ref, k)
    return InstanceSpec(name, functools.partial(sketch.import_sketch, strokes, mask, k, name),
                        sketch.sketch_source(ref, k))


def _method(obj: Any, where: str) -> Method:
    if not isinstance(obj, dict):
        raise FormatError("must be an object", where)
    _only(obj, {"solver", "formulation", "options", "max_free_pixels", "time_limit", "start"},
          where)
    solver = _req(obj, "solver", str, where)
    form = obj.get("formulation")
    if form is not None and not isinstance(form, str):
        raise FormatError("must be a string", f"{where}.formulation")
    opts = obj.get("options", {})
    if not isinstance(opts, dict):
        raise FormatError("must be an object", f"{where}.options")
    cap = obj.get("max_free_pixels")
    if cap is not None and (not isinstance(cap, int) or isinstance(cap, bool) or cap < 1):
        raise FormatError("must be an integer >= 1", f"{where}.max_free_pixels")
    t = obj.get("time_limit")
    if t is not None:
        t = seconds(t, f"{where}.time_limit")
    start = obj.get("start")
    if start is not None and not (isinstance(start, str) and start in RUNNERS
                                  and RUNNERS[start].is_baseline):
        raise FormatError("must name a baseline (greedy, smooth_complex, ...)", f"{where}.start")
    try:
        resolved = resolve_method(solver, form, opts)
        check_start(resolved, start is not None)
    except FormatError as exc:  # an error of the suite file, at this method
        raise FormatError(exc.problem, where) from None
    return Method(solver, form, dict(opts), cap, None if t is None else float(t), resolved,
                  start)


def check_filters(solvers: list[str] | None, formulations: list[str] | None) -> None:
    """``--solvers`` and ``--formulations`` name registered runners and formulations, else a
    FormatError (a misspelt filter would select no cell and exit 0)."""
    for name in solvers or []:
        if name not in RUNNERS:
            raise FormatError(f"unknown solver {name!r}; known: {', '.join(sorted(RUNNERS))}",
                              "--solvers")
    for name in formulations or []:
        if name not in FORMULATIONS:
            raise FormatError(f"unknown formulation {name!r}; known: "
                              f"{', '.join(sorted(FORMULATIONS))}", "--formulations")


def cells(suite: Suite, solvers: list[str] | None = None,
          formulations: list[str] | None = None, time_limit: float | None = None
          ) -> list[Cell]:
    """Every (instance, method) cell of ``suite``, filtered by solver and formulation names
    (``--solvers``, ``--formulations``; baselines pass a formulation filter), with the
    methods' size caps applied (which loads each capped instance once to count its pixels)."""
    check_filters(solvers, formulations)
    out = []
    sizes: dict[str, int] = {}
    for m in suite.methods:
        if solvers and m.solver not in solvers:
            continue
        if formulations and m.formulation is not None and m.formulation not in formulations:
            continue
        t = time_limit if time_limit is not None else (m.time_limit or suite.time_limit)
        for spec in suite.instances:
            if m.max_free_pixels is not None:
                if spec.name not in sizes:
                    sizes[spec.name] = spec.load().n_free
                if sizes[spec.name] > m.max_free_pixels:
                    continue
            out.extend(Cell(spec, m, float(t), r, suite.repeats) for r in range(suite.repeats))
    return out
