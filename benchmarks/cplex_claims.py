"""CPLEX's claimed optima on one collection model, against a point that checks feasible there:
the evidence behind runners/model_files.DISTRUSTED.

Usage: python benchmarks/cplex_claims.py [--model arcs-8-s1_miqp_exact_jf-mcp-sf]
       [--sibling arcs-8-s1_miqp_exact_jt-mcp-sf] [--seconds 60] [--reduce 1 2 0] [--out FILE.md]

Writes the model and its sibling (the same columns, with a feasible set the model's holds:
tight jump bounds for free ones) with the vectorised builder into a temporary folder, solves
the sibling with CPLEX (one thread, the time limit) for a point, then solves the model four
ways: its .lp, its
.mps, handed over in process (bendbench.models.handover.to_cplex), and its .lp from the
sibling's point as a MIP start, and its .lp with each presolve reduction setting of
``--reduce`` (CPLEX's preprocessing.reduce: 3 both, the default; 1 primal only; 2 dual only; 0
none). Every point CPLEX returns is checked on the model; a status of optimal at a value above
the least checked point is a false claim.
"""

from __future__ import annotations

import argparse
import platform
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import cplex
from benchkit import publish

from bendbench.ground.colmap import column_names
from bendbench.ground.instance import read_instance
from bendbench.harness.collection import variant_tag, variants
from bendbench.harness.feasibility import check_point, load_map
from bendbench.models.arrays import build
from bendbench.models.handover import to_cplex, write

REPO = Path(__file__).resolve().parent.parent


def split_name(name: str) -> tuple[str, str, str]:
    """A collection model name ``INSTANCE_FORMULATION_VARIANT`` as its three parts."""
    inst, rest = name.split("_", 1)
    form, _, tag = rest.rpartition("_")
    return inst, form, tag


def options_of(formulation: str, tag: str) -> dict[str, Any]:
    """The options of ``formulation``'s collection variant ``tag`` (``jf-mcp-sf``, ...)."""
    got = [o for o in variants(formulation) if variant_tag(o) == tag]
    if not got:
        raise SystemExit(f"{formulation} has no variant {tag!r}")
    return got[0]


def solve(c: Any, seconds: float, start: dict[str, float] | None = None, reduce: int = 3
          ) -> tuple[str, float | None, float | None, float, dict[str, float]]:
    """Solve ``c`` on one thread within ``seconds`` (presolve reductions ``reduce``):
    (status, objective, best bound, wall seconds, values by column name)."""
    for s in (c.set_log_stream, c.set_results_stream, c.set_warning_stream,
              c.set_error_stream):
        s(None)
    c.parameters.threads.set(1)
    c.parameters.preprocessing.reduce.set(reduce)
    c.parameters.timelimit.set(seconds)
    if start is not None:
        names = c.variables.get_names()
        c.MIP_starts.add(cplex.SparsePair(ind=names, val=[start.get(n, 0.0) for n in names]),
                         c.MIP_starts.effort_level.check_feasibility)
    t0 = time.perf_counter()
    c.solve()
    wall = time.perf_counter() - t0
    s = c.solution
    has = s.is_primal_feasible()
    try:  # a model handed over in process has no column names
        names = c.variables.get_names()
    except cplex.exceptions.CplexSolverError:
        names = []
    values = dict(zip(names, s.get_values(), strict=True)) if has and names else {}
    return (s.get_status_string(), s.get_objective_value() if has else None,
            s.MIP.get_best_objective(), wall, values)


