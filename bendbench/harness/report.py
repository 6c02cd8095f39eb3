"""``bendbench report``: tables and plots from bench records (pandas, matplotlib).

Definitions (also printed at the head of ``summary.md``):

- A cell's E_angle is the polished E_angle of its checked point (status optimal, feasible, or
  objective_mismatch: the point is valid, the solver's objective disagreed with its energy, so
  its bound is not used).
- best known (per instance): the least such E_angle over every record read and the best-known
  file; best bound: the greatest bound on min E_angle proven by a global solver on an exact
  formulation, from a record whose claims held (optimal or feasible).
- gap to best = (E - best) / max(|best|, 1e-6); bound gap = (best - bound) / max(|best|, 1e-6).
- A method *solves* an instance when its E_angle is within 1e-4 of the best known in that
  measure (gap to best <= 1e-4).
- Time of a cell: build + solve + polish seconds. Shifted geometric mean of time (shift 10 s, as
  Mittelmann's benchmarks): exp(mean(log(t + 10))) - 10, over the instances the method ran, a
  cell that ended without a proof of optimality (solvers) or failed counted at the time limit.
- Performance profiles (Dolan and More 2002) over the instances every plotted method ran (the
  methods that ran at least half as many instances as the widest one):
  rho_s(tau) = share of instances with r_ps <= tau, r_ps = t_ps / min_s t_ps (time; a cell that
  does not solve the instance counts as a failure, r = inf) and r_ps = (E_ps + 1e-6) / (min_s
  E_ps + 1e-6) (energy; a cell without a verified point is a failure).
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from bendbench.ground.errors import FormatError
from bendbench.ground.jsonio import atomic_write_with, is_int, is_number, write_json, write_text
from bendbench.ground.names import guard_outputs, guard_trees
from bendbench.harness.best import (
    GAP_FLOOR,
    SEED_RULE,
    Rescorer,
    by_digest,
    gap_of,
    gap_text,
    merge,
    open_store,
    record_rule,
)
from bendbench.harness.collection import read_manifest
from bendbench.harness.columns import (
    METHOD_COLUMNS,
    RECORD_COLUMNS,
    REPEAT_COLUMNS,
    SUMMARY,
    fmt,
    markdown_table,
    where,
)
from bendbench.harness.identity import Digests
from bendbench.harness.points import POINT_RUNS, POINTS_DIR, ship_points
from bendbench.harness.records import (
    POINTS,
    VERIFIED,
    check_shape,
    read_records,
    record_files,
    results_root,
    unique_records,
)
from bendbench.harness.render import draw, draw_hatching, pyplot, save_png
from bendbench.harness.site import PLOT_CAPTIONS, record_solution, write_site
from bendbench.instances.sketch import CREDIT as SKETCH_CREDIT
from bendbench.instances.sketch import (
    import_sketch,
    layer_files,
    parse_sketch_source,
    sketches_dir,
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
        ok = r.get("status") in POINTS
        e = r.get("E_angle") if ok else None
        g, kind = gap(e, b.get("E_angle"))
        bg, bkind = bound_gap(b.get("E_angle"), b.get("bound"))
        col = bound_column(r) if r.get("status") in VERIFIED else None
        rows.append({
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
            "message": r.get("message"), **spread(group),
        })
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
    per = []
    for method, g in cells_df.groupby("method", sort=True):
        ran = g[g["status"] != "skipped"]
        per.append({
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
        })
    methods_df = pd.DataFrame(per).sort_values(["solved", "best_on", "sgm_time_s"],
                                               ascending=[False, False, True], kind="stable")
    return cells_df, methods_df, best_map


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


def _savefig(fig: Any, path: Path) -> None:
    save_png(fig, path, dpi=110)


_MARKERS = ("o", "s", "^", "D", "v", "P", "X", "*", "<", ">")
_LINES = ("-", "--", ":", "-.")


def _tex_safe(label: str) -> str:
    """A method label as matplotlib draws it literally (a ``$`` would start its math text)."""
    return label.replace("$", r"\$")


def method_styles(methods: list[str]) -> dict[str, dict[str, Any]]:
    """A distinct (colour, marker, line style) per method, the same in every plot: 20
    colours of tab20, ten markers and four line styles, so that no two of up to 200 methods
    look alike."""
    import matplotlib

    cmap = matplotlib.colormaps["tab20"]
    return {m: {"color": cmap(k % 20), "marker": _MARKERS[k % len(_MARKERS)],
                "linestyle": _LINES[(k // 20) % len(_LINES)]}
            for k, m in enumerate(sorted(methods))}


def plot_profiles(cells_df: Any, out: Path) -> list[Path]:
    """The two performance profiles (time, final energy) as PNGs."""
    plt = pyplot()

    methods, insts, T, E = profile_matrices(cells_df)
    if not insts:
        return []
    paths = []
    for M, what, fname in ((T, "time (instances solved)", "profile_time.png"),
                           (E, "final E_angle", "profile_energy.png")):
        finite = M[np.isfinite(M)]
        top = max(2.0, float(finite.max()) * 1.5) if finite.size else 2.0
        taus = np.logspace(0, math.log10(top), 200)
        rho = profile(M, taus)
        styles = method_styles(list(cells_df["method"].unique()))
        fig, ax = plt.subplots(figsize=(10, 5))
        for k, m in enumerate(methods):
            st = styles[m]
            ax.step(taus, rho[:, k], where="post", label=_tex_safe(m), color=st["color"],
                    linestyle=st["linestyle"], marker=st["marker"], markevery=(k % 7, 25),
                    markersize=4)
        ax.set_xscale("log")
        ax.set_ylim(0, 1.02)
        ax.set_xlabel(f"ratio to the best method, tau ({what})")
        ax.set_ylabel("share of instances with ratio <= tau")
        ax.set_title(f"Performance profile, {what}: {len(insts)} instances every method ran",
                     fontsize=9)
        ax.legend(fontsize=6, loc="upper left", bbox_to_anchor=(1.01, 1.0), frameon=False)
        ax.grid(alpha=0.3)
        fig.tight_layout()
        _savefig(fig, out / fname)
        paths.append(out / fname)
    return paths


def plot_sizes(cells_df: Any, out: Path) -> list[Path]:
    """Polished E_angle and time against free pixels, per method (log-log)."""
    plt = pyplot()

    ok = cells_df[cells_df["status"].isin(POINTS)]
    if ok.empty:
        return []
    paths = []
    for col, label, fname in (("E_angle", "polished E_angle (+1e-6)", "size_energy.png"),
                              ("total_s", "build + solve + polish, s", "size_time.png")):
        styles = method_styles(list(cells_df["method"].unique()))
        fig, ax = plt.subplots(figsize=(10, 5))
        for m, g in ok.groupby("method"):
            st = styles[m]
            x = g["free_pixels"].astype(float)
            y = g[col].astype(float) + (ENERGY_EPS if col == "E_angle" else 0.0)
            ax.scatter(x, y, s=14, alpha=0.6, color=st["color"], marker=st["marker"])
            med = g.assign(y=y).groupby("free_pixels")["y"].median()
            ax.plot(med.index.astype(float), med.values, label=_tex_safe(m), color=st["color"],
                    linestyle=st["linestyle"], marker=st["marker"], markersize=4)
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("free pixels")
        ax.set_ylabel(label)
        ax.set_title(f"{label} against size (dots: instances, lines: medians)", fontsize=9)
        ax.legend(fontsize=6, loc="upper left", bbox_to_anchor=(1.01, 1.0), frameon=False)
        ax.grid(alpha=0.3, which="both")
        fig.tight_layout()
        _savefig(fig, out / fname)
        paths.append(out / fname)
    return paths


def plot_sketches(records: list[dict[str, Any]], out: Path, base: Path) -> list[Path]:
    """For each real sketch: curvature lines of its best verified field next to those of the
    greedy baseline's field."""
    plt = pyplot()

    root = sketches_dir()
    reference = {name for name, runner in RUNNERS.items() if runner.reference}
    paths: list[Path] = []
    by_inst: dict[str, list[dict[str, Any]]] = {}
    for r in records:
        if str(r.get("source", "")).startswith("sketch:") and r.get("status") in POINTS \
                and r.get("solution_file"):
            by_inst.setdefault(r["instance"], []).append(r)
    for name, recs in sorted(by_inst.items()):
        best = min(recs, key=lambda r: r["E_angle"])
        greedy = [r for r in recs if r.get("solver") in reference]
        if not greedy:
            continue
        g = min(greedy, key=lambda r: r["E_angle"])
        ref, k = parse_sketch_source(str(best["source"])) or ("", 1)
        inst = import_sketch(*layer_files(root, ref), k, name)
        fig, axes = plt.subplots(1, 2, figsize=(12, 6.5))
        for ax, r, what in ((axes[0], best, "best"), (axes[1], g, "greedy")):
            title = f"{what}: {r['method']}, E_angle {r['E_angle']:.4g}"
            sol = record_solution(base, r, inst)  # read inside OUT only
            if sol is not None:
                draw_hatching(ax, inst, sol, title=title)
            else:
                draw(ax, inst, None, title=title + " (solution file missing)")
        fig.tight_layout()
        _savefig(fig, out / f"sketch_{name}.png")
        paths.append(out / f"sketch_{name}.png")
    return paths


