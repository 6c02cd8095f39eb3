"""One run of a method on an instance: the method resolved once, run in a child under limits,
verified and polished.

:func:`resolve_method` is where a method's options are checked (the command line and the suite
reader call it): the runner, the formulation and every option, with their defaults, become a
frozen :class:`ResolvedMethod`. :func:`run` takes that object and checks nothing again: it
hands the request to the runner's child process (:func:`bendbench.runners.run.run_in_child`)
and the answer to :func:`bendbench.harness.verify.verify_and_polish`.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from bendbench.algorithms.polish import DEFAULT_POLISH
from bendbench.ground.errors import FormatError
from bendbench.ground.instance import Instance
from bendbench.ground.options import Options, parse_words, resolve
from bendbench.ground.solution import read_solution
from bendbench.harness.provenance import new_run_id
from bendbench.harness.records import (
    RecordFile,
    cell_key,
    keep_instance,
    key_digest,
    make_record,
    method_label,
    results_root,
    run_record,
)
from bendbench.harness.verify import RunOutcome, bound_meaning, verify_and_polish
from bendbench.models.common import Formulation, get_formulation, resolve_options
from bendbench.runners.base import Ask, RawResult, Refusal, Runner, SolveRequest, Status
from bendbench.runners.run import get_runner, run_in_child

Point = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]


@dataclass(frozen=True)
class ResolvedMethod:
    """A method with everything checked: the runner's name, the formulation's (None for a
    baseline), the formulation's options and the runner's own, defaults filled in."""

    solver: str
    formulation: str | None
    options: Options = field(default_factory=Options)
    solver_options: Options = field(default_factory=Options)

    @property
    def merged(self) -> dict[str, Any]:
        """Both sets of options in one dict (what records store as ``options``)."""
        return {**self.options, **self.solver_options}


def given_options(solver: str, flags: Mapping[str, Any], words: Sequence[str],
                  formulation: str | None = None) -> dict[str, Any]:
    """The options a command line gives a method: the formulation's flags (``--mccormick``
    ...; None: not given) and ``KEY=VALUE`` words (``--option``) for the runner's own options
    or, with ``formulation``, the formulation's (as miqp_gauge's numeric ``upper_bound``, which
    has no flag), each word parsed by its option's declared domain (the runner's first where
    both declare a key). Words when neither declares options, an unknown key, a value outside
    its domain, or a word repeating a flag's option are a FormatError naming ``--option``."""
    out = {k: v for k, v in flags.items() if v is not None}
    if words:
        runner = get_runner(solver)
        spec = dict(get_formulation(formulation).options) if formulation else {}
        spec.update(runner.options)
        owner = f"solver {solver}" + (f" with formulation {formulation}" if formulation else "")
        if not spec:
            raise FormatError(f"{owner} has no options of its own (a formulation's options "
                              "come with --formulation)", "--option")
        parsed = parse_words(spec, list(words), owner)
        again = sorted(set(parsed) & set(out))
        if again:
            raise FormatError(f"{', '.join(again)} given twice (by its flag and by --option)",
                              "--option")
        out.update(parsed)
    return out


def resolve_method(solver: str, formulation: str | None,
                   options: Mapping[str, Any] | None = None) -> ResolvedMethod:
    """Check a method and resolve its options (the formulation's and the runner's own, told
    apart by the runner's declaration). An unknown solver or formulation, a formulation of a
    class the solver does not take, a baseline given a formulation, or a bad option raise
    FormatError naming the flag."""
    runner = get_runner(solver)
    given = dict(options or {})
    _refuse(runner.can_run(Ask(formulation)))
    if runner.is_baseline:
        own = resolve(runner.options, given, f"baseline {solver}")
        return ResolvedMethod(solver, None, Options(), own)
    f = get_formulation(str(formulation))
    own = resolve(runner.options, {k: v for k, v in given.items() if k in runner.options},
                  f"solver {solver}")
    opts = resolve_options(f, {k: v for k, v in given.items() if k not in runner.options})
    _refuse(runner.can_run(Ask(f.name, {**opts, **own})))
    return ResolvedMethod(solver, f.name, opts, own)


def _refuse(why: Refusal | None) -> None:
    """A refusal of the method as a FormatError naming what it is about."""
    if why is not None:
        raise FormatError(why.reason, why.about)


def run(inst: Instance, method: ResolvedMethod, time_limit: float = 60.0, threads: int = 1,
        start: Point | None = None, grace: float | None = None,
        polish_method: str = DEFAULT_POLISH) -> RunOutcome:
    """Run ``method`` on ``inst`` under limits (a child process), verify and polish.

    A start given to a runner that takes none, or a fixed-jump formulation without one, is a
    FormatError naming ``--start``. An unavailable solver gives a ``skipped`` record with its
    reason.
    """
    runner = get_runner(method.solver)
    f = get_formulation(method.formulation) if method.formulation else None
    # the method was resolved (resolve_method): the start and this machine are left to ask
    why = runner.can_run(Ask(method.formulation, start=start is not None, here=True,
                             method=False))
    if why is not None and why.skips:
        return RunOutcome(run_record(inst, solver=runner.name, formulation=method.formulation,
                                     options=method.merged, status=Status.SKIPPED.value,
                                     solver_kind=runner.kind_for(f).value, message=why.reason),
                          None)
    _refuse(why)
    req = SolveRequest(inst, method.formulation, method.options, float(time_limit), threads,
                       start, solver_options=method.solver_options)
    raw, wall = run_in_child(runner, req, grace)
    kind = runner.kind_for(f)
    if kind is not runner.kind:
        local_only(runner, f, raw)
    return verify_and_polish(inst, raw, solver=runner.name, kind=kind.value, f=f,
                             options=method.merged,
                             bound_of=bound_meaning(runner, f, method.options),
                             time_limit=float(time_limit), threads=threads, wall=wall,
                             polish_method=polish_method)


