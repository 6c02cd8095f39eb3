"""Where a record comes from: the machine, the project's commit, run ids and time stamps."""

from __future__ import annotations

import datetime as dt
import functools
import os
import platform
import re
import secrets
import subprocess
from pathlib import Path
from typing import Any

#: The repository (for ``git rev-parse``).
REPO = Path(__file__).resolve().parents[2]


@functools.cache
def machine() -> dict[str, Any]:
    """What the records say about the machine: OS, CPU, cores, memory (GiB), Python."""
    mem = None
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemTotal:"):
                mem = round(int(line.split()[1]) / 2**20, 1)
    except OSError:
        pass
    cpu = platform.processor() or ""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return {"system": platform.platform(), "cpu": cpu, "cores": os.cpu_count(),
            "memory_gib": mem, "python": platform.python_version()}


@functools.cache
def git_commit() -> str:
    """The project's git commit (``+dirty`` when its code has changes: the benchmark's own
    outputs under results/ do not count), or ``unknown``."""
    try:
        head = subprocess.run(["git", "rev-parse", "HEAD"], cwd=REPO, capture_output=True,
                              text=True, timeout=10, check=True).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no", "--",
                                ".", ":(exclude)results"], cwd=REPO, capture_output=True,
                               text=True, timeout=10).stdout
        return head + ("+dirty" if dirty.strip() else "")
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def new_run_id(prefix: str = "") -> str:
    """A sortable, unique run id: ``PREFIX`` + UTC time stamp and 4 random hex digits."""
    return (prefix + dt.datetime.now(dt.timezone.utc).strftime("%Y%m%dT%H%M%SZ") + "-"
            + secrets.token_hex(2))


#: What :func:`new_run_id` makes (with any prefix of plain characters).
RUN_ID = re.compile(r"[A-Za-z0-9_-]{0,40}\d{8}T\d{6}Z-[0-9a-f]{4}")


def is_run_id(value: object) -> bool:
    """Whether ``value`` is a run id :func:`new_run_id` could have made (and so a safe folder
    name: no separator, no ``..``)."""
    return isinstance(value, str) and RUN_ID.fullmatch(value) is not None


def now() -> str:
    """The UTC time now, ISO 8601 to the second."""
    return dt.datetime.now(dt.timezone.utc).isoformat(timespec="seconds")
