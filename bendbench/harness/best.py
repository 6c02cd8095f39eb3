"""The best-known store (``best.json``, ``bendbench.best/1``): per instance the best verified
E_angle and the best proven bound, with the records that gave them."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from bendbench.ground.jsonio import load_json, write_json
from bendbench.harness.records import POINTS, VERIFIED

BEST_FORMAT = "bendbench.best/1"


def update_best(path: Path, recs: list[dict[str, Any]]) -> dict[str, Any]:
    """Merge ``recs`` into the best-known file at ``path`` (``bendbench.best/1``) and rewrite it
    atomically: per instance the least verified polished E_angle (with the record's run, cell,
    method and time) and the greatest bound proven on min E_angle by a global solver."""
    best: dict[str, Any] = {"format": BEST_FORMAT, "instances": {}}
    if path.exists():
        old = load_json(path)
        if isinstance(old, dict) and old.get("format") == BEST_FORMAT:
            best = old
    table = best["instances"]
    for r in recs:
        if r.get("status") not in POINTS or r.get("E_angle") is None:
            continue
        entry = table.setdefault(r["instance"], {"free_pixels": r.get("free_pixels")})
        ref = {"run_id": r.get("run_id"), "cell": r["cell"], "method": r.get("method"),
               "total_s": r.get("total_s"), "git_commit": r.get("git_commit")}
        if entry.get("E_angle") is None or r["E_angle"] < entry["E_angle"]:
            entry["E_angle"] = r["E_angle"]
            entry["found_by"] = ref
        if r.get("bound_of") == "min E_angle" and r.get("bound") is not None \
                and r.get("status") in VERIFIED:
            b = float(r["bound"])
            if entry.get("bound") is None or b > entry["bound"]:
                entry["bound"] = b
                entry["bound_by"] = ref
    for entry in table.values():
        if entry.get("E_angle") is not None and entry.get("bound") is not None:
            e, b = entry["E_angle"], entry["bound"]
            entry["gap"] = (e - b) / max(abs(e), 1e-6)
    best["instances"] = dict(sorted(table.items()))
    write_json(path, best)
    return best
