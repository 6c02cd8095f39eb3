"""The .nl file's two forms side by side for the solvers that read it: Ipopt, Bonmin, SHOT and
SCIP on the objective form (the model's own nonlinear objective) and on the epigraph form (one
row per square, MINLPLib's habit).

Usage: python benchmarks/nl_forms.py [--time-limit 10] [--out results/nl_forms.md]

Each row runs the runner's adapter in this process (no child, no kill) on the same request
with the runner's ``nl_form`` set to each form: the polish QP of greedy's jumps for Ipopt,
``miqp_exact`` with tight jumps for the others; the status, the E_angle of its point (the
energy code's, jumps rounded), wall and build seconds. What a runner reads by default is its
declared ``nl_form`` (``bendbench solvers --json``).
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import time
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent))
import benchkit  # noqa: E402

from bendbench.ground.colmap import OBJECTIVE_FORMS  # noqa: E402
from bendbench.ground.energy import energy  # noqa: E402
from bendbench.ground.instance import read_instance  # noqa: E402
from bendbench.harness.solve import resolve_method, start_point  # noqa: E402
from bendbench.instances.library import LIBRARY_DIR  # noqa: E402
from bendbench.runners import RUNNERS  # noqa: E402
from bendbench.runners.base import SolveRequest  # noqa: E402
from bendbench.runners.solver import solve_with  # noqa: E402

#: (solver, instance, formulation, options, with greedy's start)
CASES = [
    ("ipopt", "crossing-32-s1", "qp_polish", {}, True),
    ("ipopt", "waves-64-s1", "qp_polish", {}, True),
    ("bonmin", "lines-8-s1", "miqp_exact", {"jump_bounds": "tight", "dives": "yes"}, False),
    ("bonmin", "arcs-8-s1", "miqp_exact", {"jump_bounds": "tight", "dives": "yes"}, False),
    ("shot", "arcs-8-s1", "miqp_exact", {"jump_bounds": "tight"}, False),
    ("shot", "crossing-16-s1", "miqp_exact", {"jump_bounds": "tight"}, False),
    ("scip", "spiral-8-s1", "miqp_exact", {"jump_bounds": "tight", "read": "nl"}, False),
    ("scip", "crossing-32-s1", "miqp_exact", {"jump_bounds": "tight", "read": "nl"}, False),
]


def adapter_of(solver: str, opts: dict[str, Any]) -> Any:
    """The runner's adapter, as its ``solve`` makes it."""
    if solver == "bonmin":
        from bendbench.runners.bonmin import BonminAdapter
        return BonminAdapter(str(opts.get("algorithm", "B-BB")), str(opts.get("dives", "auto")))
    if solver == "shot":
        from bendbench.runners.shot import ShotAdapter
        return ShotAdapter(str(opts.get("mip", "highs")))
    if solver == "ipopt":
        from bendbench.runners.ipopt import IpoptAdapter
        return IpoptAdapter()
    from bendbench.runners.scip import ScipAdapter
    return ScipAdapter()


def row(solver: str, name: str, form: str, opts: dict[str, Any], start: bool,
        limit: float) -> list[str]:
    """The two rows of one case, one per form."""
    inst = read_instance(LIBRARY_DIR / f"{name}.json")
    m = resolve_method(solver, form, opts)
    st = start_point(inst, "greedy", limit) if start else None
    out = []
    for nl_form in OBJECTIVE_FORMS:
        runner = dataclasses.replace(RUNNERS[solver], nl_form=nl_form)
        req = SolveRequest(inst, form, m.options, limit, start=st, started=time.monotonic(),
                           solver_options=m.solver_options)
        t = time.perf_counter()
        raw = solve_with(adapter_of(solver, dict(m.solver_options)), runner, req)
        wall = time.perf_counter() - t
        e = (energy(inst, raw.alpha, raw.beta, raw.p_right.round(), raw.p_up.round()).E_angle
             if raw.alpha is not None and raw.p_right is not None and raw.p_up is not None
             else None)
        mark = " (its default)" if RUNNERS[solver].nl_form == nl_form else ""
        out.append(f"| {solver} | {name} | {form} | {nl_form}{mark} | {raw.status.value} | "
                   f"{'-' if e is None else f'{e:.6g}'} | {wall:.1f} | {raw.build_s:.1f} |")
        print(out[-1], file=sys.stderr, flush=True)
    return out


def main() -> int:
    """Run every case and write the table."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--time-limit", type=float, default=10.0)
    ap.add_argument("--out", default="results/nl_forms.md")
    args = ap.parse_args()
    rows = [r for case in CASES if not RUNNERS[case[0]].available()
            for r in row(*case, args.time_limit)]
    skipped = [c[0] for c in CASES if RUNNERS[c[0]].available()]
    text = "\n".join([
        "# The .nl file's two forms, solver by solver", "",
        f"{benchkit.made_by()}. {args.time_limit:g} s a run, in this process (no kill), one "
        "thread; E_angle of the returned point by the energy code (jumps rounded), before any "
        "polish." + (f" Not installed here: {', '.join(sorted(set(skipped)))}." if skipped
                     else ""), "",
        "| solver | instance | formulation | .nl form | status | E_angle | wall (s) | "
        "build (s) |", "|---|---|---|---|---|---|---|---|", *rows, ""])
    return benchkit.publish(text, args.out)


if __name__ == "__main__":
    sys.exit(main())
