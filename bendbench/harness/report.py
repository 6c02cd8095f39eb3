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

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from bendbench.ground.errors import FormatError
from bendbench.ground.jsonio import atomic_write_with, is_number, write_json, write_text
from bendbench.ground.names import (
    guard_outputs,
    guard_trees,
    output_folder,
    refuse_links,
    resolved,
)
from bendbench.harness.best import SEED_RULE, merge, open_store, record_rule
from bendbench.harness.columns import (
    METHOD_COLUMNS,
    RECORD_COLUMNS,
    REPEAT_COLUMNS,
    SUMMARY,
    fmt,
    markdown_table,
    where,
)
from bendbench.harness.gaps import gap_text
from bendbench.harness.identity import Digests
from bendbench.harness.manifest import read_manifest
from bendbench.harness.plots import plot_profiles, plot_sizes, plot_sketches
from bendbench.harness.points import POINT_RUNS, POINTS_DIR, ship_points
from bendbench.harness.records import (
    POINTS,
    check_shape,
    read_records,
    record_files,
    results_root,
    unique_records,
)
from bendbench.harness.rescore import Rescorer
from bendbench.harness.site import PLOT_CAPTIONS, write_site
from bendbench.harness.tables import latest_cells, tables
from bendbench.instances.sketch import CREDIT as SKETCH_CREDIT

# ---- the report -------------------------------------------------------------------------------
#: The files the report writes into OUT under fixed names (the plots' PNGs besides).
FIXED_OUTPUTS = ("summary.md", "cells.csv", "methods.csv", "best.json", "profile_time.png",
                 "profile_energy.png", "size_energy.png", "size_time.png")


#: The folders the report (and a bench run) fills under OUT.
OUTPUT_TREES = ("site", "best-points", "records", "solutions", "instances")


def guard_report_outputs(out_dir: str | os.PathLike[str],
                         inputs: dict[str, str | os.PathLike[str] | None]) -> None:
    """Refuse (FormatError, before anything is written) inputs that the report or a bench run
    into ``out_dir`` would overwrite (its fixed files, its sketch pictures, anything under the
    folders it fills), an empty ``out_dir``, and output folders or files that are symbolic
    links (a write would go through them)."""
    out = output_folder(out_dir, "--out")
    guard_outputs({f"--out ({n})": str(out / n) for n in FIXED_OUTPUTS}, inputs)
    guard_trees({f"--out ({t}/)": out / t for t in OUTPUT_TREES}, inputs)
    for flag, inp in inputs.items():
        if inp is not None and resolved(Path(inp).parent, flag) == resolved(out, "--out") \
                and Path(inp).name.startswith("sketch_") and Path(inp).suffix == ".png":
            raise FormatError(f"{str(inp)!r} is where the report draws a sketch: it would be "
                              "overwritten", flag)
    refuse_links(out, (*FIXED_OUTPUTS, *OUTPUT_TREES, ".bench.lock"), "--out")


def report(out_dir: str | os.PathLike[str], records_from: list[Path] | None = None,
           command: str | None = None, plots: bool = True, site: bool = True,
           collection: str | os.PathLike[str] | None = None) -> dict[str, Path]:
    """Write summary.md, cells.csv, methods.csv and the plots into ``out_dir`` from the records
    under ``out_dir/records`` (or ``records_from``); update best.json; with ``site``, write the
    results site ``out_dir/site/`` (:mod:`bendbench.harness.site`; pictures only with
    ``plots``), linking the model files of ``collection`` when given. Returns the paths."""
    out = Path(out_dir)
    files, per_file = _read(out, records_from, collection)
    records = unique_records(per_file.values())
    store = _settle_best(out, per_file, records)
    cells_df, methods_df, best_map = tables(records, store.best, store.digests)
    written: dict[str, Path] = {}
    if not cells_df.empty:
        for df, name in ((cells_df, "cells.csv"), (methods_df, "methods.csv")):
            atomic_write_with(out / name, lambda tmp, df=df: df.to_csv(tmp, index=False))
            written[name] = out / name
    lines = ["# Benchmark summary", ""]
    if command:
        lines += [f"Made by `{command}`.", ""]
    lines += _head_lines(records, files, store)
    if cells_df.empty:
        lines.append("No records.")
    else:
        lines += _methods_lines(cells_df, methods_df)
        lines += ["", "## Instances", ""] + _instance_lines(cells_df, best_map)
    pngs: list[Path] = []
    if plots and not cells_df.empty:
        pngs = plot_profiles(cells_df, out) + plot_sizes(cells_df, out) + plot_sketches(
            records, out, out)
        lines += _plot_lines(pngs)
        written.update({p.name: p for p in pngs})
    if site and not cells_df.empty:
        written["site"] = write_site(out, latest_cells(records), cells_df, methods_df,
                                     best_map, pngs, collection, pictures=plots,
                                     best_sources=tuple(store.used))
        lines += ["The results site: [site/index.html](site/index.html).", ""]
    write_text(out / "summary.md", "\n".join(lines) + "\n")
    written["summary.md"] = out / "summary.md"
    written["best.json"] = store.path
    return written


