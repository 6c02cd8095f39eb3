"""What several subcommands share: argument types (a count, a grid size, a block side) and the
command line as a record states it. Light on purpose: every command imports it."""

from __future__ import annotations

import argparse
import re
import shlex


def command_line(args: argparse.Namespace) -> str:
    """The command as typed, ``bendbench`` and its arguments quoted for a shell (what records
    state as their ``command``)."""
    return "bendbench " + " ".join(shlex.quote(a) for a in args.argv)


def size(text: str) -> tuple[int, int]:
    """``--size``'s value: N (square) or WxH, as (width, height) in pixels."""
    m = re.fullmatch(r"(\d+)(?:x(\d+))?", text.strip())
    if not m:
        raise argparse.ArgumentTypeError(f"size must be N or WxH, got {text!r}")
    w = int(m.group(1))
    return w, int(m.group(2) or w)


def positive_int(text: str) -> int:
    """A count given on the command line: a whole number from 1 to 1024."""
    if not text.isdigit() or not 1 <= int(text) <= 1024:
        raise argparse.ArgumentTypeError(f"must be a whole number from 1 to 1024, got {text!r}")
    return int(text)


def block_size(text: str) -> int | str:
    """``--block``'s value: a side B as an int, WxH as the string (checked by BoundOptions)."""
    return int(text) if text.isdigit() else text
