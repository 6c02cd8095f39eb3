"""LNS against greedy rounding at equal time budgets (issue: windowed improvement).

Usage: python benchmarks/lns.py [--instances NAME ...] [--min-size 16] [--max-size 256]
       [--suite FILE] [--sketches [LAYER ...]] [--budgets 1 3 10]
       [--methods lns-milp lns-miqp corner] [--out FILE.md]

For every library instance with side between --min-size and --max-size (or the ones named, or
with --suite the instances of that suite file, e.g. instances/suites/certify-small.json), and
with --sketches every real sketch in instances/sketches at full resolution (or the layers named,
e.g. ``--sketches bag/l2``): greedy runs
once through the runner framework (child process, verify, polish); its wall seconds T are the
unit. Then each method runs with time limits b x T for every budget b: ``lns-milp`` (lns,
milp windows on HiGHS), ``lns-miqp`` (lns, miqp_exact windows on SCIP), both with their
default windows (4 x 4, 2 s each) and starts (best of greedy, smooth_complex and corner; at a
budget of 1 x T greedy's share leaves little for the rest), and ``corner`` (corner start and
alternating descent, which stops by itself). The table gives E_angle(method) / E_angle(greedy)
for each budget, the cheapest start's ratio (min of smooth_complex and corner, measured once),
and, where ``results/best.json`` holds a certified optimum (gap <= 1e-4), the gap of lns to it.
Every energy is the runner framework's verified, polished E_angle.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import re
import sys
import time
from pathlib import Path
from typing import Any

from bendbench.ground.instance import Instance, read_instance
from bendbench.ground.jsonio import write_text
from bendbench.instances.library import LIBRARY_DIR

REPO = Path(__file__).resolve().parents[1]
#: Energies below this count as 0 (the table shows them, not a ratio to them).
ZERO_E = 1e-9
METHODS = {
    "lns-milp": ("lns", "milp", {}),
    "lns-miqp": ("lns", "miqp_exact", {}),
    "corner": ("corner", None, {}),
}


def _instances(args: argparse.Namespace) -> list[Instance]:
    out = []
    if args.suite:
        from bendbench.harness.suites import load_suite

        out = [spec.load() for spec in load_suite(args.suite).instances]
    elif args.instances:
        out = [read_instance(LIBRARY_DIR / f"{n}.json") for n in args.instances]
    else:
        for p in sorted(LIBRARY_DIR.glob("*.json")):
            inst = read_instance(p)
            if args.min_size <= max(inst.width, inst.height) <= args.max_size:
                out.append(inst)
    if args.sketches is not None:
        from bendbench.instances import sketch

        root = sketch.sketches_dir()
        for ref in sketch.list_layers(root):
            if args.sketches is not True and ref not in args.sketches:
                continue
            strokes, mask = sketch.layer_files(root, ref)
            out.append(sketch.import_sketch(strokes, mask, 1, sketch.layer_name(ref, 1)))
    return sorted(out, key=lambda i: (i.n_free, i.name))


#: Where every run's record goes (the project's record format; ``--records``), so that its
#: points and bounds merge into results/best.json like a bench run's.
RECORDS = {"path": REPO / "results" / "records" / "lns-benchmark.jsonl"}


def _run(inst: Instance, solver: str, form: str | None, opts: dict[str, Any], t: float
         ) -> dict[str, Any]:
    from bendbench.harness.solve import record_run, resolve_method, run

    method = resolve_method(solver, form, opts)
    out = run(inst, method, time_limit=t)
    rec = record_run(RECORDS["path"], out, inst, method, opts, t, "lns-benchmark",
                     f"benchmarks/lns.py:{inst.name}", " ".join(sys.argv))
    if rec["status"] not in ("optimal", "feasible"):
        raise RuntimeError(f"{solver} on {inst.name}: {rec['status']} {rec.get('message')}")
    return rec


def measure(inst: Instance, budgets: list[float], methods: list[str], certified: dict
            ) -> dict[str, Any]:
    """One row: greedy's time and energy, each method's E_angle at each budget."""
    g = _run(inst, "greedy", None, {}, 3600)
    T = max(float(g["wall_s"]), 1.0)
    row: dict[str, Any] = {"instance": inst.name, "free_pixels": inst.n_free,
                           "greedy_s": float(g["wall_s"]), "budget_unit_s": T,
                           "greedy_E": g["polished"]["E_angle"]}
    cheap = []
    for s in ("smooth_complex", "corner"):
        cheap.append(_run(inst, s, None, {}, 3600)["polished"]["E_angle"])
    row["cheap_E"] = min(cheap)
    row["certified_E"] = certified.get(inst.content_sha256)
    for m in methods:
        solver, form, opts = METHODS[m]
        for b in budgets:
            if m == "corner" and b != budgets[-1]:
                continue  # stops by itself: one run at the largest budget
            t0 = time.perf_counter()
            rec = _run(inst, solver, form, opts, b * T)
            row[f"{m}@{b:g}"] = rec["polished"]["E_angle"]
            row[f"{m}@{b:g}_s"] = time.perf_counter() - t0
            if "lns" in rec:
                row[f"{m}@{b:g}_info"] = rec["message"]
        print(json.dumps(row), file=sys.stderr, flush=True)
    return row


def _certified() -> dict[str, float]:
    """Content digest -> certified optimum, from the committed best.json."""
    from bendbench.harness.best import load_best

    best = load_best(REPO / "results" / "best.json")["instances"]
    return {v["sha256"]: v["E_angle"] for v in best.values()
            if v.get("status") == "certified" and v.get("sha256")}


def table(rows: list[dict[str, Any]], budgets: list[float], methods: list[str]) -> str:
    """The Markdown table of ratios to greedy."""
    head = ["instance", "free px", "greedy s", "greedy E", "cheapest start / greedy"]
    for m in methods:
        head += ([f"{m} {b:g}x / greedy" for b in budgets] if m != "corner"
                 else ["corner / greedy"])
    head += ["gap of lns to certified"]
    lns_methods = [m for m in methods if m != "corner"]
    head += [f"{m} {budgets[-1]:g}x: start, windows, accepted" for m in lns_methods]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in rows:
        g = r["greedy_E"]

        def ratio(e: float | None, g: float = g) -> str:
            if e is None:
                return ""
            if g < ZERO_E:  # greedy found the exact 0 (lines): a ratio would mean nothing
                return f"E {e:.2g}"
            return f"{e / g:.3f}"
        cells = [r["instance"], str(r["free_pixels"]), f"{r['greedy_s']:.2f}", f"{g:.4g}",
                 ratio(r["cheap_E"])]
        for m in methods:
            bs = budgets if m != "corner" else budgets[-1:]
            cells += [ratio(r.get(f"{m}@{b:g}")) for b in bs]
        c = r.get("certified_E")
        lns_best = min((r[k] for k in r if k.startswith("lns") and "@" in k
                        and not k.endswith(("_s", "_info"))), default=None)
        cells.append("" if c is None or lns_best is None else
                     f"{(lns_best - c) / max(abs(c), 1e-6):.2%}")
        for m in lns_methods:
            info = re.match(r"start (.+?); \d+ sweep\(s\), (\d+) windows .*?, (\d+) accepted",
                            str(r.get(f"{m}@{budgets[-1]:g}_info", "")))
            cells.append(f"{info[1]}, {info[2]}, {info[3]}" if info else "")
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def rerender(log: Path, out: Path, budgets: list[float], methods: list[str]) -> int:
    """Rewrite the table of ``out`` from the rows in ``log`` (no solver runs)."""
    rows: dict[str, dict[str, Any]] = {}
    for line in log.read_text().splitlines():
        if line.startswith("{"):
            r = json.loads(line)
            rows[r["instance"]] = r
    head = out.read_text().split("\n| instance |")[0].rstrip("\n")
    write_text(out, head + "\n\n" + table(list(rows.values()), budgets, methods) + "\n")
    return 0


def main() -> int:
    """Run the comparison and write the Markdown report."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--instances", nargs="+")
    ap.add_argument("--min-size", type=int, default=16)
    ap.add_argument("--max-size", type=int, default=256)
    ap.add_argument("--suite", help="a suite file: its instances instead of the library's")
    ap.add_argument("--sketches", nargs="*", default=None,
                    help="every real sketch, or the layers named (e.g. bag/l2)")
    ap.add_argument("--budgets", type=float, nargs="+", default=[1, 3, 10])
    ap.add_argument("--methods", nargs="+", default=list(METHODS), choices=list(METHODS))
    ap.add_argument("--out", default="results/lns.md")
    ap.add_argument("--records", default=str(RECORDS["path"]),
                    help="record file every run is appended to (merged into --best)")
    ap.add_argument("--best", default=str(REPO / "results" / "best.json"),
                    help="the best-known file the records merge into")
    ap.add_argument("--from-log", help="re-render --out from the JSON lines a run printed "
                    "(its last line per instance), keeping the file's first paragraph")
    args = ap.parse_args()
    RECORDS["path"] = Path(args.records)
    if args.from_log:
        return rerender(Path(args.from_log), Path(args.out), args.budgets, args.methods)
    if args.sketches == []:
        args.sketches = True
    cert = _certified()
    t0 = time.perf_counter()
    insts = _instances(args)
    cmd = "python benchmarks/lns.py " + " ".join(sys.argv[1:])
    if not insts:
        print("no instances to run", file=sys.stderr)
        return 1
    rows: list[dict[str, Any]] = []
    for inst in insts:  # the table is rewritten after each row: a stopped run keeps its rows
        rows.append(measure(inst, args.budgets, args.methods, cert))
        left = len(insts) - len(rows)
        text = (f"# LNS against greedy at equal time budgets\n\n`{cmd}` "
                f"({time.perf_counter() - t0:.0f} s; {platform.processor() or platform.machine()}"
                f", Python {platform.python_version()})"
                + (f"; partial: {left} of {len(insts)} instances still to run" if left else "")
                + ".\n\nRatios of verified, polished E_angle to greedy's (below 1: better than "
                "greedy). The budget unit is greedy's own wall time (at least 1 s). lns's "
                "message per cell (start, sweeps, windows, accepted) is in the JSON lines the "
                "script prints.\n\n" + table(rows, args.budgets, args.methods) + "\n")
        write_text(args.out, text)
    from bendbench.harness.best import update_best
    from bendbench.harness.records import read_records, results_root

    update_best(args.best, read_records(RECORDS["path"])[0],
                os.path.relpath(RECORDS["path"], Path(args.best).parent),
                base=os.path.relpath(results_root(RECORDS["path"]), Path(args.best).parent))
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
