"""``bendbench bound``: the project's own proven lower bound on min E_angle.

Three bounds, each a proof of min E_angle >= L:

- the fold bound (:mod:`bendbench.algorithms.foldbound`): with tau = fold(alpha + beta)
  (tau / sqrt(2) is 1-Lipschitz on the band of crosses), every edge term is at least
  (tau_i - tau_j)^2 and every stroke term w (tau - fold(theta))^2, so the minimum of that
  Laplacian system bounds min E_angle (one sparse solve; method ``fold`` stops there);
- the block bound (:mod:`bendbench.algorithms.decompose`): the grid cut into size x size
  blocks, each block's subproblem solved by an exact solver (:mod:`bendbench.runners.blocks`),
  the proven block bounds summed (:math:`L(\\mu) \\le \\min E_{angle}` for every multiplier
  :math:`\\mu`); the plain bound has mu = 0, each block's residuals capped by an upper bound of
  its own minimum (the reference point's share, mapped into the block);
- the two combined (:func:`bendbench.algorithms.foldbound.split_bound`): each block's terms
  shared between the fold and its exact block bound.

Method ``lift`` gives the larger of the fold bound and the least over the classes of face
indices (:mod:`~bendbench.algorithms.faceindex`: R_0 for no singular face, a lifted search
for one or a pair, cheap bounds for the rest); a leaf below the reference becomes it.
Method ``lift-blocks`` runs it on each block of ``--block`` as an instance of its own.

Method ``blocks`` (the default) gives the largest of the three; method ``lagrange`` then
raises the block bound by supergradient steps on mu (Polyak's step towards the reference's
E_angle, from the best mu met; a step that does not raise L halves the next one). Each round
of block solves is a set of independent tasks of a scheduler
(:mod:`bendbench.harness.schedulers`: here, ``jobs`` at a time, or on a Dask cluster), each in
a child process killed at its limit plus grace; a block whose solver gives no bound counts
with the trivial bound of its signs.

A run's record (suite ``bounds``, solver ``bound``, kind ``bound``) holds the reference point
(verified and polished like any solver's) with the bound on "min E_angle" and how it was made:
the plain bound, every iteration's L with its time, the blocks' statuses. Records go to
``OUT/records/bounds-RUNID.jsonl`` and their bounds into ``OUT/best.json``.
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from bendbench.algorithms.decompose import (
    Block,
    Decomposition,
    Point,
    block_shape,
    build_block,
    decompose,
    from_block,
    tile_blocks,
    to_block,
)
from bendbench.algorithms.descent import alternate, corner_start
from bendbench.algorithms.faceindex import lift_bound
from bendbench.algorithms.foldbound import fold_bound, split_bound
from bendbench.algorithms.liftblocks import lift_blocks
from bendbench.ground.energy import energy
from bendbench.ground.errors import FormatError
from bendbench.ground.instance import Instance
from bendbench.ground.names import is_plain
from bendbench.ground.solution import Solution, read_solution
from bendbench.ground.subproblem import SubPoint, lower_bound_trivial, sub_energy
from bendbench.harness.best import update_best
from bendbench.harness.gaps import CERTIFY_GAP, relative_gap
from bendbench.harness.identity import Digests
from bendbench.harness.lagrange import lagrange
from bendbench.harness.records import (
    RecordFile,
    cell_key,
    keep_instance,
    key_digest,
    make_record,
    record_files,
)
from bendbench.harness.records import read_records as read_record_file
from bendbench.harness.schedulers import Call, Scheduler
from bendbench.harness.verify import verify_and_polish
from bendbench.runners.base import RawResult, Status
from bendbench.runners.blocks import SOLVERS, BlockAnswer, choose

METHODS = ("fold", "blocks", "lagrange", "lift", "lift-blocks")
SOLVER, KIND, SUITE = "bound", "bound", "bounds"


@dataclass(frozen=True)
class BoundOptions:
    """How a bound is made (every field checked by :meth:`check`).

    Attributes:
        block: the blocks' side B in pixels, or "WxH" for blocks W wide and H high (a block at
            least the grid: one block, the exact problem).
        method: ``fold`` (the fold bound alone), ``blocks`` (and the plain block bound, and
            both combined), ``lagrange`` (then supergradient steps on the multipliers) or
            ``lift`` (the fold bound and min(B_sing, R_0)).
        block_solver: ``auto`` (CPLEX where the block fits its edition, else SCIP), ``cplex``,
            ``scip``.
        block_time: seconds per block solve (None: the time limit for a single block, 60 s
            otherwise).
        iterations: supergradient steps at most (``lagrange``).
        step: Polyak's factor theta of mu += theta (U - L) / |g|^2 g, from the best multipliers
            met (L their bound, g its supergradient); a step that does not raise L is not
            taken and halves theta.
        time_limit: seconds for the whole bound (blocks stop being started after it).
        target_ratio: ``lift`` only: the bound sought as a share of the reference point's
            E_angle (:func:`~bendbench.algorithms.faceindex.lift_bound`'s ``goal``); None: as
            high as the searches reach. A record keeps it only when given.
        jobs: ``lift`` only: processes for R_0 and the singular classes at once (``lift_bound``'s
            ``jobs``); a record keeps it only when above 1.
        coarse: ``lift`` only: R_0 bounded through the coarse grids of this stride (``lift_bound``'s
            ``coarse``, :mod:`bendbench.algorithms.coarsen`); 1: R_0's own search. A record
            keeps it only when above 1.
        coarse_classes: ``lift`` only: the singular classes bounded through the coarse grids
            of this stride before their own searches (``lift_bound``'s ``coarse_classes``);
            1: their own searches alone. A record keeps it only when above 1.
    """

    block: int | str = 8
    method: str = "blocks"
    block_solver: str = "auto"
    block_time: float | None = None
    iterations: int = 30
    step: float = 0.1
    time_limit: float = 3600.0
    target_ratio: float | None = None
    jobs: int = 1
    coarse: int = 1
    coarse_classes: int = 1

    def check(self) -> BoundOptions:
        """Self, or a FormatError naming the flag whose value is out of its domain."""
        self.shape()
        if self.method not in METHODS:
            raise FormatError(f"must be one of {', '.join(METHODS)}", "--method")
        if self.block_solver not in SOLVERS:
            raise FormatError(f"must be one of {', '.join(SOLVERS)}", "--block-solver")
        for flag, v in (("--block-time", self.block_time), ("--time-limit", self.time_limit)):
            if v is not None and not (math.isfinite(v) and 0 < v <= 7 * 86400):
                raise FormatError(f"must be in (0, 604800] seconds, got {v!r}", flag)
        if not isinstance(self.iterations, int) or not 0 <= self.iterations <= 100000:
            raise FormatError(f"must be an integer in [0, 100000], got {self.iterations!r}",
                              "--iterations")
        if not (math.isfinite(self.step) and 0 < self.step <= 2):
            raise FormatError(f"must be in (0, 2], got {self.step!r}", "--step")
        r = self.target_ratio
        if r is not None and not (self.method == "lift" and math.isfinite(r) and 0 < r <= 1):
            raise FormatError("goes with --method lift" if self.method != "lift" else
                              f"must be in (0, 1], got {r!r}", "--target-ratio")
        if not (isinstance(self.jobs, int) and 1 <= self.jobs <= 1024):
            raise FormatError(f"must be an integer in [1, 1024], got {self.jobs!r}", "--jobs")
        if not (isinstance(self.coarse, int) and 1 <= self.coarse <= 8) \
                or self.coarse > 1 and self.method != "lift":
            raise FormatError("goes with --method lift" if self.method != "lift" else
                              f"must be an integer in [1, 8], got {self.coarse!r}", "--coarse")
        if not (isinstance(self.coarse_classes, int) and 1 <= self.coarse_classes <= 8) \
                or self.coarse_classes > 1 and self.method != "lift":
            raise FormatError("goes with --method lift" if self.method != "lift" else
                              f"must be an integer in [1, 8], got {self.coarse_classes!r}",
                              "--coarse-classes")
        return self

    def shape(self) -> tuple[int, int]:
        """(w, h): the blocks' width and height in pixels (``block`` B: B x B; "WxH": W wide,
        H high); a FormatError for anything else."""
        shape = block_shape(self.block)
        if shape is None:
            raise FormatError(f"must be a side B >= 1 or WxH, got {self.block!r}", "--block")
        return shape

    @property
    def label(self) -> str:
        """The blocks' size as the method name spells it: B for B x B blocks, else WxH."""
        w, h = self.shape()
        return str(w) if w == h else f"{w}x{h}"

    def as_dict(self) -> dict[str, Any]:
        """The options as a record stores them (``target_ratio`` only when given, ``jobs`` and
        ``coarse`` and ``coarse_classes`` above 1)."""
        return {k: v for k, v in asdict(self).items()
                if not (k == "target_ratio" and v is None
                        or k in ("jobs", "coarse", "coarse_classes") and v == 1)}


@dataclass
class BoundRun:
    """One bound: the best L met and how.

    Attributes:
        bound: the best bound: the fold bound, the best L (sum of block bounds) over the
            iterations, or the two combined, whichever is largest.
        fold: the fold bound.
        plain: the plain block bound (iteration 0, mu = 0; None for method ``fold``).
        history: (seconds since the start, L) of every iteration.
        blocks: how many blocks; statuses: block statuses (optimal, stopped, failed) of the
            iteration that gave the bound; solvers: block solvers used, with counts.
        reference, reference_energy: the point the charts and the caps come from, its E_angle.
        seconds: wall time.
    """

    bound: float
    fold: float
    plain: float | None
    history: list[tuple[float, float]]
    blocks: int
    statuses: dict[str, int]
    solvers: dict[str, int]
    reference: Point
    reference_energy: float
    seconds: float
    extra: dict[str, Any] = field(default_factory=dict)


def reference_point(inst: Instance, start: Point | None = None,
                    deadline: float | None = None) -> tuple[Point, float]:
    """The best of the corner start and ``start`` (if given), each after alternating descent
    (:mod:`bendbench.algorithms.descent`): the point whose energy caps the blocks and whose
    field centres the charts; with its E_angle."""
    cands = [corner_start(inst)] + ([start] if start is not None else [])
    best: tuple[Point, float] | None = None
    for c in cands:
        pt, e, _ = alternate(inst, c, deadline=deadline)
        e = energy(inst, *pt).E_angle
        if best is None or e < best[1]:
            best = (pt, e)
    assert best is not None
    return best


def _solve_all(sched: Scheduler, dec: Decomposition, blocks: dict[int, Block],
               starts: dict[int, SubPoint | None], solver: str, limit: float
               ) -> dict[int, BlockAnswer]:
    """Every block's answer, the solves handed to ``sched`` as calls."""
    keys = sorted(blocks)
    calls = [Call("bendbench.runners.blocks", "solve_in_child",
                  (blocks[k].sub, choose(blocks[k].sub, solver), limit, 1, starts.get(k)),
                  f"bound-{dec.inst.name}-{k}-{time.monotonic_ns()}") for k in keys]
    out: dict[int, BlockAnswer] = {}
    for idx, value, why in sched.map(calls):
        k = keys[idx]
        if value is None:
            value = BlockAnswer("failed", lower_bound_trivial(blocks[k].sub), None, None, None,
                                solver, 0.0, why)
        out[k] = value
    return out


#: The most free pixels a bound is computed on: the fold bound's systems take about 2 KB a
#: pixel (a 512x512 grid peaked at 0.48 GB), so memory stays below 1 GiB; the largest sketch
#: of the library has 134,593.
MAX_BOUND_PIXELS = 3 * 2**17


def bound(inst: Instance, opts: BoundOptions, sched: Scheduler, start: Point | None = None,
          progress: Callable[[str], None] | None = None) -> BoundRun:
    """The decomposition bound of ``inst`` (module doc) with ``opts``, its block solves run by
    ``sched``; ``start`` joins the reference candidates; ``progress`` gets a line per
    iteration."""
    opts.check()
    if inst.n_free > MAX_BOUND_PIXELS:  # sized before anything is built for it
        raise FormatError(f"{inst.name} has {inst.n_free} free pixels, more than the "
                          f"{MAX_BOUND_PIXELS} a bound is computed on (the fold bound's "
                          "systems take about 2 KB a pixel)", "instance")
    t0 = time.monotonic()
    deadline = t0 + opts.time_limit
    ref, U = reference_point(inst, start, deadline=t0 + 0.1 * opts.time_limit)
    fb = fold_bound(inst).bound
    if progress:
        progress(f"{inst.name}: fold bound {fb:.6g} against E_angle {U:.6g}")
    if opts.method == "fold":
        return BoundRun(fb, fb, None, [(time.monotonic() - t0, fb)], 0, {}, {}, ref, U,
                        time.monotonic() - t0)
    if opts.method == "lift":
        return _lift(inst, ref, U, fb, t0, deadline, progress, opts)
    if opts.method == "lift-blocks":
        return _lift_blocks(inst, opts, ref, U, fb, t0, deadline)
    blk = tile_blocks(inst, opts.shape())
    dec = decompose(inst, blk, ref)
    K = dec.n_blocks
    block_time = opts.block_time or (opts.time_limit if K == 1 else 60.0)
    blocks, mapped = _capped_blocks(dec, ref)

    def remaining() -> float:
        return deadline - time.monotonic()

    def iteration(bl: dict[int, Block], starts: dict[int, SubPoint | None]
                  ) -> tuple[float, dict[int, BlockAnswer]]:
        ans = _solve_all(sched, dec, bl, starts, opts.block_solver,
                         max(1.0, min(block_time, remaining())))
        return float(sum(a.bound for a in ans.values())), ans

    L0, ans = iteration(blocks, dict(mapped))
    history = [(time.monotonic() - t0, L0)]
    split = split_bound(inst, blk, np.array([ans[k].bound for k in range(K)]))
    if progress:
        progress(f"{inst.name}: plain block bound {L0:.6g}, fold and blocks combined "
                 f"{split.bound:.6g}")
    if K == 1 and ans[0].point is not None:  # the exact problem: its incumbent is a point
        cand = from_block(dec, blocks[0], ans[0].point)
        e = energy(inst, *cand).E_angle
        if e < U:
            ref, U = cand, e
    best, best_ans = L0, ans
    if progress:
        progress(f"{inst.name}: plain bound {L0:.6g} ({K} blocks) against E_angle {U:.6g}")
    if opts.method == "lagrange" and K > 1:
        best, best_ans = lagrange(inst.name, dec, ans, ref, U, L0, opts.iterations, opts.step,
                                  iteration, remaining,
                                  lambda L: history.append((time.monotonic() - t0, L)),
                                  progress)
    statuses: dict[str, int] = {}
    solvers: dict[str, int] = {}
    for a in best_ans.values():
        statuses[a.status] = statuses.get(a.status, 0) + 1
        solvers[a.solver] = solvers.get(a.solver, 0) + 1
    # the evidence a store checks again (harness/proofs): each block's bound and status of
    # the plain iteration and of the best, and the split's shares (F at them is recomputed)
    evidence = {"plain_block_bounds": [float(ans[k].bound) for k in range(K)],
                "block_bounds": [float(best_ans[k].bound) for k in range(K)],
                "block_status_list": [best_ans[k].status for k in range(K)],
                "block_margins": [best_ans[k].margin for k in range(K)],
                "split_lambda": [float(x) for x in split.lam]}
    return BoundRun(max(best, fb, split.bound), fb, L0, history, K, statuses, solvers, ref, U,
                    time.monotonic() - t0, {"split_bound": split.bound,
                                            "split_fold_share": float(split.lam.mean()),
                                            **evidence})


def _lift(inst: Instance, ref: Point, U: float, fb: float, t0: float, deadline: float,
          progress: Callable[[str], None] | None, opts: BoundOptions) -> BoundRun:
    """Method ``lift`` (module doc): :func:`~bendbench.algorithms.faceindex.lift_bound`
    until ``deadline`` against the reference's E_angle U (seeking ``opts.target_ratio`` U
    where given) on ``opts.jobs`` processes, R_0 through coarse grids of stride
    ``opts.coarse`` (above 1) from the reference ``ref`` (the singular classes through those
    of stride ``opts.coarse_classes``, above 1), and the larger of it and the fold."""
    ratio = opts.target_ratio
    out = lift_bound(inst, U, fb, max(1.0, deadline - time.monotonic()),
                     goal=math.inf if ratio is None else ratio * U, jobs=opts.jobs,
                     coarse=opts.coarse, ref=ref, coarse_classes=opts.coarse_classes)
    if out.point is not None and (e := energy(inst, *out.point).E_angle) < U:
        ref, U = out.point, e
    bound = max(fb, out.bound)
    if progress:
        progress(f"{inst.name}: lift {out.bound:.6g}, bound {bound:.6g} against E_angle {U:.6g}")
    return BoundRun(bound, fb, None, [(time.monotonic() - t0, bound)], 0, {}, {}, ref, U,
                    time.monotonic() - t0, out.figures)


def _lift_blocks(inst: Instance, opts: BoundOptions, ref: Point, U: float, fb: float,
                 t0: float, deadline: float) -> BoundRun:
    """Method ``lift-blocks``: :func:`~bendbench.algorithms.liftblocks.lift_blocks` on the
    blocks of ``--block``, with the blocks' evidence a store checks (each block's bound, its
    status: optimal where it reached the reference's share, the split's shares)."""
    lb = lift_blocks(inst, opts.shape(), ref, max(1.0, deadline - time.monotonic()))
    K = int(lb.bounds.size)
    bounds = [float(v) for v in lb.bounds]
    status = ["optimal" if r else "stopped" for r in lb.reached]
    extra = {"plain_block_bounds": bounds, "block_bounds": bounds, "block_status_list": status,
             "block_margins": [0.0] * K, "split_lambda": [float(v) for v in lb.lam],
             "split_bound": lb.split, "lift_blocks": lb.figures}
    statuses = {s: status.count(s) for s in set(status)}
    return BoundRun(max(fb, lb.plain, lb.split), fb, lb.plain,
                    [(time.monotonic() - t0, lb.plain)], K, statuses, {"lift": K}, ref, U,
                    time.monotonic() - t0, extra)


def _capped_blocks(dec: Decomposition, ref: Point
                   ) -> tuple[dict[int, Block], dict[int, SubPoint]]:
    """Each block built with an upper bound of its minimum, the reference's energy on the
    block (its residual caps, :func:`~bendbench.algorithms.decompose.build_block`), and the
    reference mapped into each block (a feasible start)."""
    mapped = {}
    blocks: dict[int, Block] = {}
    for k in range(dec.n_blocks):
        b0 = build_block(dec, k)
        pt = to_block(dec, b0, ref)
        share = sub_energy(b0.sub, pt)
        blocks[k] = build_block(dec, k, upper=share * (1 + 1e-9) + 1e-12)
        mapped[k] = to_block(dec, blocks[k], ref)
    return blocks, mapped


def bound_record(inst: Instance, run: BoundRun, opts: BoundOptions, run_id: str, source: str,
                 command: str | None = None) -> tuple[dict[str, Any], Solution | None]:
    """The record of a bound: the reference point verified and polished as a solver's is,
    the bound on "min E_angle" (status ``optimal`` when it certifies the point), and the
    method's figures; with the polished point (None if it failed verification)."""
    alpha, beta, pr, pu = run.reference
    certified = relative_gap(run.reference_energy, run.bound) <= CERTIFY_GAP
    raw = RawResult(Status.OPTIMAL if certified else Status.FEASIBLE, objective=None,
                    bound=run.bound, alpha=alpha, beta=beta, p_right=pr, p_up=pu,
                    solve_s=run.seconds, message=f"{opts.method} bound: fold {run.fold:.6g}"
                    + (f", blocks of {'x'.join(map(str, opts.shape()))} ({run.blocks})"
                       if run.blocks else ""), solver_version="bendbench")
    out = verify_and_polish(inst, raw, solver=SOLVER, kind=KIND, f=None,
                            options=opts.as_dict(), bound_of="min E_angle",
                            time_limit=opts.time_limit, threads=opts.jobs, wall=run.seconds)
    given = {k: v for k, v in opts.as_dict().items() if k != "time_limit"}
    extra = {"bound_method": {
        "method": opts.method, "block": opts.block, "blocks": run.blocks,
        "fold_bound": run.fold, "plain_bound": run.plain, **run.extra,
        "block_bound": max((v for _, v in run.history), default=None) if run.blocks else None,
        "iterations": len(run.history) - 1,
        "history": [[round(t, 3), v] for t, v in run.history],
        "block_statuses": run.statuses, "block_solvers": run.solvers,
        "reference_E_angle": run.reference_energy}}
    if command:
        extra["command"] = command
    return make_record(out.record, cell=cell_key(inst.name, SOLVER, None, given,
                                                 opts.time_limit),
                       run_id=run_id, suite=SUITE,
                       method=method_name(opts), instance=inst.name,
                       source=source, time_limit=opts.time_limit, inst=inst,
                       **extra), out.solution


def method_name(opts: BoundOptions) -> str:
    """The record's method: ``bound/fold`` and ``bound/lift`` (no blocks; ``-coarse-S`` after
    it with R_0 through coarse grids of stride S, ``-classes-S`` with the singular classes
    through them first), else ``bound/METHOD-B`` (B x B blocks) or ``bound/METHOD-WxH``."""
    if opts.method == "lift" and (opts.coarse > 1 or opts.coarse_classes > 1):
        return "bound/lift" + (f"-coarse-{opts.coarse}" if opts.coarse > 1 else "") + (
            f"-classes-{opts.coarse_classes}" if opts.coarse_classes > 1 else "")
    if opts.method in ("fold", "lift"):
        return f"bound/{opts.method}"
    return f"bound/{opts.method}-{opts.label}"


def done_cells(out_dir: str | Path) -> set[str]:
    """Cell keys of the bound records already in ``OUT/records`` (what ``--resume`` skips)."""
    keys: set[str] = set()
    for p in record_files(out_dir):
        if p.name.startswith(f"{SUITE}-"):
            recs, _ = read_record_file(p)
            keys.update(str(r["cell"]) for r in recs if r.get("status") in ("optimal",
                                                                           "feasible"))
    return keys


def record_bound(out_dir: str | Path, rec: dict[str, Any], run_id: str,
                 solution: Solution | None = None, inst: Instance | None = None) -> Path:
    """Append ``rec`` to ``OUT/records/bounds-RUNID.jsonl`` (its point, when given with its
    instance, written first to ``OUT/solutions/RUNID/DIGEST.json`` and named by the record's
    ``solution_file``, as a bench cell's) and merge it into ``OUT/best.json``; the record
    file."""
    path = Path(out_dir) / "records" / f"{SUITE}-{run_id}.jsonl"
    if solution is not None and inst is not None:
        sol = Path(out_dir) / "solutions" / run_id / f"{key_digest(str(rec['cell']))}.json"
        solution.write(sol, inst)
        rec = {**rec, "solution_file": os.path.relpath(sol, out_dir)}
    RecordFile(path).append(rec)
    digests = Digests([rec], folders=[Path(out_dir)])
    if inst is not None:  # kept by digest: the point is re-scored on it
        keep_instance(out_dir, inst)
        digests.add(inst)
    update_best(Path(out_dir) / "best.json", [rec], file=str(path.relative_to(out_dir)),
                digests=digests)
    return path


def start_from(inst: Instance, path: str | None, folder: str | None = None) -> Point | None:
    """The point of a solution file (``--start``), or of ``FOLDER/NAME.best.json.gz`` (the
    instance's name, when plain, in a folder such as results/best-points) if it is there, or
    None."""
    if path is None and folder is not None and is_plain(inst.name):
        given = Path(folder) / f"{inst.name}.best.json.gz"
        path = str(given) if given.is_file() else None
    if path is None:
        return None
    sol = read_solution(path, inst)
    return sol.alpha, sol.beta, sol.p_right, sol.p_up
