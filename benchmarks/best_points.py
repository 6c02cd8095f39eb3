"""Reproduce the best-known points that results/ does not hold, so that every instance of
results/best.json ships its point (results/best-points/).

Usage: python benchmarks/best_points.py [--results results] [--jobs 2] [--max-limit 900]
       [--rerun-bounds] [--dry-run]

For each instance entry without a shipped point, the method that found its best E_angle is
read from the entry's ``found_by`` cell key (``INSTANCE|SOLVER|FORMULATION|OPTIONS|LIMIT``)
and run again, under the same limit (at most ``--max-limit`` seconds), as a bench suite named
``best-points-...`` whose records and solutions go into RESULTS/best-points/run (the report
merges them into best.json and ships their points; they stay out of the tables). A bound
record's point (``bound/...``) is the corner start after descent, or the exact block's point
when one block holds the grid: the ``corner`` baseline is run, or with ``--rerun-bounds`` the
same ``bendbench bound`` again; an exact MIQP's point on a
grid of at most 64 pixels is found again by CPLEX on ``miqp_gauge`` (the same optima, certified
in under a minute where ``miqp_exact`` took up to 600 s). Then ``bendbench report`` (run it
after this) merges the records: a point that re-scores to the entry's E_angle is shipped; a
better one becomes the new best; a worse one (a solver that did not find the same optimum
again within the limit) leaves the instance listed as without a point in summary.md.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path
from typing import Any

from bendbench.harness.bench import run_suite
from bendbench.harness.best import load_best
from bendbench.harness.points import POINT_RUNS
from bendbench.harness.suites import load_suite
from bendbench.instances.library import LIBRARY_DIR
from bendbench.instances.registry import parse_instance_name

REPO = Path(__file__).resolve().parents[1]


def instance_entry(name: str) -> dict[str, Any] | None:
    """The suite entry that makes instance ``name`` (library, generated, or a sketch layer)."""
    base, _, wb = name.rpartition("-wb")
    w_beta = None
    if base and wb and wb.replace(".", "", 1).replace("e-", "", 1).isdigit():
        name, w_beta = base, float(wb)
    out: dict[str, Any] | None = None
    if (LIBRARY_DIR / f"{name}.json").is_file():
        out = {"library": name}
    elif parse_instance_name(name) is not None:
        g = parse_instance_name(name)
        assert g is not None
        out = {"generate": {"family": g["family"], "width": g["width"], "height": g["height"],
                            **{k: g[k] for k in ("seed", "mask", "noise", "gaps") if k in g}}}
    elif name.startswith("sketch-"):
        ref, _, k = name[len("sketch-"):].rpartition("-d")
        if not k.isdigit():
            ref, k = name[len("sketch-"):], "1"
        obj, _, layer = ref.rpartition("-")
        out = {"sketch": f"{obj}/{layer}", "downsample": int(k)}
    if out is not None and w_beta is not None:
        out["w_beta"] = [w_beta]
    return out


def plan(results: Path, max_limit: float, rerun_bounds: bool = False
         ) -> dict[str, dict[str, Any]]:
    """Suite name -> suite object, one per (method, limit) group of entries without a point
    (a bound record's point: the corner baseline, or with ``rerun_bounds`` the bound again)."""
    best = load_best(results / "best.json", must_exist=True)
    groups: dict[tuple[str, str, str, float], list[dict[str, Any]]] = {}
    for key, e in best["instances"].items():
        point = e.get("point") or {}
        if e.get("E_angle") is None or (point and "best_file" not in point
                                        and (results / str(point.get("file"))).is_file()):
            continue
        cell = str((e.get("found_by") or {}).get("cell") or "")
        parts = cell.split("|")
        if len(parts) != 5:
            print(f"{key}: no cell key to rerun ({cell!r})", file=sys.stderr)
            continue
        _, solver, form, opts, limit = parts
        if solver == "bound" and not rerun_bounds:
            solver, form, opts = "corner", "-", "{}"
        elif form in ("miqp_exact", "miqp_gauge") and (e.get("free_pixels") or 0) <= 64:
            # the gauge-fixed MIQP has the same optima and CPLEX certifies up to 8x8 with it
            # in under a minute (results/certify.md), where miqp_exact took up to 600 s
            solver, form, opts = "cplex", "miqp_gauge", "{}"
        entry = instance_entry(key)
        if entry is None:
            print(f"{key}: cannot tell how to make it", file=sys.stderr)
            continue
        t = min(float(limit) if limit not in ("-", "") else 60.0, max_limit)
        groups.setdefault((solver, form, opts, t), []).append(entry)
    suites = {}
    for k, ((solver, form, opts, t), entries) in enumerate(sorted(groups.items())):
        if solver == "bound":
            suites[f"best-points-bound-{k + 1}"] = {
                "format": "bendbench.suite/1", "name": f"best-points-bound-{k + 1}",
                "description": f"reproduce best-known points: bound {opts}", "time_limit": t,
                "instances": entries, "methods": [{"solver": "greedy"}], "bound": opts}
            continue
        method: dict[str, Any] = {"solver": solver}
        if form != "-":
            method["formulation"] = form
        given = json.loads(opts)
        if given:
            method["options"] = given
        name = f"best-points-{k + 1}"
        suites[name] = {"format": "bendbench.suite/1", "name": name,
                        "description": f"reproduce best-known points: {solver} {form} {opts}",
                        "time_limit": t, "instances": entries, "methods": [method]}
    return suites


def main() -> int:
    """Plan the reruns and run them (or print the plan)."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--results", type=Path, default=REPO / "results")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--max-limit", type=float, default=900.0)
    ap.add_argument("--dry-run", action="store_true")
    ap.add_argument("--rerun-bounds", action="store_true",
                    help="run a bound record's bound again instead of the corner baseline")
    args = ap.parse_args()
    suites = plan(args.results, args.max_limit, args.rerun_bounds)
    runs = args.results / POINT_RUNS
    tmp = runs / "suites"
    for name, obj in suites.items():
        print(f"{name}: {obj['description']}, {len(obj['instances'])} instance(s), "
              f"{obj['time_limit']:g} s", file=sys.stderr)
        if args.dry_run:
            continue
        tmp.mkdir(parents=True, exist_ok=True)
        path = tmp / f"{name}.json"
        bound = obj.pop("bound", None)
        path.write_text(json.dumps(obj, indent=1) + "\n")
        if bound is None:
            run_suite(load_suite(str(path)), runs, jobs=args.jobs, quiet=True)
            continue
        o = json.loads(bound)  # the bound's own options, as its cell key has them
        cmd = [str(Path(sys.executable).with_name("bendbench")), "bound", "--suite", str(path),
               "--block", str(o["block"]), "--method", o["method"],
               "--block-solver", o.get("block_solver") or "auto", "--iterations",
               str(o.get("iterations", 30)), "--step", str(o.get("step", 0.1)),
               "--time-limit", f"{obj['time_limit']:g}", "--jobs", str(args.jobs),
               "--out", str(runs), "--quiet"]
        if o.get("block_time") is not None:
            cmd += ["--block-time", f"{o['block_time']:g}"]
        subprocess.run(cmd, check=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
