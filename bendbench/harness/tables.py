"""The report's numbers: each cell's row (its E_angle, gap to the best known, bound, counted
time) and each method's (cells, proofs, best on, solved, shifted geometric mean of time, median
gap, spreads over repeats), and the performance-profile matrices. The definitions are
:mod:`bendbench.harness.report`'s (printed at the head of ``summary.md``).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

from bendbench.ground.jsonio import is_int, is_number
from bendbench.harness.best import SEED_RULE, by_digest, record_rule
from bendbench.harness.gaps import GAP_FLOOR, gap_of
from bendbench.harness.records import (
    POINTS,
    VERIFIED,
)
from bendbench.runners.base import RUNNERS, Kind

SHIFT_S = 10.0
SOLVED_GAP = 1e-4
ENERGY_EPS = 1e-6
#: Kinds of runner whose time is what they took: they stop when their job is done.
DONE_WHEN_STOPPED = (Kind.BASELINE.value, Kind.HEURISTIC.value, "external", "bound")


def gap(e: float | None, best: float | None) -> tuple[float | None, str | None]:
    """(gap, kind) of a point's E_angle to the best known: (e - best) / |best| (``relative``),
    or e - best (``absolute``) when the best is 0; (None, None) when either is missing."""
    if e is None or best is None or (isinstance(e, float) and math.isnan(e)):
        return None, None
    return gap_of(e, best, best)


def bound_gap(best: float | None, bound: float | None) -> tuple[float | None, str | None]:
    """(gap, kind) of the best known E_angle to the bound (clamped at 0, a bound every
    instance has): (best - bound) / |best|, or absolute when the best is 0."""
    if best is None:
        return None, None
    return gap_of(best, max(bound or 0.0, 0.0), best)


def is_solved(g: float | None, kind: str | None) -> bool:
    """Within 1e-4 of the best known: relatively, or within 1e-10 of a best known 0."""
    if g is None:
        return False
    return g <= (SOLVED_GAP if kind == "relative" else SOLVED_GAP * GAP_FLOOR)


def shifted_geomean(times: list[float], shift: float = SHIFT_S) -> float:
    """exp(mean(log(t + shift))) - shift (NaN for no times)."""
    if not times:
        return math.nan
    return math.exp(sum(math.log(t + shift) for t in times) / len(times)) - shift


def profile(ratios: np.ndarray, taus: np.ndarray) -> np.ndarray:
    """Dolan-More profile: for ratios (P, S) (inf = failure), the (T, S) shares of problems
    with ratio <= tau."""
    return (ratios[None, :, :] <= taus[:, None, None]).mean(axis=1)


def latest_cells(records: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """One record per (instance, method, repeat): the latest finished, skipped ones left out
    when a non-skipped record of the cell exists."""
    chosen: dict[tuple[str, str, int], dict[str, Any]] = {}
    for r in sorted(records, key=lambda r: str(r.get("finished_at", ""))):
        rep = r.get("repeat")
        k = (str(r.get("instance")), str(r.get("method")), rep if is_int(rep) else 0)
        if k in chosen and r.get("status") == "skipped" and chosen[k].get("status") != "skipped":
            continue
        chosen[k] = r
    return list(chosen.values())


def _rank(r: dict[str, Any]) -> tuple[bool, float, float]:
    """How good a run is: a point before none, then less E_angle, then less time."""
    e = r.get("E_angle") if r.get("status") in POINTS else None
    return (e is None, float(e) if is_number(e) else math.inf, cell_time(r))


def median_repeat(group: list[dict[str, Any]]) -> dict[str, Any]:
    """The run that stands for a cell run k times: the median by :func:`_rank` (the upper
    one for even k), so one lucky or one unlucky run never decides it (MIPLIB's way of
    reading performance variability). A single run stands for itself."""
    return sorted(group, key=_rank)[len(group) // 2]


def outcome(r: dict[str, Any]) -> tuple[Any, ...]:
    """What a run gave, as repeats are compared: its status, whether it proved min E_angle,
    and its E_angle to 9 significant digits."""
    e = r.get("E_angle") if r.get("status") in POINTS else None
    return (r.get("status"), r.get("status") == "optimal" and r.get("bound_of") == "min E_angle",
            float(f"{e:.9g}") if is_number(e) else None)


def spread(group: list[dict[str, Any]]) -> dict[str, Any]:
    """A cell's spread over its repeats: how many, how many distinct outcomes
    (:func:`outcome`), the least and greatest E_angle and counted time."""
    es = [float(r["E_angle"]) for r in group
          if r.get("status") in POINTS and is_number(r.get("E_angle"))]
    ts = [cell_time(r) for r in group]
    return {"repeats": len(group), "outcomes": len({outcome(r) for r in group}),
            "E_angle_min": min(es, default=None), "E_angle_max": max(es, default=None),
            "time_min_s": min(ts), "time_max_s": max(ts)}


def solver_kind(r: dict[str, Any]) -> str | None:
    """The kind of runner a record comes from (``baseline``, ``heuristic``, ``exact``,
    ``external``): as the record states it, or, for records written before they did, as the
    runner registered under its name declares it."""
    if r.get("solver_kind"):
        return str(r["solver_kind"])
    runner = RUNNERS.get(str(r.get("solver")))
    return runner.kind.value if runner is not None else None


def cell_time(r: dict[str, Any]) -> float:
    """The time a cell counts for: its total seconds if it finished its job (a solver proving
    optimality; a baseline or heuristic, which stops when it is done), else its time limit."""
    limit = float(r.get("time_limit") or 0.0)
    total = float(r.get("total_s") or 0.0)
    st = r.get("status")
    if st == "optimal" or (st == "feasible" and solver_kind(r) in DONE_WHEN_STOPPED):
        return total
    return max(limit, total) if st != "skipped" else math.nan


#: Relative tolerance (to max(|best|, 1e-6)) of "the best on an instance" among the cells.
BEST_ON_RTOL = 1e-9


def bound_column(r: dict[str, Any]) -> str | None:
    """Where a cell's bound goes in the tables, by what it bounds: ``bound_E_angle`` (a bound
    on min E_angle), ``bound_E_L1`` (on min E_L1, the MILP's), ``bound_other`` (anything else
    a solver proved: E_mixed, E_angle with fixed jumps), None without one."""
    of = r.get("bound_of")
    if r.get("bound") is None or not of:
        return None
    return {"min E_angle": "bound_E_angle", "min E_L1": "bound_E_L1"}.get(str(of),
                                                                        "bound_other")


def tables(records: list[dict[str, Any]], best: dict[str, Any],
           digest: Callable[[dict[str, Any]], str | None] | None = None
           ) -> tuple[Any, Any, dict[str, dict[str, Any]]]:
    """(per cell DataFrame, per method DataFrame, best-known per instance name): ``best`` is
    the best-known store with every record merged (:func:`bendbench.harness.best.merge`); a
    record finds its entry by its instance's digest (``digest``, default the record's
    ``instance_sha256``), and a record scored under another stroke rule has no best known."""
    import pandas as pd  # the tables only (it takes most of a second to import)

    digest = digest or (lambda r: r.get("instance_sha256"))
    entries = by_digest(best)
    best_map: dict[str, dict[str, Any]] = {}
    rows = []
    groups: dict[tuple[str, str], list[dict[str, Any]]] = {}
    for r in latest_cells(records):
        groups.setdefault((str(r["instance"]), str(r["method"])), []).append(r)
    for group in groups.values():  # a cell run k times counts as its median run
        r = median_repeat(group)
        b = entries.get(digest(r) or "", {}) if record_rule(r) == SEED_RULE else {}
        if b:
            best_map.setdefault(r["instance"], b)
        rows.append(_cell_row(r, b, group))
    cells_df = pd.DataFrame(rows)
    if cells_df.empty:
        return cells_df, pd.DataFrame(), best_map
    cells_df = cells_df.sort_values(["free_pixels", "instance", "method"], kind="stable")
    seed = cells_df["energy"] == "E_angle"  # "best on" compares one energy
    least = cells_df[seed].groupby("instance")["E_angle"].min()
    cells_df["best_on"] = [
        bool(sd) and e is not None and not (isinstance(e, float) and math.isnan(e))
        and e <= least[i] + BEST_ON_RTOL * max(abs(least[i]), GAP_FLOOR)
        for i, e, sd in zip(cells_df["instance"], cells_df["E_angle"], seed, strict=True)]
    # an instance counts for "best on" when at least two methods have a point on it
    pointed = cells_df[seed & cells_df["status"].isin(POINTS)].groupby("instance")["method"]
    contested = set(pointed.nunique()[lambda c: c >= 2].index)
    per = [_method_row(method, g, contested)
           for method, g in cells_df.groupby("method", sort=True)]
    methods_df = pd.DataFrame(per).sort_values(["solved", "best_on", "sgm_time_s"],
                                               ascending=[False, False, True], kind="stable")
    return cells_df, methods_df, best_map


def _cell_row(r: dict[str, Any], b: dict[str, Any], group: list[dict[str, Any]]
              ) -> dict[str, Any]:
    """The cells table's row of the cell whose median run is ``r`` (``group``: its runs; ``b``:
    its instance's best-known entry)."""
    ok = r.get("status") in POINTS
    e = r.get("E_angle") if ok else None
    g, kind = gap(e, b.get("E_angle"))
    bg, bkind = bound_gap(b.get("E_angle"), b.get("bound"))
    col = bound_column(r) if r.get("status") in VERIFIED else None
    return {
        "instance": r["instance"], "free_pixels": r.get("free_pixels"),
        "w_beta": r.get("w_beta"), "source": r.get("source"), "method": r["method"],
        "solver": r.get("solver"), "solver_kind": solver_kind(r),
        "formulation": r.get("formulation"),
        "status": r.get("status"), "E_angle": e, "E_angle_raw": r.get("E_angle_raw")
        if ok else None, "E_L1": r.get("E_L1") if ok else None,
        "shear": r.get("shear") if ok else None,
        "best_known": b.get("E_angle"), "gap_to_best": g, "gap_kind": kind,
        "instance_status": b.get("status", "open"), "best_bound": b.get("bound"),
        "bound_gap": bg, "bound_gap_kind": bkind,
        "energy": "E_angle" if record_rule(r) == SEED_RULE
        else f"E_angle, strokes={record_rule(r)}",
        "objective": r.get("objective"),
        **{c: (r.get("bound") if c == col else None)
           for c in ("bound_E_angle", "bound_E_L1", "bound_other")},
        "bound_of": r.get("bound_of"), "nodes": r.get("nodes"),
        "build_s": r.get("build_s"), "solve_s": r.get("solve_s"),
        "polish_s": r.get("polish_s"), "total_s": r.get("total_s"),
        "time_limit": r.get("time_limit"), "time_counted_s": cell_time(r),
        "solved": is_solved(g, kind),
        "solver_version": r.get("solver_version"), "run_id": r.get("run_id"),
        "message": r.get("message"), "point_checked": r.get("point_checked"),
        **spread(group),
    }


