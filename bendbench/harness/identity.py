"""An instance's identity: its content digest (:attr:`Instance.content_sha256`), which
``best.json`` matches bests by, and where the instance of a record comes from.

A record written since the digest existed carries ``instance_sha256``; an older one is
resolved by loading its instance from what the record names (a shipped suite, a
``library:NAME`` or ``sketch:OBJECT/LAYER`` source), never from a path its text gives. A record
nothing explains has no digest and enters no best-known entry.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from pathlib import Path
from typing import Any

from bendbench.ground.errors import FormatError
from bendbench.ground.instance import Instance, read_instance
from bendbench.ground.names import is_plain
from bendbench.harness.records import instance_file
from bendbench.harness.suites import SUITES_DIR, load_suite
from bendbench.instances import generate
from bendbench.instances.library import LIBRARY_DIR
from bendbench.instances.registry import parse_instance_name
from bendbench.instances.sketch import (
    import_sketch,
    layer_files,
    parse_sketch_source,
    sketches_dir,
)

#: The largest grid a record's ``generate:NAME`` source is regenerated at (pixels).
MAX_GENERATED_PIXELS = 1024 * 1024


def instance_loaders(records: list[dict[str, Any]]) -> dict[str, Callable[[], Instance]]:
    """Instance name -> loader, from the suites the records name (registered suites only, read
    with the suite reader's checks) and, for records of other suites, from ``library:NAME``,
    ``file:.../library/NAME.json`` (the shipped library's file of that name, never the path),
    ``generate:NAME`` (a canonical generated name, regenerated from its parameters) and
    ``sketch:OBJECT/LAYER [downsample K]`` sources. Names no source explains are left
    out (their pages have no pictures)."""
    out: dict[str, Callable[[], Instance]] = {}
    for suite in sorted({str(r.get("suite")) for r in records if is_plain(r.get("suite"))}):
        if not (SUITES_DIR / f"{suite}.json").is_file():
            continue  # only the shipped suites: a record's text never names a file to read
        try:
            s = load_suite(str(SUITES_DIR / f"{suite}.json"))
        except (FormatError, OSError):
            continue
        for spec in s.instances:
            out.setdefault(spec.name, spec.load)
    root = sketches_dir()
    for r in records:
        name, src = r.get("instance"), str(r.get("source") or "")
        if name in out or not is_plain(name) or " w_beta=" in src:
            continue
        kind, _, what = src.partition(":")
        layer = parse_sketch_source(src)
        if kind == "file":  # a library file named by a relative path: its name only
            parts = what.replace("\\", "/").split("/")
            what = parts[-1][:-len(".json")] if parts[-2:-1] == ["library"] \
                and parts[-1].endswith(".json") else ""
            kind = "library"
        gen = parse_instance_name(what) if kind == "generate" and what == name else None
        if gen is not None and gen["width"] * gen["height"] <= MAX_GENERATED_PIXELS:
            out[name] = functools.partial(generate, **gen)
        elif kind == "library" and is_plain(what) and (LIBRARY_DIR / f"{what}.json").exists():
            out[name] = functools.partial(read_instance, LIBRARY_DIR / f"{what}.json")
        elif layer is not None:
            try:
                strokes, mask = layer_files(root, layer[0])
            except FormatError:
                continue
            out[name] = functools.partial(import_sketch, strokes, mask, layer[1], name)
    return out


def shipped_loaders() -> dict[str, Callable[[], Instance]]:
    """Instance name -> loader for every instance of every shipped suite and of the library."""
    out: dict[str, Callable[[], Instance]] = {}
    for f in sorted(LIBRARY_DIR.glob("*.json")):
        out.setdefault(f.stem, functools.partial(read_instance, f))
    for f in sorted(SUITES_DIR.glob("*.json")):
        try:
            s = load_suite(str(f))
        except (FormatError, OSError):
            continue
        for spec in s.instances:
            out.setdefault(spec.name, spec.load)
    return out


class Digests:
    """Record -> instance content digest: the record's own ``instance_sha256``, else the digest
    of the instance its name and source resolve to (:func:`instance_loaders`, then
    :func:`shipped_loaders`), else None. Each instance is loaded at most once.

    :meth:`instance_of` rebuilds the instance of a digest: one given with :meth:`add`, one
    kept under a results folder of ``folders`` (``instances/SHA.json.gz``, believed only when
    its content hashes to its name), or one its names load."""

    def __init__(self, records: list[dict[str, Any]],
                 folders: list[Path] | None = None) -> None:
        self._records = records
        self._loaders: dict[str, Callable[[], Instance]] | None = None
        self._all: dict[str, Callable[[], Instance]] | None = None
        self._loaded: dict[str, Instance | None] = {}
        self._by_sha: dict[str, Instance] = {}
        self._folders = list(folders or [])

    def add(self, inst: Instance) -> None:
        """Know ``inst`` by its content digest (a bench's own instances)."""
        self._by_sha[inst.content_sha256] = inst

    def instance_of(self, sha: str, names: list[str]) -> Instance | None:
        """The instance whose content digest is ``sha`` (hex), or None when nothing here
        rebuilds it."""
        if not (isinstance(sha, str) and len(sha) == 64
                and all(c in "0123456789abcdef" for c in sha)):
            return None
        if sha in self._by_sha:
            return self._by_sha[sha]
        for folder in self._folders:
            path = instance_file(folder, sha)
            if path.is_file():
                try:
                    inst = read_instance(path)
                except (FormatError, OSError, ValueError):
                    continue
                if inst.content_sha256 == sha:
                    self._by_sha[sha] = inst
                    return inst
        for name in names:
            inst = self.instance(name) if is_plain(name) else None
            if inst is not None and inst.content_sha256 == sha:
                self._by_sha[sha] = inst
                return inst
        return None

    def __call__(self, r: dict[str, Any]) -> str | None:
        sha = r.get("instance_sha256")
        if isinstance(sha, str) and len(sha) == 64:
            return sha
        return self.of_name(r.get("instance"))

    def instance(self, name: str) -> Instance | None:
        """The instance the records name ``name`` (None when nothing explains it)."""
        if name not in self._loaded:
            if self._loaders is None:
                self._loaders = instance_loaders(self._records)
            load = self._loaders.get(name)
            if load is None:
                if self._all is None:
                    self._all = shipped_loaders()
                load = self._all.get(name)
            try:
                self._loaded[name] = load() if load is not None else None
            except (FormatError, OSError, ValueError):
                self._loaded[name] = None
        return self._loaded[name]

    def of_name(self, name: Any) -> str | None:
        """The digest of the instance the records name ``name`` (None if none resolves)."""
        inst = self.instance(name) if isinstance(name, str) else None
        return inst.content_sha256 if inst is not None else None
