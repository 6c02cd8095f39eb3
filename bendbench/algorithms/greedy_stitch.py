"""BendFields' greedy family (modes ``faithful``, ``window``, ``cascade``): the system holds only
the stitched edges' terms (:class:`StitchSystem`), and after each round its relaxed solution is
updated exactly over the touched parts, on a window, or by BendFields' cascade. The rounds are
the core's (:class:`bendbench.algorithms.rounding.Rounds`).
"""

from __future__ import annotations

import math
import time

import numpy as np
import scipy.sparse as sp
from scipy import ndimage
from scipy.sparse.csgraph import connected_components

from bendbench.algorithms.linsolve import FaceFactor
from bendbench.algorithms.polish import (
    COARSE_MIN_PIXELS,
    Quadratic,
    box_bounds,
    coarse_space,
    edge_lists,
    gpcg,
)
from bendbench.algorithms.rounding import (
    GREEDY_LOCAL_CG,
    GREEDY_RADIUS,
    HALF_PI,
    STITCH_BUDGET,
    Rounds,
    label_decided,
    region_labels,
    stroke_and_beta_rows,
)
from bendbench.ground.energy import sign_of_parity
from bendbench.ground.gauge import grid
from bendbench.ground.instance import Instance

# ---- the faithful mode: BendFields' HarmonicCrossField::smoothWithIterativeGreedy -------------
#: The updates of :func:`stitch_greedy` (BendFields' system).
STITCH_UPDATES = ("window", "faithful", "cascade")
#: BendFields' residual threshold of its local Gauss-Seidel (in units of the system A x = b,
#: A the Hessian of E_angle) and its cap on Gauss-Seidel updates per round.
GS_THRESHOLD, GS_MAX_UPDATES = 0.1, 25
#: BendFields' conjugate gradients: relative residual 1e-3 within 1000 iterations (here the
#: box-constrained GPCG with that tolerance and as many CG iterations at most).
CG_RTOL, CG_ITER = 1e-3, 1000
#: The exact solves (the first, the last, and the cascade's last resort): GPCG to a projected
#: gradient of 1e-8, as the polish.
EXACT_TOL, EXACT_MAX_ITER = 1e-8, 10000
#: How the exact solves are computed (:func:`exact_solve`).
EXACT_METHODS = ("reuse", "fresh")


