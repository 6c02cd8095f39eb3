"""SCIP's two model inputs side by side: the array model in process (one epigraph per square)
and Pyomo's .nl file (one nonlinear objective), through the runner as the bench runs it.

Usage: python benchmarks/scip_input.py [--instances NAME ...] [--time-limit 10]
       [--out results/scip_input.md]

Each cell is ``bendbench solve INSTANCE --solver scip --formulation miqp_exact --jump-bounds
tight --option read=arrays|nl --time-limit T`` run in its child process (build, solve, verify,
polish): status, wall seconds (a child still running at T + grace is killed), build seconds,
SCIP's own solve seconds, the objective it reports, the verified E_angle of its point (raw and
polished), its dual bound. A second table times where the .nl route's extra time goes, by
phases in this process: Pyomo build and .nl write, SCIP's read, its presolve, and the rest of
``optimize`` before the first LP (the curvature check of the one nonlinear objective, whose
dense Hessian SCIP hands to LAPACK's ``dsyev``: seen with ``py-spy dump --native``).
"""

from __future__ import annotations

import argparse
import platform
import sys
import tempfile
import time

from bendbench.ground.instance import read_instance
from bendbench.ground.jsonio import write_text
from bendbench.harness.solve import resolve_method, run
from bendbench.instances.library import LIBRARY_DIR
from bendbench.runners.base import SolveRequest
from bendbench.runners.files import write_for

DEFAULT = ["lines-8-s1", "arcs-8-s1", "mixed-8-s1", "lines-16-s1", "mixed-16-s1",
           "crossing-32-disc-s2", "lines-32-s1", "mixed-32-s1", "mixed-64-s1", "spiral-64-s1"]


def _f(v: object, d: int = 4) -> str:
    return "-" if v is None else f"{v:.{d}g}" if isinstance(v, float) else str(v)


def cells(names: list[str], limit: float) -> list[str]:
    """The side-by-side table's rows, one per (instance, input)."""
    rows = []
    for name in names:
        inst = read_instance(LIBRARY_DIR / f"{name}.json")
        for read in ("arrays", "nl"):
            m = resolve_method("scip", "miqp_exact", {"jump_bounds": "tight", "read": read})
            t = time.perf_counter()
            r = run(inst, m, time_limit=limit).record
            wall = time.perf_counter() - t
            raw = (r.get("raw") or {}).get("E_angle")
            pol = (r.get("polished") or {}).get("E_angle")
            rows.append(f"| {name} | {inst.n_free} | {read} | {r['status']} | {wall:.1f} | "
                        f"{_f(r.get('build_s'), 3)} | {_f(r.get('solve_s'), 3)} | "
                        f"{_f(r.get('objective'), 6)} | {_f(raw, 6)} | {_f(pol, 6)} | "
                        f"{_f(r.get('bound'), 4)} | {_f(r.get('incumbent_objective'), 4)} |")
            print(rows[-1], file=sys.stderr, flush=True)
    return rows


def phases(name: str, limit: float) -> str:
    """One row: where the .nl route's time goes, in this process."""
    import pyscipopt

    inst = read_instance(LIBRARY_DIR / f"{name}.json")
    m = resolve_method("scip", "miqp_exact", {"jump_bounds": "tight", "read": "nl"})
    req = SolveRequest(inst, "miqp_exact", m.options, limit)
    with tempfile.TemporaryDirectory() as tmp:
        t = time.perf_counter()
        w = write_for(req, "nl", tmp)
        build = time.perf_counter() - t
        s = pyscipopt.Model()
        s.hideOutput()
        t = time.perf_counter()
        s.readProblem(str(w.path))
        read = time.perf_counter() - t
        s.setParam("limits/time", limit)
        s.setParam("expr/pow/expandmaxexponent", 1)
        t = time.perf_counter()
        s.optimize()
        total = time.perf_counter() - t
        pre = s.getPresolvingTime()
        lp = s.getNLPIterations()
    return (f"| {name} | {inst.n_free} | {build:.2f} | {read:.2f} | {pre:.2f} | {total:.2f} | "
            f"{limit:g} | {s.getStatus()} | {lp} |")


def main() -> int:
    """Run both tables and write them."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--instances", nargs="+", default=DEFAULT)
    ap.add_argument("--time-limit", type=float, default=10.0)
    ap.add_argument("--phases", nargs="*", default=["mixed-16-s1", "lines-32-s1"],
                    help="instances whose .nl phases are timed in process")
    ap.add_argument("--out", default="results/scip_input.md")
    args = ap.parse_args()
    t0 = time.perf_counter()
    rows = cells(args.instances, args.time_limit)
    ph = [phases(n, args.time_limit) for n in args.phases]
    cmd = "python benchmarks/scip_input.py " + " ".join(sys.argv[1:])
    text = "\n".join([
        "# SCIP: the array model in process against the .nl file", "",
        f"`{cmd}` ({time.perf_counter() - t0:.0f} s; {platform.processor() or platform.machine()}"
        f", Python {platform.python_version()}). `miqp_exact` with hull McCormick and tight "
        f"jumps, {args.time_limit:g} s a cell, one thread, each in its own child process with "
        "the bench's kill at the limit + 5 s + 10%.", "",
        "| instance | free px | input | status | wall (s) | build (s) | SCIP solve (s) | "
        "SCIP objective | E_angle of its point | polished | dual bound | slack incumbent |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|", *rows, "",
        "Where the .nl route's time goes (in this process, no kill): Pyomo build + .nl write, "
        "SCIP's read, its presolve, the whole `optimize` (presolve included) against the "
        "limit, and the LP iterations it made.", "",
        "| instance | free px | build + write (s) | read (s) | presolve (s) | optimize (s) | "
        "limit (s) | status | LP iterations |", "|---|---|---|---|---|---|---|---|---|", *ph,
        ""])
    write_text(args.out, text)
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
