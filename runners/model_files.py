"""Solvers run on a model file as it is, the way a solver developer runs a collection's file:
what ``bendbench bench-collection`` calls in a child process (:func:`solve_file`).

Each solver is declared as data (:data:`FILE_SOLVERS`: the formats it reads, in the order it
prefers them, the model classes it solves to global optimality, its package, what its work
limit counts). It reads the file itself (a gzipped file is decompressed into a private
temporary folder first: SCIP's .nl reader takes no gzip), runs on one thread within a node
limit (deterministic: the same answer on every run) and a wall-clock cap, and answers with a
:class:`FileAnswer`: its status, the objective it reports, the dual bound its status proves
(optimal, or stopped by a limit with a finite bound; never from an error, an infeasible or an
unknown status) and its incumbent as values by the map's column names. Nothing here is
believed: the caller checks the values against the model rebuilt from the map and scores them
in the model's own objective.
"""

from __future__ import annotations

import gzip
import importlib
import math
import os
import shutil
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import highspy

from bendbench.ground.options import ModelClass

from .base import RUNNERS, Ask, ModelSize
from .file_answer import FileAnswer, FileLimits
from .lift_file import solve_lift, takes
from .solver import ADAPTERS, ModelInput

#: SCIP's statuses of a solve ended by a limit: its dual bound is proven.
SCIP_LIMITS = frozenset({"timelimit", "nodelimit", "totalnodelimit", "stallnodelimit",
                         "memlimit", "sollimit", "bestsollimit", "restartlimit", "gaplimit"})


@dataclass(frozen=True)
class FileSolver:
    """A solver of model files, as data: ``reads`` its formats (preferred first),
    ``classes`` the model classes it solves to global optimality, ``solve`` (path, the map's
    column names in file order, limits, a start by column name or None) -> FileAnswer; the
    registered runner of the same name says whether it can run here. ``distrusted``: why its
    bounds do not count as proofs for the reference values (None: they count); its points
    count either way, each checked. ``takes``: which models of its classes it takes (a
    manifest row -> bool; None: all). ``own``: the project's own solver, which reads the
    instance the model's map names rather than the file (no runner, no edition) and runs
    only when named."""

    name: str
    reads: tuple[str, ...]
    classes: frozenset[ModelClass]
    solve: Callable[[Path, list[str], FileLimits, dict[str, float] | None], FileAnswer]
    work: str
    distrusted: str | None = None
    takes: Callable[[dict[str, str]], bool] | None = None
    own: bool = False

    def cannot_run_here(self) -> str | None:
        """Why the solver cannot run on this machine (its runner's answer), None when it can."""
        if self.own:
            return None
        why = RUNNERS[self.name].can_run(Ask(method=False, here=True))
        return None if why is None else why.reason

    def refusal(self, size: ModelSize) -> str | None:
        """Why the solver's edition here takes no model of ``size`` (its runner's size limits,
        where its licence is size-limited), None when it does."""
        if self.own or RUNNERS[self.name].edition is None:
            return None
        why = RUNNERS[self.name].can_run(Ask(method=False, size=size))
        return None if why is None else why.reason


def _finite(x: float | None, big: float = 1e19) -> float | None:
    return None if x is None or not math.isfinite(x) or abs(x) >= big else float(x)


def _highs(path: Path, names: list[str], limits: FileLimits,
           start: dict[str, float] | None) -> FileAnswer:
    """HiGHS reads the .mps or .lp file; a MILP's dual bound at a node limit is proven, a
    convex QP's objective is its bound when optimal."""
    h = highspy.Highs()
    h.setOptionValue("output_flag", False)
    h.setOptionValue("threads", limits.threads)
    h.setOptionValue("time_limit", float(limits.seconds))
    h.setOptionValue("mip_max_nodes", int(limits.nodes))
    h.setOptionValue("mip_rel_gap", float(limits.gap))
    if h.readModel(str(path)) == highspy.HighsStatus.kError:
        return FileAnswer("error", "HiGHS could not read the file")
    lp = h.getLp()
    cols = list(lp.col_names_)
    is_mip = any(t != highspy.HighsVarType.kContinuous for t in lp.integrality_)
    if start is not None and is_mip:
        sol = highspy.HighsSolution()
        sol.col_value = [float(start.get(n, 0.0)) for n in cols]
        h.setSolution(sol)
    h.run()
    ms = h.getModelStatus()
    info = h.getInfo()
    S = highspy.HighsModelStatus
    has = info.primal_solution_status == 2  # kSolutionStatusFeasible
    values = dict(zip(cols, h.getSolution().col_value, strict=True)) if has else None
    objective = float(info.objective_function_value) if has else None
    if ms == S.kOptimal:
        status = "optimal"
        bound = _finite(info.mip_dual_bound) if is_mip else objective
    elif ms in (S.kInfeasible,):
        status, bound = "infeasible", None
    elif ms in (S.kTimeLimit, S.kIterationLimit, S.kSolutionLimit, S.kObjectiveBound,
                S.kObjectiveTarget) or str(ms).endswith("kNodeLimit"):
        status = "stopped"
        bound = _finite(info.mip_dual_bound) if is_mip else None
    else:
        status, bound = "error", None
    return FileAnswer(status, h.modelStatusToString(ms), objective, bound, values,
                      int(info.mip_node_count) if is_mip else None,
                      version=f"HiGHS {h.version()}", hit_wall=ms == S.kTimeLimit)


