"""The report's plots (matplotlib): performance profiles of time and energy, E_angle and time
against the number of free pixels, and each sketch's best field beside BendFields' reference.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from bendbench.ground.errors import FormatError
from bendbench.ground.names import is_plain
from bendbench.harness.records import (
    POINTS,
)
from bendbench.harness.render import draw, draw_hatching, pyplot, save_png
from bendbench.harness.site import record_solution
from bendbench.harness.tables import ENERGY_EPS, profile, profile_matrices
from bendbench.instances.sketch import (
    import_sketch,
    layer_files,
    parse_sketch_source,
    sketches_dir,
)
from bendbench.runners.base import RUNNERS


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
    for r in records:  # a picture's name comes from a plain instance name only
        if str(r.get("source", "")).startswith("sketch:") and r.get("status") in POINTS \
                and r.get("solution_file") and is_plain(r.get("instance")):
            by_inst.setdefault(r["instance"], []).append(r)
    for name, recs in sorted(by_inst.items()):
        best = min(recs, key=lambda r: r["E_angle"])
        greedy = [r for r in recs if r.get("solver") in reference]
        if not greedy:
            continue
        g = min(greedy, key=lambda r: r["E_angle"])
        ref, k = parse_sketch_source(str(best["source"])) or ("", 1)
        try:
            inst = import_sketch(*layer_files(root, ref), k, name)
        except FormatError:  # a source that names no shipped layer: no picture
            continue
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
