"""SCIP's two model inputs side by side: the array model in process (one epigraph per square,
each a power of its linear form) and Pyomo's .nl file (MINLPLib's epigraph form), through the
runner as the bench runs it; and the two forms of the .nl file.

Usage: python benchmarks/scip_input.py [--instances NAME ...] [--time-limit 10]
       [--small NAME ...] [--small-limit 120] [--out results/scip_input.md]

Each cell is ``bendbench solve INSTANCE --solver scip --formulation miqp_exact --jump-bounds
tight --option read=arrays|nl [--option squares=expanded] --time-limit T`` run in its child
process (build, solve, verify, polish): status, wall seconds (a child still running at T +
grace is killed), build seconds, SCIP's own solve seconds, the objective it reports, the
verified E_angle of its point (raw and polished), its dual bound. A second table runs SCIP in
this process on the two forms of the same .nl file: ``objective`` (Pyomo's own, one nonlinear
objective, which SCIP turns into one epigraph row whose dense Hessian it hands to LAPACK's
``dsyev`` before it solves: seen with ``py-spy dump --native``) and ``epigraph`` (one row per
square, what ``write_model`` writes): Pyomo build and write, SCIP's read, its presolve, the
whole ``optimize`` against the limit.
A third table gives the small instances (``--small``) to SCIP with its default options, both
inputs, ``--small-limit`` seconds, ``miqp_exact`` with p2 free (the paper's (7)), beside the
certified optimum in results/best.json.
"""

from __future__ import annotations

import argparse
import platform
import sys
import tempfile
import time

from bendbench.ground.instance import read_instance
from bendbench.ground.jsonio import write_text
from bendbench.harness.best import entry_for, load_best
from bendbench.harness.solve import resolve_method, run
from bendbench.instances.library import LIBRARY_DIR
from bendbench.instances.registry import generate
from bendbench.models.writer import epigraph_form
from bendbench.runners.base import SolveRequest
from bendbench.runners.files import write_for

DEFAULT = ["lines-8-s1", "arcs-8-s1", "mixed-8-s1", "lines-16-s1", "mixed-16-s1",
           "crossing-32-disc-s2", "lines-32-s1", "mixed-32-s1", "crossing-32-s1", "mixed-64-s1",
           "spiral-64-s1", "waves-64-s1"]
SMALL = ["arcs-4-s1", "crossing-4-s1", "ellipse-4-s1", "lines-4-s1", "mixed-4-s1",
         "spiral-4-s1", "waves-4-s1"]


def _f(v: object, d: int = 4) -> str:
    return "-" if v is None else f"{v:.{d}g}" if isinstance(v, float) else str(v)


def cells(names: list[str], limit: float) -> list[str]:
    """The side-by-side table's rows, one per (instance, input)."""
    rows = []
    for name in names:
        inst = read_instance(LIBRARY_DIR / f"{name}.json")
        for read, squares in (("arrays", "power"), ("arrays", "expanded"), ("nl", "power")):
            m = resolve_method("scip", "miqp_exact", {"jump_bounds": "tight", "read": read,
                                                      "squares": squares})
            read = read if read == "nl" else f"arrays, squares={squares}"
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


def phases(name: str, limit: float, form: str) -> str:
    """One row: where the time goes on the .nl file in ``form``, in this process."""
    import pyscipopt

    inst = read_instance(LIBRARY_DIR / f"{name}.json")
    m = resolve_method("scip", "miqp_exact", {"jump_bounds": "tight", "read": "nl"})
    req = SolveRequest(inst, "miqp_exact", m.options, limit)
    with tempfile.TemporaryDirectory() as tmp:
        t = time.perf_counter()
        w = write_for(req, "nl", tmp)  # the epigraph form
        if form == "objective":
            epigraph_form(w.model, False)
            w.model.write(str(w.path), io_options={"symbolic_solver_labels": False,
                                                   "linear_presolve": False})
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
        sols = s.getNSols()
    return (f"| {name} | {inst.n_free} | {form} | {build:.2f} | {read:.2f} | {pre:.2f} | "
            f"{total:.2f} | {limit:g} | {s.getStatus()} | {lp} | {sols} |")


