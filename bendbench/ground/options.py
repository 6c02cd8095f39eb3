"""Option and model-class types: declared domains, checked once, then a frozen resolved object.

A formulation or a runner declares its options as data (:class:`Option`: name, default, domain,
description). Where options come in (the command line, a suite file, a column map, a caller of
the public builders) :func:`resolve` checks the given values against the declaration, fills in
the defaults and returns :class:`Options`, an immutable mapping. Code below that boundary
receives the resolved object and does not check again: :func:`resolve` returns an
:class:`Options` resolved by the same declaration unchanged.

Domains: :class:`Choice` (a finite set of values, as the formulation switches),
:class:`Number` (an int or float range, as a time in seconds or a radius in pixels) and
:class:`AutoOr` (``"auto"``, the value chosen for the instance, or a number).
"""

from __future__ import annotations

import enum
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, Protocol

from .errors import FormatError


class ModelClass(enum.Enum):
    """The class of optimisation problem a formulation is (what a solver must accept)."""

    MILP = "MILP"
    CONVEX_QP = "convex QP"
    CONVEX_MIQP = "convex MIQP"
    NONCONVEX_MIQCP = "nonconvex MIQCP"
    MINLP = "MINLP"


#: The convex classes (their relaxations are convex: a local optimum is a global one).
CONVEX_CLASSES = frozenset({ModelClass.MILP, ModelClass.CONVEX_QP, ModelClass.CONVEX_MIQP})
#: What the commercial MIQCP solvers take: everything but the cubic MINLP.
UP_TO_MIQCP = frozenset({ModelClass.MILP, ModelClass.CONVEX_QP, ModelClass.CONVEX_MIQP,
                         ModelClass.NONCONVEX_MIQCP})


class Domain(Protocol):
    """The values an option may take."""

    def check(self, value: Any) -> Any:
        """``value`` if it is in the domain (numbers normalised to the domain's type), else
        ValueError saying what the domain is."""
        ...

    def parse(self, text: str) -> Any:
        """The value a command-line word stands for (checked)."""
        ...

    def describe(self) -> str:
        """The domain in words, for messages and ``--help``."""
        ...


@dataclass(frozen=True)
class Choice:
    """A finite domain: one of ``values`` (a bool domain takes only bools)."""

    values: tuple[Any, ...]

    def check(self, value: Any) -> Any:
        """``value`` if it is one of the values (bools only where the values are bools)."""
        for v in self.values:
            if value == v and isinstance(value, bool) == isinstance(v, bool) \
                    and type(value) in (type(v), int, float):
                return v
        raise ValueError(self.describe())

    def parse(self, text: str) -> Any:
        """The value whose spelling is ``text`` (``true``/``false`` for bools)."""
        for v in self.values:
            spelled = str(v).lower() if isinstance(v, bool) else str(v)
            if text == spelled or (isinstance(v, bool) and text.lower() == spelled):
                return v
        for kind in (int, float):
            try:
                return self.check(kind(text))
            except ValueError:
                pass
        raise ValueError(self.describe())

    def describe(self) -> str:
        """``one of a, b, c``."""
        return "one of " + ", ".join(str(v).lower() if isinstance(v, bool) else str(v)
                                     for v in self.values)


@dataclass(frozen=True)
class Number:
    """A numeric domain: ``kind`` (int or float) within [lo, hi]; ``lo_open`` excludes lo."""

    kind: type = float
    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False

    def check(self, value: Any) -> Any:
        """``value`` as ``kind`` if it is a finite number in range (an int domain takes only
        whole numbers)."""
        if isinstance(value, bool) or not isinstance(value, int | float) \
                or not math.isfinite(value):
            raise ValueError(self.describe())
        if self.kind is int:
            if value != int(value):
                raise ValueError(self.describe())
            value = int(value)
        else:
            value = float(value)
        if self.lo is not None and (value < self.lo or (self.lo_open and value == self.lo)):
            raise ValueError(self.describe())
        if self.hi is not None and value > self.hi:
            raise ValueError(self.describe())
        return value

    def parse(self, text: str) -> Any:
        """``kind(text)``, checked."""
        try:
            value = float(text) if self.kind is float else int(text)
        except ValueError:
            raise ValueError(self.describe()) from None
        return self.check(value)

    def describe(self) -> str:
        """``a number > 0``, ``an integer in [1, 64]``."""
        what = "an integer" if self.kind is int else "a number"
        if self.lo is not None and self.hi is not None:
            return f"{what} in {'(' if self.lo_open else '['}{self.lo:g}, {self.hi:g}]"
        if self.lo is not None:
            return f"{what} {'>' if self.lo_open else '>='} {self.lo:g}"
        if self.hi is not None:
            return f"{what} <= {self.hi:g}"
        return what


AUTO = "auto"
#: An option's word for "no such limit" (a work limit) and for "the solver's own" (a seed).
OFF, DEFAULT = "off", "default"