class StitchSystem:
    """E_angle's quadratic over x = (alpha, beta) with only the decided edges' terms (BendFields'
    system: an undecided edge is out of it until it is stitched), kept as
    f(x) = x'Qx - 2c'x + d on the box; BendFields' A x = b is 2Q x = 2c.

    Q holds every edge's alpha and beta entries in its sparsity pattern (zero until the edge is
    decided), so deciding edges is a vectorised write into ``Q.data``.
    """

    def __init__(self, inst: Instance, i: np.ndarray, j: np.ndarray) -> None:
        n = inst.n_free
        self.n, self.i, self.j = n, i, j
        A_rest, b_rest = stroke_and_beta_rows(inst)
        q_rest = (A_rest.T @ A_rest).tocoo()
        ai, aj, bi, bj = i, j, n + i, n + j
        rows = np.concatenate([ai, aj, ai, aj, bi, bj, bi, bj])
        cols = np.concatenate([ai, aj, aj, ai, bi, bj, bj, bi])
        N = 2 * n
        Q = sp.coo_matrix((np.concatenate([np.zeros(rows.size), q_rest.data]),
                           (np.concatenate([rows, q_rest.row]),
                            np.concatenate([cols, q_rest.col]))), shape=(N, N)).tocsr()
        Q.sum_duplicates()
        Q.sort_indices()
        self.Q = Q
        keys = np.repeat(np.arange(N, dtype=np.int64), np.diff(Q.indptr)) * N + Q.indices
        self._pos = {name: np.searchsorted(keys, r.astype(np.int64) * N + c).astype(
            Q.indices.dtype) for name, r, c in (
            ("aii", ai, ai), ("ajj", aj, aj), ("aij", ai, aj), ("aji", aj, ai),
            ("bii", bi, bi), ("bjj", bj, bj), ("bij", bi, bj), ("bji", bj, bi))}
        self.c = np.asarray(A_rest.T @ b_rest, dtype=float)
        self.d = float(b_rest @ b_rest)
        self.lo, self.hi = box_bounds(inst)
        self.p = np.zeros(i.size, dtype=np.int64)  # the decided jumps (0 while undecided)
        # the exact solves' factor of the last pixels solved (:func:`exact_solve`)
        self.face: FaceFactor | None = None
        self.face_key: bytes | None = None

    def decide(self, edges: np.ndarray, p: np.ndarray) -> None:
        """Add the terms 2[(alpha_i - alpha_j + pi/2 p)^2 + ((-1)^p beta_i - beta_j)^2] of
        ``edges`` (indices) with integer jumps ``p`` (same length)."""
        s = sign_of_parity(p).astype(float)
        data = self.Q.data
        for name, v in (("aii", 2.0), ("ajj", 2.0), ("aij", -2.0), ("aji", -2.0),
                        ("bii", 2.0), ("bjj", 2.0)):
            np.add.at(data, self._pos[name][edges], v)
        np.add.at(data, self._pos["bij"][edges], -2.0 * s)
        np.add.at(data, self._pos["bji"][edges], -2.0 * s)
        k = HALF_PI * np.asarray(p, dtype=float)
        np.add.at(self.c, self.i[edges], -2.0 * k)
        np.add.at(self.c, self.j[edges], 2.0 * k)
        self.d += float(2.0 * (k @ k))
        self.p[edges] = p

    def quadratic(self) -> Quadratic:
        """The box QP as it stands (shares Q and c)."""
        return Quadratic(self.Q, self.c, self.d, self.lo, self.hi)

    def residual(self, x: np.ndarray) -> np.ndarray:
        """BendFields' A x - b = 2 (Q x - c), shape (2|I|,)."""
        return 2.0 * (self.Q @ x - self.c)


def _coarse(inst: Instance, system: StitchSystem) -> sp.csr_matrix | None:
    """The polish's two-level coarse space for the system's jumps (undecided ones as 0), from
    COARSE_MIN_PIXELS free pixels (None below)."""
    if inst.n_free < COARSE_MIN_PIXELS:
        return None
    _, _, pr, pu = grid(inst, np.zeros(inst.n_free), np.zeros(inst.n_free), system.p)
    return coarse_space(inst, pr, pu)