def small(names: list[str], limit: float, best_file: str) -> list[str]:
    """Rows of the small instances: SCIP's default options, both inputs, against best.json."""
    best = load_best(best_file, must_exist=True)
    rows = []
    for name in names:
        family, n, seed = name.split("-")
        inst = generate(family, int(n), seed=int(seed[1:]))
        _, ref = entry_for(best, inst.content_sha256)
        for read in ("arrays", "nl"):
            opts = {} if read == "arrays" else {"read": "nl"}
            r = run(inst, resolve_method("scip", "miqp_exact", opts), time_limit=limit).record
            pol = (r.get("polished") or {}).get("E_angle")
            rows.append(f"| {name} | {read} | {r['status']} | {_f(r.get('wall_s'), 3)} | "
                        f"{_f(pol, 8)} | {_f(r.get('bound'), 8)} | {_f(ref.get('E_angle'), 8)} "
                        f"| {ref.get('status', '-')} |")
            print(rows[-1], file=sys.stderr, flush=True)
    return rows


def main() -> int:
    """Run both tables and write them."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--instances", nargs="+", default=DEFAULT)
    ap.add_argument("--time-limit", type=float, default=10.0)
    ap.add_argument("--phases", nargs="*", default=["mixed-16-s1", "lines-32-s1"],
                    help="instances whose .nl phases are timed in process")
    ap.add_argument("--small", nargs="*", default=SMALL)
    ap.add_argument("--small-limit", type=float, default=120.0)
    ap.add_argument("--best", default="results/best.json")
    ap.add_argument("--out", default="results/scip_input.md")
    args = ap.parse_args()
    t0 = time.perf_counter()
    rows = cells(args.instances, args.time_limit)
    ph = [phases(n, args.time_limit, form) for n in args.phases
          for form in ("objective", "epigraph")]
    sm = small(args.small, args.small_limit, args.best)
    cmd = "python benchmarks/scip_input.py " + " ".join(sys.argv[1:])
    text = "\n".join([
        "# SCIP: the array model in process against the .nl file, and the .nl file's forms",
        "",
        f"`{cmd}` ({time.perf_counter() - t0:.0f} s; {platform.processor() or platform.machine()}"
        f", Python {platform.python_version()}). `miqp_exact` with hull McCormick and tight "
        f"jumps, {args.time_limit:g} s a cell, one thread, each in its own child process with "
        "the bench's kill at the limit + 5 s + 10%.", "",
        "| instance | free px | input | status | wall (s) | build (s) | SCIP solve (s) | "
        "SCIP objective | E_angle of its point | polished | dual bound | slack incumbent |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|", *rows, "",
        "The two forms of the .nl file (in this process, no kill): Pyomo build + .nl write, "
        "SCIP's read, its presolve, the whole `optimize` (presolve included) against the "
        "limit, the LP iterations it made and the solutions it found.", "",
        "| instance | free px | .nl form | build + write (s) | read (s) | presolve (s) | "
        "optimize (s) | limit (s) | status | LP iterations | solutions |",
        "|---|---|---|---|---|---|---|---|---|---|---|", *ph, "",
        f"The small instances with SCIP's default options (`bendbench solve INSTANCE --solver "
        f"scip --formulation miqp_exact [--option read=nl] --time-limit "
        f"{args.small_limit:g}`, p2 free), beside the certified optimum of `{args.best}`.", "",
        "| instance | input | status | wall (s) | polished E_angle | SCIP's bound | "
        "best known | its status |", "|---|---|---|---|---|---|---|---|", *sm, ""])
    write_text(args.out, text)
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
