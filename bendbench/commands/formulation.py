"""The formulation options with a flag of their own, shared by ``export`` and ``solve``: their
flags (choices and help from the declarations in :mod:`bendbench.models.common`) and the
options a call gives."""

from __future__ import annotations

import argparse
from typing import Any

from bendbench.models.common import JUMP_BOUNDS, MCCORMICK, STROKES

#: The formulation options with a flag of their own (export, solve).
FORM_FLAGS = [("--mccormick", MCCORMICK), ("--jump-bounds", JUMP_BOUNDS), ("--strokes", STROKES)]


def formulation_flags(args: argparse.Namespace) -> dict[str, Any]:
    """The formulation options the flags give (None where a flag is not given)."""
    return {"mccormick": args.mccormick, "jump_bounds": args.jump_bounds,
            "strokes": args.strokes, "fully_l1": True if args.fully_l1 else None}