def _scip(path: Path, names: list[str], limits: FileLimits,
          start: dict[str, float] | None) -> FileAnswer:
    """SCIP reads the .nl (its columns ``xK``/``bK``/``iK`` are the map's K-th), .mps or .lp
    file (columns by name); it adds an objective variable of its own (``nlobjvar``,
    ``quadobjvar``), which is not a column of the model. Squares are kept as powers
    (``expr/pow/expandmaxexponent = 1``)."""
    import pyscipopt

    m = pyscipopt.Model()
    m.hideOutput()
    m.readProblem(str(path))
    by_name: dict[str, Any] = {}
    positional = path.suffix == ".nl"
    for v in m.getVars():
        if positional:
            if v.name[:1] in "xbi" and v.name[1:].isdigit() and int(v.name[1:]) < len(names):
                by_name[names[int(v.name[1:])]] = v
        elif v.name in names or not names:
            by_name[v.name] = v
    m.setParam("limits/time", float(limits.seconds))
    m.setParam("limits/totalnodes", int(limits.nodes))
    m.setParam("limits/gap", float(limits.gap))
    m.setParam("parallel/maxnthreads", limits.threads)
    m.setParam("expr/pow/expandmaxexponent", 1)
    if start is not None:
        sol = m.createPartialSol()
        for n, v in by_name.items():
            if n in start:
                m.setSolVal(sol, v, float(start[n]))
        m.addSol(sol, free=True)
    m.optimize()
    st = m.getStatus()
    has = m.getNSols() > 0
    values = objective = None
    if has:
        best = m.getBestSol()
        values = {n: float(m.getSolVal(best, v)) for n, v in by_name.items()}
        objective = float(m.getSolObjVal(best))
    if st == "optimal":
        status = "optimal"
    elif st in SCIP_LIMITS:
        status = "stopped"
    elif st == "infeasible":
        status = "infeasible"
    else:
        status = "error"
    bound = _finite(float(m.getDualbound())) if status in ("optimal", "stopped") else None
    return FileAnswer(status, st, objective, bound, values, int(m.getNTotalNodes()),
                      version=f"SCIP {m.version()}", hit_wall=st == "timelimit")


def _adapted(name: str) -> Callable[[Path, list[str], FileLimits, dict[str, float] | None],
                                     FileAnswer]:
    """The file solve of a solver the project runs through an adapter
    (:class:`bendbench.runners.solver.FileAdapter`: COPT, CPLEX, Gurobi, Xpress): it reads
    the .lp or .mps file, is checked against its edition's limits on what it read, runs within
    the node limit, and reports ``stopped`` only when a limit ended the solve (its MIP bound
    is then proven); columns by name, as in the file."""

    def solve(path: Path, names: list[str], limits: FileLimits,
              start: dict[str, float] | None) -> FileAnswer:
        runner = RUNNERS[name]
        importlib.import_module(f"bendbench.runners.{name}")
        adapter = ADAPTERS[name]()
        inp = ModelInput(path.suffix[1:], 0.0, path=path, start=start)
        m = adapter.open(inp)
        try:
            version = f"{name} {adapter.version()}"
            why = runner.can_run(Ask(method=False, size=adapter.size(m))) \
                if runner.edition is not None else None
            if why is not None:
                return FileAnswer("error", why.reason, version=version)
            adapter.configure(m, float(limits.seconds), int(limits.threads), float(limits.gap))
            adapter.set_nodes(m, int(limits.nodes))
            is_mip = adapter.is_mip(m)
            if start is not None and is_mip:
                adapter.set_start(m, inp)
            adapter.optimize(m)
            o = adapter.outcome(m, is_mip)
            limit = adapter.stopped_by(m)
            status = "optimal" if o.optimal else "infeasible" if o.infeasible \
                else "stopped" if limit is not None else "error"
            bound = _finite(o.bound, adapter.infinity) if status in ("optimal", "stopped") \
                else None
            values = None
            if o.has_solution and status != "error":
                got = adapter.values(m, inp)
                assert isinstance(got, dict)
                keep = set(names)
                values = {k: float(v) for k, v in got.items() if k in keep or not names}
            return FileAnswer(status, o.message, o.objective if values is not None else None,
                              bound, values, o.nodes, version=version,
                              hit_wall=limit == "time")
        finally:
            adapter.close(m)

    solve.__doc__ = f"{name} reads the .lp or .mps file and solves it (:func:`_adapted`)."
    return solve


