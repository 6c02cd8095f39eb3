"""The adapter that the casadi runners (``bonmin``, ``ipopt``) share: the request's .nl file read
by casadi's ``NlpBuilder.import_nl`` and solved by one of casadi's ``nlpsol`` plugins.

casadi's wheel carries Bonmin and Ipopt (with MUMPS) as plugins: no licence, no size limit, no
executable on PATH. ``import_nl`` reads an .nl written without symbolic labels (the project
writes none; with them it stops at "Unknown instruction: #"). Its variables are the file's
columns in order, which the column map names. The plugins print from C (Ipopt's banner,
Bonmin's per-node NLP lines) whatever their print levels say, so the solve runs with file
descriptor 1 pointed at /dev/null.

Neither plugin reports a dual bound through casadi: a proven optimum's bound is what its
stopping rule implies, its objective less the relative gap asked for; any other run has none.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from bendbench.ground.stdio import silent_stdout

from .base import ModelSize
from .files import OBJECTIVE_KEY
from .solver import ModelInput, Outcome

#: Feasibility tolerances of the adapter's own check of a returned point (the harness checks
#: the point again with its own): bounds and rows, integrality.
FEAS_TOL, INT_TOL = 1e-6, 1e-5


@dataclass
class CasadiModel:
    """An .nl file read by casadi, with what the plugin is to be called with.

    Attributes:
        nl: casadi's ``NlpBuilder`` of the file.
        names: the column names, in the file's column order.
        options: the plugin's options (its own under the plugin's name).
        x0: the initial point (the file's, or the start's).
        result, stats: what the solve returned.
    """

    nl: Any
    names: list[str]
    options: dict[str, Any] = field(default_factory=dict)
    x0: np.ndarray | None = None
    result: dict[str, Any] | None = None
    stats: dict[str, Any] = field(default_factory=dict)
    gap: float = 0.0


class CasadiAdapter:
    """One casadi nlpsol plugin on an .nl file (:class:`bendbench.runners.solver.Adapter`).

    Subclasses name the plugin and say how to set its limits and read its statuses.
    """

    plugin = ""
    infinity = 1e19

    def __init__(self) -> None:
        import casadi

        self.ca = casadi
        self.errors: tuple[type[BaseException], ...] = (RuntimeError,)

    def version(self) -> str:
        """casadi's version and the plugin's name (the plugin's own version is casadi's
        build)."""
        return f"{self.plugin} (casadi {self.ca.__version__})"

    def open(self, inp: ModelInput) -> CasadiModel:
        """The .nl file read by ``import_nl``; its columns named by the map."""
        assert inp.path is not None and inp.colmap is not None
        nl = self.ca.NlpBuilder()
        nl.import_nl(str(inp.path))
        names = [str(c["name"]) for c in inp.colmap["columns"]]
        if len(names) != len(nl.x):
            raise RuntimeError(f"casadi read {len(nl.x)} columns, the map lists {len(names)}")
        return CasadiModel(nl, names, x0=np.asarray(nl.x_init, dtype=float))

    def size(self, m: CasadiModel) -> ModelSize:
        """Variables and rows (no size limit)."""
        return ModelSize(len(m.nl.x), len(m.nl.g), any(m.nl.discrete), True)

    def is_mip(self, m: CasadiModel) -> bool:
        """Whether a column is discrete."""
        return any(m.nl.discrete)

    def set_start(self, m: CasadiModel, inp: ModelInput) -> float | None:
        """The start as the initial point of the first NLP, not an incumbent (so Bonmin
        declares no start; Ipopt's start gives the polish QP its jumps, and a QP is no MIP, so
        this is not called for it): None, no incumbent objective."""
        assert isinstance(inp.start, dict)
        x0 = np.asarray(m.x0, dtype=float).copy()
        for k, name in enumerate(m.names):
            if name in inp.start and name != OBJECTIVE_KEY:
                x0[k] = inp.start[name]
        m.x0 = x0
        return None

    def watch(self, m: CasadiModel, incumbents: list[float]) -> None:
        """casadi reports no incumbents while it runs."""

    def configure_plugin(self, m: CasadiModel, time_limit: float, threads: int,
                         gap: float) -> None:
        """The plugin's own options (subclasses)."""
        raise NotImplementedError

    def configure(self, m: CasadiModel, time_limit: float, threads: int, gap: float) -> None:
        """casadi's options (no timing print) and the plugin's (:meth:`configure_plugin`)."""
        m.options, m.gap = {"print_time": False}, float(gap)
        if self.is_mip(m):
            m.options["discrete"] = list(m.nl.discrete)
        self.configure_plugin(m, time_limit, threads, gap)

    def optimize(self, m: CasadiModel) -> None:
        """Build the plugin's solver on the file's expressions and call it (stdout silenced)."""
        ca, nl = self.ca, m.nl
        problem = {"x": ca.vertcat(*nl.x), "f": nl.f, "g": ca.vertcat(*nl.g)}
        with silent_stdout():
            solver = ca.nlpsol("bendbench", self.plugin, problem, m.options)
            m.result = solver(x0=m.x0, lbx=nl.x_lb, ubx=nl.x_ub, lbg=nl.g_lb, ubg=nl.g_ub)
        m.stats = dict(solver.stats())
        # Bonmin's result holds no row values (NaN): the rows are evaluated here
        rows = ca.Function("rows", [problem["x"]], [problem["g"]])
        m.result = dict(m.result, g=rows(m.result["x"]))

    def point_ok(self, m: CasadiModel) -> bool:
        """Whether the returned point is within the bounds, rows and integrality (to
        ``FEAS_TOL``/``INT_TOL``): the plugins return a point also when they found none."""
        if m.result is None:
            return False
        x = np.asarray(m.result["x"], dtype=float).ravel()
        g = np.asarray(m.result["g"], dtype=float).ravel()
        if not (np.all(np.isfinite(x)) and np.all(np.isfinite(g))):
            return False
        lbx, ubx = np.asarray(m.nl.x_lb, float), np.asarray(m.nl.x_ub, float)
        lbg, ubg = np.asarray(m.nl.g_lb, float), np.asarray(m.nl.g_ub, float)
        tol = FEAS_TOL * np.maximum(1.0, np.abs(x))
        if np.any(x < lbx - tol) or np.any(x > ubx + tol):
            return False
        gtol = FEAS_TOL * np.maximum(1.0, np.abs(g))
        if g.size and (np.any(g < lbg - gtol) or np.any(g > ubg + gtol)):
            return False
        disc = np.asarray(m.nl.discrete, dtype=bool)
        return not (disc.any() and np.max(np.abs(x[disc] - np.round(x[disc]))) > INT_TOL)

    def read_status(self, status: str, is_mip: bool) -> tuple[bool, bool]:
        """(proved optimal, proved infeasible) from the plugin's return status (subclasses)."""
        raise NotImplementedError

    def outcome(self, m: CasadiModel, is_mip: bool) -> Outcome:
        """The plugin's return status read by :meth:`read_status`; the point counts only if
        it passes :meth:`point_ok`; a proven optimum's bound is its objective less the gap."""
        status = str(m.stats.get("return_status", "unknown"))
        optimal, infeasible = self.read_status(status, is_mip)
        has = self.point_ok(m)
        obj = float(m.result["f"]) if has and m.result is not None else None
        if obj is not None and not (math.isfinite(obj) and abs(obj) < self.infinity):
            has, obj = False, None  # Bonmin's 1e50: no incumbent, whatever point it returns
        optimal = optimal and has
        return Outcome(optimal, infeasible and not has, has, objective=obj,
                       bound=obj - m.gap * abs(obj) if optimal and obj is not None else None,
                       message=status,
                       extra={"iterations": m.stats.get("iter_count")})

    def values(self, m: CasadiModel, inp: ModelInput) -> dict[str, float]:
        """The returned point by column name."""
        assert m.result is not None
        x = np.asarray(m.result["x"], dtype=float).ravel()
        return dict(zip(m.names, x.tolist(), strict=True))

    def is_size_error(self, exc: BaseException) -> bool:
        """No size limit."""
        return False

    def close(self, m: CasadiModel) -> None:
        """Nothing to free by hand."""


def casadi_plugin_available(plugin: str) -> str | None:
    """None when casadi imports and carries ``plugin`` (an nlpsol plugin), else why not."""
    try:
        import casadi
    except ImportError as exc:
        return f"casadi is not installed ({exc}); install the project's [minlp] extra"
    if not casadi.has_nlpsol(plugin):
        return f"casadi {casadi.__version__} carries no {plugin} plugin"
    return None
