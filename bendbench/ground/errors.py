"""The one error type for bad input: it names the file, the field and the problem."""

from __future__ import annotations


class FormatError(ValueError):
    """A malformed file or argument.

    ``str(err)`` is one line ``FILE: FIELD: PROBLEM`` (the parts that are known), which the
    command line prints as it is, with exit status 2 and no traceback.
    """

    def __init__(self, problem: str, field: str | None = None, path: str | None = None) -> None:
        self.problem = problem
        self.field = field
        self.path = path
        super().__init__(self._line())

    def _line(self) -> str:
        parts = [p for p in (self.path, self.field) if p]
        return ": ".join([*parts, self.problem])

    def at(self, path: str) -> FormatError:
        """Return the same error attributed to file ``path``."""
        return FormatError(self.problem, self.field, str(path))


class SchedulerError(RuntimeError):
    """The cluster a bench run used went away mid-run (the records so far are kept)."""
