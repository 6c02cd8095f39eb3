"""What the benchmark scripts share: the line that says how a table was made, and its output.

Imported by the scripts as ``benchkit`` (a script's own directory is first on ``sys.path``).
"""

from __future__ import annotations

import os
import platform
import sys
from pathlib import Path

from bendbench.ground.jsonio import write_text


def made_by() -> str:
    """'Made by `python benchmarks/SCRIPT.py ARGS` on MACHINE, N cores, Python X.Y.Z' for the
    running script, its arguments as given (``sys.argv``)."""
    cmd = " ".join([f"python benchmarks/{Path(sys.argv[0]).name}", *sys.argv[1:]])
    return (f"Made by `{cmd}` on {platform.machine()}, {os.cpu_count()} cores, Python "
            f"{platform.python_version()}")


def publish(text: str, out: str | None) -> int:
    """Print ``text`` and, when ``out`` is given, write it there (whole or not at all, as
    :func:`bendbench.ground.jsonio.write_text` does); return 0, the script's exit status."""
    print(text)
    if out:
        write_text(out, text)
    return 0
