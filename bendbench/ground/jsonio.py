"""Strict JSON reading and atomic, deterministic JSON writing.

Reading rejects what Python's ``json`` module lets through by default (``NaN``,
``Infinity``, duplicate keys). Writing goes to a temporary file in the target's folder and
is renamed over the target only once complete, so an interrupted write never leaves a
partial file under the final name.
"""

from __future__ import annotations

import gzip
import hashlib
import io
import json
import math
import os
import re
import stat
import tempfile
import zlib
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any, BinaryIO, TextIO

from bendbench.ground.errors import FormatError, shorten


def _reject_constant(name: str) -> Any:
    raise FormatError(f"{name} is not a number JSON allows")


def _no_duplicates(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, v in pairs:
        if k in out:
            raise FormatError("appears twice", field=k)
        out[k] = v
    return out


#: The largest input file read (bytes), as stored and once decompressed: a larger one is
#: refused as it is read. 256 MiB holds a 2048 x 2048 grid's solution with room to spare and
#: keeps a read (bytes, decompressed bytes and text) well below 1 GiB.
MAX_FILE_BYTES = 1 << 28
#: The hidden temporary files this process writes: ``.NAME.PID.tmpXXXX`` beside their target.
_TMP = re.compile(r"^\.(?P<name>.+)\.(?P<pid>\d+)\.tmp[^/]*$")


def open_regular(path: str | os.PathLike[str]) -> BinaryIO:
    """``path`` opened for reading in binary, only if it is (or a symlink resolves to) a
    regular file: a folder, a device (``/dev/zero``) or a FIFO is a FormatError, and a FIFO
    is never waited on (opened non-blocking, checked with ``fstat`` before any read)."""
    p = str(path)
    try:
        fd = os.open(p, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))
    except OSError as exc:
        raise FormatError(f"cannot read: {exc.strerror or exc}", path=p) from None
    try:
        mode = os.fstat(fd).st_mode
        if not stat.S_ISREG(mode):
            kind = ("a folder" if stat.S_ISDIR(mode) else "a FIFO" if stat.S_ISFIFO(mode)
                    else "a device" if stat.S_ISCHR(mode) or stat.S_ISBLK(mode) else "a socket")
            raise FormatError(f"is {kind}, not a regular file", path=p)
        return os.fdopen(fd, "rb")
    except BaseException:
        os.close(fd)
        raise


def read_bytes(path: str | os.PathLike[str], limit: int = MAX_FILE_BYTES) -> bytes:
    """A regular file's bytes (:func:`open_regular`), at most ``limit``: the cap holds as the
    bytes are read, whatever the file's stated size."""
    p = str(path)
    try:
        with open_regular(p) as fh:
            data = fh.read(limit + 1)
    except OSError as exc:
        raise FormatError(f"cannot read: {exc.strerror or exc}", path=p) from None
    if len(data) > limit:
        raise FormatError(f"is more than the {limit} bytes read", path=p)
    return data


def gunzipped(data: bytes, path: str, limit: int = MAX_FILE_BYTES) -> bytes:
    """``data`` decompressed when it is gzip (by its magic bytes; at most ``limit`` bytes,
    capped while decompressing), else ``data``; a broken or oversized stream is a
    FormatError naming ``path``."""
    if data[:2] != b"\x1f\x8b":
        return data
    try:
        with gzip.GzipFile(fileobj=io.BytesIO(data)) as gz:
            out = gz.read(limit + 1)
    except (OSError, EOFError, zlib.error) as exc:
        raise FormatError(f"not a readable gzip file ({type(exc).__name__})", path=path) from None
    if len(out) > limit:
        raise FormatError(f"decompresses to more than the {limit} bytes read", path=path)
    return out


def read_text(path: str | os.PathLike[str], limit: int = MAX_FILE_BYTES) -> str:
    """A UTF-8 text file (:func:`read_bytes`), or a gzip file of one (:func:`gunzipped`);
    any problem is a FormatError."""
    p = str(path)
    try:
        return gunzipped(read_bytes(p, limit), p, limit).decode("utf-8")
    except UnicodeDecodeError:
        raise FormatError("not UTF-8 text", path=p) from None


