"""Proven lower bounds on min E_angle (``bendbench bound``): how close they come to the best
known points, and the optima they certify.

Usage: python benchmarks/bounds.py [--records FILE ...] [--greedy-records FILE ...]
       [--best results/best.json]
       [--out results/bounds.md]

Reads the bound records (default: every ``bounds-*.jsonl`` of ``results/D/records`` for the
folders D of RECORD_DIRS, made by the commands of ``make bench-bounds``) and the full sketches'
bench records (``--greedy-records``), merges them into the best-known file
(``bendbench.harness.best.merge``, each file named by its path; a record's point that is its
instance's best shipped into best-points/, as the report ships the bench's) and writes, from
the records alone:

- per instance and method: the fold bound, the plain block bound and the two combined (the
  bound is the largest, or after the Lagrangian steps), over the best known E_angle (best.json,
  verified points only), with the blocks, the block statuses and the seconds;
- the issue's targets by group (16x16, 32x32, 64x64 grids and the downsampled sketches of the
  default suite): the least ratio and how many instances reach it, and the same for each
  bound of the records alone (fold, plain blocks, combined);
- the lift search's parts per instance (B_sing, the singular classes, R_0, seconds);
- the instances the single exact block or the lift search certifies (10x10, 12x12):
  certified or not, seconds;
- for the sketches at full resolution, greedy's E_angle (its records) over the bound: how far
  BendFields' algorithm is at most from the optimum.

Nothing is rerun.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent))
import benchkit  # noqa: E402

from bendbench.ground.jsonio import write_json  # noqa: E402
from bendbench.harness.best import merge, open_store  # noqa: E402
from bendbench.harness.gaps import CERTIFY_GAP, relative_gap  # noqa: E402
from bendbench.harness.identity import Digests  # noqa: E402
from bendbench.harness.points import ship_points  # noqa: E402
from bendbench.harness.records import POINTS, VERIFIED, all_records, results_root  # noqa: E402
from bendbench.harness.rescore import Rescorer  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
#: The issue's targets: (group, what it holds, least bound / best known).
TARGETS = (("16x16", "the default suite's 16x16 grids", 0.9),
           ("32x32", "its 32x32 grids", 0.8),
           ("64x64", "its 64x64 grids", 0.7),
           ("sketch-d4", "its two sketches downsampled by 4", 0.7))
#: Where make bench-bounds writes its bound records (under results/).
RECORD_DIRS = ("certify-12", "bounds", "sketches-full", "lift-16", "lift-32", "lift-64")
#: The parts of a bound record (``bound_method``) measured alone in the targets' table.
PARTS = ("fold_bound", "plain_bound", "split_bound", "lift_bound")


def group(rec: dict[str, Any]) -> str | None:
    """The target group of a record's instance (None: none)."""
    name = str(rec.get("instance"))
    if name.startswith("sketch-"):
        return "sketch-d4" if name.endswith("-d4") else "sketch-full"
    w, h = rec.get("width"), rec.get("height")
    if w == h and w in (16, 32, 64):
        return f"{w}x{w}"
    if w == h and w in (10, 12):
        return "certify"
    return None


def best_bounds(recs: list[dict[str, Any]], canonical: dict[str, str] | None = None
                ) -> dict[str, dict[str, Any]]:
    """Per instance (its best-known entry's name, ``canonical`` mapping every alias to it), the
    bound records that count (verified, bounding min E_angle), the best of each method kept."""
    out: dict[str, dict[str, Any]] = {}
    for r in recs:
        if r.get("solver") != "bound" or r.get("status") not in VERIFIED \
                or r.get("bound_of") != "min E_angle" or r.get("bound") is None:
            continue
        name = str(r["instance"])
        per = out.setdefault((canonical or {}).get(name, name), {})
        m = str(r.get("method"))
        if m not in per or r["bound"] > per[m]["bound"]:
            per[m] = r
    return out


def ratio_of(bound: float, e: float | None) -> float | None:
    """bound / e, 1 where e is 0 (a zero energy is optimal, every bound >= 0 certifies it),
    None without e."""
    if e is None:
        return None
    return 1.0 if abs(e) <= 1e-9 and bound >= -1e-9 else bound / e