def _classes(name: str) -> frozenset[ModelClass]:
    """The model classes a runner declares it solves (to global optimality: the exact ones)."""
    importlib.import_module(f"bendbench.runners.{name}")
    return frozenset(RUNNERS[name].model_classes)


#: The file solvers whose claimed optima were seen undercut by a checked point, and where.
DISTRUSTED = {
    "cplex": "CPLEX 22.2 CE claims optima above points that check feasible, with presolve's "
             "primal reductions: in 4 of 7 solves of arcs-8-s1_miqp_exact_jf-mcp-sf and of "
             "waves-8-s1_miqp_exact_jf-mch-se (results/cplex_claims.md, "
             "results/cplex_claims_hull.md), and 7 of its 51 optimal answers on the 8x8 models "
             "(results/collection/README.md)",
}

#: The file solvers bench-collection knows, by name.
FILE_SOLVERS: dict[str, FileSolver] = {
    "highs": FileSolver("highs", ("mps", "lp"),
                        frozenset({ModelClass.MILP, ModelClass.CONVEX_QP}),
                        _highs,
                        "branch-and-bound nodes (mip_max_nodes)"),
    "scip": FileSolver("scip", ("nl", "mps", "lp"), frozenset(ModelClass), _scip,
                       "branch-and-bound nodes, restarts included (limits/totalnodes)"),
    **{n: FileSolver(n, ("lp", "mps"), _classes(n), _adapted(n), f"branch-and-bound nodes "
                     f"({param})", DISTRUSTED.get(n))
       for n, param in (("copt", "NodeLimit"), ("cplex", "mip.limits.nodes"),
                        ("gurobi", "NodeLimit"), ("xpress", "maxnode"))},
    "lift": FileSolver("lift", ("mps", "lp", "nl"), frozenset({ModelClass.CONVEX_MIQP}),
                       solve_lift, "nodes of each branch-and-bound search (R_0's and each "
                       "class of face indices'), within the time cap", takes=takes, own=True),
}


def quiet() -> None:
    """Send this process's standard output and error to the null device: a solver's own
    library prints there (SoPlex's tolerance notices) whatever its output flag says. Called in
    the child process a solve runs in, never in the command's own."""
    null = os.open(os.devnull, os.O_WRONLY)
    os.dup2(null, 1)
    os.dup2(null, 2)
    os.close(null)


def solve_file(solver: str, path: str, names: list[str], limits: FileLimits,
               start: dict[str, float] | None = None) -> FileAnswer:
    """Solve the model file ``path`` (gzipped or not) with file solver ``solver`` within
    ``limits``, from ``start`` (values by column name) if given; ``names`` are the map's
    column names in the file's order. Its wall seconds include the read. Meant for a child
    process (:func:`bendbench.runners.run.call_in_child`): its output goes to the null
    device."""
    t0 = time.perf_counter()
    s = FILE_SOLVERS[solver]
    p = Path(path)
    quiet()
    with tempfile.TemporaryDirectory(prefix=f"bendbench-{solver}-") as tmp:
        if p.suffix == ".gz" and not s.own:  # the project's own reads the instance
            plain = Path(tmp) / p.name[:-3]
            with gzip.open(p, "rb") as src, open(plain, "wb") as dst:
                shutil.copyfileobj(src, dst)
            p = plain
        try:
            ans = s.solve(p, names, limits, start)
        except Exception as exc:  # noqa: BLE001 - a solver's failure is an answer
            ans = FileAnswer("error", f"{type(exc).__name__}: {str(exc)[:300]}")
    ans.seconds = time.perf_counter() - t0
    return ans
