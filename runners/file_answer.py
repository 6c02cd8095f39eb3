"""What a solver of a collection's model files is asked and answers (:mod:`bendbench.runners.
model_files` runs them): its limits and its answer."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

#: The statuses of a FileAnswer: ``optimal`` (proved to the gap asked), ``stopped`` (a limit
#: ended it), ``infeasible`` (proved), ``error`` (the solver failed; nothing it says counts).
STATUSES = ("optimal", "stopped", "infeasible", "error")


@dataclass(frozen=True)
class FileLimits:
    """What a solve may spend: ``nodes`` branch-and-bound nodes (the deterministic limit),
    ``seconds`` of wall clock (a cap; a solve it ends is not repeatable), the relative ``gap``
    at which it stops, on ``threads`` threads."""

    nodes: int
    seconds: float
    gap: float = 1e-6
    threads: int = 1


@dataclass
class FileAnswer:
    """What a solver said of a model file.

    Attributes:
        status: one of :data:`STATUSES`; message: the solver's own status words.
        objective: the objective it reports at its incumbent (None without one).
        bound: the dual bound its status proves (None: none proven).
        values: its incumbent by the map's column names (None without one).
        nodes: branch-and-bound nodes; seconds: wall seconds of read and solve.
        version: the solver's version; hit_wall: the wall-clock cap ended the solve.
    """

    status: str
    message: str = ""
    objective: float | None = None
    bound: float | None = None
    values: dict[str, float] | None = None
    nodes: int | None = None
    seconds: float = 0.0
    version: str = ""
    hit_wall: bool = False
    extra: dict[str, Any] = field(default_factory=dict)
