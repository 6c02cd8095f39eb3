"""Strict JSON reading and atomic, deterministic JSON writing.

Reading rejects what Python's ``json`` module lets through by default (``NaN``,
``Infinity``, duplicate keys). Writing goes to a temporary file in the target's folder and
is renamed over the target only once complete, so an interrupted write never leaves a
partial file under the final name.
"""

from __future__ import annotations

import json
import math
import os
import tempfile
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any, TextIO

from bendbench.ground.errors import FormatError


def _reject_constant(name: str) -> Any:
    raise FormatError(f"{name} is not a number JSON allows")


def _no_duplicates(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, v in pairs:
        if k in out:
            raise FormatError("appears twice", field=k)
        out[k] = v
    return out


def load_json(path: str | os.PathLike[str]) -> Any:
    """Read one JSON document strictly; any problem becomes a :class:`FormatError`."""
    p = str(path)
    try:
        with open(p, encoding="utf-8") as fh:
            text = fh.read()
    except OSError as exc:
        raise FormatError(f"cannot read: {exc.strerror or exc}", path=p) from None
    except UnicodeDecodeError:
        raise FormatError("not UTF-8 text", path=p) from None
    try:
        return json.loads(text, parse_constant=_reject_constant, object_pairs_hook=_no_duplicates)
    except FormatError as exc:
        raise exc.at(p) from None
    except json.JSONDecodeError as exc:
        raise FormatError(f"bad JSON at line {exc.lineno} column {exc.colno}: {exc.msg}",
                          path=p) from None


@contextmanager
def atomic_open(path: str | os.PathLike[str], mode: str = "w") -> Iterator[TextIO]:
    """Open a temporary file next to ``path``; rename it to ``path`` only on success.

    On any exception the temporary file is removed and ``path`` is left as it was.
    """
    target = Path(path).absolute()  # the rename must not depend on the working directory
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".part", dir=target.parent)
    try:
        with os.fdopen(fd, mode, encoding=None if "b" in mode else "utf-8") as fh:
            yield fh  # type: ignore[misc]
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, target)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise


def atomic_write_with(path: str | os.PathLike[str], write: Callable[[str], None]) -> None:
    """Call ``write(tmp_path)`` to produce a file, then rename it to ``path``.

    For writers that insist on a file name (Pyomo, HiGHS, matplotlib). The temporary name keeps
    the target's suffix so writers that choose a format by suffix still work.
    """
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{target.stem}.", suffix=target.suffix, dir=target.parent)
    os.close(fd)
    try:
        write(tmp)
        os.replace(tmp, target)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise


def dumps_compact_lines(obj: dict[str, Any]) -> str:
    """Serialise a flat-ish dict: one top-level key a line, values compact, keys in order.

    Deterministic: floats use Python's shortest round-trip repr, so equal inputs give equal
    bytes. NaN and infinities are refused (``allow_nan=False``).
    """
    lines = []
    for k, v in obj.items():
        lines.append(f"  {json.dumps(k)}: {json.dumps(v, separators=(',', ':'), allow_nan=False)}")
    return "{\n" + ",\n".join(lines) + "\n}\n"


def write_text(path: str | os.PathLike[str], text: str) -> None:
    """Write ``text`` to ``path`` atomically (UTF-8)."""
    with atomic_open(path) as fh:
        fh.write(text)


def write_json(path: str | os.PathLike[str], obj: dict[str, Any]) -> None:
    """Write ``obj`` atomically with :func:`dumps_compact_lines`."""
    write_text(path, dumps_compact_lines(obj))


def is_number(v: Any) -> bool:
    """True for a finite JSON number (int or float, not bool)."""
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def is_int(v: Any) -> bool:
    """True for a JSON integer (not bool, not float)."""
    return isinstance(v, int) and not isinstance(v, bool)
