"""The results site's pictures, drawn with :mod:`bendbench.harness.render`: an instance with
its best field's shear, every field's curvature lines, a sketch beside BendFields' reference.
"""

from __future__ import annotations

import math
import re
from pathlib import Path
from typing import Any

from bendbench.ground.instance import Instance
from bendbench.ground.solution import Solution
from bendbench.harness.columns import (
    fmt,
)
from bendbench.harness.render import (
    draw_hatching,
    draw_instance,
    draw_reference,
    draw_shear,
    mask_box,
    pyplot,
    save_png,
)
from bendbench.instances.sketch import (
    load_grey,
)

#: Colours kept in a site picture (palette PNG).
PALETTE = 64
#: Hatching lines per longer side of the mask box in the small pictures of instance pages.
PANEL_LINES = 24


# ---- pictures ---------------------------------------------------------------------------------
def panel_spacing(inst: Instance) -> float:
    """The spacing of a panel's curvature lines: PANEL_LINES across the mask's box."""
    x0, x1, y0, y1 = mask_box(inst, 0.0)
    return max(1.0, max(x1 - x0, y1 - y0) / PANEL_LINES)


def label(method: str, width: int = 30) -> str:
    """``method`` on lines of at most about ``width`` characters, broken after ``/ [ ,``, with
    ``$`` escaped (matplotlib would read math text)."""
    lines = [""]
    for tok in re.split(r"(?<=[/\[,])", method.replace("$", r"\$")):
        if lines[-1] and len(lines[-1]) + len(tok) > width:
            lines.append("")
        lines[-1] += tok
    return "\n".join(lines)


def picture_instance(inst: Instance, best: tuple[dict[str, Any], Solution] | None,
                     path: Path) -> None:
    """The instance (strokes coloured by theta) and, when there is one, the best field's shear
    map, each with its colour bar (radians)."""
    plt = pyplot()
    n = 2 if best else 1
    fig, axes = plt.subplots(1, n, figsize=(4.6 * n, 4.0), squeeze=False)
    im = draw_instance(axes[0, 0], inst, "strokes, coloured by theta")
    cb = fig.colorbar(im, ax=axes[0, 0], fraction=0.046, pad=0.04, ticks=[0, math.pi / 2,
                                                                           math.pi])
    cb.ax.set_yticklabels(["0", "pi/2", "pi"])
    cb.set_label("theta mod pi (radians)", fontsize=8)
    if best:
        r, sol = best
        im = draw_shear(axes[0, 1], inst, sol, f"shear |beta| of the best field\n"
                        f"({label(r['method'], 40)})")
        cb = fig.colorbar(im, ax=axes[0, 1], fraction=0.046, pad=0.04,
                          ticks=[0, math.pi / 8, math.pi / 4])
        cb.ax.set_yticklabels(["0", "pi/8", "pi/4"])
        cb.set_label("|beta| (radians)", fontsize=8)
    fig.tight_layout()
    save_png(fig, path, dpi=80, colours=256)


def picture_fields(inst: Instance, fields: list[tuple[dict[str, Any], Solution]],
                   path: Path) -> None:
    """Every field's curvature lines, lowest E_angle first, each titled with its method and
    E_angle."""
    plt = pyplot()
    cols = min(4, len(fields))
    rows = math.ceil(len(fields) / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(2.9 * cols, 3.6 * rows), squeeze=False)
    spacing = panel_spacing(inst)
    for k, ax in enumerate(axes.ravel()):
        if k >= len(fields):
            ax.set_axis_off()
            continue
        r, sol = fields[k]
        head = "best here: " if k == 0 else ""
        draw_hatching(ax, inst, sol, spacing,
                      f"{head}{label(r['method'])}\nE_angle {fmt(r.get('E_angle'), 6)}")
    fig.tight_layout()
    save_png(fig, path, dpi=72, colours=16)


def picture_sketch(inst: Instance, reference: Path | None,
                   shown: list[tuple[str, dict[str, Any], Solution]], path: Path) -> None:
    """BendFields' reference hatching (when it exists) beside the curvature lines of the given
    fields, each titled with what it is, its E_angle and time."""
    plt = pyplot()
    n = len(shown) + (1 if reference else 0)
    fig, axes = plt.subplots(1, n, figsize=(5.0 * n, 5.4), squeeze=False)
    k = 0
    if reference:
        draw_reference(axes[0, 0], load_grey(reference),
                       "BendFields' reference hatching\n(full resolution)")
        k = 1
    for what, r, sol in shown:
        draw_hatching(axes[0, k], inst, sol, None,
                      f"{what}: {label(r['method'], 40)}\nE_angle "
                      f"{fmt(r.get('E_angle'), 6)} in {fmt(r.get('total_s'), 3)} s")
        k += 1
    fig.tight_layout()
    save_png(fig, path, dpi=80, colours=PALETTE)
