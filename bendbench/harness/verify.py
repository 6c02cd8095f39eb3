"""Verification: a returned point checked, re-scored by the energy code and polished.

Every answer enters a table only through :func:`verify_and_polish`: the point is checked (box
within ``BOX_TOL``, jumps within ``INT_TOL`` of integers), re-evaluated with the project's energy
code, the solver's objective compared with the energy its formulation's objective equals
(``OBJ_RTOL``, :func:`objective_atol`), and the jumps polished with the polish QP. Every figure in
the returned record comes from that check. A solver's run (``bendbench.harness.solve``) and an
imported external solution (``bendbench.harness.external``) go through the same function.

An objective above the energy of the point is a solution whose auxiliaries (epigraph variables
of the 1-norm or of the squares) are not at their tight values: valid, and recorded as
``objective_slack``; an objective below it, or an "optimal" claim whose slack exceeds its gap,
contradicts the point (``objective_mismatch``: the point still counts, the bound does not).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from bendbench.algorithms.polish import DEFAULT_POLISH, polish
from bendbench.ground.energy import best_stroke_choice, energy
from bendbench.ground.errors import FormatError
from bendbench.ground.instance import Instance
from bendbench.ground.jsonio import is_number
from bendbench.ground.solution import MAX_JUMP, Solution
from bendbench.harness.records import RunRecord, run_record
from bendbench.models.common import Formulation
from bendbench.runners.base import RawResult, Runner, Status

BOX_TOL = 1e-6
INT_TOL = 1e-5
OBJ_RTOL = 1e-5
OBJ_ATOL = 1e-5
#: Per objective term (edge, stroke and beta terms): a solver's feasibility tolerance (1e-6
#: by default) lets every auxiliary of an epigraph row sit that far off its tight value.
OBJ_ATOL_PER_TERM = 1e-6


@dataclass
class RunOutcome:
    """The verified record of one run and the polished solution (None without one)."""

    record: RunRecord
    solution: Solution | None


def objective_energy_key(f: Formulation | None, options: Mapping[str, Any]) -> str:
    """Which energy the formulation's objective equals at a tight integer point (a baseline's
    objective, if it states one, is E_angle)."""
    return "E_angle" if f is None else f.energy_of_objective(options)


def bound_meaning(runner: Runner, f: Formulation | None, options: Mapping[str, Any]
                  ) -> str | None:
    """What the solver's bound is a lower bound of, read from the runner's kind and the
    formulation's flags, or None when it bounds nothing we report.

    A global solver's bound (global on ``f``'s class: :meth:`Runner.kind_for`) on a
    formulation that ``bounds_e_angle`` (the exact models, and their relaxations such as the
    paper's McCormick (26)) bounds min E_angle; on one with fixed jumps only the energy with
    those jumps; on the others the minimum of their own objective's energy (E_L1 for the MILP).
    """
    if f is None or not runner.is_global_for(f):
        return None
    if f.fixed_jumps:
        return "min E_angle with the given jumps"
    if f.bounds_e_angle:
        return "min E_angle"
    return f"min {f.energy_of_objective(options)}"


def objective_atol(inst: Instance) -> float:
    """Absolute objective tolerance of an instance: OBJ_ATOL + OBJ_ATOL_PER_TERM per term."""
    return OBJ_ATOL + OBJ_ATOL_PER_TERM * (2 * inst.n_edges + inst.n_strokes + inst.n_free)


def verify_and_polish(inst: Instance, raw: RawResult, *, solver: str, kind: str,
                      f: Formulation | None, options: Mapping[str, Any],
                      bound_of: str | None, time_limit: float | None, threads: int,
                      wall: float, polish_method: str = DEFAULT_POLISH) -> RunOutcome:
    """Check, re-score and polish a raw result; return the record and the polished solution.

    Args:
        inst: the instance the point is for.
        raw: what the solver (or an external file) claims: status, objective, bound, point.
        solver: its name, for the record.
        kind: ``baseline``, ``heuristic``, ``exact`` (the runner's kind) or ``external``.
        f: the formulation solved (None for a baseline).
        options: its options merged with the runner's own, as the record stores them.
        bound_of: what ``raw.bound`` bounds (:func:`bound_meaning`), None if nothing reported.
        time_limit: the run's limit in seconds (None: none).
        threads: solver threads.
        wall: wall seconds of the run.
        polish_method: the polish QP's method.
    """
    strokes = options.get("strokes", "first")
    key = objective_energy_key(f, options)
    rec = run_record(
        inst, solver=solver, formulation=f.name if f is not None else None, options=options,
        status=raw.status.value, solver_kind=kind, solver_version=raw.solver_version,
        time_limit=time_limit, threads=threads, objective=raw.objective,
        objective_energy=key, bound=raw.bound, gap=raw.gap,
        bound_of=bound_of if raw.bound is not None else None, nodes=raw.nodes,
        build_s=raw.build_s, solve_s=raw.solve_s, polish_s=None, wall_s=wall,
        message=raw.message, start_objective=raw.start_objective,
        tolerances={"box": BOX_TOL, "integer": INT_TOL, "objective_rel": OBJ_RTOL,
                    "objective_abs": objective_atol(inst)},
        raw=None, polished=None, shear=None)
    rec.update(raw.extra)  # a runner's own fields
    if raw.alpha is None or raw.status in (Status.ERROR, Status.TIME_LIMIT_KILLED):
        return RunOutcome(rec, None)
    try:
        alpha, beta, pr, pu = checked_point(inst, raw)
    except FormatError as exc:
        rec["status"] = Status.ERROR.value
        rec["message"] = f"returned point rejected: {exc}"
        return RunOutcome(rec, None)
    e_raw = energy(inst, alpha, beta, pr, pu, strokes=strokes)
    rec["raw"] = e_raw.as_dict()
    _cap_bound(rec, inst, raw, f, options, e_raw.E_angle)
    if raw.objective is not None:
        _check_objective(rec, inst, raw, f, options, key, e_raw.as_dict()[key])
    q = best_stroke_choice(inst, alpha, beta) if strokes == "either" else None
    pol = polish(inst, pr, pu, q=q, start=(alpha, beta), method=polish_method)
    rec["polish_s"] = pol.seconds
    rec["polish_method"] = pol.method
    e_pol = energy(inst, pol.alpha, pol.beta, pr, pu, strokes=strokes)
    rec["polished"] = e_pol.as_dict()
    rec["shear"] = float(np.abs(pol.beta[inst.mask]).mean()) if inst.n_free else 0.0
    sol = Solution(inst.name, pol.alpha, pol.beta, pr, pu, formulation=rec["formulation"],
                   solver=solver, status=rec["status"], objective=raw.objective,
                   bound=raw.bound, time_s=wall,
                   extra={"E_angle_raw": e_raw.E_angle, "E_angle": e_pol.E_angle,
                          "options": rec["options"]})
    return RunOutcome(rec, sol)


def _cap_bound(rec: RunRecord, inst: Instance, raw: RawResult, f: Formulation | None,
               options: Mapping[str, Any], e_angle: float) -> None:
    """Drop the bound of a model that holds only points with E_angle <= U (its option
    ``f.bound_valid_below``) when the point's ``e_angle`` lies above U: there it bounds
    nothing."""
    given = options.get(f.bound_valid_below) if f is not None and f.bound_valid_below else None
    # a number the caller chose (auto: the model's own feasible point, never below the optimum)
    cap = float(given) if is_number(given) else 0.0
    if cap > 0 and rec["bound"] is not None and e_angle > cap * (1 + 1e-9) \
            + objective_atol(inst):
        # the model holds only points with E_angle <= cap: above it, its bound bounds nothing
        rec["bound"], rec["bound_of"] = None, None
        rec["message"] = (f"{raw.message}; its point's E_angle {e_angle:.6g} is above "
                          f"{f.bound_valid_below}={cap:g}, so its bound is not one on min "
                          "E_angle").lstrip("; ")


def _check_objective(rec: RunRecord, inst: Instance, raw: RawResult, f: Formulation | None,
                     options: Mapping[str, Any], key: str, target: float) -> None:
    """Hold the solver's objective against ``target``, the energy ``key`` of its point: an
    objective below it (not a relaxation) or an "optimal" far above it is a mismatch; above it
    within the claim, slack auxiliaries (said in the message)."""
    assert raw.objective is not None
    tol = objective_atol(inst) + OBJ_RTOL * abs(target)
    relaxed = f is not None and f.is_relaxation(options)
    # The model's objective at the solver's whole solution is at least the energy of its
    # point (auxiliaries at their tight values minimise it); more is slack auxiliaries, a
    # valid solution, but an "optimal" claim beyond its gap says its bound is not one. Less
    # contradicts the point, except for a relaxation (the paper's McCormick).
    slack = raw.objective - target
    gap_room = raw.gap if raw.gap is not None else 0.0
    if slack > tol:
        rec["objective_slack"] = slack
    below = not relaxed and slack < -tol
    false_optimum = (raw.status == Status.OPTIMAL and not relaxed
                     and slack > tol + max(gap_room, 1e-4) * abs(raw.objective))
    if below or false_optimum:
        rec["status"] = Status.OBJECTIVE_MISMATCH.value
        rec["message"] = (f"solver objective {raw.objective!r} but {key} of its point is "
                          f"{target!r} (tolerance {tol:.2e})")
    elif slack > tol:
        rec["message"] = (f"{raw.message}; its objective {raw.objective:.6g} has slack "
                          f"auxiliaries: {key} of its point is {target:.6g}").lstrip("; ")


def checked_point(inst: Instance, raw: RawResult
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The raw point with the box and integrality checked (to tolerances), then snapped;
    a FormatError names the array that fails."""
    H, W = inst.height, inst.width
    alpha = np.asarray(raw.alpha, dtype=float)
    beta = np.asarray(raw.beta, dtype=float)
    pr = np.asarray(raw.p_right, dtype=float)
    pu = np.asarray(raw.p_up, dtype=float)
    for name, a, shape in (("alpha", alpha, (H, W)), ("beta", beta, (H, W)),
                           ("p_right", pr, (H, W - 1)), ("p_up", pu, (H - 1, W))):
        if a.shape != shape:
            raise FormatError(f"shape {a.shape}, expected {shape}", name)
    m = inst.mask
    for name, a, lo, hi in (("alpha", alpha, 0.0, math.pi / 2),
                            ("beta", beta, -math.pi / 4, math.pi / 4)):
        v = a[m]
        if not np.isfinite(v).all():
            raise FormatError("not finite at a free pixel", name)
        worst = max(float((lo - v).max(initial=0.0)), float((v - hi).max(initial=0.0)))
        if worst > BOX_TOL:
            raise FormatError(f"outside its box by {worst:.3g}", name)
    for name, p, e in (("p_right", pr, inst.right_edges), ("p_up", pu, inst.up_edges)):
        v = p[e]
        if not np.isfinite(v).all():
            raise FormatError("not finite on an edge", name)
        off = float(np.abs(v - np.round(v)).max(initial=0.0))
        if off > INT_TOL:
            raise FormatError(f"{off:.3g} away from an integer", name)
        big = float(np.abs(v).max(initial=0.0))
        if big > MAX_JUMP:  # what a solution file may hold: the polished point is written
            raise FormatError(f"a jump of {big:.3g}, more than the {MAX_JUMP} a solution "
                              "holds", name)
    alpha = np.where(m, np.clip(alpha, 0.0, math.pi / 2), np.nan)
    beta = np.where(m, np.clip(beta, -math.pi / 4, math.pi / 4), np.nan)
    pr_i = np.where(inst.right_edges, np.round(np.nan_to_num(pr)), 0).astype(np.int64)
    pu_i = np.where(inst.up_edges, np.round(np.nan_to_num(pu)), 0).astype(np.int64)
    return alpha, beta, pr_i, pu_i
