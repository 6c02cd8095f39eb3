"""Best-known points shipped beside ``best.json``, as MIPLIB ships a solution per instance.

For every instance entry of the store, the verified point behind its best E_angle is kept as
``OUT/best-points/KEY.best.json.gz``: the polished ``bendbench.solution/1`` of a record of that
instance (matched by content digest) whose E_angle is the entry's, gzipped (deterministic bytes:
no time stamp). Before it is written, the point is read back and re-scored by the energy code;
it is shipped only when its E_angle is the entry's within
:data:`bendbench.harness.best.POINT_RTOL`. The entry's ``point`` says where it is, its sha256,
its re-scored E_angle and the record it came from. A point is never believed because a file
says so: :func:`bendbench.harness.best.verify_entries` scores it again whenever the store is
opened.
"""

from __future__ import annotations

import gzip
import hashlib
from collections.abc import Callable
from pathlib import Path
from typing import Any

from bendbench.ground.errors import FormatError
from bendbench.ground.instance import Instance
from bendbench.ground.jsonio import atomic_write_with, dumps_compact_lines, load_json
from bendbench.ground.names import inside, is_plain
from bendbench.harness.best import SEED_RULE, record_rule, ref
from bendbench.harness.records import POINTS
from bendbench.harness.rescore import same_energy, score_point

POINTS_DIR = "best-points"
#: Where the runs that reproduce points keep their records and solutions (under OUT).
POINT_RUNS = f"{POINTS_DIR}/run"


def point_path(key: str) -> str:
    """The shipped point of entry ``key``, relative to the store's folder."""
    return f"{POINTS_DIR}/{key}.best.json.gz"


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
            continue  # shipped here already (verify_entries scored it)
        cands = [(b, r) for b, r in by_sha.get(entry.get("sha256") or "", [])
                 if same_energy(float(r["E_angle"]), e)]
        inst = load(key) if cands and is_plain(key) else None
        shipped = False
        for base, r in sorted(cands, key=lambda c: str(c[1].get("finished_at", ""))):
            if inst is None:
                break
            try:
                src = inside(base, base / r["solution_file"], "solution_file")
                value = score_point(src, inst)[1]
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
