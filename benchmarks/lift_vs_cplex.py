"""The project's exact search (``bendbench bound --method lift``: branch and bound over face
indices and stroke periods, no external solver) against CPLEX on ``miqp_gauge`` on the 10x10
library grids: seconds to certify, as a ratio measured in one run.

Usage: python benchmarks/lift_vs_cplex.py [--instances arcs-10-s1 ...] [--time-limit 300]
       [--out results/lift_vs_cplex.md]

Per instance, one after the other in one process (each its own child command, timed by its
wall clock): ``bendbench bound FILE --method lift`` (its reference point from the corner start,
no best known point given) and ``bendbench solve FILE --solver cplex --formulation miqp_gauge
--threads 1`` (CPLEX's free edition, no start), each with the same time limit. Each is
certified when its bound is within 1e-4 (relative) of the best known E_angle
(results/best.json); its seconds are the whole command's. A model over the free edition's
size limit is refused before it is built (its row says so).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from benchkit import made_by, publish

REPO = Path(__file__).resolve().parent.parent
BIN = Path(sys.executable).parent / "bendbench"
GAP = 1e-4


def timed(cmd: list[str]) -> tuple[float, str]:
    """(wall seconds, stdout) of a command (exit status 0, or 1: a solve stopped at its limit
    without proving its point optimal, which still prints its record)."""
    t = time.perf_counter()
    run = subprocess.run(cmd, capture_output=True, text=True, check=False)
    if run.returncode not in (0, 1) or not run.stdout.strip():
        raise SystemExit(f"{' '.join(cmd)} failed ({run.returncode}): {run.stderr[-300:]}")
    return time.perf_counter() - t, run.stdout


def main() -> int:
    """Run both on each instance and print (and optionally write) the Markdown table."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--instances", nargs="+", default=[
        f"{f}-10-s1" for f in ("arcs", "crossing", "ellipse", "mixed", "spiral", "waves")])
    ap.add_argument("--time-limit", type=float, default=300.0)
    ap.add_argument("--out")
    args = ap.parse_args()
    best = json.loads((REPO / "results" / "best.json").read_text())["instances"]
    rows = []
    for name in args.instances:
        f = REPO / "instances" / "library" / f"{name}.json"
        e = float(best[name]["E_angle"])
        with tempfile.TemporaryDirectory() as tmp:
            sec_l, out = timed([str(BIN), "bound", str(f), "--method", "lift", "--quiet",
                                "--json", "--time-limit", str(args.time_limit),
                                "--out", str(Path(tmp) / "lift")])
            lift = json.loads(out.strip().splitlines()[-1])
            sec_c, out = timed([str(BIN), "solve", str(f), "--solver", "cplex",
                                "--formulation", "miqp_gauge", "--threads", "1",
                                "--time-limit", str(args.time_limit), "--json",
                                "-o", str(Path(tmp) / "cplex.json")])
            cplex = json.loads(out)
        lb_l = float(lift["bound"])
        ok_l = (e - lb_l) / e <= GAP
        if cplex.get("status") == "skipped":  # refused before solving: no time to compare
            rows.append(f"| {name} | {e:.6g} | {lb_l / e:.6f} | {'yes' if ok_l else 'no'} | "
                        f"{sec_l:.1f} | skipped: {cplex.get('message')} | | | |")
        else:
            lb_c = float(cplex.get("bound") or 0.0)
            ok_c = (e - lb_c) / e <= GAP
            rows.append(f"| {name} | {e:.6g} | {lb_l / e:.6f} | {'yes' if ok_l else 'no'} | "
                        f"{sec_l:.1f} | {lb_c / e:.6f} | {'yes' if ok_c else 'no'} | "
                        f"{sec_c:.1f} | {sec_l / sec_c:.3f} |")
        print(rows[-1], file=sys.stderr)
    text = "\n".join([
        "# The lift search against CPLEX on miqp_gauge (10x10)", "",
        f"{made_by()}, time limit {args.time_limit:g} s each. Bounds as shares of the best "
        "known E_angle; certified: within 1e-4; seconds: each whole command's wall time; "
        "ratio: lift's seconds over CPLEX's.", "",
        "| instance | best known | lift bound | certified | lift s | CPLEX bound | certified "
        "| CPLEX s | ratio |", "| --- | ---: | ---: | --- | ---: | ---: | --- | ---: | ---: |",
        *rows]) + "\n"
    return publish(text, args.out)


if __name__ == "__main__":
    raise SystemExit(main())
