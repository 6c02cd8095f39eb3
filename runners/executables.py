"""Helpers for runners that call a solver executable on a model file."""

from __future__ import annotations

import os
import signal
import subprocess


def run_exe(args: list[str], time_limit: float, grace: float = 10.0) -> tuple[int | None, str]:
    """Run a solver executable in its own process group; kill the group at the deadline.

    Returns (exit status, or None when it was killed; combined output).
    """
    proc = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            start_new_session=True)
    try:
        out, _ = proc.communicate(timeout=time_limit + grace)
        return proc.returncode, out
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        out, _ = proc.communicate()
        return None, out


def version_of(args: list[str], marker: str) -> str:
    """The first output line of ``args`` containing ``marker`` (a version banner), or ''."""
    try:
        out = subprocess.run(args, capture_output=True, text=True, timeout=10).stdout
    except (OSError, subprocess.SubprocessError):
        return ""
    return next((ln.strip() for ln in out.splitlines() if marker in ln), "")
