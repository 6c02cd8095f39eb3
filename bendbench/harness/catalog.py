"""What this installation offers: every runner with its kind, availability here (or the reason it
is unavailable), the model classes and inputs it takes, its options and its free edition's
limits (``bendbench solvers``, as ``pyomo help --solvers`` and ``benchopt info``)."""

from __future__ import annotations

from typing import Any

from bendbench.runners.base import RUNNERS, Ask, Limits, Runner

#: Solvers the seed paper or MINLP benchmarks use that cannot run here, each with the reason
#: measured on this project's machine (fresh venv, December 2026) and how to use the exported
#: files with them where a licence exists. All three MINLP solvers read AMPL's .nl, which
#: ``bendbench export --format nl`` and ``export-collection`` write; their .sol answers go back
#: through ``bendbench import-solution``, which re-checks the point on the model.
ELSEWHERE: tuple[dict[str, str], ...] = (
    {"name": "baron", "summary": "BARON, global MINLP (the seed paper's solver)",
     "reason": "its only wheel here is GAMSPy's, whose bundled demo licence stops with "
               "\"Time-limited license expired\"",
     "use": "with a licence: baron MODEL.nl -AMPL (BARON's AMPL driver) writes MODEL.sol"},
    {"name": "knitro", "summary": "Artelys Knitro, local MINLP/NLP",
     "reason": "the knitro wheel stops with \"Could not find a valid license\"",
     "use": "with a licence: knitroampl MODEL.nl -AMPL writes MODEL.sol"},
    {"name": "couenne", "summary": "Couenne, global MINLP (COIN-OR)",
     "reason": "no wheel on PyPI ships a Couenne library or executable",
     "use": "build it from COIN-OR (coinbrew) or take AMPL's binary: couenne MODEL.nl -AMPL "
            "writes MODEL.sol"},
    {"name": "gams", "summary": "the GAMS solvers (BARON, DICOPT, LINDOGLOBAL, ANTIGONE, ...)",
     "reason": "GAMSPy's bundled demo licence has expired (\"Time-limited license "
               "expired\")",
     "use": "Pyomo writes .gms (model.write('MODEL.gms')); the collection keeps .nl, .lp and "
            ".mps, since p2 free has no bound GAMS's integer default can hold (Pyomo "
            "warns) and no GAMS here could check a file"},
)


def _limits(t: Limits | None) -> dict[str, int] | None:
    if t is None:
        return None
    out = {"variables": t.variables, "constraints": t.constraints,
           "rows_plus_columns": t.rows_plus_columns}
    return {k: v for k, v in out.items() if v is not None}


def describe(r: Runner, probe: bool = True) -> dict[str, Any]:
    """One runner as data: name, summary, kind, availability (``probe``: ask the runner, which
    imports its package and may start a licence check), model classes, inputs, start, options
    and edition limits (with whether they apply to the licence found here)."""
    refusal = r.can_run(Ask(method=False, here=True)) if probe else None
    why = refusal.reason if refusal is not None else None
    out: dict[str, Any] = {
        "name": r.name, "summary": r.summary, "kind": r.kind.value,
        "exact_on": (sorted(c.value for c in r.exact_on & r.model_classes)
                     if r.exact_on is not None else None),
        "available": why is None if probe else None, "reason": why,
        "model_classes": sorted(c.value for c in r.model_classes),
        "reads": list(r.formats), "nl_form": r.nl_form if "nl" in r.formats else None,
        "relaxes": sorted(c.value for c in r.relaxes), "accepts_start": r.accepts_start,
        "formulations": sorted(r.formulations) if r.formulations is not None else None,
        "options": {k: {"default": o.default, "domain": o.domain.describe(),
                        "description": o.description} for k, o in r.options.items()},
        "edition": None,
    }
    if r.edition is not None:
        e = r.edition
        out["edition"] = {"name": e.edition, "linear": _limits(e.linear),
                          "integer": _limits(e.integer), "quadratic": _limits(e.quadratic),
                          "applies": (bool(r.restricted()) if probe and why is None
                                      else None)}
    return out


def solvers(probe: bool = True) -> list[dict[str, Any]]:
    """Every registered runner (:func:`describe`), in name order."""
    return [describe(RUNNERS[n], probe) for n in sorted(RUNNERS)]


def elsewhere() -> list[dict[str, str]]:
    """The solvers not runnable here (:data:`ELSEWHERE`): name, summary, measured reason, how
    to use the exported files with them."""
    return [dict(e) for e in ELSEWHERE]


def limits_text(edition: dict[str, Any] | None) -> str:
    """An edition's limits in one phrase (``-`` for none)."""
    if edition is None:
        return "-"
    parts = []
    for tier in ("linear", "integer", "quadratic"):
        lim = edition.get(tier)
        if lim:
            words = ", ".join(f"{v} {k.replace('_', ' ')}" for k, v in lim.items())
            parts.append(words if tier == "linear" else f"{tier}: {words}")
    applies = {True: "applies here", False: "a full licence is installed", None: ""}
    tail = applies[edition.get("applies")]
    return f"{edition['name']}: " + "; ".join(parts) + (f" ({tail})" if tail else "")