# ---- the report -------------------------------------------------------------------------------
#: The files the report writes into OUT under fixed names (the plots' PNGs besides).
FIXED_OUTPUTS = ("summary.md", "cells.csv", "methods.csv", "best.json", "profile_time.png",
                 "profile_energy.png", "size_energy.png", "size_time.png")


def guard_report_outputs(out_dir: str | os.PathLike[str],
                         inputs: dict[str, str | os.PathLike[str] | None]) -> None:
    """Refuse (FormatError, before anything is written) inputs that the report into
    ``out_dir`` would overwrite: its fixed files and anything under its site folder."""
    out = Path(out_dir)
    guard_outputs({f"--out ({n})": str(out / n) for n in FIXED_OUTPUTS}, inputs)
    guard_trees({"--out (site/)": out / "site"}, inputs)


def report(out_dir: str | os.PathLike[str], records_from: list[Path] | None = None,
           command: str | None = None, plots: bool = True, site: bool = True,
           collection: str | os.PathLike[str] | None = None) -> dict[str, Path]:
    """Write summary.md, cells.csv, methods.csv and the plots into ``out_dir`` from the records
    under ``out_dir/records`` (or ``records_from``); update best.json; with ``site``, write the
    results site ``out_dir/site/`` (:mod:`bendbench.harness.site`; pictures only with
    ``plots``), linking the model files of ``collection`` when given. Returns the paths."""
    out = Path(out_dir)
    guard_report_outputs(out, {f"--records {k + 1}": p for k, p in
                               enumerate(records_from or [])}
                         | {"--collection (manifest.csv)": Path(collection) / "manifest.csv"
                            if collection is not None else None})
    if collection is not None and not (Path(collection) / "manifest.csv").is_file():
        raise FormatError("no manifest.csv in this folder (bendbench export-collection writes "
                          "one)", "--collection", str(collection))
    if collection is not None:  # read (and checked) before anything is written
        read_manifest(Path(collection) / "manifest.csv")
    files = records_from if records_from is not None else record_files(out)
    per_file = {p: read_records(p)[0] for p in files}  # each file read once
    for p, recs in per_file.items():  # the fields the tables read, of their types
        for k, r in enumerate(recs):
            check_shape(r, f"record {k + 1}", str(p))
    records = unique_records(per_file.values())
    best_path = out / "best.json"
    point_runs = out / POINT_RUNS
    digests = Digests(records, folders=[out, point_runs])
    # nothing read back is believed: every stored value and every record's value that would
    # become a best is re-scored from its point first
    rescorer = Rescorer(out, digests.instance_of)
    best, used = open_store(best_path, digests.of_name, rescorer)
    for p, recs in per_file.items():  # each file's records, with the file they came from
        merge(best, recs, os.path.relpath(p, out), digests, rescorer,
              os.path.relpath(results_root(p), out))
    # the runs that reproduce best points (benchmarks/best_points.py): their points and
    # values count, their cells are not the benchmark's and stay out of the tables
    extra = record_files(point_runs) if (point_runs / "records").is_dir() else []
    extra_recs = []
    for p in extra:
        recs = read_records(p)[0]
        merge(best, recs, os.path.relpath(p, out), digests, rescorer,
              os.path.relpath(results_root(p), out))
        extra_recs += recs
    no_point = ship_points(out, best, [(out, records), (point_runs, extra_recs)], digests,
                           digests.instance)
    write_json(best_path, best)
    cells_df, methods_df, best_map = tables(records, best, digests)
    written: dict[str, Path] = {}
    if not cells_df.empty:
        for df, name in ((cells_df, "cells.csv"), (methods_df, "methods.csv")):
            atomic_write_with(out / name, lambda tmp, df=df: df.to_csv(tmp, index=False))
            written[name] = out / name
    lines = ["# Benchmark summary", ""]
    if command:
        lines += [f"Made by `{command}`.", ""]
    made_by = sorted({str(r["command"]) for r in records if r.get("command")})
    suites = sorted({str(r.get("suite")) for r in records})
    lines += [f"Records of suite(s) {', '.join(suites) or '-'}"
              + (f", made by {', '.join(f'`{c}`' for c in made_by)}" if made_by else "")
              + ".", ""]
    runs = sorted({str(r.get("run_id")) for r in records})
    commits = sorted({str(r.get("git_commit")) for r in records})
    mach = records[0].get("machine", {}) if records else {}
    lines += [f"Records: {len(records)} from {len(files)} file(s), runs {', '.join(runs) or '-'};"
              f" project commit(s) {', '.join(commits) or '-'}.",
              f"Machine: {mach.get('cpu', '?')}, {mach.get('cores', '?')} cores, "
              f"{mach.get('memory_gib', '?')} GiB, {mach.get('system', '?')}, "
              f"Python {mach.get('python', '?')}.", "",
              "E_angle is the polished energy of the verified point; gap = (E - best known) / "
              "|best known| as a percentage (absolute, marked abs, when the best known is 0); "
              "solved = gap <= 1e-4 (or within 1e-10 of a best known 0); best on = the least "
              "E_angle among the methods here; time = build + solve + polish, counted at the "
              "limit unless the method finished its job (optimality proven, or a baseline or "
              "heuristic stopped: the runner's declared kind); SGM = shifted geometric mean, "
              "shift 10 s. An instance is certified when a proven bound on min E_angle is "
              "within 1e-4 of its best verified E_angle (best.json; 0 bounds every instance, "
              "E_angle being a sum of squares). Bounds appear by what they bound: on "
              "E_angle, on E_L1 (the MILP's), or other. Definitions: "
              "`bendbench/harness/report.py`, `bendbench/harness/best.py`.", "",
              f"Best known values: `{best_path}`, made from "
              + (", ".join(f"`{u}`" for u in used) if used else "these records alone")
              + "; a record meets its instance's entry by the digest of the instance's "
              "content, and the entries score the seed's E_angle (stroke rule `first`). "
              f"The best point of each instance is in `{POINTS_DIR}/` (re-scored before it "
              "was written)"
              + (f"; {len(no_point)} instance(s) have none here: {', '.join(no_point)}"
                 if no_point else "") + ".", ""]
    if rescorer.notes:  # what was not believed, and why
        lines += [f"Not counted in the best known values: {len(rescorer.notes)} value(s) whose "
                  "point cannot be re-scored here (no solution file in this folder, or no "
                  "instance to score it on); the first: "
                  + "; ".join("`" + n.replace("`", "'") + "`" for n in rescorer.notes[:3])
                  + ".", ""]
    if cells_df.empty:
        lines.append("No records.")
    else:
        lines += ["## Methods", ""]
        repeated = int(methods_df["repeats"].max()) > 1
        lines += markdown_table(methods_df, where(METHOD_COLUMNS, SUMMARY)
                                 + (REPEAT_COLUMNS if repeated else []))
        if repeated:
            lines += ["", "Repeats: each cell ran k times (repeat r > 0 with seed r where the "
                      "solver takes one); a cell counts as its median run, ranked by having a "
                      "point, then E_angle, then time (the upper median for even k), so "
                      "solved, best on, proofs and times hold for a majority of the runs and "
                      "no single lucky or unlucky one decides them. Unstable: cells whose "
                      "runs gave more than one outcome (status, proof, E_angle to 9 digits). "
                      "Spreads: medians over the method's cells of (max - min) / min of "
                      "E_angle and of max / min of the counted time; cells.csv has each "
                      "cell's E_angle_min/max and time_min_s/max_s."]
        lines += ["", "Proven optimal: E_angle counts the cells whose solver proved min E_angle "
                  "(an exact formulation); own objective only, those that proved their model's "
                  "own objective optimal (E_L1 for the MILP, E_mixed, a relaxation, E_angle "
                  "with the jumps fixed), which proves nothing about E_angle. Best on k / n: "
                  "the least E_angle among the methods here on k of the n instances where "
                  "this method and at least one other have a point (the seed's stroke rule "
                  "only). Median gap: over the method's points; on an instance whose best is "
                  "0, a point counts 0 when solved, else as infinitely far."]
        skipped = cells_df[cells_df["status"] == "skipped"]
        if not skipped.empty:
            lines += ["", "Skipped (with the reason the runner gave):", ""]
            for (m, msg), g in skipped.groupby(["method", "message"]):
                lines.append(f"- {m}: {len(g)} cell(s): {msg}")
        lines += ["", "## Instances", ""]
        for inst, g in cells_df.groupby("instance", sort=False):
            b = best_map.get(inst, {})
            found = (b.get("found_by") or {}).get("method")
            proved = (b.get("bound_by") or {}).get("method")
            lines.append(f"### {inst} ({fmt(g['free_pixels'].iloc[0])} free pixels, w_beta "
                         f"{fmt(g['w_beta'].iloc[0])}): {b.get('status', 'open')}")
            lines.append("")
            lines.append(f"Best known E_angle {fmt(b.get('E_angle'), 8)}"
                         + (f" ({found})" if found else "")
                         + f"; best bound on min E_angle {fmt(b.get('bound'), 8)}"
                         + (f" ({proved})" if proved else "")
                         + (f"; bound gap {gap_text(b.get('gap'), b.get('gap_kind'))}"
                            if b.get("gap") is not None else "")
                         + "".join(f"; flagged: {fl['by'].get('method')}'s bound "
                                   f"{fmt(fl['bound'], 8)} lies above a verified point"
                                   for fl in b.get("flags", [])) + ".")
            lines.append("")
            lines += markdown_table(g, where(RECORD_COLUMNS, SUMMARY))
            lines.append("")
    pngs: list[Path] = []
    if plots and not cells_df.empty:
        pngs = plot_profiles(cells_df, out) + plot_sizes(cells_df, out) + plot_sketches(
            records, out, out)
        if pngs:
            lines += ["## Plots", ""] + [
                f"![{PLOT_CAPTIONS.get(p.stem, p.stem)}]({p.name})\n\n"
                f"{PLOT_CAPTIONS.get(p.stem, p.stem.replace('_', ' '))}\n" for p in pngs] + [""]
            if any(p.name.startswith("sketch_") for p in pngs):
                lines += [f"The sketch_*.png pictures show sketches from {SKETCH_CREDIT} "
                          "(instances/sketches/README.md).", ""]
        for p in pngs:
            written[p.name] = p
    if site and not cells_df.empty:
        written["site"] = write_site(out, latest_cells(records), cells_df, methods_df,
                                     best_map, pngs, collection, pictures=plots,
                                     best_sources=tuple(used))
        lines += ["The results site: [site/index.html](site/index.html).", ""]
    write_text(out / "summary.md", "\n".join(lines) + "\n")
    written["summary.md"] = out / "summary.md"
    written["best.json"] = best_path
    return written


def methods_text(out_dir: str | os.PathLike[str]) -> str:
    """The methods table of ``summary.md`` (what CI prints)."""
    text = (Path(out_dir) / "summary.md").read_text()
    start = text.find("## Methods")
    end = text.find("## Instances")
    return text[start:end if end >= 0 else None].strip()