def main() -> int:
    """Run the solves and print (and optionally write) the Markdown table."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--model", default="arcs-8-s1_miqp_exact_jf-mcp-sf")
    ap.add_argument("--sibling", default="arcs-8-s1_miqp_exact_jt-mcp-sf")
    ap.add_argument("--seconds", type=float, default=60.0)
    ap.add_argument("--reduce", type=int, nargs="*", default=[1, 2, 0])
    ap.add_argument("--out")
    args = ap.parse_args()
    inst_name, form, variant = split_name(args.model)
    inst = read_instance(REPO / "instances" / "library" / f"{inst_name}.json")
    rows = []
    point, pt = None, None
    checked: list[float] = []  # every point CPLEX returned, checked on the model
    with tempfile.TemporaryDirectory(prefix="bendbench-cplex-") as tmp:
        model = build(inst, form, None, options_of(form, variant))
        lp, mps, sib = Path(tmp) / "m.lp", Path(tmp) / "m.mps", Path(tmp) / "s.lp"
        write(model, inst, "lp", lp)
        write(model, inst, "mps", mps)
        colmap = load_map(lp)
        names = column_names(colmap)

        def check(values: dict[str, float]) -> float | None:
            chk = check_point(inst, colmap, {n: values.get(n, 1.0) for n in names}, None)
            return chk.own_objective if chk.feasible else None

        if args.sibling:  # a point of it, checked on the model
            s_inst, s_form, s_variant = split_name(args.sibling)
            if (s_inst, s_form) != (inst_name, form):
                raise SystemExit("the sibling must be of the model's instance and formulation")
            write(build(inst, form, None, options_of(form, s_variant)), inst, "lp", sib)
            st, obj, bd, wall, pt = solve(cplex.Cplex(str(sib)), args.seconds)
            rows.append((f"{args.sibling} (.lp)", st, obj, bd, wall))
            point = check(pt) if pt else None
            checked += [point] if point is not None else []
        for how, c, start, r in (("its .lp", cplex.Cplex(str(lp)), None, 3),
                                 ("its .mps", cplex.Cplex(str(mps)), None, 3),
                                 ("in process (to_cplex)", to_cplex(model), None, 3),
                                 *((("its .lp from the sibling's point", cplex.Cplex(str(lp)),
                                     pt, 3),) if pt else ()),
                                 *((f"its .lp, preprocessing.reduce {r}", cplex.Cplex(str(lp)),
                                    None, r) for r in args.reduce)):
            st, obj, bd, wall, got = solve(c, args.seconds, start, r)
            if not got and c.solution.is_primal_feasible():  # in process: columns by position
                got = {f"c{k}": v for k, v in enumerate(c.solution.get_values())}
            v = check(got) if got else None
            checked += [v] if v is not None else []
            rows.append((f"{args.model}, {how}", st, obj, bd, wall))
    point = min(checked) if checked else None
    lines = ["# CPLEX's claimed optima against a checked point", "",
             f"Made by `python benchmarks/cplex_claims.py --model {args.model} --sibling "
             f"{args.sibling} --seconds {args.seconds:g} --reduce "
             f"{' '.join(map(str, args.reduce))}` on {platform.machine()}, Python "
             f"{platform.python_version()}, CPLEX {cplex.Cplex().get_version()}, one thread.", "",
             f"Every point CPLEX returned (the sibling's too) is checked on {args.model} "
             "(bendbench.harness.feasibility.check_point); the least objective of those that "
             "check feasible: " + (f"{point:.10g}." if point is not None else "none."), "",
             "| solve | status | objective | best bound | seconds | false claim |",
             "| --- | --- | ---: | ---: | ---: | --- |"]
    false = 0
    for how, st, obj, bd, wall in rows:
        claim = point is not None and "optimal" in st and obj is not None \
            and obj > point + 1e-4 * max(1.0, abs(point)) and how.startswith(args.model)
        false += claim
        lines.append(f"| {how} | {st} | {obj if obj is None else f'{obj:.6g}'} | "
                     f"{bd:.6g} | {wall:.1f} | {'yes' if claim else ''} |")
    lines += ["", f"False claims of optimality: {false} of "
              f"{len(rows) - bool(args.sibling)} solves of the model."]
    return publish("\n".join(lines) + "\n", args.out)


if __name__ == "__main__":
    sys.exit(main())
