"""Best-known points shipped beside ``best.json``, as MIPLIB ships a solution per instance.

For every instance entry of the store, the verified point behind its best E_angle is kept as
``OUT/best-points/KEY.best.json.gz``: the polished ``bendbench.solution/1`` of a record of that
instance (matched by content digest) whose E_angle is the entry's, gzipped (deterministic bytes:
no time stamp). Before it is written, the point is read back and re-scored by the energy code;
it is shipped only when its E_angle is the entry's within :data:`POINT_RTOL`. The entry's
``point`` says where it is, its sha256, its re-scored E_angle and the record it came from. A
point is never believed because a file says so: :func:`check_point_file` scores it again.
"""

from __future__ import annotations

import gzip
import hashlib
from collections.abc import Callable
from pathlib import Path
from typing import Any

from bendbench.ground.energy import energy
from bendbench.ground.errors import FormatError
from bendbench.ground.instance import Instance
from bendbench.ground.jsonio import atomic_write_with, dumps_compact_lines, load_json
from bendbench.ground.names import inside, is_plain
from bendbench.ground.solution import Solution, read_solution
from bendbench.harness.best import SEED_RULE, record_rule, ref
from bendbench.harness.records import POINTS

POINTS_DIR = "best-points"
#: Where the runs that reproduce points keep their records and solutions (under OUT).
POINT_RUNS = f"{POINTS_DIR}/run"
#: How close (relative to max(1, |E|)) a point's re-scored E_angle must be to the entry's.
POINT_RTOL = 1e-9


def point_path(key: str) -> str:
    """The shipped point of entry ``key``, relative to the store's folder."""
    return f"{POINTS_DIR}/{key}.best.json.gz"


def same_energy(value: float, e: float) -> bool:
    """Whether a re-scored E_angle ``value`` is the entry's ``e`` (within POINT_RTOL)."""
    return abs(value - e) <= POINT_RTOL * max(1.0, abs(e))


def read_point(path: Path, inst: Instance) -> tuple[Solution, float]:
    """The solution file at ``path`` (gzipped or not) on ``inst`` and its E_angle, re-scored
    by the energy code after the solution reader's checks (box, integers, shapes)."""
    sol = read_solution(path, inst)
    return sol, float(energy(inst, sol.alpha, sol.beta, sol.p_right, sol.p_up).E_angle)


def check_point_file(path: Path, inst: Instance) -> float:
    """The re-scored E_angle of the solution file at ``path`` on ``inst``."""
    return read_point(path, inst)[1]


def ship_points(out: Path, best: dict[str, Any],
                runs: list[tuple[Path, list[dict[str, Any]]]],
                digest: Callable[[dict[str, Any]], str | None],
                load: Callable[[str], Instance | None]) -> list[str]:
    """Write the best point of every entry of ``best`` that a record holds (updating the
    entries' ``point`` in place) into ``out/best-points/``; return the keys left without one.

    Args:
        out: the results folder the store belongs to.
        best: the store, merged.
        runs: (folder, its records): each record's solution file is read inside its folder
            only (``out`` itself, or ``out/best-points/run`` for the reproduction runs).
        digest: record -> its instance's content digest.
        load: instance key -> the instance (None when it cannot be loaded).
    """
    by_sha: dict[str, list[tuple[Path, dict[str, Any]]]] = {}
    for base, records in runs:
        for r in records:
            sha = digest(r)
            if sha and r.get("status") in POINTS and r.get("E_angle") is not None \
                    and record_rule(r) == SEED_RULE and isinstance(r.get("solution_file"), str):
                by_sha.setdefault(sha, []).append((base, r))
    missing = []
    for key, entry in best["instances"].items():
        e = entry.get("E_angle")
        if e is None:
            continue
        have = entry.get("point") or {}
        known = have.get("E_angle") is not None and same_energy(float(have["E_angle"]), e)
        if known and "best_file" not in have and (out / str(have.get("file"))).is_file():
            continue  # shipped here already (check_shipped scores it again)
        cands = [(b, r) for b, r in by_sha.get(entry.get("sha256") or "", [])
                 if same_energy(float(r["E_angle"]), e)]
        inst = load(key) if cands and is_plain(key) else None
        shipped = False
        for base, r in sorted(cands, key=lambda c: str(c[1].get("finished_at", ""))):
            if inst is None:
                break
            try:
                src = inside(base, base / r["solution_file"], "solution_file")
                value = check_point_file(src, inst)
            except (FormatError, OSError, ValueError):
                continue
            if not same_energy(value, e):
                continue
            data = gzip.compress(dumps_compact_lines(load_json(src)).encode(), mtime=0)
            dst = out / point_path(key)
            dst.parent.mkdir(parents=True, exist_ok=True)
            atomic_write_with(dst, lambda tmp, data=data: Path(tmp).write_bytes(data))
            entry["point"] = {"file": point_path(key),
                              "sha256": hashlib.sha256(data).hexdigest(),
                              "E_angle": value, "from": ref(r)}
            shipped = True
            break
        if not shipped and not known:  # a known point elsewhere: in the committed folder
            missing.append(key)
    return missing


def check_shipped(out: Path, best: dict[str, Any], load: Callable[[str], Instance | None]
                  ) -> int:
    """Re-score every point shipped in ``out`` (entries whose ``point`` has no
    ``best_file``): a point file that is missing, unreadable or scores another E_angle than
    its entry is a FormatError naming the entry (a tampered store or point). Returns how many
    were checked."""
    n = 0
    for key, entry in best["instances"].items():
        pt = entry.get("point") or {}
        if not pt or "best_file" in pt or entry.get("E_angle") is None:
            continue
        where = f"instances.{key}.point"
        inst = load(key) if is_plain(key) else None
        if inst is None or inst.content_sha256 != entry.get("sha256"):
            raise FormatError("its instance cannot be rebuilt to score the point", where,
                              str(out / "best.json"))
        path = inside(out, out / str(pt.get("file")), "point.file")
        value = check_point_file(path, inst)
        if not same_energy(value, float(entry["E_angle"])):
            raise FormatError(f"the shipped point scores E_angle {value!r}, the entry says "
                              f"{entry['E_angle']!r}", where, str(out / "best.json"))
        n += 1
    return n

