"""The one error type for bad input: it names the file, the field and the problem."""

from __future__ import annotations

#: The longest problem text and file or field name an error line quotes (characters).
MAX_PROBLEM, MAX_PART = 400, 200


def shorten(text: str, limit: int) -> str:
    """``text`` with its middle cut out (``...``) when it is longer than ``limit`` characters,
    and any character that cannot be printed (a lone surrogate, a control character) escaped:
    an error line quotes values of any size from any file."""
    text = str(text)
    if len(text) > limit:
        text = f"{text[:limit * 2 // 3]}...({len(text) - limit} characters)...{text[-limit // 4:]}"
    if not text.isprintable():
        text = text.encode("unicode_escape", "backslashreplace").decode("ascii")
    return text


class FormatError(ValueError):
    """A malformed file or argument.

    ``str(err)`` is one line ``FILE: FIELD: PROBLEM`` (the parts that are known), which the
    command line prints as it is, with exit status 2 and no traceback.
    """

    def __init__(self, problem: str, field: str | None = None, path: str | None = None) -> None:
        self.problem = shorten(problem, MAX_PROBLEM)
        self.field = shorten(field, MAX_PART) if field is not None else None
        self.path = shorten(str(path), MAX_PART) if path is not None else None
        super().__init__(self._line())

    def _line(self) -> str:
        parts = [p for p in (self.path, self.field) if p]
        return ": ".join([*parts, self.problem])

    def at(self, path: str) -> FormatError:
        """Return the same error attributed to file ``path``."""
        return FormatError(self.problem, self.field, str(path))


class SchedulerError(RuntimeError):
    """The cluster a bench run used went away mid-run (the records so far are kept)."""