def _method_row(method: str, g: Any, contested: set[str]) -> dict[str, Any]:
    """The methods table's row of ``method`` from its cells ``g`` (``contested``: the
    instances where at least two methods have a point)."""
    ran = g[g["status"] != "skipped"]
    return {
        "method": method, "kind": g["solver_kind"].iloc[0], "cells": len(g),
        "ran": len(ran), "skipped": int((g["status"] == "skipped").sum()),
        "verified": int(ran["status"].isin(POINTS).sum()),
        "optimal_E_angle": int(((ran["status"] == "optimal")
                                & (ran["bound_of"] == "min E_angle")).sum()),
        "optimal_own": int(((ran["status"] == "optimal")
                            & (ran["bound_of"] != "min E_angle")).sum()),
        "mismatch": int((ran["status"] == "objective_mismatch").sum()),
        "killed": int((ran["status"] == "time_limit_killed").sum()),
        "failed": int((~ran["status"].isin(POINTS)).sum()),
        "best_on": int((ran["best_on"] & ran["instance"].isin(contested)).sum()),
        "compared_on": int((ran["status"].isin(POINTS) & (ran["energy"] == "E_angle")
                            & ran["instance"].isin(contested)).sum()),
        "solved": int(ran["solved"].sum()),
        "sgm_time_s": shifted_geomean([float(t) for t in ran["time_counted_s"]
                                       if not math.isnan(t)]),
        "median_gap_to_best": _median_gap(ran),
        "repeats": int(g["repeats"].max()),
        "unstable": int((ran["outcomes"] > 1).sum()),
        **_spreads(ran),
    }