#: The longest number token a JSON file may hold (characters): 64-bit integers and floats in
#: full precision fit; Python's own limits (4300 digits, float overflow) are never reached.
MAX_NUMBER_CHARS = 40


def _bounded_int(token: str) -> int:
    if len(token) > 20:  # a sign and 19 digits: every 64-bit integer
        raise FormatError(f"an integer of {len(token)} characters is more than a 64-bit one")
    return int(token)


def _bounded_float(token: str) -> float:
    if len(token) > MAX_NUMBER_CHARS:
        raise FormatError(f"a number of {len(token)} characters is longer than the "
                          f"{MAX_NUMBER_CHARS} read")
    return float(token)  # a short token that overflows is inf: the field's check names it


#: A surrogate escape (``\\uD800``-``\\uDFFF``) in JSON text: the only way a lone surrogate gets
#: into a parsed string (UTF-8 text cannot hold one).
_SURROGATE_ESCAPE = re.compile(r"\\u[dD][89a-fA-F]")


def _no_lone_surrogates(obj: Any) -> None:
    """A FormatError when a string of ``obj`` (a key or a value) holds a lone surrogate,
    which no file name, label or UTF-8 output can carry."""
    if isinstance(obj, str):
        try:
            obj.encode("utf-8")
        except UnicodeEncodeError:
            raise FormatError(f"a string holds a lone surrogate ({shorten(obj, 40)})") from None
    elif isinstance(obj, dict):
        for k, v in obj.items():
            _no_lone_surrogates(k)
            _no_lone_surrogates(v)
    elif isinstance(obj, list):
        for v in obj:
            if isinstance(v, (str, dict, list)):
                _no_lone_surrogates(v)


def loads(text: str, where: str | None = None) -> Any:
    """One JSON document, strictly (no NaN, Infinity or duplicate keys, no lone surrogates;
    nesting within Python's recursion limit); any problem is a FormatError attributed to
    ``where``."""
    try:
        obj = json.loads(text, parse_constant=_reject_constant, object_pairs_hook=_no_duplicates,
                         parse_int=_bounded_int, parse_float=_bounded_float)
        if _SURROGATE_ESCAPE.search(text):  # only then can a string hold one
            _no_lone_surrogates(obj)
        return obj
    except FormatError as exc:
        raise exc.at(where) if where else exc from None
    except json.JSONDecodeError as exc:
        raise FormatError(f"bad JSON at line {exc.lineno} column {exc.colno}: {exc.msg}",
                          path=where) from None
    except RecursionError:
        raise FormatError("nested too deeply to read", path=where) from None


def load_json(path: str | os.PathLike[str]) -> Any:
    """Read one JSON document strictly; any problem becomes a :class:`FormatError`."""
    return loads(read_text(path), str(path))


def _tmp_name(target: Path) -> tuple[str, str]:
    """(prefix, suffix) of a temporary file beside ``target``: hidden, with this process's
    id, keeping the target's suffix (writers that choose a format by suffix need it)."""
    return f".{target.name}.{os.getpid()}.tmp", target.suffix


def clean_stale(folder: str | os.PathLike[str], mine: bool = False) -> list[Path]:
    """Remove the temporary files in ``folder`` left by writers that were killed (their
    process no longer runs), and with ``mine`` this process's own (for a caller that knows
    none of its writers is open: an interrupt can land between a temporary file's creation
    and the code that would remove it); return what was removed."""
    out = []
    try:
        names = os.listdir(folder)
    except OSError:
        return out
    for name in names:
        m = _TMP.match(name)
        if m is None:
            continue
        pid = int(m.group("pid"))
        if (pid == os.getpid() and not mine) or (pid != os.getpid() and _alive(pid)):
            continue
        p = Path(folder) / name
        try:
            p.unlink()
            out.append(p)
        except OSError:
            pass
    return out


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _publish(tmp: str, target: Path) -> None:
    """Give the finished temporary file the mode a plain ``open`` would (0666 less the
    umask; mkstemp makes it 0600) and rename it over ``target``."""
    mask = os.umask(0)
    os.umask(mask)
    os.chmod(tmp, 0o666 & ~mask)
    os.replace(tmp, target)


