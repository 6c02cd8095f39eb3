"""Nothing read back is believed: a best-known value counts only after the energy code has
scored its point again (:class:`Rescorer`), from the point shipped beside the store or the
solution file of the record that found it, on the instance its digest names.
"""

from __future__ import annotations

import os
import stat
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

from bendbench.ground.energy import energy
from bendbench.ground.errors import FormatError
from bendbench.ground.instance import Instance
from bendbench.ground.jsonio import sha256_of
from bendbench.ground.names import inside
from bendbench.ground.solution import Solution, read_solution

#: How close (relative to max(1, |E|)) a re-scored E_angle must be to the value stated for it.
POINT_RTOL = 1e-9


#: The repository's committed store (absent in an installation without the repository).
COMMITTED = Path(__file__).resolve().parents[2] / "results" / "best.json"

#: (file identity, instance digest) -> the E_angle re-scored there: a process scores a file
#: once however often it opens the store (a bench merges after every cell).
_SCORED: dict[tuple[Any, ...], float] = {}

def committed_path() -> Path | None:
    """The repository's ``results/best.json``, or None when it is not there."""
    return COMMITTED if COMMITTED.is_file() else None


def same_energy(value: float, e: float) -> bool:
    """Whether a re-scored E_angle ``value`` is the stated ``e`` (within POINT_RTOL)."""
    return abs(value - e) <= POINT_RTOL * max(1.0, abs(e))


def score_point(path: str | os.PathLike[str], inst: Instance) -> tuple[Solution, float]:
    """The solution file at ``path`` (gzipped or not) on ``inst`` and its E_angle (radians
    squared, the seed's energy), re-scored by the energy code after the solution reader's
    checks (box, integers, shapes, bounded reads). The instance is matched by content (the
    store's digest), so the name the file gives it is not checked."""
    sol = read_solution(path, inst, any_name=True)
    return sol, float(energy(inst, sol.alpha, sol.beta, sol.p_right, sol.p_up).E_angle)


#: (content digest, names it may go by) -> the instance of that digest, or None.
InstanceOf = Callable[[str, list[str]], Instance | None]


class Rescorer:
    """Re-scores the points behind a store's values with the energy code before they count.

    ``folder`` is the store's folder: every path a store entry or a record gives is read
    inside it (a ``best_file`` ref inside the committed store's folder, and only when it names
    the committed store), through the bounded readers; ``instance(sha, names)`` rebuilds the
    instance of a content digest (None when it cannot). ``notes`` collects what did not count
    and why.
    """

    def __init__(self, folder: str | os.PathLike[str], instance: InstanceOf) -> None:
        self.folder = Path(folder)
        self.instance = instance
        self.notes: list[str] = []

    def base_of(self, src: Mapping[str, Any]) -> Path | None:
        """The folder a ref's paths are relative to: the committed store's for a ref merged
        from it, the store's own otherwise; None for a ref from any other store."""
        label = src.get("best_file")
        if label is None:
            return self.folder
        ref_path = committed_path()  # merge_stores marks refs with its path
        return ref_path.parent if ref_path is not None and label == str(ref_path) else None

    def score(self, rel: Any, base: Path | None, sha: Any, names: list[str]) -> float | None:
        """The E_angle of the solution file ``rel`` (inside ``base``) on the instance of
        digest ``sha``: None when the file or the instance is not here (or the path leaves
        ``base``), a FormatError when the file is there but is no solution of it."""
        if base is None or not isinstance(rel, str) or not rel or os.path.isabs(rel) \
                or not isinstance(sha, str):
            return None
        try:
            path = inside(base, base / rel, "solution_file")
            st = path.stat()
        except (FormatError, OSError, ValueError):
            return None
        if not stat.S_ISREG(st.st_mode):
            return None
        key = (str(path), st.st_ino, st.st_size, st.st_mtime_ns, sha)
        if key not in _SCORED:
            inst = self.instance(sha, names)
            if inst is None or inst.content_sha256 != sha:
                return None
            _SCORED[key] = score_point(path, inst)[1]
        return _SCORED[key]

    def check(self, rel: Any, base: Path | None, sha: Any, names: list[str], stated: float,
              where: str, path: str | None, whose: str) -> bool:
        """Whether the point ``rel`` (inside ``base``, on the instance of ``sha``) re-scores
        to the E_angle ``stated``: True; False when it cannot be re-scored here; a
        FormatError naming ``where`` in ``path`` when it is no solution of the instance or
        scores another E_angle than ``whose`` (``the entry``, ``the record``) says."""
        try:
            value = self.score(rel, base, sha, names)
        except FormatError as exc:
            raise FormatError(f"its point {str(rel)[:80]!r} is no solution of the instance "
                              f"({exc})", where, path) from None
        if value is None:
            return False
        if not same_energy(value, stated):
            raise FormatError(f"its point scores E_angle {value!r}, {whose} says {stated!r}",
                              where, path)
        return True

    def is_named_file(self, point: Any, base: Path | None) -> bool:
        """Whether a shipped point's file (inside ``base``) has the sha256 the entry gives
        it: True when the entry ships no point or names no digest (the record's solution file
        is scored instead), or when the file is not here (:meth:`check` says so); False when
        the file there has other bytes."""
        if not isinstance(point, dict) or not point.get("file") or base is None:
            return True
        named = point.get("sha256")
        if named is None:
            return True
        try:
            path = inside(base, base / str(point["file"]), "point.file")
            if not path.is_file():
                return True
            return sha256_of(path) == named
        except (FormatError, OSError):
            return True

    def entry_point(self, entry: Mapping[str, Any]) -> tuple[Any, Path | None]:
        """(path, folder) of the point behind an entry's E_angle: its shipped point, else the
        solution file of the record that found it."""
        pt = entry.get("point")
        if isinstance(pt, dict) and pt.get("file"):
            return pt["file"], self.base_of(pt)
        by = entry.get("found_by")
        by = by if isinstance(by, dict) else {}
        return by.get("solution_file"), self.base_of(by)


