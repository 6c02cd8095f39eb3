"""``bendbench library``: rebuild the instance library, or check it against its manifest. Its
arguments (:func:`arguments`) and what it does (:func:`run`); :mod:`bendbench.cli` dispatches
to it."""

from __future__ import annotations

import argparse

from bendbench.instances import library


def arguments(lib: argparse.ArgumentParser) -> None:
    """``bendbench library``'s arguments."""
    lib.add_argument("--check", action="store_true",
                     help="regenerate in memory and compare with the manifest's sha256")


def run(args: argparse.Namespace) -> int:
    """Rebuild the instance library, or check it against its manifest."""
    if args.check:
        problems = library.check()
        for p in problems:
            print(p)
        print(f"{len(library.LIBRARY) - len(problems)} of {len(library.LIBRARY)} instances "
              "regenerate byte-identically" if not problems else f"{len(problems)} problems")
        return 1 if problems else 0
    rows = library.build()
    print(f"wrote {len(rows)} instances and manifest.csv to {library.LIBRARY_DIR}")
    return 0