def _spreads(ran: Any) -> dict[str, float | None]:
    """A method's spread over repeats: the medians over its cells of the relative E_angle
    spread (max - min) / max(min, 1e-6) and of the time spread max / min (None without
    points or times)."""
    es = [(hi - lo) / max(lo, GAP_FLOOR) for lo, hi in zip(ran["E_angle_min"], ran["E_angle_max"],
                                                         strict=True)
          if is_number(lo) and is_number(hi) and not (math.isnan(lo) or math.isnan(hi))]
    ts = [hi / max(lo, 1e-3) for lo, hi in zip(ran["time_min_s"], ran["time_max_s"], strict=True)
          if is_number(lo) and is_number(hi) and not (math.isnan(lo) or math.isnan(hi))]
    return {"E_angle_spread": float(np.median(es)) if es else None,
            "time_spread": float(np.median(ts)) if ts else None}


def _median_gap(ran: Any) -> float | None:
    """The median relative gap to the best known over a method's points; a point on an
    instance whose best is 0 counts as 0 when solved and as infinitely far otherwise."""
    vals = []
    for g, kind in zip(ran["gap_to_best"], ran["gap_kind"], strict=True):
        if g is None or (isinstance(g, float) and math.isnan(g)):
            continue
        vals.append(float(g) if kind == "relative" else (0.0 if is_solved(g, kind)
                                                         else math.inf))
    return float(np.median(vals)) if vals else None