@dataclass(frozen=True)
class WordOr:
    """A word (``off``, ``default``: leave the solver as it is) or a number of ``number``."""

    word: str
    number: Number

    def check(self, value: Any) -> Any:
        """The word, or the checked number."""
        return self.word if value == self.word else self.number.check(value)

    def parse(self, text: str) -> Any:
        """The word, or a number's spelling."""
        return self.word if text == self.word else self.number.parse(text)

    def describe(self) -> str:
        """``off or a number > 0``."""
        return f"{self.word} or {self.number.describe()}"


@dataclass(frozen=True)
class AutoOr:
    """``"auto"`` (the code chooses the value for the instance) or a number of ``number``.
    ``legacy_auto``: a number that earlier versions wrote to mean auto, read as ``"auto"``."""

    number: Number
    legacy_auto: float | None = None

    def check(self, value: Any) -> Any:
        """``"auto"`` for ``"auto"`` (or the legacy number), else the checked number."""
        if value == AUTO or (self.legacy_auto is not None and not isinstance(value, bool)
                             and isinstance(value, int | float) and value == self.legacy_auto):
            return AUTO
        return self.number.check(value)

    def parse(self, text: str) -> Any:
        """``auto`` or a number's spelling."""
        return AUTO if text == AUTO else self.check(self.number.parse(text)) \
            if self.legacy_auto is not None else self.number.parse(text)

    def describe(self) -> str:
        """``auto or a number > 0``."""
        return f"auto or {self.number.describe()}"


@dataclass(frozen=True)
class Option:
    """A declared option: its name, default, domain and a one-line description."""

    name: str
    default: Any
    domain: Domain
    description: str

    @property
    def choices(self) -> tuple[Any, ...]:
        """The values of a finite domain (every variant of a formulation, for collections);
        a numeric domain has none to list."""
        return self.domain.values if isinstance(self.domain, Choice) else ()


#: Seconds a run may be given: finite, positive, at most a week (a limit of 1e308 s would
#: overflow the deadline arithmetic of the solvers that take it).
TIME_LIMIT = Number(float, lo=0.0, hi=7 * 24 * 3600.0, lo_open=True)


def seconds(value: Any, what: str) -> float:
    """``value`` as a time limit in seconds (:data:`TIME_LIMIT`), else a FormatError naming
    ``what``."""
    try:
        return float(TIME_LIMIT.check(value))
    except ValueError as exc:
        raise FormatError(f"must be {exc}, got {value!r}", what) from None


def choice(name: str, values: tuple[Any, ...], default: Any, description: str) -> Option:
    """An option with a finite domain."""
    return Option(name, default, Choice(tuple(values)), description)


class Options(dict):  # type: ignore[type-arg]
    """Resolved options: every declared name with a checked value. A frozen dict (JSON and
    pickle take it as they take a dict; every mutation raises); ``owner`` says whose
    declaration resolved it."""

    __slots__ = ("owner",)

    def __init__(self, items: Mapping[str, Any] | None = None, owner: str = "") -> None:
        super().__init__(items or {})
        self.owner = owner

    def _frozen(self, *args: Any, **kwargs: Any) -> Any:
        raise TypeError("Options are frozen: resolve a new set instead")

    __setitem__ = __delitem__ = __ior__ = _frozen
    clear = pop = popitem = setdefault = update = _frozen

    def __reduce__(self) -> tuple[Any, ...]:
        return (Options, (dict(self), self.owner))

    def __hash__(self) -> int:  # type: ignore[override]
        return hash((tuple(sorted((k, repr(v)) for k, v in self.items())), self.owner))

    def __repr__(self) -> str:
        return f"Options({dict(self)!r})"


def resolve(spec: Mapping[str, Option], given: Mapping[str, Any] | None, owner: str) -> Options:
    """Check ``given`` against the declaration ``spec`` (name -> Option) and fill in the
    defaults; an unknown name or a value outside its domain is a FormatError naming the option
    and ``owner``. A value None means the default. An :class:`Options` that ``owner`` already
    resolved is returned as it is."""
    if isinstance(given, Options) and given.owner == owner:
        return given
    given = dict(given or {})
    for key in given:
        if key not in spec:
            known = ", ".join(spec) or "none"
            raise FormatError(f"{owner} has no option {key!r} (options: {known})", key)
    out = {}
    for key, opt in spec.items():
        v = given.get(key)
        if v is None:
            v = opt.default
        try:
            out[key] = opt.domain.check(v)
        except ValueError as exc:
            raise FormatError(f"must be {exc} for {owner}, got {v!r}", key) from None
    return Options(out, owner)


def parse_words(spec: Mapping[str, Option], pairs: list[str], owner: str) -> dict[str, Any]:
    """``KEY=VALUE`` words (``--option``) to values, each parsed by its option's domain; an
    unknown key, a word without ``=`` or a value outside the domain is a FormatError."""
    out: dict[str, Any] = {}
    for pair in pairs:
        key, eq, text = pair.partition("=")
        if not eq or not key:
            raise FormatError(f"expected KEY=VALUE, got {pair!r}", "--option")
        if key not in spec:
            known = ", ".join(spec) or "none"
            raise FormatError(f"{owner} has no option {key!r} (options: {known})", "--option")
        try:
            out[key] = spec[key].domain.parse(text)
        except ValueError as exc:
            raise FormatError(f"{key} must be {exc} for {owner}, got {text!r}",
                              "--option") from None
    return out
