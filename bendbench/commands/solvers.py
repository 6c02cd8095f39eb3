"""``bendbench solvers``: list every runner: kind, availability here (or why not), model classes,
limits. Its arguments (:func:`arguments`) and what it does (:func:`run`); :mod:`bendbench.cli`
dispatches to it."""

from __future__ import annotations

import argparse
import json

from bendbench.harness import catalog


def arguments(s: argparse.ArgumentParser) -> None:
    """``bendbench solvers``'s arguments."""
    s.add_argument("--json", action="store_true", help="one JSON list")
    s.add_argument("--elsewhere", action="store_true",
                   help="the solvers not runnable here instead: why, and how to use the "
                        "exported files with them")


def run(args: argparse.Namespace) -> int:
    """List every runner: kind, availability here (or why not), model classes, limits."""
    if args.elsewhere:
        rows = catalog.elsewhere()
        if args.json:
            print(json.dumps(rows, allow_nan=False))
            return 0
        for e in rows:
            print(f"{e['name']:<15} {e['summary']}\n{'':<15} why: {e['reason']}\n"
                  f"{'':<15} use: {e['use']}")
        return 0
    rows = catalog.solvers()
    if args.json:
        print(json.dumps(rows, allow_nan=False))
        return 0
    for r in rows:
        state = "available" if r["available"] else f"unavailable: {r['reason']}"
        takes = ", ".join(r["model_classes"]) or "no formulation (its own algorithm)"
        print(f"{r['name']:<15} {r['kind']:<9} {state}")
        print(f"{'':<15} {r['summary']}")
        print(f"{'':<15} takes: {takes}" + (f"; reads {r['reads'][0]}" if r["reads"] else "")
              + ("; takes a start" if r["accepts_start"] else ""))
        if r["options"]:
            print(f"{'':<15} options: " + ", ".join(
                f"{k}={o['default']} ({o['domain']})" for k, o in r["options"].items()))
        if r["relaxes"]:
            print(f"{'':<15} relaxes: {', '.join(r['relaxes'])} (a bound, no point)")
        if r["exact_on"] is not None:
            print(f"{'':<15} exact on: {', '.join(r['exact_on'])}; a heuristic on the others")
        if r["edition"]:
            print(f"{'':<15} free edition: {catalog.limits_text(r['edition'])}")
    print("\nNot runnable here (bendbench solvers --elsewhere):")
    for e in catalog.elsewhere():
        print(f"{e['name']:<15} {e['reason']}")
    return 0
