"""Window subproblems for the ``lns`` runner: a window's exact model from arrays, solved by HiGHS
(``milp``) or SCIP (``miqp_exact``), its answer read back as a point of the crop."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import highspy
import numpy as np

from bendbench.algorithms.lns import Point, Window, polish_window
from bendbench.ground import colmap
from bendbench.ground.options import ModelClass
from bendbench.models.arrays import ArrayModel, build
from bendbench.models.arrays_point import tight_point
from bendbench.models.common import Formulation
from bendbench.models.handover import to_highs, to_scip


@dataclass(frozen=True)
class WindowSolver:
    """A solver of window subproblems: the model class it takes, the optional package it
    needs (None: a base dependency), its solve function ``(window, time_limit, nodes, *,
    formulation) -> (crop point or None, what the solver said)`` and the formulations whose
    windows it solves (exact models of an energy with hull McCormick and tight jumps)."""

    name: str
    model_class: ModelClass
    package: str | None
    solve: Callable[..., tuple[Point | None, dict]]
    formulations: frozenset[str]


HALF_PI = math.pi / 2
QUARTER_PI = math.pi / 4


def window_model(win: Window, formulation: str) -> tuple[ArrayModel, np.ndarray]:
    """The window's ``formulation`` (``milp`` or ``miqp_exact``, hull McCormick, tight jump
    bounds) built from arrays on the crop, with the ring's angles and the ring-to-ring jumps
    fixed by their bounds; and the current point as a column vector (a feasible start)."""
    sub = win.sub
    model = build(sub, formulation, mccormick="hull", jump_bounds="tight")
    x0 = tight_point(sub, model, win.alpha, win.beta, win.p_right, win.p_up)
    ring = ~win.inner[sub.mask]
    for kind in ("alpha", "beta"):
        f, _ = model.blocks[kind]
        cols = f + np.flatnonzero(ring)
        model.lb[cols] = model.ub[cols] = x0[cols]
    fixed = np.concatenate([win.fixed_right[sub.right_edges], win.fixed_up[sub.up_edges]])
    for kind in ("p1", "p2"):
        f, _ = model.blocks[kind]
        cols = f + np.flatnonzero(fixed)
        model.lb[cols] = model.ub[cols] = x0[cols]
    return model, x0


def _crop_point(win: Window, model: ArrayModel, x: np.ndarray) -> Point:
    """The crop's point of a solver's column vector: jumps rounded, ring as it was."""
    a, b, pr, pu = colmap.point_from_blocks(win.sub, model.blocks, x)
    pr = np.where(win.sub.right_edges, np.round(np.nan_to_num(pr)), 0).astype(np.int64)
    pu = np.where(win.sub.up_edges, np.round(np.nan_to_num(pu)), 0).astype(np.int64)
    # the solver's angles to its tolerance; the ring exactly as it was
    a = np.where(win.inner, np.clip(a, 0.0, HALF_PI), win.alpha)
    b = np.where(win.inner, np.clip(b, -QUARTER_PI, QUARTER_PI), win.beta)
    return a, b, pr, pu


def solve_window_highs(win: Window, time_limit: float, nodes: int | None = None, *,
                       formulation: str) -> tuple[Point | None, dict]:
    """The window's ``formulation`` (a MILP: ``milp``) on HiGHS (a fresh ``Highs`` each
    time: a reused one counts its time limit across runs), started at the current point,
    within ``time_limit`` seconds and at most ``nodes`` branch-and-bound nodes (None: no node
    limit); its jumps, with the window's angles polished for E_angle. Returns (crop point or
    None, what the solver said)."""
    model, x0 = window_model(win, formulation)
    h = to_highs(model)
    h.setOptionValue("time_limit", max(0.05, float(time_limit)))
    if nodes is not None:
        h.setOptionValue("mip_max_nodes", int(nodes))
    h.setOptionValue("threads", 1)
    h.setOptionValue("mip_rel_gap", 1e-4)
    sol = highspy.HighsSolution()
    sol.col_value = x0
    sol.value_valid = True
    h.setSolution(sol)
    h.run()
    info = h.getInfo()
    said = {"status": h.modelStatusToString(h.getModelStatus()),
            "nodes": int(info.mip_node_count)}
    if info.primal_solution_status != 2:
        return None, said
    x = np.asarray(h.getSolution().col_value, dtype=float)
    a, b, pr, pu = _crop_point(win, model, x)
    a, b = polish_window(win, pr, pu, (a, b))
    return (a, b, pr, pu), said


def solve_window_scip(win: Window, time_limit: float, nodes: int | None = None, *,
                      formulation: str) -> tuple[Point | None, dict]:
    """The window's ``formulation`` (a convex MIQP: ``miqp_exact``) on SCIP
    (:func:`bendbench.models.handover.to_scip`, started at the current point), within
    ``time_limit`` seconds and at most ``nodes`` branch-and-bound nodes (None: no node limit),
    the window's angles then polished. Returns (crop point or None, what SCIP said)."""
    model, x0 = window_model(win, formulation)
    sm = to_scip(model, x0)
    m = sm.scip
    m.setParam("limits/time", max(0.05, float(time_limit)))
    if nodes is not None:
        m.setParam("limits/totalnodes", int(nodes))
    m.setParam("limits/gap", 1e-4)
    m.setParam("parallel/maxnthreads", 1)
    m.optimize()
    said = {"status": m.getStatus(), "nodes": int(m.getNNodes())}
    if not m.getNSols():
        return None, said
    best = m.getBestSol()
    x = sm.values(best)
    a, b, pr, pu = _crop_point(win, model, x)
    a, b = polish_window(win, pr, pu, (a, b))
    return (a, b, pr, pu), said


#: The window solvers, by name (the lns runner's ``sub_solver``).
WINDOW_SOLVERS = {
    "scip": WindowSolver("scip", ModelClass.CONVEX_MIQP, "pyscipopt", solve_window_scip,
                         frozenset({"miqp_exact"})),
    "highs": WindowSolver("highs", ModelClass.MILP, None, solve_window_highs,
                          frozenset({"milp"})),
}


def window_solvers(f: Formulation) -> tuple[str, ...]:
    """The window solvers of formulation ``f``: those that name it and take its model class,
    when the vectorised builder makes it and it has jumps to choose (none otherwise)."""
    if f.arrays is None or f.fixed_jumps:
        return ()
    return tuple(n for n, w in WINDOW_SOLVERS.items()
                 if f.name in w.formulations and w.model_class is f.model_class)
