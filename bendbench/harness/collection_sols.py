"""The best point of a collection's instance in each model's own columns: the shipped point
read and re-scored (:func:`shipped_point`) and MIPLIB's ``.sol`` beside each model file
(:func:`write_sols`, every model with free jumps); the jumps a fixed-jump model is written
at (:func:`greedy_jumps`) and its polished point there (:func:`polished_point`)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from bendbench.algorithms.greedy import greedy
from bendbench.algorithms.polish import polish
from bendbench.ground.colmap import column_names
from bendbench.ground.energy import best_stroke_choice, energy
from bendbench.ground.errors import FormatError
from bendbench.ground.jsonio import sha256_of, write_text
from bendbench.ground.names import inside
from bendbench.ground.solution import Solution
from bendbench.harness.rescore import Rescorer, same_energy, score_point
from bendbench.models.writer import epigraph_form


def shipped_point(entry: dict[str, Any], rescorer: Rescorer | None, inst: Any
                  ) -> tuple[np.ndarray, ...] | None:
    """(alpha, beta, p_right, p_up) of the entry's shipped best point, read inside its store's
    folder (:meth:`Rescorer.base_of`: never a folder a file names) and re-scored: None when
    there is none; a point that is unreadable or does not score the entry's E_angle is a
    FormatError (a tampered store or point)."""
    pt = entry.get("point") or {}
    if rescorer is None or not pt.get("file") or entry.get("E_angle") is None:
        return None
    base = rescorer.base_of(pt)
    if base is None:
        return None
    sol, e = score_point(inside(base, base / str(pt["file"]), "point.file"), inst)
    if not same_energy(e, float(entry["E_angle"])):
        raise FormatError(f"the shipped point scores E_angle {e!r}, the best-known file says "
                          f"{entry['E_angle']!r}", f"{inst.name}.point", str(rescorer.folder))
    return sol.alpha, sol.beta, sol.p_right, sol.p_up


def write_sols(inst: Any, f: Any, opts: dict[str, Any], point: tuple[np.ndarray, ...],
               written: list[Any], root: Path) -> float | None:
    """Beside each written file of a model, ``point`` in its columns (the best point of a
    model whose jumps are free; a fixed-jump model's polished point at its own jumps,
    :func:`polished_point`), auxiliaries tight, as MIPLIB's ``.sol`` (``=obj= VALUE``, then
    ``NAME VALUE`` per column), named in the row's ``sol_file``; return the model's objective
    there: the energy the formulation's objective names
    (:meth:`~bendbench.models.common.Formulation.energy_of_objective`, with the model's stroke
    rule) computed by the energy code, which the built model's own objective must equal.
    None, and no file, when the point's jumps leave the model's bounds, a column has no value
    or the two objectives differ (a fixed-jump model with ``strokes="either"`` whose point
    would pick another stroke direction than the model fixes)."""
    a, b, pr, pu = point
    if opts.get("jump_bounds") == "tight" and (np.abs(pr).max(initial=0) > 1
                                               or np.abs(pu).max(initial=0) > 1):
        return None
    scored = getattr(energy(inst, a, b, pr, pu, strokes=opts.get("strokes", "first")),
                     f.energy_of_objective(opts))
    at: dict[int, tuple[float, dict[str, float | None]]] = {}  # each model's point set once
    for w in written:  # a model kept from before is built here, in the form its files state
        if w.colmap.get("objective_form") == "epigraph" and w.built().builder == "pyomo":
            epigraph_form(w.built().model, True)
    sols = []
    texts: dict[tuple[int, tuple[str, ...]], str] = {}  # files of one model in one order: once
    for w in written:
        bm = w.built()
        if id(bm) not in at:
            at[id(bm)] = bm.values_at(point)
        objective, values = at[id(bm)]
        names = tuple(column_names(w.colmap))
        if not same_energy(objective, scored):
            return None
        key = (id(bm), names)
        if key not in texts:
            got = list(map(values.get, names))
            if None in got:
                return None
            texts[key] = miplib_sol_text(scored, names, got)  # type: ignore[arg-type]
        sols.append((w, texts[key]))
    for w, text in sols:
        sol = Path(f"{w.path}.sol")
        write_text(sol, text)
        w.row["sol_file"] = sol.relative_to(root).as_posix()
    return scored


def polished_point(inst: Any, jumps: Any, opts: dict[str, Any]) -> tuple[np.ndarray, ...]:
    """(alpha, beta, p_right, p_up): the polish QP's minimiser (:func:`~bendbench.algorithms.
    polish.polish`, feasible in the box) at the jumps of ``jumps`` (a Solution), with the
    stroke directions ``qp_polish`` fixes from its point under ``strokes="either"``."""
    q = None
    if opts.get("strokes") == "either":
        q = best_stroke_choice(inst, np.where(inst.mask, jumps.alpha, 0.0),
                               np.where(inst.mask, jumps.beta, 0.0))
    res = polish(inst, jumps.p_right, jumps.p_up, q)
    return res.alpha, res.beta, jumps.p_right, jumps.p_up


def greedy_jumps(inst: Any) -> Any:
    """The jumps qp_polish is exported at: greedy rounding's (deterministic, always there)."""
    a, b, pr, pu, _ = greedy(inst)
    return Solution(inst.name, a, b, pr, pu, solver="greedy")


def miplib_sol_text(objective: float, names: Sequence[str], values: Sequence[float]) -> str:
    """MIPLIB's ``.sol`` text: ``=obj= VALUE``, then ``NAME VALUE`` per column, in order
    (each value as ``repr`` of its float; each distinct value, to its sign of zero, formatted
    once)."""
    bits = np.asarray(values, dtype=float).view(np.int64)
    distinct, at = np.unique(bits, return_inverse=True)
    text = [repr(v) for v in distinct.view(np.float64).tolist()]
    body = "\n".join(map(" ".join, zip(names, map(text.__getitem__, at.tolist()),
                                           strict=True)))
    return f"=obj= {objective!r}\n" + body + ("\n" if body else "")


def write_miplib_sol(path: Path, objective: float, values: dict[str, float]) -> str:
    """MIPLIB's ``.sol`` at ``path`` (``=obj= VALUE``, then ``NAME VALUE`` per column in the
    order of ``values``), written atomically; its sha256."""
    write_text(path, miplib_sol_text(objective, list(values), list(values.values())))
    return sha256_of(path)
