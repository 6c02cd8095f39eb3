"""What new best-known values change: every method's gaps, and the bounds' ratios.

Usage: python benchmarks/best_moves.py [--before REV] [--results results]
       [--out results/best_moves.md]

Compares the best-known values of ``git show REV:results/best.json`` (before) with those of
RESULTS/best.json (after), instance by instance (matched by content digest), and reads the
cells of RESULTS/cells.csv (the committed bench run):

- per method: on how many of its cells the gap to the best known grew (the best known fell),
  the median and largest growth in percentage points, how many cells count as solved (gap at
  most 1e-4) before and after, and its median gap before and after;
- per instance whose best known moved: before, after, the move, who found the new value, and
  the best bound over the best known before and after (results/bounds.md's ratio).

Nothing is rerun.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import subprocess
from pathlib import Path
from statistics import median
from typing import Any

from benchkit import made_by, publish

from bendbench.harness.best import load_best
from bendbench.harness.tables import gap, is_solved

REPO = Path(__file__).resolve().parents[1]
#: A best known counts as moved when it fell by more than this, relative.
MOVED = 1e-6


def _by_sha(instances: dict[str, Any]) -> dict[str, dict[str, Any]]:
    return {e["sha256"]: {**e, "key": k} for k, e in instances.items() if e.get("sha256")}


def before_store(rev: str) -> dict[str, Any]:
    """results/best.json at git revision ``rev``."""
    text = subprocess.run(["git", "show", f"{rev}:results/best.json"], cwd=REPO, check=True,
                          capture_output=True, text=True).stdout
    return json.loads(text)


def _pp(v: float | None) -> str:
    return "-" if v is None else f"{100 * v:.3g}"


def _ratio(bound: Any, e: Any) -> str:
    if not isinstance(bound, (int, float)) or not isinstance(e, (int, float)) or e <= 1e-9:
        return "-"
    return f"{max(bound, 0.0) / e:.3f}"


def method_lines(cells: list[dict[str, str]], before: dict[str, dict[str, Any]],
                 after: dict[str, dict[str, Any]]) -> list[str]:
    """The per-method table (module doc); ``before``/``after``: instance name -> entry."""
    per: dict[str, list[tuple[float | None, str | None, float | None, str | None]]] = {}
    for c in cells:
        if c.get("energy") != "E_angle" or c.get("E_angle") in ("", None):
            continue
        e = float(c["E_angle"])
        b, a = before.get(c["instance"], {}), after.get(c["instance"], {})
        per.setdefault(c["method"], []).append((*gap(e, b.get("E_angle")),
                                                *gap(e, a.get("E_angle"))))
    lines = ["| method | cells | gap grew on | median growth (pp) | largest growth (pp) | "
             "solved before | solved after | median gap before | median gap after |",
             "|---|---|---|---|---|---|---|---|---|"]
    for m in sorted(per):
        rows = per[m]
        grew = [ga - gb for gb, kb, ga, ka in rows if gb is not None and ga is not None
                and kb == ka == "relative" and ga - gb > 1e-9]
        sb = sum(is_solved(gb, kb) for gb, kb, _, _ in rows)
        sa = sum(is_solved(ga, ka) for _, _, ga, ka in rows)
        gb_rel = [gb for gb, kb, _, _ in rows if gb is not None and kb == "relative"]
        ga_rel = [ga for _, _, ga, ka in rows if ga is not None and ka == "relative"]
        lines.append(f"| {m} | {len(rows)} | {len(grew)} | "
                     f"{_pp(median(grew)) if grew else '-'} | {_pp(max(grew)) if grew else '-'} "
                     f"| {sb} | {sa} | {_pp(median(gb_rel)) if gb_rel else '-'} | "
                     f"{_pp(median(ga_rel)) if ga_rel else '-'} |")
    return lines


def instance_lines(before: dict[str, Any], after: dict[str, Any]) -> tuple[list[str], int]:
    """The per-instance table of the moved values and how many moved."""
    bs, rows = _by_sha(before), []
    for key, a in sorted(after.items(), key=lambda kv: (kv[1].get("free_pixels") or 0, kv[0])):
        b = bs.get(a.get("sha256") or "")
        if b is None or not isinstance(b.get("E_angle"), (int, float)) or \
                not isinstance(a.get("E_angle"), (int, float)):
            continue
        eb, ea = float(b["E_angle"]), float(a["E_angle"])
        if not ea < eb - MOVED * max(abs(eb), 1e-12):
            continue
        rows.append(f"| {key} | {a.get('free_pixels')} | {eb:.6g} | {ea:.6g} | "
                    f"{(eb - ea) / eb:.2%} | {(a.get('found_by') or {}).get('method', '')} | "
                    f"{_ratio(b.get('bound'), eb)} | {_ratio(a.get('bound'), ea)} |")
    head = ["| instance | free px | before | after | fell by | found by | bound / best "
            "before | bound / best after |", "|---|---|---|---|---|---|---|---|"]
    return head + rows, len(rows)


def report(rev: str, results: Path) -> str:
    """The whole page."""
    before = before_store(rev)["instances"]
    after = load_best(results / "best.json")["instances"]
    with open(results / "cells.csv", newline="") as f:
        cells = list(csv.DictReader(f))
    inst_rows, moved = instance_lines(before, after)
    by_name_after = {k: v for k, v in after.items()}
    by_name_before = {k: v for k, v in before.items()}
    finite = [float(v["E_angle"]) for v in after.values()
              if isinstance(v.get("E_angle"), (int, float)) and math.isfinite(v["E_angle"])]
    return "\n".join([
        "# What the new best-known values change", "",
        f"{made_by()}; before: `results/best.json` at {rev}, after: `results/best.json` "
        f"({len(finite)} instances), cells: `results/cells.csv`.", "",
        "## Gaps per method", "",
        "A method's gap to the best known grows where the best known fell. Gaps in "
        "percentage points (pp) of the best known; solved: gap at most 1e-4.", "",
        *method_lines(cells, by_name_before, by_name_after), "",
        f"## Best-known values that fell ({moved} instances)", "",
        "The bound over the best known is results/bounds.md's ratio (the best bound in "
        "best.json over its best E_angle): a lower best known raises it.", "",
        *inst_rows, ""])


def main() -> int:
    """Write the page."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--before", default="075741f",
                    help="the git revision whose results/best.json is 'before'")
    ap.add_argument("--results", type=Path, default=REPO / "results")
    ap.add_argument("--out")
    args = ap.parse_args()
    return publish(report(args.before, args.results), args.out)


if __name__ == "__main__":
    raise SystemExit(main())