def _read(out: Path, records_from: list[Path] | None, collection: str | os.PathLike[str] | None
          ) -> tuple[list[Path], dict[Path, list[dict[str, Any]]]]:
    """The record files and their records, checked before anything is written: no input an
    output would overwrite, the collection's manifest readable, every record of the shape the
    tables read."""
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
    return files, per_file


def check_cells(per_file: dict[Path, list[dict[str, Any]]], digests: Digests,
                rescorer: Rescorer) -> None:
    """Every record's E_angle (the seed's stroke rule) re-scored from its solution file where
    the file is here, before a table shows it: ``point_checked`` True; False when its point is
    not here (the tables then show what the record says); a point that scores another value is
    a FormatError naming the cell (an edited record)."""
    for p, recs in per_file.items():
        root = results_root(p)
        for r in recs:
            if r.get("status") not in POINTS or not is_number(r.get("E_angle")) \
                    or record_rule(r) != SEED_RULE:
                r["point_checked"] = False
                continue
            r["point_checked"] = rescorer.check(
                r.get("solution_file"), root, digests(r), [str(r.get("instance"))],
                float(r["E_angle"]), f"cell {str(r.get('cell'))[:120]}", str(p), "the record")


@dataclass
class _Store:
    """best.json as the report settled it: the store, the files it was made from, what was
    not believed, the instances without a point, the digests."""

    path: Path
    best: dict[str, Any]
    used: list[str]
    rescorer: Rescorer
    no_point: list[str]
    digests: Digests


def _settle_best(out: Path, per_file: dict[Path, list[dict[str, Any]]],
                 records: list[dict[str, Any]]) -> _Store:
    """Merge every record (and the best-point runs') into best.json, each value re-scored from
    its point first, ship the best points and write the store."""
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
    check_cells(per_file, digests, rescorer)
    no_point = ship_points(out, best, [(out, records), (point_runs, extra_recs)], digests,
                           digests.instance)
    write_json(best_path, best)
    return _Store(best_path, best, list(used), rescorer, list(no_point), digests)


def _head_lines(records: list[dict[str, Any]], files: list[Path], store: _Store) -> list[str]:
    """summary.md's head: where the records come from, the machine, the definitions, the
    best-known values and what was not believed."""
    best_path, used, no_point, rescorer = store.path, store.used, store.no_point, store.rescorer
    lines: list[str] = []
    made_by = sorted({str(r["command"]) for r in records if r.get("command")})
    suites = sorted({str(r.get("suite")) for r in records})
    lines += [f"Records of suite(s) {', '.join(suites) or '-'}"
              + (f", made by {', '.join(f'`{c}`' for c in made_by)}" if made_by else "")
              + ".", ""]
    runs = sorted({str(r.get("run_id")) for r in records})
    commits = sorted({str(r.get("git_commit")) for r in records})
    mach = records[0].get("machine", {}) if records else {}
    checked = sum(1 for r in records if r.get("point_checked"))
    lines += [f"Records: {len(records)} from {len(files)} file(s), runs {', '.join(runs) or '-'};"
              f" project commit(s) {', '.join(commits) or '-'}; the E_angle of {checked} "
              "re-scored from their points here (cells.csv's `point_checked`), the others' "
              "as their records state (no point here).",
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
                  "evidence does not hold here (a point that cannot be re-scored: no solution "
                  "file in this folder, or no instance to score it on; a bound or a model's "
                  "value that its record does not state); the first: "
                  + "; ".join("`" + n.replace("`", "'") + "`" for n in rescorer.notes[:3])
                  + ".", ""]
    return lines


def _methods_lines(cells_df: Any, methods_df: Any) -> list[str]:
    """summary.md's methods table, its notes, and the skipped cells with their reasons."""
    lines: list[str] = []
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
    return lines


def _instance_lines(cells_df: Any, best_map: dict[str, dict[str, Any]]) -> list[str]:
    """summary.md's section of each instance: its best known value and bound, its cells."""
    lines: list[str] = []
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
    return lines


def _plot_lines(pngs: list[Path]) -> list[str]:
    """summary.md's plots, each with its caption (none without plots)."""
    if not pngs:
        return []
    lines = ["## Plots", ""] + [
        f"![{PLOT_CAPTIONS.get(p.stem, p.stem)}]({p.name})\n\n"
        f"{PLOT_CAPTIONS.get(p.stem, p.stem.replace('_', ' '))}\n" for p in pngs] + [""]
    if any(p.name.startswith("sketch_") for p in pngs):
        lines += [f"The sketch_*.png pictures show sketches from {SKETCH_CREDIT} "
                  "(instances/sketches/README.md).", ""]
    return lines


def methods_text(out_dir: str | os.PathLike[str]) -> str:
    """The methods table of ``summary.md`` (what CI prints)."""
    text = (Path(out_dir) / "summary.md").read_text()
    start = text.find("## Methods")
    end = text.find("## Instances")
    return text[start:end if end >= 0 else None].strip()