def fmt(v: float | None, d: int = 4) -> str:
    """A number for the tables."""
    return "-" if v is None else f"{v:.{d}g}"


def reached(ratios: list[float], target: float) -> str:
    """'K/N, least R': how many of the ratios reach the target, of how many, and the least."""
    if not ratios:
        return "-"
    return f"{sum(x >= target for x in ratios)}/{len(ratios)}, least {fmt(min(ratios), 3)}"


def main(argv: list[str] | None = None) -> int:
    """Write the report (module doc)."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--records", nargs="+", type=Path, help="record files (default: "
                    f"results/{{{','.join(RECORD_DIRS)}}}/records/bounds-*.jsonl)")
    ap.add_argument("--best", type=Path, default=REPO / "results" / "best.json")
    ap.add_argument("--greedy-records", nargs="*", type=Path,
                    default=sorted((REPO / "results" / "sketches-full" / "records"
                                    ).glob("sketches-full-*.jsonl")),
                    help="records with greedy's runs of the full-size sketches")
    ap.add_argument("--out")
    args = ap.parse_args(argv)
    files = args.records or sorted(p for d in RECORD_DIRS
                                   for p in (REPO / "results" / d / "records").glob(
                                       "bounds-*.jsonl"))
    read = {p: all_records([p]) for p in [*files, *args.greedy_records]}  # each file once
    recs = [r for p in files for r in read[p]]
    digests = Digests([r for rs in read.values() for r in rs],
                      folders=[results_root(p) for p in read])
    rescorer = Rescorer(args.best.parent, digests.instance_of)  # values re-scored first
    merged, _ = open_store(args.best, digests.of_name, rescorer)
    for p, rs in read.items():  # each file's records, named by its path
        merge(merged, rs, os.path.relpath(p, args.best.parent), digests, rescorer,
              os.path.relpath(results_root(p), args.best.parent))
    # a bound record's point that is an instance's best (the lift search's leaves) is shipped
    # into best-points/ as the report ships the bench's (re-scored before it is written)
    ship_points(args.best.parent, merged, [(results_root(p), read[p]) for p in files], digests,
                digests.instance)
    write_json(args.best, merged)
    best = dict(merged["instances"])  # by name and by every alias of an entry
    for entry in merged["instances"].values():
        for alias in entry.get("aliases", []):
            best.setdefault(alias, entry)
    canonical = {a: key for key, entry in merged["instances"].items()
                 for a in [key, *entry.get("aliases", [])]}
    bounds = best_bounds(recs, canonical)
    wall = sum(float(r.get("total_s") or 0) for rs in read.values() for r in rs)
    lines = ["# Proven lower bounds on min E_angle", "", benchkit.made_by() + ", from "
             f"{len(recs)} bound records in {len(files)} file(s); the wall seconds of these "
             f"and of the full sketches' bench records add up to {wall / 3600:.2f} hours.", "",
             "Every bound is a proof of min E_angle >= bound. `fold`: with tau = fold(alpha "
             "+ beta) (tau / sqrt(2) is 1-Lipschitz on the band of crosses), every edge term "
             "is at least (tau_i - tau_j)^2 and every stroke term w (tau - fold(theta))^2, so "
             "the minimum of that Laplacian system bounds min E_angle "
             "(`bendbench/algorithms/foldbound.py`). `plain blocks`: the sum of exact "
             "block bounds (`bendbench/algorithms/decompose.py`), every block's minimum proven "
             "by CPLEX (its free edition, where the block fits) or SCIP, the solver's dual "
             "bound lowered by 1e-6 + 1e-7 per term, the cut edges' copies free. `combined`: "
             "each block's terms shared between the fold and its block bound "
             "(`foldbound.split_bound`). The record's bound is the largest of the three; "
             "`lagrange` raises the block bound by supergradient steps on the copies' "
             "multipliers. `lift` (`bendbench bound --method lift`, "
             "`bendbench/algorithms/faceindex.py`): the least over the classes of face "
             "indices, R_0 (no singular face: branch and bound over the stroke pixels' periods "
             "of the lifted field), one face or an adjacent pair of index +-1 (the same "
             "search with the jumps of a cut), and cheap bounds for the rest (B_sing: a "
             "singular face costs pi^2/8 over the fold of the rest); no external solver. "
             "`lift-coarse-S` (`--coarse S`, `bendbench/algorithms/coarsen.py`): R_0 at least "
             "1/S^2 times the sum of the R_0 of the S^2 coarse grids of every S-th pixel (their "
             "stroke and w_beta terms S^2 times as heavy), each searched on its own; "
             "`-classes-S` (`--coarse-classes S`): each singular class below the target after "
             "its windows at least 1/S^2 times the sum of the coarse grids' bounds of the "
             "classes it restricts to (`searches`: `coarse closed / made, k raised` to the "
             "target). "
             "Seconds are wall seconds of the whole bound on this 2-core "
             "machine, its blocks solved one at a time beside other bound runs. "
             "ratio = bound / best known "
             "E_angle (best.json); an instance is certified at ratio >= 1 - 1e-4.", ""]
    rows = []
    for name, per in sorted(bounds.items(), key=lambda kv: (
            next(iter(kv[1].values())).get("free_pixels") or 0, kv[0])):
        e = (best.get(name) or {}).get("E_angle")
        for m, r in sorted(per.items()):
            bm = r.get("bound_method") or {}
            rows.append((name, r, m, e, bm))
    lines += ["## Every instance", "",
              "| instance | free px | best known E_angle | method | blocks | fold | plain "
              "blocks | combined | lift | bound | ratio | seconds | block statuses |",
              "|---|---:|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|---|"]
    for name, r, m, e, bm in rows:
        ratio = ratio_of(r["bound"], e)
        st = ", ".join(f"{k} {v}" for k, v in sorted((bm.get("block_statuses") or {}).items()))
        lines.append(f"| {name} | {r.get('free_pixels')} | {fmt(e, 6)} | {m} | "
                     f"{bm.get('blocks')} | {fmt(bm.get('fold_bound'), 6)} | "
                     f"{fmt(bm.get('plain_bound'), 6)} | {fmt(bm.get('split_bound'), 6)} | "
                     f"{fmt(bm.get('lift_bound'), 6)} | {fmt(r['bound'], 6)} | {fmt(ratio, 3)} | "
                     f"{fmt(r.get('total_s'), 4)} | {st} |")
    lines += ["", "## Targets", "",
              "Per group: how many instances reach the target ratio and the least ratio, with "
              "the bound, and with each of its parts alone (the same records).", "",
              "| group | instances | target ratio | bounded | reaching it | least ratio | "
              "fold alone | plain blocks alone | combined alone | lift alone |",
              "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for g, what, target in TARGETS:
        ratios: dict[str, list[float]] = {k: [] for k in ("bound", *PARTS)}
        for name, per in bounds.items():
            r0 = next(iter(per.values()))
            e = (best.get(name) or {}).get("E_angle")
            if group(r0) != g or e is None:
                continue
            ratios["bound"].append(ratio_of(max(r["bound"] for r in per.values()), e))
            for k in PARTS:
                vals = [(r.get("bound_method") or {}).get(k) for r in per.values()]
                vals = [v for v in vals if v is not None]
                if vals:
                    ratios[k].append(ratio_of(max(vals), e))
        b = ratios["bound"]
        lines.append(f"| {g} | {what} | {target} | {len(b)} | "
                     f"{sum(x >= target for x in b)} | {fmt(min(b), 3) if b else '-'} | "
                     + " | ".join(reached(ratios[k], target) for k in PARTS) + " |")
    lifts = [(name, m, r) for name, per in bounds.items() for m, r in per.items()
             if m == "bound/lift" or m.startswith(("bound/lift-coarse-", "bound/lift-classes-"))]
    if lifts:
        lines += ["", "## The lift search", "",
                  "B_sing and the singular classes (one face or an adjacent pair of index +-1 "
                  "searched, `searches closed / made`; a class left open keeps its cheap bound), "
                  "R_0 (`R_0 by`: its own search, or the sum over the coarse grids of stride S, "
                  "each searched against its share of the target, `coarse S, k/S^2 closed`; "
                  "`R_0 target`: what its searches ran against, summed over the coarse grids; "
                  "`closed`: every search closed against the target it names), the lift "
                  "bound min(R_0, classes) and the seconds of each search.", "",
                  "| instance | best known | fold | B_sing | classes | searches | R_0 by | R_0 "
                  "| R_0 target | closed | R_0 nodes | R_0 s | classes s | lift |",
                  "|---|---:|---:|---:|---:|---:|---|---:|---:|---|---:|---:|---:|---:|"]
        for name, _, r in sorted(lifts, key=lambda t: (t[2].get("free_pixels") or 0, t[0],
                                                       t[1])):
            bm = r.get("bound_method") or {}
            e = (best.get(name) or {}).get("E_angle")
            searches = (f"{bm['classes_closed']}/{bm['classes_searched']}"
                        if "classes_searched" in bm else "-")
            if "classes_coarse_searches" in bm:
                searches += (f"; coarse {bm['classes_coarse_closed']}/"
                             f"{bm['classes_coarse_searches']}, {bm['classes_coarsened']} raised")
            parts = bm.get("coarse_parts") or []
            by = (f"coarse {bm['coarse_stride']}, {sum(bool(p[4]) for p in parts)}/"
                  f"{len(parts)} closed" if "coarse_stride" in bm else "search")
            target = sum(p[3] for p in parts) if parts else bm.get("lift_upper")
            lines.append(
                f"| {name} | {fmt(e, 6)} | {fmt(bm.get('fold_bound'), 6)} | "
                f"{fmt(bm.get('singular_bound'), 6)} | {fmt(bm.get('classes_bound'), 6)} | "
                f"{searches} | {by} | {fmt(bm.get('lifted_bound'), 6)} | {fmt(target, 6)} | "
                f"{'yes' if bm.get('lift_complete') else 'no'} | {bm.get('lift_nodes', '-')} | "
                f"{fmt(bm.get('lift_seconds'), 4)} | {fmt(bm.get('classes_seconds'), 4)} | "
                f"{fmt(bm.get('lift_bound'), 6)} |")
    cert = [(n, per) for n, per in bounds.items() if group(next(iter(per.values()))) ==
            "certify"]
    if cert:
        lines += ["", "## Certified optima at 10x10 and 12x12 (one exact block, or the lift "
                  "search)", "",
                  "| instance | E_angle | bound | certified | seconds | block solver |",
                  "|---|---:|---:|---|---:|---|"]
        for name, per in sorted(cert, key=lambda kv: (next(iter(kv[1].values()))["width"],
                                                       kv[0])):
            r = max(per.values(), key=lambda x: x["bound"])
            e = (best.get(name) or {}).get("E_angle")
            ok = e is not None and relative_gap(e, r["bound"]) <= CERTIFY_GAP
            solvers = ", ".join((r.get("bound_method") or {}).get("block_solvers") or {}) \
                or str(r.get("method"))
            lines.append(f"| {name} | {fmt(e, 8)} | {fmt(r['bound'], 8)} | "
                         f"{'yes' if ok else 'no'} | {fmt(r.get('total_s'), 4)} | {solvers} |")
    full = [(n, per) for n, per in bounds.items()
            if group(next(iter(per.values()))) == "sketch-full"]
    if full:
        greedy: dict[str, float] = {}
        for r in (r for p in args.greedy_records for r in read[p]):
            if r.get("solver") == "greedy" and r.get("status") in POINTS \
                    and r.get("E_angle") is not None:
                n = str(r["instance"])
                greedy[n] = min(greedy.get(n, float("inf")), float(r["E_angle"]))
        lines += ["", "## Real sketches at full resolution", "",
                  "| sketch | free px | greedy's E_angle | best known | bound | greedy / bound "
                  "(greedy is at most this many times the optimum) |",
                  "|---|---:|---:|---:|---:|---:|"]
        for name, per in sorted(full):
            b = max(r["bound"] for r in per.values())
            g = greedy.get(name)
            e = (best.get(name) or {}).get("E_angle")
            lines.append(f"| {name} | {next(iter(per.values())).get('free_pixels')} | "
                         f"{fmt(g, 6)} | {fmt(e, 6)} | {fmt(b, 6)} | "
                         f"{fmt(g / b if g and b > 0 else None, 4)} |")
    return benchkit.publish("\n".join(lines) + "\n", args.out)


if __name__ == "__main__":
    sys.exit(main())
