"""A collection model's reference values from a best-known store: whether a model's optimum
is min E_angle (:func:`scores_seed_energy`), then its best known value with its status
(:func:`model_reference`) and a proven bound on it (:func:`model_dual_bound`)."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from bendbench.ground.jsonio import is_number
from bendbench.harness.best import SEED_RULE, entry_for, model_key
from bendbench.models.common import FORMULATIONS, resolve_options


def scores_seed_energy(f: Any, options: Mapping[str, Any]) -> bool:
    """Whether formulation ``f``'s objective with ``options`` is the seed's E_angle exactly at
    every point it holds (no relaxation, jumps free to move, the stroke rule ``first``): then
    its optimum is min E_angle and the instance's values are the model's."""
    opts = resolve_options(f, {k: v for k, v in options.items() if k in f.options})
    return (f.energy_of_objective(opts) == "E_angle" and not f.is_relaxation(opts)
            and not f.fixed_jumps and opts.get("strokes", SEED_RULE) == SEED_RULE)


def model_reference(best: Mapping[str, Any], sha256: str, formulation: str,
                    options: Mapping[str, Any]) -> tuple[float | None, str]:
    """The best known value of a model's objective and its status, ``.solu``-style, for the
    instance of content digest ``sha256``: (value, ``opt``) when it is proven, (value,
    ``best``) when a solver found it, (None, ``unknown``) when nothing ran. A model whose
    objective is the seed's E_angle exactly (:func:`scores_seed_energy`) takes its instance's
    best E_angle: ``opt`` when certified, else ``best`` when no better value of the model is
    known."""
    f = FORMULATIONS[formulation]
    key, inst = entry_for(best, sha256)
    if key is None:
        return None, "unknown"
    m = (best.get("models") or {}).get(model_key(key, formulation, options))
    if scores_seed_energy(f, options) and inst.get("E_angle") is not None:
        # every verified point is a point of this model (its jumps within {-1, 0, 1}, the
        # bounded-jumps fact) of the same value, unless a given upper_bound leaves it out
        e = float(inst["E_angle"])
        cap = options.get(f.bound_valid_below) if f.bound_valid_below else None
        if inst.get("status") == "certified":
            return e, "opt"
        if not is_number(cap) or e <= float(cap):
            if m is None or m["status"] != "opt" and e <= float(m["objective"]):
                return e, "best"
    if m is not None:
        return float(m["objective"]), str(m["status"])
    return None, "unknown"


def model_dual_bound(best: Mapping[str, Any], sha256: str, formulation: str,
                     options: Mapping[str, Any]) -> float | None:
    """A proven lower bound on the optimum of a model's own objective: its instance's bound
    on min E_angle when that objective is the seed's E_angle exactly (as
    :func:`model_reference` decides), else None."""
    _, inst = entry_for(best, sha256)
    return float(inst["bound"]) if scores_seed_energy(FORMULATIONS[formulation], options) \
        and inst.get("bound") is not None else None
