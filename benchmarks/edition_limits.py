"""Measure the size limits of the installed solvers' free editions by bisection.

For each runner with a declared edition (``runners/*.py: EDITION``) and an installed package,
builds synthetic models through the solver's own API (``fits``: n variables in [0, 1], m
single-variable rows, optionally integer, optionally one square in the objective) and bisects
the largest size each licence solves. Writes the table the runners' declared limits come from.

    python benchmarks/edition_limits.py --out results/edition_limits.md
"""

from __future__ import annotations

import argparse
import importlib
import importlib.metadata
import platform
import sys
from collections.abc import Callable

import numpy as np
from benchkit import publish

from bendbench.runners import RUNNERS

PROBES: list[tuple[str, Callable[[int], tuple[int, int, bool, bool]]]] = [
    ("variables, continuous LP (1 row)", lambda n: (n, 1, False, False)),
    ("rows, continuous LP (10 variables)", lambda n: (10, n, False, False)),
    ("variables = rows, continuous LP", lambda n: (n, n, False, False)),
    ("variables, integer (1 row)", lambda n: (n, 1, True, False)),
    ("variables = rows, integer", lambda n: (n, n, True, False)),
    ("variables, one square in the objective (1 row)", lambda n: (n, 1, False, True)),
]


def largest(fits: Callable[[int], bool], hi: int = 20000) -> str:
    """The largest n in [1, hi] with fits(n) (fits is monotone), or '> hi'."""
    if fits(hi):
        return f"> {hi}"
    lo = 1
    if not fits(lo):
        return "0"
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if fits(mid):
            lo = mid
        else:
            hi = mid
    return str(lo)


def _version(runner: str) -> str:
    package = {"gurobi": "gurobipy", "copt": "coptpy"}.get(runner, runner)
    try:
        return importlib.metadata.version(package)
    except importlib.metadata.PackageNotFoundError:
        return "-"


def largest_grids(names: list[str], up_to: int = 16) -> list[str]:
    """Table rows: per formulation, the largest full n x n grid (jumps tight, defaults) whose
    model, by its own counts, each declared edition takes."""
    from bendbench.ground.instance import Instance
    from bendbench.models import FORMULATIONS
    from bendbench.models.common import make, resolve_options
    from bendbench.models.writer import model_stats
    from bendbench.runners.base import ModelSize

    sizes: dict[str, dict[int, ModelSize]] = {}
    for f in FORMULATIONS.values():
        if f.name in ("qp_polish", "minlp_cubic"):
            continue
        sizes[f.name] = {}
        for n in range(2, up_to + 1):
            inst = Instance("grid", n, n, np.ones((n, n), bool), np.array([0]), np.array([0]),
                            np.array([0.4]), np.array([1.0]))
            opts = resolve_options(f, {"jump_bounds": "tight"} if "jump_bounds" in f.options
                                   else {})
            st = model_stats(make(f, inst, opts))
            sizes[f.name][n] = ModelSize(st["continuous"] + st["binary"] + st["integer"],
                                         st["constraints"], True, f.model_class.value != "MILP")
    rows = ["| formulation | " + " | ".join(names) + " |", "|" + "---|" * (len(names) + 1)]
    for fname, by_n in sizes.items():
        cells = []
        for name in names:
            r = RUNNERS[name]
            if FORMULATIONS[fname].model_class not in r.model_classes:
                cells.append("not accepted")
                continue
            assert r.edition is not None
            ok = [n for n, size in by_n.items() if r.edition.refusal(size) is None]
            cells.append("none" if not ok else f">= {up_to}" if max(ok) == up_to
                         else f"{max(ok)}x{max(ok)}")
        rows.append(f"| {fname} | " + " | ".join(cells) + " |")
    return rows


def main(argv: list[str] | None = None) -> int:
    """Bisect every installed edition's limits; print (and optionally write) the table."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", help="write the Markdown table here")
    args = ap.parse_args(argv)
    names = [n for n, r in RUNNERS.items() if r.edition is not None]
    header = "| probe | " + " | ".join(names) + " |"
    rows = [header, "|" + "---|" * (len(names) + 1)]
    cols: dict[str, dict[str, str]] = {}
    versions = []
    for name in names:
        r = RUNNERS[name]
        why = r.available()
        mod = importlib.import_module(f"bendbench.runners.{name}")
        cols[name] = {}
        for label, shape in PROBES:
            cols[name][label] = (f"unavailable: {why}" if why else
                                 largest(lambda n, s=shape, f=mod.fits: f(*s(n))))
        licence = "not installed" if why else (
            "restricted licence" if r.restricted() else "full licence")
        versions.append(f"{name} {_version(name)}: {licence}")
    for label, _ in PROBES:
        rows.append(f"| {label} | " + " | ".join(cols[n][label] for n in names) + " |")
    text = "\n".join([
        "# Free-edition size limits, measured",
        "",
        "Largest synthetic model each installed licence solves (bisection over sizes up to",
        "20000; `python benchmarks/edition_limits.py --out results/edition_limits.md`).",
        "The runners' declared limits (`EDITION` in `runners/<solver>.py`) come from this table.",
        "",
        f"Machine: {platform.platform()}, Python {sys.version.split()[0]}. "
        + "; ".join(versions) + ".",
        "",
        *rows, "",
        "Largest full n x n grid each free edition takes, per formulation (jumps tight; counted",
        "on the Pyomo model, as the runners check the model the solver read):",
        "",
        *largest_grids(names), ""])
    return publish(text, args.out)


if __name__ == "__main__":
    raise SystemExit(main())
