"""How hard one LNS window is: each sub-solver on k x k windows of an instance.

Usage: python benchmarks/windows.py [--instance mixed-16-s1] [--sizes 4 6 8] [--x 4 --y 4]
       [--time-limit 10] [--start greedy|corner] [--out FILE.md]

At the start point (greedy's polished field, or the corner start after alternating descent),
the window with lower-left pixel (x, y) of each size is solved by SCIP (``miqp_exact``, one
epigraph variable per square) and by HiGHS (``milp``, then the window polish) within the time
limit: wall seconds, what the solver said (status, nodes) and the change of E_angle (the
subproblem's, equal to the full one).
"""

from __future__ import annotations

import argparse
import sys
import time

from bendbench.algorithms.descent import alternate, corner_start
from bendbench.algorithms.lns import window
from bendbench.ground.energy import best_jumps, energy
from bendbench.ground.instance import read_instance
from bendbench.ground.jsonio import write_text
from bendbench.instances.library import LIBRARY_DIR
from bendbench.runners.windows import solve_window_highs, solve_window_scip


def main() -> int:
    """Solve the windows and write the Markdown table."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--instance", default="mixed-16-s1")
    ap.add_argument("--sizes", type=int, nargs="+", default=[4, 6, 8])
    ap.add_argument("--x", type=int, default=4)
    ap.add_argument("--y", type=int, default=4)
    ap.add_argument("--time-limit", type=float, default=10.0)
    ap.add_argument("--start", choices=["greedy", "corner"], default="greedy")
    ap.add_argument("--out", default="results/windows.md")
    args = ap.parse_args()
    inst = read_instance(LIBRARY_DIR / f"{args.instance}.json")
    if args.start == "greedy":
        from bendbench.harness.solve import run_method as run

        sol = run(inst, "greedy", time_limit=600).solution
        point = (sol.alpha, sol.beta, *best_jumps(inst, sol.alpha, sol.beta))
    else:
        point, _, _ = alternate(inst, corner_start(inst))
    e0 = energy(inst, *point).E_angle
    rows = ["| window | free px | solver | seconds | status | nodes | E_angle change |",
            "|---|---|---|---|---|---|---|"]
    for k in args.sizes:
        win = window(inst, point, args.x, args.y, k)
        base = energy(win.sub, win.alpha, win.beta, win.p_right, win.p_up).E_angle
        for name, fn, form in (("scip miqp_exact", solve_window_scip, "miqp_exact"),
                               ("highs milp", solve_window_highs, "milp")):
            t = time.perf_counter()
            part, said = fn(win, args.time_limit, formulation=form)
            dt = time.perf_counter() - t
            d = "" if part is None else f"{energy(win.sub, *part).E_angle - base:.3g}"
            rows.append(f"| {k}x{k} at ({args.x}, {args.y}) | {win.n_inner} | {name} | "
                        f"{dt:.2f} | {said['status']} | {said['nodes']} | {d} |")
            print(rows[-1], file=sys.stderr, flush=True)
    cmd = "python benchmarks/windows.py " + " ".join(sys.argv[1:])
    text = (f"# One LNS window\n\n`{cmd}`: {inst.name}, start {args.start} (E_angle "
            f"{e0:.6g}), {args.time_limit:g} s a window.\n\n" + "\n".join(rows) + "\n")
    write_text(args.out, text)
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
