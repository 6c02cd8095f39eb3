"""``greedy``: BendFields' greedy rounding of the period jumps, inside the box (baseline;
the algorithm is :mod:`bendbench.algorithms.greedy`)."""

from __future__ import annotations

import time

from bendbench.algorithms.greedy import GREEDY_RADIUS, STITCH_BUDGET, UPDATES, greedy
from bendbench.ground.options import Number, Option, choice

from .base import Kind, RawResult, Runner, SolveRequest, Status, register


def solve(req: SolveRequest) -> RawResult:
    """Run the greedy rounding under the request's time limit."""
    t = time.perf_counter()
    o = req.solver_options
    alpha, beta, pr, pu, stats = greedy(req.instance, o["regions"], req.remaining(), o["update"],
                                        o["radius"], budget=o["budget"])
    msg = (f"{stats['rounds']} rounds over {stats['undecided_edges']} undecided of "
           f"{stats['edges']} edges" + ("; time limit: the rest rounded at once"
                                        if stats["rushed"] else ""))
    return RawResult(Status.FEASIBLE, alpha=alpha, beta=beta, p_right=pr, p_up=pu,
                     solve_s=time.perf_counter() - t, solver_version="bendbench",
                     message=msg, extra={"greedy": stats})


RUNNER = register(Runner(
    name="greedy", kind=Kind.BASELINE,
    summary="BendFields' greedy rounding inside the box (baseline)",
    model_classes=frozenset(), formats=(), accepts_start=False,
    available=lambda: None, solve=solve, reference=True, options={
        "regions": choice("regions", (True, False), True,
                          "region reduction: edges inside one nearest-stroke label get p = 0"),
        "update": choice("update", UPDATES, "faithful",
                         "after a round: the exact relaxed optimum (faithful, BendFields' "
                         "algorithm), an exact solve near the stitched edges (window, faster), "
                         "BendFields' Gauss-Seidel/CG/"
                         "exact cascade (cascade); or the relaxed system with real jumps, "
                         "near the decided edges (local) or whole (full)"),
        "radius": Option("radius", GREEDY_RADIUS, Number(int, lo=1),
                         "pixels around the decided edges a window or local update re-solves"),
        "budget": Option("budget", STITCH_BUDGET, Number(float, lo=0.0, lo_open=True),
                         "edge energy stitched per round (BendFields' 1; faithful, window, "
                         "cascade): larger is fewer rounds on less current angles"),
    },
    deterministic=True,
))
