"""Names that become paths: a plain-name check, and a check that a path stays inside its folder.

Any name read from data (a suite's ``name``, an instance's ``name``, a suite's library
reference) becomes part of a file name only through :func:`plain_name`: letters, digits and
``. _ - + = @ ,``, starting with a letter or digit, at most ``MAX_NAME`` characters, never
``..``. So a name can neither climb out of its folder (``../x``), nor name another one
(``/abs``, ``a/b``, ``a\\b``), nor hide (``.x``).
"""

from __future__ import annotations

import os
import re
from pathlib import Path

from .errors import FormatError

#: The longest name a path is made of.
MAX_NAME = 200
_PLAIN = re.compile(r"[A-Za-z0-9][A-Za-z0-9._+=@,-]*")


def is_plain(name: object) -> bool:
    """Whether ``name`` is a plain name (the module doc)."""
    return (isinstance(name, str) and 0 < len(name) <= MAX_NAME
            and _PLAIN.fullmatch(name) is not None and ".." not in name)


def plain_name(name: object, what: str) -> str:
    """``name`` if it is a plain name, else a FormatError naming ``what``."""
    if not is_plain(name):
        shown = repr(name)[:80]
        raise FormatError(f"{shown} is not a plain name (letters, digits and . _ - + = @ , "
                          f"only, at most {MAX_NAME} characters, no path, no '..')", what)
    return str(name)


def resolved(path: str | os.PathLike[str], what: str | None) -> Path:
    """``path`` with its links resolved; a loop of links is a FormatError naming ``what``
    (pathlib raises RuntimeError)."""
    try:
        return Path(path).resolve()
    except RuntimeError:
        raise FormatError(f"{str(path)[:80]!r} is a loop of symbolic links", what) from None


def inside(folder: str | os.PathLike[str], path: str | os.PathLike[str], what: str) -> Path:
    """``path`` resolved, if it lies inside ``folder`` (links resolved too), else a
    FormatError naming ``what``."""
    base = resolved(folder, what)
    p = resolved(path, what)
    if p != base and base not in p.parents:
        raise FormatError(f"{str(path)!r} lies outside {str(folder)!r}", what)
    return p


def guard_outputs(outputs: dict[str, str | os.PathLike[str] | None],
                  inputs: dict[str, str | os.PathLike[str] | None]) -> None:
    """Refuse (FormatError, nothing written) an output that is one of the command's own inputs
    (the same file, through any link or spelling) or a directory. ``outputs`` and ``inputs``
    map a flag or argument name to a path (None: not given)."""
    for oflag, out in outputs.items():
        if out is None:
            continue
        o = Path(out)
        if o.is_dir():
            raise FormatError(f"{str(o)!r} is a directory, not a file", oflag)
        for iflag, inp in inputs.items():
            if inp is None:
                continue
            i = Path(inp)
            same = (o.exists() and i.exists() and os.path.samefile(o, i)) or (
                resolved(o, oflag) == resolved(i, iflag))
            if same:
                raise FormatError(f"{str(o)!r} is also the {iflag} ({str(i)!r}): it would be "
                                  "overwritten", oflag)


def guard_trees(trees: dict[str, str | os.PathLike[str]],
                inputs: dict[str, str | os.PathLike[str] | None]) -> None:
    """Refuse (FormatError) an input that lies inside a folder the command replaces or fills
    (a results site, a collection's models): ``trees`` maps a name to the folder."""
    for tflag, tree in trees.items():
        t = resolved(tree, tflag)
        for iflag, inp in inputs.items():
            if inp is None:
                continue
            i = resolved(inp, iflag)
            if i == t or t in i.parents:
                raise FormatError(f"{str(inp)!r} lies inside {str(tree)!r} ({tflag}), which "
                                  "this command rewrites", iflag)



def refuse_links(root: str | os.PathLike[str], names: tuple[str, ...], what: str) -> None:
    """Refuse (FormatError naming ``what``) when any of ``names`` (paths relative to ``root``:
    the folders and files a command writes under it) is a symbolic link: a write there would
    go through the link into whatever it points at."""
    for name in names:
        p = Path(root) / name
        if p.is_symlink():
            raise FormatError(f"{str(p)!r} is a symbolic link: refusing to write through it "
                              "(remove it, or choose another folder)", what)


def output_folder(given: str | os.PathLike[str], what: str) -> Path:
    """``given`` as an output folder: an empty name is refused (it would mean the working
    folder without saying so), as is an existing path that is not a folder."""
    if str(given).strip() == "":
        raise FormatError("is empty: name the output folder (. for this one)", what)
    p = Path(given)
    if p.exists() and not p.is_dir():
        raise FormatError(f"{str(given)!r} is not a folder", what)
    return p
