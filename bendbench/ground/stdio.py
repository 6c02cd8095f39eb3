"""Small standard-stream helpers for libraries that print from C."""

from __future__ import annotations

import contextlib
import os
from collections.abc import Iterator


@contextlib.contextmanager
def silent_stdout() -> Iterator[None]:
    """Point file descriptor 1 at /dev/null for the block: for libraries that print banners
    from C (HiGHS on construction, COPT's licence check), which no option silences."""
    saved = os.dup(1)
    null = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(null, 1)
        yield
    finally:
        os.dup2(saved, 1)
        os.close(saved)
        os.close(null)