@contextmanager
def atomic_open(path: str | os.PathLike[str], mode: str = "w") -> Iterator[TextIO]:
    """Open a temporary file next to ``path``; rename it to ``path`` only on success.

    On any exception the temporary file is removed and ``path`` is left as it was; temporary
    files of killed writers in the folder are removed first.
    """
    target = Path(path).absolute()  # the rename must not depend on the working directory
    target.parent.mkdir(parents=True, exist_ok=True)
    clean_stale(target.parent)
    prefix, suffix = _tmp_name(target)
    fd, tmp = tempfile.mkstemp(prefix=prefix, suffix=suffix, dir=target.parent)
    try:
        with os.fdopen(fd, mode, encoding=None if "b" in mode else "utf-8") as fh:
            yield fh  # type: ignore[misc]
            fh.flush()
            os.fsync(fh.fileno())
        _publish(tmp, target)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise


def atomic_write_with(path: str | os.PathLike[str], write: Callable[[str], None]) -> None:
    """Call ``write(tmp_path)`` to produce a file, then rename it to ``path``.

    For writers that insist on a file name (Pyomo, HiGHS, matplotlib). The temporary name keeps
    the target's suffix so writers that choose a format by suffix still work; it is removed if
    ``write`` fails, and temporary files of killed writers in the folder are removed first.
    """
    target = Path(path).absolute()
    target.parent.mkdir(parents=True, exist_ok=True)
    clean_stale(target.parent)
    prefix, suffix = _tmp_name(target)
    fd, tmp = tempfile.mkstemp(prefix=prefix, suffix=suffix, dir=target.parent)
    os.close(fd)
    try:
        write(tmp)
        _publish(tmp, target)
    except BaseException:
        for aux in (tmp, *(str(Path(tmp).with_suffix(s)) for s in (".col", ".row"))):
            try:
                os.unlink(aux)
            except FileNotFoundError:
                pass
        raise


#: The gzip level of the files written gzipped: the first of zlib's lazy-matching levels, a
#: fraction of the time of levels 6 (the gzip tool's default) and 9 (Python's) for files within
#: a few per cent of their sizes (results/gzip_levels.md).
GZIP_LEVEL = 4


def gzip_into(path: str | os.PathLike[str], data: bytes) -> None:
    """Write ``data`` gzipped (:data:`GZIP_LEVEL`, no name, no timestamp) to ``path`` as it
    is (not atomically: for a writer's temporary file)."""
    with open(path, "wb") as raw, gzip.GzipFile(filename="", mode="wb", fileobj=raw, mtime=0,
                                                compresslevel=GZIP_LEVEL) as dst:
        dst.write(data)


def write_gzipped(path: str | os.PathLike[str], data: bytes) -> None:
    """Write ``data`` gzipped (:func:`gzip_into`) to ``path`` atomically."""
    atomic_write_with(path, lambda tmp: gzip_into(tmp, data))


def gzip_in_place(path: str | os.PathLike[str]) -> Path:
    """The file at ``path`` gzipped beside itself (``PATH.gz``, atomically) and removed; the
    new path."""
    p = Path(path)
    gz = p.with_name(p.name + ".gz")
    with open_regular(p) as fh:
        write_gzipped(gz, fh.read())
    p.unlink()
    return gz


def sha256_of(path: str | os.PathLike[str]) -> str:
    """Hex sha256 of a regular file's bytes (:func:`open_regular`: never a device or FIFO)."""
    h = hashlib.sha256()
    with open_regular(path) as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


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
