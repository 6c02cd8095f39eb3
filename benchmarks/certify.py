"""Certified optima: how far the exact MIQP gets, and what hull McCormick and tight jumps buy.

Usage: python benchmarks/certify.py [--records FILE ...] [--best results/best.json]
       [--out results/certify.md]

Reads the bench records of the certification suites (default: every record file under
``results/certify-small/records`` and ``results/certify/records``, made by ``bendbench bench
--suite instances/suites/certify-small.json --out results/certify-small`` and ``--suite
certify --out results/certify``), merges their verified points and proven bounds into the
best-known file (``bendbench.harness.best.update_best``: ``results/best.json``) and writes a
report:

- per instance: the best verified E_angle, the best proven bound, whether it is certified
  (a global solver proved optimality and (E_angle - max(bound, 0)) / max(|E_angle|, 1e-6)
  <= 1e-4 for the project's own polished E_angle of the solver's point; E_angle >= 0 always)
  and by which solver and variant, in how many seconds;
- per (size, solver, variant): cells run, the solver's "optimal" statuses, certificates, the
  shifted geometric mean of the time to certify (shift 10 s; a cell without a certificate
  counts at its time limit), nodes;
- per solver: the speed-up of hull McCormick and of tight jumps, SGM(variant) / SGM(hull,
  tight) over the instances where both ran (the paper's statement is paper McCormick, free
  jumps), and the largest size whose every instance was certified within the limit.

Every figure comes from the records; nothing is rerun.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
from collections import defaultdict
from pathlib import Path
from typing import Any

from bendbench.ground.jsonio import write_text
from bendbench.harness.best import update_best
from bendbench.harness.gaps import GAP_FLOOR
from bendbench.harness.identity import Digests
from bendbench.harness.records import VERIFIED, all_records, results_root
from bendbench.harness.tables import SOLVED_GAP, latest_cells, shifted_geomean

REPO = Path(__file__).resolve().parents[1]
DEFAULT_DIRS = ("results/certify-small/records", "results/certify/records",
                "results/certify-gauge/records", "results/certify-gauge-scip/records")
VARIANTS = (("hull", "tight"), ("hull", "free"), ("paper", "tight"), ("paper", "free"),
            ("gauge", "forest"))


def certified(r: dict[str, Any]) -> bool:
    """A proof of optimality whose bound is within 1e-4 (relative) of the verified E_angle."""
    e, b = r.get("E_angle"), r.get("bound")
    if r.get("status") != "optimal" or r.get("bound_of") != "min E_angle" or e is None \
            or b is None:
        return False
    # E_angle is a sum of squares: 0 is a bound too (the lines instances' optimum is 0, where
    # a solver's bound of -4e-9 would otherwise be a relative gap of 4e-3 with the 1e-6 floor)
    return (e - max(b, 0.0)) / max(abs(e), GAP_FLOOR) <= SOLVED_GAP


def certify_time(r: dict[str, Any]) -> float:
    """Seconds to a certified optimum: the cell's total time if it certified one, else its time
    limit (a solver's "optimal" on the paper's McCormick is the optimum of a relaxation whose
    point is worse than its bound: not a certificate, so it counts at the limit)."""
    if certified(r):
        return float(r["total_s"])
    return max(float(r.get("time_limit") or 0.0), float(r.get("total_s") or 0.0))


def variant(r: dict[str, Any]) -> tuple[str, str]:
    """(mccormick, jump_bounds) of a record's formulation options; ("gauge", "forest") for
    ``miqp_gauge`` (hull McCormick on the cycle edges, the gauge fixed on a forest)."""
    if r.get("formulation") == "miqp_gauge":
        return "gauge", "forest"
    o = r.get("options") or {}
    return str(o.get("mccormick", "paper")), str(o.get("jump_bounds", "free"))


def vlabel(v: tuple[str, str]) -> str:
    """A variant as the tables print it."""
    return "miqp_gauge" if v == ("gauge", "forest") else "+".join(v)


def _f(v: float | None, d: int = 4) -> str:
    return "-" if v is None or (isinstance(v, float) and math.isnan(v)) else f"{v:.{d}g}"


def gauge_table(groups: dict[tuple[int, str, tuple[str, str]], list[dict[str, Any]]],
                side: dict[str, int]) -> list[str]:
    """Per instance and solver: miqp_gauge's time to certify beside miqp_exact's (hull +
    tight), their ratio, and whether the two certified optima agree (within 1e-4)."""
    rows = []
    for (s, solver, v), rs in sorted(groups.items()):
        if v != ("gauge", "forest"):
            continue
        ref = {r["instance"]: r for r in groups.get((s, solver, ("hull", "tight")), [])}
        for r in sorted(rs, key=lambda r: r["instance"]):
            x = ref.get(r["instance"])
            if x is None:
                continue
            tg, tx = certify_time(r), certify_time(x)
            agree = "-"
            if certified(r) and certified(x):
                e1, e2 = float(r["E_angle"]), float(x["E_angle"])
                agree = "yes" if abs(e1 - e2) <= SOLVED_GAP * max(abs(e1), abs(e2), GAP_FLOOR) \
                    else f"no ({e1:.7g} vs {e2:.7g})"
            rows.append(f"| {r['instance']} | {side[r['instance']]} | {solver} | "
                        f"{_f(tx, 3)}{'' if certified(x) else ' (not certified)'} | "
                        f"{_f(tg, 3)}{'' if certified(r) else ' (not certified)'} | "
                        f"{_f(tx / tg if tg > 0 else math.nan, 3)} | {agree} |")
    if not rows:
        return []
    return ["", "## miqp_gauge beside miqp_exact, per instance", "",
            "Seconds to certify (the cell's limit when it did not), the ratio exact / gauge "
            "(above 1: the gauge-fixed model is faster), and whether both certified the same "
            "optimum (relative 1e-4).", "",
            "| instance | size | solver | miqp_exact hull+tight (s) | miqp_gauge (s) | ratio | "
            "same optimum |", "|---|---|---|---|---|---|---|", *rows]


def report(records: list[dict[str, Any]]) -> str:
    """The Markdown report of the module doc from the (latest per cell) records."""
    latest = latest_cells(records)
    cells = [r for r in latest if r.get("status") != "skipped"]
    skipped = [r for r in latest if r.get("status") == "skipped"]
    by_inst: dict[str, list[dict[str, Any]]] = defaultdict(list)
    for r in cells:
        by_inst[r["instance"]].append(r)
    side = {r["instance"]: max(int(r.get("width") or 0), int(r.get("height") or 0))
            for r in cells}
    out = ["## Per instance", "",
           "| instance | size | free px | best E_angle | best bound | certified | by | "
           "seconds | note |", "|---|---|---|---|---|---|---|---|---|"]
    cert_at: dict[int, list[bool]] = defaultdict(list)
    for name in sorted(by_inst, key=lambda n: (side[n], n)):
        rs = by_inst[name]
        best = min((r["E_angle"] for r in rs if r.get("E_angle") is not None), default=None)
        bounds = [r["bound"] for r in rs if r.get("bound") is not None
                  and r.get("bound_of") == "min E_angle" and r.get("status") in VERIFIED]
        bound = max(bounds, default=None)
        proofs = sorted((r for r in rs if certified(r)), key=lambda r: float(r["total_s"]))
        cert_at[side[name]].append(bool(proofs))
        by = (f"{proofs[0]['solver']} {vlabel(variant(proofs[0]))}" if proofs else "")
        note = ""
        if best is not None and bound is not None and bound > best + 1e-6 * max(1.0, abs(best)):
            over = [r for r in rs if r.get("bound") == bound][0]
            note = (f"{over['solver']}'s bound is {bound - best:.2g} above a verified point "
                    "(its tolerance)")
        out.append(f"| {name} | {side[name]} | {rs[0].get('free_pixels')} | {_f(best, 7)} | "
                   f"{_f(bound, 7)} | {'yes' if proofs else 'no'} | {by} | "
                   f"{_f(float(proofs[0]['total_s']), 3) if proofs else '-'} | {note} |")
    largest = max((s for s, v in cert_at.items() if all(v)
                   and all(all(cert_at[t]) for t in cert_at if t < s)), default=None)
    out += ["", "## Per size, solver and variant", "",
            "Solver optimal: the solver's own status; certified: that and a bound within 1e-4 "
            "of the verified E_angle of its point. Time to certify: shifted geometric mean "
            "(shift 10 s) over the cells, a cell without a certificate counted at its limit.", "",
            "| size | solver | mccormick + jumps | cells | solver optimal | certified | "
            "SGM time to certify (s) | max certified (s) | median nodes |",
            "|---|---|---|---|---|---|---|---|---|"]
    groups: dict[tuple[int, str, tuple[str, str]], list[dict[str, Any]]] = defaultdict(list)
    for r in cells:
        groups[(side[r["instance"]], str(r["solver"]), variant(r))].append(r)
    ordered = sorted(groups.items(), key=lambda kv: (
        kv[0][0], kv[0][1], VARIANTS.index(kv[0][2]) if kv[0][2] in VARIANTS else len(VARIANTS)))
    for (s, solver, v), rs in ordered:
        proofs = [float(r["total_s"]) for r in rs if certified(r)]
        nodes = sorted(int(r["nodes"]) for r in rs if r.get("nodes") is not None)
        opt = sum(r.get("status") == "optimal" for r in rs)
        out.append(f"| {s} | {solver} | {vlabel(v)} | {len(rs)} | {opt} | {len(proofs)} | "
                   f"{_f(shifted_geomean([certify_time(r) for r in rs]), 3)} | "
                   f"{_f(max(proofs), 3) if proofs else '-'} | "
                   f"{nodes[len(nodes) // 2] if nodes else '-'} |")
    out += ["", "## Speed-ups of hull McCormick, tight jumps and the gauge-fixed model", "",
            "SGM time to certify of a variant / that of hull + tight, per solver and size, over "
            "the instances where both ran (above 1: hull + tight is faster). paper + free is "
            "the paper's statement; miqp_gauge is the gauge-fixed model (below 1: it is "
            "faster).", "",
            "| size | solver | variant | instances | SGM variant (s) | SGM hull+tight (s) | "
            "ratio |", "|---|---|---|---|---|---|---|"]
    for (s, solver, v), rs in ordered:
        if v == ("hull", "tight"):
            continue
        ref = {r["instance"]: r for r in groups.get((s, solver, ("hull", "tight")), [])}
        both = [r for r in rs if r["instance"] in ref]
        if not both:
            continue
        a = shifted_geomean([certify_time(r) for r in both])
        b = shifted_geomean([certify_time(ref[r["instance"]]) for r in both])
        out.append(f"| {s} | {solver} | {vlabel(v)} | {len(both)} | {_f(a, 3)} | "
                   f"{_f(b, 3)} | {_f(a / b if b > 0 else math.nan, 3)} |")
    out += gauge_table(groups, side)
    summary = ["## Summary", "",
               f"Certified (relative gap <= {SOLVED_GAP:g}): "
               + ", ".join(f"{sum(v)} of {len(v)} at {s}x{s}" for s, v in sorted(cert_at.items()))
               + ". Largest size with every instance certified within the cells' limits: "
               + (f"{largest}x{largest}." if largest else "none."), ""]
    if skipped:
        why = sorted({f"{r.get('method')}: {r.get('message')}" for r in skipped})
        summary += [f"Skipped cells: {len(skipped)} ({'; '.join(why)[:600]}).", ""]
    return "\n".join(summary + out) + "\n"


def main() -> int:
    """Merge the certification records into the best-known file and write the report."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--records", nargs="+", help="record files (default: the two suites')")
    ap.add_argument("--best", default="results/best.json")
    ap.add_argument("--out", default="results/certify.md")
    args = ap.parse_args()
    files = ([Path(f) for f in args.records] if args.records else
             sorted(p for d in DEFAULT_DIRS for p in (REPO / d).glob("*.jsonl")))
    records = all_records(files)
    if not records:
        print("no certification records found", file=sys.stderr)
        return 1
    digests = Digests(records, folders=[results_root(f) for f in files])
    for f in files:  # each file's points are read inside its own results folder
        update_best(Path(args.best), all_records([f]), os.path.relpath(f, Path(args.best).parent),
                    digests, os.path.relpath(results_root(f), Path(args.best).parent))
    cmd = "python benchmarks/certify.py " + " ".join(sys.argv[1:])
    text = (f"# Certified optima\n\n`{cmd}`, from {len(records)} records in "
            + ", ".join(f"`{f.relative_to(REPO) if f.is_relative_to(REPO) else f}`"
                        for f in files)
            + f" (runs {', '.join(sorted({str(r.get('run_id')) for r in records}))}; "
            f"machine: {records[0].get('machine', {}).get('cpu', '?')}, "
            f"{records[0].get('machine', {}).get('cores', '?')} cores). The merged optima and "
            f"bounds are in `{args.best}`.\n\n" + report(records))
    write_text(args.out, text)
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