def run_method(inst: Instance, solver: str, formulation: str | None = None,
               options: Mapping[str, Any] | None = None, time_limit: float = 60.0,
               threads: int = 1, start: Point | None = None, grace: float | None = None,
               polish_method: str = DEFAULT_POLISH) -> RunOutcome:
    """:func:`run` for Python callers: the method given by names, resolved here (the boundary
    for them, as the command line and the suite reader are for theirs)."""
    return run(inst, resolve_method(solver, formulation, options), time_limit, threads, start,
               grace, polish_method)


def local_only(runner: Runner, f: Formulation | None, raw: RawResult) -> None:
    """Read ``raw`` as a heuristic's answer: an exact runner outside the classes it proves
    global optima on (``Runner.exact_on``) claims only a local optimum, so ``optimal`` becomes
    ``feasible`` and its bound is dropped, both said in the message."""
    said = []
    if raw.status is Status.OPTIMAL:
        raw.status = Status.FEASIBLE
        said.append("its optimum is a local one")
    if raw.bound is not None:
        said.append(f"its bound {raw.bound:.6g} is not a global one")
        raw.bound = None
    if said and f is not None:
        raw.message = (f"{raw.message}; {runner.name} is exact only on "
                       f"{', '.join(sorted(c.value for c in runner.exact_on or ()))}, not on "
                       f"{f.model_class.value}: {' and '.join(said)}").lstrip("; ")


def check_start(method: ResolvedMethod, given: bool) -> None:
    """A start given to a runner that takes none, or none given to a formulation that keeps a
    start's jumps fixed, is a FormatError naming ``--start`` and the runner."""
    _refuse(get_runner(method.solver).can_run(Ask(method.formulation, start=given,
                                                  method=False)))


def solve_and_record(inst: Instance, method: ResolvedMethod, given: Mapping[str, Any], *,
                     time_limit: float, output: str, threads: int = 1,
                     start: str | None = None, polish_method: str = DEFAULT_POLISH,
                     record: str | None = None, source: str = "",
                     command: str | None = None) -> RunOutcome:
    """``bendbench solve``: the start made (:func:`start_point`), the method run
    (:func:`run`), the polished solution written to ``output``, and with ``record`` the record
    appended to that file (suite ``solve``, a run id of its own, the cell key a bench run
    would give it), so that ``bendbench report --records FILE`` tabulates it.

    Args:
        inst: the instance.
        method: the resolved method.
        given: the options as given (what the cell key and the method label show).
        time_limit: seconds.
        output: the solution file.
        threads: solver threads.
        start: a solution file or a baseline's name.
        polish_method: the polish QP's method.
        record: a record file to append to.
        source: where the instance came from (its file).
        command: the command line.
    """
    check_start(method, start is not None)
    pt = start_point(inst, start, time_limit) if start else None
    out = run(inst, method, time_limit, threads, pt, polish_method=polish_method)
    if out.solution is not None:
        out.solution.write(output, inst)
    if record:
        record_run(record, out, inst, method, given, time_limit, "solve", source, command)
    return out


def record_run(path: str | Path, out: RunOutcome, inst: Instance, method: ResolvedMethod,
               given: Mapping[str, Any], time_limit: float, suite: str, source: str = "",
               command: str | None = None) -> dict[str, Any]:
    """Append the record of a run made outside a bench (``solve --record``, the benchmarks'
    scripts) to the record file ``path``: suite ``suite``, a run id of its own, the cell key a
    bench cell of that method and limit would have. In a results folder (``path`` inside a
    ``records/`` folder) the verified point is kept as a bench keeps its cells':
    ``ROOT/solutions/RUNID/DIGEST.json``, named by the record's ``solution_file``, and the
    instance under ``ROOT/instances/`` (what best.json re-scores the point on). Returns the
    record."""
    path = Path(path)
    cell = cell_key(inst.name, method.solver, method.formulation, given, time_limit)
    run_id = new_run_id(f"{suite}-")
    root = results_root(path)
    extra: dict[str, Any] = {"command": command} if command else {}
    if out.solution is not None and path.parent.name == "records":
        sol = root / "solutions" / run_id / f"{key_digest(cell)}.json"
        out.solution.write(sol, inst)
        keep_instance(root, inst)
        extra["solution_file"] = os.path.relpath(sol, root)
    rec = make_record(out.record, cell=cell, run_id=run_id, suite=suite,
                      method=method_label(method.solver, method.formulation, given),
                      instance=inst.name, source=source, time_limit=time_limit, inst=inst,
                      **extra)
    RecordFile(path).append(rec)
    return rec


def start_point(inst: Instance, spec: str, time_limit: float) -> Point:
    """The start ``spec`` names: a solution file of ``inst``, or the name of a baseline run
    here (within ``time_limit``) for its verified, polished field. Anything else is a
    FormatError naming ``--start``."""
    if Path(spec).exists():
        sol = read_solution(spec, inst)
    else:
        try:
            base = get_runner(spec)
        except FormatError:
            base = None
        if base is None or not base.is_baseline:
            raise FormatError(f"{spec!r} is neither a solution file nor a baseline", "--start")
        sol = run(inst, resolve_method(spec, None), time_limit).solution
        if sol is None:
            raise FormatError(f"baseline {spec} found no start", "--start")
    return sol.alpha, sol.beta, sol.p_right, sol.p_up
