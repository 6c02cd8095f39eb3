"""The command line: ``bendbench COMMAND ...``. Each subcommand lives in its own module of
:mod:`bendbench.commands` (its arguments and what it does), named in :data:`COMMANDS` with its
one-line help; a call imports the module of the command it names and no other, so
``bendbench generate`` does not load what ``bench`` needs. Errors of the user's input end in
one line and exit status 2 (:func:`main`)."""

from __future__ import annotations

import argparse
import importlib
import signal
import sys
import threading
from collections.abc import Sequence
from types import ModuleType
from typing import Any

from bendbench import __version__
from bendbench.ground.errors import FormatError, SchedulerError

#: Every subcommand: the module that holds its ``arguments(parser)`` and ``run(args)``, and
#: its one-line help (what ``bendbench --help`` lists without importing any of them).
COMMANDS: dict[str, tuple[str, str]] = {
    "generate": ("bendbench.commands.generate", "write a synthetic sketch instance"),
    "evaluate": ("bendbench.commands.evaluate", "print the energies of a solution"),
    "render": ("bendbench.commands.render", "draw an instance and optionally a cross field"),
    "export": ("bendbench.commands.export", "write a formulation as .nl, .mps or .lp"),
    "export-collection": ("bendbench.commands.export_collection",
                          "every model of a suite, with column maps and manifest.csv"),
    "bench-collection": ("bendbench.commands.bench_collection",
                         "reference values of a collection: its files solved as they are, the "
                         "points checked and re-scored, collection.solu written again"),
    "import-solution": ("bendbench.commands.import_solution",
                        "check, polish and record a solver's solution of an exported model"),
    "solve": ("bendbench.commands.solve", "run a solver or baseline under limits, verify, polish"),
    "import-sketch": ("bendbench.commands.import_sketch",
                      "a raster sketch (and mask) to an instance"),
    "bench": ("bendbench.commands.bench", "run every available cell of a suite, then report"),
    "report": ("bendbench.commands.report", "tables and plots from the records of bench runs"),
    "library": ("bendbench.commands.library", "rebuild instances/library, or --check it"),
    "bound": ("bendbench.commands.bound",
              "prove a lower bound on min E_angle by decomposition into blocks (exact block "
              "solves, Lagrange multipliers)"),
    "solvers": ("bendbench.commands.solvers",
                "every runner: availability here, model classes, limits"),
}


def command_module(name: str) -> ModuleType:
    """The module of subcommand ``name`` (:data:`COMMANDS`), imported."""
    return importlib.import_module(COMMANDS[name][0])


def build_parser(only: str | None = None) -> argparse.ArgumentParser:
    """The argument parser of every subcommand (``args.command`` names the one given); with
    ``only``, the arguments of that subcommand alone (the others are listed by name and help,
    and their modules are not imported)."""
    p = argparse.ArgumentParser(prog="bendbench", description=(
                "Benchmark formulations and solvers on the sketch cross-field problem."))
    p.add_argument("--version", action="version", version=f"bendbench {__version__}")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name, (_, text) in COMMANDS.items():
        parser = sub.add_parser(name, help=text)
        if only is None or name == only:
            command_module(name).arguments(parser)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; return the exit status (2 for bad input)."""
    argv = list(sys.argv[1:] if argv is None else argv)
    named = argv[0] if argv and argv[0] in COMMANDS else ""  # no command: nothing imported
    args = build_parser(named).parse_args(argv)
    args.argv = argv
    main_thread = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGTERM, _interrupt) if main_thread else None
    try:
        for name, flag in (("out", "--out"), ("output", "-o"), ("record", "--record")):
            if isinstance(getattr(args, name, None), str) and not getattr(args, name).strip():
                raise FormatError("is empty: name a file or folder", flag)
        return int(command_module(args.command).run(args))
    except KeyboardInterrupt:  # Ctrl-C or SIGTERM: children killed on the way out
        print(f"bendbench: {args.command} interrupted; what was written before is kept",
              file=sys.stderr)
        return 130
    except FormatError as exc:
        print(f"bendbench: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:  # a file that cannot be written: a folder not writable, a full disk
        where = f"{exc.filename}: " if getattr(exc, "filename", None) else ""
        print(f"bendbench: error: {where}{exc.strerror or exc}", file=sys.stderr)
        return 2
    except SchedulerError as exc:
        print(f"bendbench: error: {exc}", file=sys.stderr)
        return 1
    except RuntimeError as exc:  # pathlib's loop of links, wherever a path was resolved
        if "Symlink loop" not in str(exc):
            raise
        print(f"bendbench: error: {str(exc)[:300]}", file=sys.stderr)
        return 2
    except BrokenPipeError:
        return 1
    finally:
        if main_thread:
            signal.signal(signal.SIGTERM, previous)


def _interrupt(signum: int, frame: Any) -> None:
    """SIGTERM ends a command as Ctrl-C does (:func:`main`)."""
    raise KeyboardInterrupt


if __name__ == "__main__":
    sys.exit(main())