class Parts:
    """The connected parts of the free pixels under the stitched edges: the blocks of the
    system, whose box QP separates over them (the box is per variable, and only stitched
    edges couple pixels)."""

    def __init__(self, n: int, i: np.ndarray, j: np.ndarray, stitched: np.ndarray) -> None:
        g = sp.coo_matrix((np.ones(int(stitched.sum())), (i[stitched], j[stitched])),
                          shape=(n, n))
        self.count, self.label = connected_components(g, directed=False)

    def merge(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Join the parts of the pixel pairs (a_k, b_k) (the ends of edges just stitched);
        return the boolean mask (n,) of the pixels of every part they touch (the only
        pixels whose optimum can move)."""
        la, lb = self.label[a], self.label[b]
        g = sp.coo_matrix((np.ones(la.size), (la, lb)), shape=(self.count, self.count))
        self.count, new = connected_components(g, directed=False)
        self.label = new[self.label]
        hit = np.zeros(self.count, dtype=bool)
        hit[new[la]] = True
        return hit[self.label]


def exact_solve(inst: Instance, system: StitchSystem, x: np.ndarray,
                pixels: np.ndarray | None = None, method: str = "reuse") -> np.ndarray:
    """The box QP solved to a projected gradient of EXACT_TOL. With ``pixels`` (a boolean mask
    (n,), a union of parts of :class:`Parts`), only their alpha and beta move: the QP separates
    over the parts, so this is the whole QP's solve when the other parts were solved already.

    Both ``method`` s (EXACT_METHODS) run GPCG with a direct solve per face
    (:func:`~bendbench.algorithms.polish.gpcg`'s ``direct_max``, a
    :class:`~bendbench.algorithms.linsolve.FaceFactor`). ``"reuse"`` keeps the factor's
    symbolic analysis on the system while the same pixels are solved again (a round whose
    stitched edges all lie inside parts already joined changes the values, not the pattern:
    the system's pattern holds every edge); ``"fresh"`` analyses every solve anew (the path
    before; same points)."""
    if method not in EXACT_METHODS:
        raise ValueError(f"exact solve method must be one of {EXACT_METHODS}, got {method!r}")
    if pixels is None:
        idx = np.arange(x.size)
        q = system.Q  # canonical (sorted, summed) already: no copy of the whole system
    else:
        pix = np.flatnonzero(pixels)
        idx = np.concatenate([pix, system.n + pix])
        q = system.Q[idx][:, idx].tocsr()
        q.sort_indices()
    f = Quadratic(q, system.c[idx], 0.0, system.lo[idx], system.hi[idx])
    out = x.copy()
    key = idx.tobytes()
    if method == "reuse" and system.face is not None and system.face_key == key:
        face = system.face  # the same pixels: the same pattern (set_values checks it)
        face.set_values(q)
    else:
        # drop the last factor before making the next: two alive at once was the peak memory
        system.face = system.face_key = None
        face = FaceFactor(q)
        if method == "reuse":
            system.face, system.face_key = face, key
    out[idx], _, _ = gpcg(f, x[idx], EXACT_TOL, EXACT_MAX_ITER, direct_max=idx.size, face=face)
    return out


def local_gauss_seidel(system: StitchSystem, x: np.ndarray, queue: list[int]
                       ) -> np.ndarray | None:
    """BendFields' ``localGaussSeidel``, inside the box: up to GS_MAX_UPDATES variables are
    taken from the front of ``queue``; one whose residual r_k = b_k - (A x)_k exceeds
    GS_THRESHOLD moves to clip(x_k + r_k / A_kk) (exact coordinate descent of the box QP) and
    puts its neighbours in the system at the front of the queue, once each. Returns the
    updated x if the queue ran empty (converged), None otherwise (x untouched)."""
    Q, c = system.Q, system.c
    lo, hi = system.lo, system.hi
    xa = x.copy()
    seen = set(queue)
    queue = list(queue)
    updates = 0
    while queue and updates < GS_MAX_UPDATES:
        updates += 1
        k = queue.pop(0)
        a, b = Q.indptr[k], Q.indptr[k + 1]
        cols, vals = Q.indices[a:b], Q.data[a:b]
        r = 2.0 * (c[k] - float(vals @ xa[cols]))
        if abs(r) > GS_THRESHOLD:
            diag = 2.0 * float(vals[cols == k].sum())
            if diag > 0:
                xa[k] = min(max(xa[k] + r / diag, lo[k]), hi[k])
            for nb in cols[vals != 0]:
                nb = int(nb)
                if nb not in seen:
                    queue.insert(0, nb)
                    seen.add(nb)
    return xa if not queue else None


def conjugate_gradients(inst: Instance, system: StitchSystem, x: np.ndarray
                        ) -> np.ndarray | None:
    """BendFields' fallback CG (relative residual CG_RTOL within CG_ITER iterations), inside
    the box: GPCG with that tolerance on the projected gradient (relative to |b|) and at most
    CG_ITER conjugate-gradient iterations in all. Returns x if it converged, else None."""
    f = system.quadratic()
    tol = CG_RTOL * max(float(np.abs(2.0 * system.c).max(initial=0.0)), 1e-12)
    outer = max(1, CG_ITER // GREEDY_LOCAL_CG)
    out, _, ok = gpcg(f, x, tol, outer, GREEDY_LOCAL_CG, coarse=_coarse(inst, system))
    return out if ok else None


def cascade(inst: Instance, system: StitchSystem, x: np.ndarray, queue: list[int],
            pixels: np.ndarray | None = None) -> tuple[np.ndarray, str]:
    """BendFields' update after a round: local Gauss-Seidel, then conjugate gradients if it
    did not converge, then an exact solve (of the parts ``pixels``, :func:`exact_solve`) if
    CG did not either. Returns (x, which of ``gauss-seidel``, ``cg``, ``exact`` gave it)."""
    out = local_gauss_seidel(system, x, queue)
    if out is not None:
        return out, "gauss-seidel"
    out = conjugate_gradients(inst, system, x)
    if out is not None:
        return out, "cg"
    return exact_solve(inst, system, x, pixels), "exact"


def window_solve(inst: Instance, system: StitchSystem, x: np.ndarray, seeds: np.ndarray,
                 radius: int) -> tuple[np.ndarray, int]:
    """The box QP in the alpha and beta of the pixels within ``radius`` 4-neighbour steps
    (inside the mask) of the ``seeds`` (pixel indices), every other variable fixed at x:
    Q_SS and c_S - Q_SN x_N, solved exactly (:func:`exact_solve`'s GPCG). Returns the new x
    and the window's pixel count."""
    n = system.n
    py, px = np.nonzero(inst.mask)
    seed = np.zeros(inst.mask.shape, dtype=bool)
    seed[py[seeds], px[seeds]] = True
    near = ndimage.binary_dilation(seed, iterations=radius, mask=inst.mask)[inst.mask]
    pix = np.flatnonzero(near)
    idx = np.concatenate([pix, n + pix])
    rows = system.Q[idx]
    q_ss = rows[:, idx].tocsr()
    c_s = system.c[idx] - (rows @ x - q_ss @ x[idx])
    f = Quadratic(q_ss, c_s, 0.0, system.lo[idx], system.hi[idx])
    out = x.copy()
    out[idx], _, _ = gpcg(f, x[idx], EXACT_TOL, EXACT_MAX_ITER, direct_max=idx.size)
    return out, int(pix.size)


def label_start(inst: Instance) -> np.ndarray:
    """A start x = (alpha, beta), shape (2|I|,), for the first solve: each free pixel takes its
    nearest stroke pixel's theta as alpha + beta with alpha = clip(theta, 0, pi/2) (beta the
    rest, in its box). On a part of the label map this is the minimiser but for the w_beta
    term's pull, so GPCG starts next to the optimum (alpha = pi/4, beta = 0 without strokes).
    The exact solve's point does not depend on it (the system is strictly convex: w_beta)."""
    n = inst.n_free
    if inst.n_strokes == 0:
        return np.concatenate([np.full(n, math.pi / 4), np.zeros(n)])
    at = np.zeros(inst.height * inst.width)
    at[inst.stroke_y * inst.width + inst.stroke_x] = inst.theta
    theta = at[region_labels(inst)[inst.mask]]
    alpha = np.clip(theta, 0.0, HALF_PI)
    return np.concatenate([alpha, np.clip(theta - alpha, -math.pi / 4, math.pi / 4)])


def stitch_greedy(inst: Instance, regions: bool = True, time_limit: float = math.inf,
                  update: str = "faithful", radius: int = GREEDY_RADIUS,
                  exact: str = "reuse", budget: float = STITCH_BUDGET
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, object]]:
    """BendFields' greedy rounding step for step (``smoothWithIterativeGreedy``), every solve
    inside the box (1), (2) as the seed's energy requires (models/FORMULATIONS.md).

    1. Label map (:func:`region_labels`): edges inside one label get p = 0 and enter the
       system; the others stay out of it (undecided).
    2. An exact solve of that system.
    3. Each round: every undecided edge's best jump and cost (:func:`best_rounding`: floor
       and ceil of a = (alpha_j - alpha_i) / (pi/2), or a - 1, a, a + 1 when a is integral;
       the cost is the edge's energy (4), which is BendFields' ``estimateCost``), sorted by
       cost (stable: ties keep the edges' order); the cheapest are stitched, their terms
       added, while the costs stitched this round are below ``budget`` (BendFields' 1,
       :func:`stitch_count`; a larger budget makes fewer rounds, each on less current
       angles: results/greedy_faithful.md's ``faithful-b4`` and ``-b16``).
    4. The relaxed solution after the round, by ``update``:

       - ``"faithful"``: the exact minimiser of the system in the box (:func:`exact_solve`,
         over the parts the stitched edges touch, :class:`Parts`: the same point as a solve
         of the whole system, which separates over its parts);
       - ``"cascade"``: BendFields' update as written (:func:`cascade`): local Gauss-Seidel
         on the variables whose residual changed by more than 0.1, then CG, then an exact
         solve; its tolerances decide edges on angles that are not the relaxed optimum's;
       - ``"window"``: the exact minimiser over the pixels within ``radius`` steps of the
         stitched edges, the rest fixed (:func:`window_solve`): BendFields' local update
         made exact on a window. results/greedy_faithful.md compares the three.
    5. When every edge is stitched, a last exact solve (faithful, cascade; the window mode
       leaves it to the harness's polish, which is the same QP).

    When the time limit runs out the remaining edges are rounded at once by their best jump.
    Returns alpha, beta (H, W), p_right, p_up and statistics.
    """
    if update not in STITCH_UPDATES:
        raise ValueError(f"greedy update must be one of {STITCH_UPDATES}, got {update!r}")
    t0 = time.perf_counter()
    H, W = inst.height, inst.width
    i, j, _ = edge_lists(inst, np.zeros((H, W - 1), int), np.zeros((H - 1, W), int))
    m, n = i.size, inst.n_free
    system = StitchSystem(inst, i, j)
    decided = label_decided(inst, i, j, regions)
    rounds = Rounds(i, j, decided, t0 + time_limit, budget)
    system.decide(np.flatnonzero(decided), rounds.p[decided])
    initially_undecided = int((~decided).sum())
    step = _Update(inst, system, Parts(n, i, j, decided), update, radius, exact)
    x = exact_solve(inst, system, label_start(inst), method=exact)
    while (edges := rounds.next(x[:n], x[n:])) is not None:
        before = np.abs(system.residual(x)) if update == "cascade" else None
        system.decide(edges, rounds.p[edges])
        touched = step.parts.merge(i[edges], j[edges]) if update != "window" else None
        if rounds.done:
            break
        x = step(x, edges, touched, before)
    if update != "window":
        x = exact_solve(inst, system, x, method=exact)
    alpha, beta, pr, pu = grid(inst, x[:n], x[n:], rounds.p)
    used = step.used
    solves = used["window"] + used["exact"] if update != "cascade" else 0
    stats = {"rounds": rounds.count, "undecided_edges": initially_undecided, "edges": m,
             "rushed": rounds.rushed, "update": update, "updates_by": used, "budget": budget,
             "radius": radius if update == "window" else None,
             "mean_solved_pixels": step.moved / solves if solves else None}
    return alpha, beta, pr, pu, stats


class _Update:
    """Step 4 of :func:`stitch_greedy`: the relaxed solution after a round, by ``update``;
    counts the updates by kind (``used``) and the pixels they solved (``moved``)."""

    def __init__(self, inst: Instance, system: StitchSystem, parts: Parts, update: str,
                 radius: int, exact: str) -> None:
        self.inst, self.system, self.parts = inst, system, parts
        self.update, self.radius, self.exact = update, radius, exact
        self.used = {"gauss-seidel": 0, "cg": 0, "exact": 0, "window": 0}
        self.moved = 0

    def __call__(self, x: np.ndarray, edges: np.ndarray, touched: np.ndarray | None,
                 before: np.ndarray | None) -> np.ndarray:
        """x (2n,) after stitching ``edges``: ``touched`` the pixels of the parts they joined,
        ``before`` the residuals' magnitudes before (cascade)."""
        inst, system = self.inst, self.system
        i, j, n = system.i, system.j, system.n
        if self.update == "window":
            x, size = window_solve(inst, system, x, np.concatenate([i[edges], j[edges]]),
                                   self.radius)
            self.moved += size
            self.used["window"] += 1
            return x
        if self.update == "faithful":
            assert touched is not None
            self.moved += int(touched.sum())
            self.used["exact"] += 1
            return exact_solve(inst, system, x, touched, method=self.exact)
        assert before is not None
        changed = before - np.abs(system.residual(x))
        modified = dict.fromkeys(np.stack([i[edges], n + i[edges], j[edges], n + j[edges]],
                                          axis=1).ravel().tolist())
        queue = [k for k in reversed(list(modified)) if abs(changed[k]) > GS_THRESHOLD]
        x, how = cascade(inst, system, x, queue, touched)
        self.used[how] += 1
        return x