# ---- plots ------------------------------------------------------------------------------------
def profile_matrices(cells_df: Any) -> tuple[list[str], list[str], np.ndarray, np.ndarray]:
    """(methods, instances, time ratios, energy ratios) over the instances every kept method
    ran. Kept: the methods that ran at least half as many instances as the widest one (size
    caps leave the others out); then, while fewer than 3 instances are common and more than 2
    methods remain, the method with the fewest instances is dropped."""
    ran = cells_df[cells_df["status"] != "skipped"]
    by_method = {m: set(g["instance"]) for m, g in ran.groupby("method")}
    widest = max((len(v) for v in by_method.values()), default=0)
    methods = sorted((m for m in by_method if 2 * len(by_method[m]) >= widest),
                     key=lambda m: (-len(by_method[m]), m))
    while True:
        common = set.intersection(*(by_method[m] for m in methods)) if methods else set()
        if len(common) >= 3 or len(methods) <= 2:
            break
        methods = methods[:-1]
    insts = sorted(common)
    T = np.full((len(insts), len(methods)), np.inf)
    E = np.full((len(insts), len(methods)), np.inf)
    idx = ran.set_index(["instance", "method"])
    for a, inst in enumerate(insts):
        for b, m in enumerate(methods):
            r = idx.loc[(inst, m)]
            if r["status"] in POINTS and r["E_angle"] is not None:
                E[a, b] = float(r["E_angle"]) + ENERGY_EPS
                if r["solved"]:
                    T[a, b] = max(float(r["total_s"] or 0.0), 1e-3)
    for M in (T, E):
        best = M.min(axis=1, keepdims=True)
        with np.errstate(invalid="ignore"):
            M /= np.where(np.isfinite(best), best, np.inf)
        M[~np.isfinite(M)] = np.inf
    return methods, insts, T, E
