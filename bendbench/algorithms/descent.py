"""Local improvement of a field: the corner start, alternating descent, and window subproblems.

*Alternating descent* (the ``alternate`` runner, and a step of ``lns``): for the current angles
take every edge's best jump (:func:`bendbench.ground.energy.best_jumps`: the edge terms separate, so
this is the exact minimum over the jumps), then polish the angles with those jumps fixed
(the polish QP, warm-started; by default over the jumps' gauge class, :func:`unwrapped_polish`),
and repeat while E_angle drops. Each half step is an exact or descent minimisation of E_angle
over one block of variables, so E_angle never increases.

The *corner start* (FORMULATIONS.md, "Sheared optima"): every pixel takes its nearest
stroke's angle as alpha + beta with alpha at a corner of its box (0 or pi/2); from there
alternating descent reaches the sheared low-energy region that greedy rounding does not.

A *window* (``lns``): the k x k pixels with lower-left corner (x0, y0). Its subproblem frees the
window's angles and the jumps of every edge with an end in the window, and fixes everything
else; it is the instance cropped to the window and a ring of one pixel around it, with the
ring's angles and the ring-to-ring jumps fixed at their current values. Every term of E_angle
that involves a free variable lies inside the crop, so the subproblem's energy minus the full
E_angle is a constant (tested): minimising it is minimising E_angle over the window.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy import ndimage

from bendbench.algorithms.polish import Quadratic, _gpcg, polish, quadratic
from bendbench.ground.energy import best_jumps, energy
from bendbench.ground.instance import Instance

HALF_PI = math.pi / 2
QUARTER_PI = math.pi / 4
#: Relative decrease of E_angle below which a descent step counts as no progress.
DESCENT_RTOL = 1e-9

Point = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]


def corner_start(inst: Instance) -> Point:
    """Every free pixel takes the stroke angle theta of its nearest stroke pixel (Euclidean
    distance on the grid) as alpha + beta with alpha at a box corner: alpha = 0, beta = theta
    for theta < pi/4, else alpha = pi/2, beta = theta - pi/2 (theta lies in [-pi/4, 3pi/4),
    so beta is in its box and the stroke term is 0); jumps the best for those angles. Without
    strokes alpha = beta = 0.

    Returns (alpha, beta, p_right, p_up): (H, W) radians (NaN off the mask), (H, W-1) and
    (H-1, W) int jumps.
    """
    H, W = inst.height, inst.width
    t = np.zeros((H, W))
    if inst.n_strokes:
        t = np.full((H, W), np.nan)
        t[inst.stroke_y, inst.stroke_x] = inst.theta
        _, (iy, ix) = ndimage.distance_transform_edt(np.isnan(t), return_indices=True)
        t = t[iy, ix]
    high = t >= QUARTER_PI
    alpha = np.where(inst.mask, np.where(high, HALF_PI, 0.0), np.nan)
    beta = np.where(inst.mask, np.clip(np.where(high, t - HALF_PI, t), -QUARTER_PI,
                                       QUARTER_PI), np.nan)
    pr, pu = best_jumps(inst, alpha, beta)
    return alpha, beta, pr, pu


@dataclass
class Trajectory:
    """(seconds since the start, E_angle) after each accepted step, for plotting."""

    times: list[float]
    energies: list[float]

    def add(self, t: float, e: float) -> None:
        """Append one point."""
        self.times.append(float(t))
        self.energies.append(float(e))


def gauge(inst: Instance, point: Point, k: np.ndarray) -> Point:
    """The same field with pixel i's cross written in branch k_i: alpha_i - (pi/2) k_i, beta_i
    times (-1)^k_i, and every edge's jump p_ij + k_i - k_j (i its first end). Every edge term
    (4) and beta term is unchanged; a stroke term is unchanged where k is 0 (a stroke pixel's
    term names its first direction, alpha + beta, which an odd k swaps for the second).

    ``k``: (H, W) integers (0 off the mask). Returns (alpha, beta, p_right, p_up).
    """
    alpha, beta, pr, pu = point
    k = np.where(inst.mask, k, 0).astype(np.int64)
    a = np.where(inst.mask, alpha - HALF_PI * k, np.nan)
    b = np.where(inst.mask, np.where(k % 2 != 0, -beta, beta), np.nan)
    r = np.where(inst.right_edges, np.asarray(pr) + k[:, :-1] - k[:, 1:], 0).astype(np.int64)
    u = np.where(inst.up_edges, np.asarray(pu) + k[:-1, :] - k[1:, :], 0).astype(np.int64)
    return a, b, r, u


def unwrapped_polish(inst: Instance, point: Point) -> tuple[Point, float]:
    """The polish QP over the jumps' gauge class: minimise E_angle over the angles with the
    jumps fixed, where the box 0 <= alpha_i <= pi/2 is kept at stroke pixels only, then write
    every cross back in its box (:func:`gauge`, k_i = floor(alpha_i / (pi/2))).

    Off the strokes, moving alpha_i past 0 or pi/2 is the same cross in the next branch (alpha
    shifted by pi/2, beta negated, the pixel's jumps shifted by one): E_angle does not change
    (:func:`gauge`). So this QP's optimum is the least E_angle over every field reachable from
    ``point`` by such moves and the polish of each, at most the plain polish's (whose alpha
    box stops a pixel at 0 or pi/2 where the field would rotate on: a local minimum that
    alternating descent cannot leave, since no single edge's jump moves it). The written-back
    point has exactly that E_angle (jumps may leave {-1, 0, 1}; :func:`best_jumps` brings them
    back without raising it).

    Returns the point (alpha, beta, p_right, p_up) and its E_angle.
    """
    from bendbench.algorithms.polish import COARSE_MIN_PIXELS, coarse_space

    alpha, beta, pr, pu = point
    f = quadratic(inst, pr, pu)
    n = inst.n_free
    off = ~inst.stroke_mask[inst.mask]
    lo, hi = f.lo.copy(), f.hi.copy()
    lo[:n][off], hi[:n][off] = -np.inf, np.inf
    g = Quadratic(f.Q, f.c, f.d, lo, hi)
    x0 = np.clip(np.concatenate([np.nan_to_num(alpha[inst.mask]),
                                 np.nan_to_num(beta[inst.mask])]), f.lo, f.hi)
    coarse = coarse_space(inst, pr, pu) if n >= COARSE_MIN_PIXELS else None
    x, _, _ = _gpcg(g, x0, 1e-8, 10000, coarse=coarse)  # a descent method: never above x0
    au = np.full(inst.mask.shape, np.nan)
    bu = np.full(inst.mask.shape, np.nan)
    au[inst.mask], bu[inst.mask] = x[:n], x[n:]
    k = np.where(inst.mask, np.floor(np.nan_to_num(au) / HALF_PI), 0).astype(np.int64)
    k = np.where(inst.stroke_mask, 0, k)  # boxed: alpha = pi/2 stays pi/2
    a, b, r, u = gauge(inst, (au, bu, pr, pu), k)
    a = np.where(inst.mask, np.clip(a, 0.0, HALF_PI), np.nan)  # round-off at the box's ends
    out = (a, b, r, u)
    return out, energy(inst, *out).E_angle


def alternate(inst: Instance, point: Point, deadline: float | None = None,
              max_rounds: int = 1000, trajectory: Trajectory | None = None,
              t0: float | None = None, unwrap: bool = True) -> tuple[Point, float, int]:
    """Alternating descent from ``point`` (alpha, beta, p_right, p_up) until E_angle stops
    dropping (relative DESCENT_RTOL), ``max_rounds`` rounds, or ``time.monotonic()`` passes
    ``deadline``. A round: every edge's best jump for the current angles, then the polish of
    the angles with those jumps (with ``unwrap``, :func:`unwrapped_polish`: over the jumps'
    gauge class, then written back in the box). Returns the best point, its E_angle and the
    rounds taken; every accepted point's energy goes into ``trajectory`` (time from ``t0``)."""
    t0 = time.monotonic() if t0 is None else t0
    alpha, beta, pr, pu = point
    best = (alpha, beta, pr, pu)
    e_best = energy(inst, alpha, beta, pr, pu).E_angle
    rounds = 0
    while rounds < max_rounds and (deadline is None or time.monotonic() < deadline):
        rounds += 1
        a, b = best[0], best[1]
        pr, pu = best_jumps(inst, a, b)
        if unwrap:
            cand, e = unwrapped_polish(inst, (a, b, pr, pu))
        else:
            pol = polish(inst, pr, pu, start=(a, b))
            cand = (pol.alpha, pol.beta, pr, pu)
            e = energy(inst, *cand).E_angle
        if not e < e_best - DESCENT_RTOL * max(abs(e_best), 1e-12):
            if e <= e_best:
                best, e_best = cand, e
            break
        best, e_best = cand, e
        if trajectory is not None:
            trajectory.add(time.monotonic() - t0, e_best)
    return best, e_best, rounds


# ---- windows ---------------------------------------------------------------------------------
@dataclass
class Window:
    """The subproblem of one window (module doc).

    Attributes:
        x0, y0, k: the window's lower-left pixel and side.
        cx, cy: the crop's lower-left pixel in the full grid.
        sub: the cropped instance (window plus ring), named ``NAME@x0,y0,k``.
        inner: (h, w) bool, the crop's free pixels that are in the window (free variables).
        fixed_right, fixed_up: the crop's edges whose jumps stay fixed (both ends in the ring).
        alpha, beta, p_right, p_up: the current point restricted to the crop.
    """

    x0: int
    y0: int
    k: int
    cx: int
    cy: int
    sub: Instance
    inner: np.ndarray
    fixed_right: np.ndarray
    fixed_up: np.ndarray
    alpha: np.ndarray
    beta: np.ndarray
    p_right: np.ndarray
    p_up: np.ndarray

    @property
    def n_inner(self) -> int:
        """Free pixels of the window."""
        return int(self.inner.sum())

    def embed(self, full: Point, part: Point) -> Point:
        """``full`` with the window's angles and free jumps replaced by those of ``part`` (a
        point of the crop); arrays are copied."""
        alpha, beta, pr, pu = (np.array(a, copy=True) for a in full)
        h, w = self.sub.height, self.sub.width
        ys, xs = slice(self.cy, self.cy + h), slice(self.cx, self.cx + w)
        a, b = alpha[ys, xs], beta[ys, xs]
        a[self.inner] = part[0][self.inner]
        b[self.inner] = part[1][self.inner]
        r, u = pr[ys, self.cx:self.cx + w - 1], pu[self.cy:self.cy + h - 1, xs]
        free_r = self.sub.right_edges & ~self.fixed_right
        free_u = self.sub.up_edges & ~self.fixed_up
        r[free_r] = np.asarray(part[2])[free_r]
        u[free_u] = np.asarray(part[3])[free_u]
        return alpha, beta, pr, pu


def window(inst: Instance, point: Point, x0: int, y0: int, k: int) -> Window:
    """The subproblem of the k x k window at (x0, y0) (clipped to the grid) at ``point``."""
    H, W = inst.height, inst.width
    x1, y1 = min(W, x0 + k), min(H, y0 + k)
    cx, cy = max(0, x0 - 1), max(0, y0 - 1)
    cx1, cy1 = min(W, x1 + 1), min(H, y1 + 1)
    ys, xs = slice(cy, cy1), slice(cx, cx1)
    mask = inst.mask[ys, xs]
    inner = np.zeros_like(mask)
    inner[y0 - cy:y1 - cy, x0 - cx:x1 - cx] = True
    inner &= mask
    keep = ((inst.stroke_x >= cx) & (inst.stroke_x < cx1) & (inst.stroke_y >= cy)
            & (inst.stroke_y < cy1))
    sub = Instance(f"{inst.name}@{x0},{y0},{k}", cx1 - cx, cy1 - cy, mask,
                   inst.stroke_x[keep] - cx, inst.stroke_y[keep] - cy, inst.theta[keep],
                   inst.weight[keep], inst.w_beta)
    ring = mask & ~inner
    fixed_r = sub.right_edges & ring[:, :-1] & ring[:, 1:]
    fixed_u = sub.up_edges & ring[:-1, :] & ring[1:, :]
    alpha, beta, pr, pu = point
    return Window(x0, y0, k, cx, cy, sub, inner, fixed_r, fixed_u,
                  np.array(alpha[ys, xs]), np.array(beta[ys, xs]),
                  np.array(pr[ys, cx:cx1 - 1]), np.array(pu[cy:cy1 - 1, xs]))


def window_origins(inst: Instance, k: int, stride: int | None = None) -> list[tuple[int, int]]:
    """Lower-left corners of overlapping k x k windows sweeping the grid (stride k/2 by
    default), keeping those with at least one free pixel, in row-major order."""
    s = max(1, stride if stride is not None else k // 2)
    H, W = inst.height, inst.width
    xs = list(range(0, max(0, W - k) + 1, s))
    ys = list(range(0, max(0, H - k) + 1, s))
    if xs[-1] + k < W:
        xs.append(W - k)
    if ys[-1] + k < H:
        ys.append(H - k)
    return [(x, y) for y in ys for x in xs if inst.mask[y:y + k, x:x + k].any()]


def edge_energy_map(inst: Instance, point: Point) -> np.ndarray:
    """(H, W) the energy of each pixel's edges (half of each edge term to each end) plus its
    stroke and beta terms: where a window is most worth re-solving."""
    from bendbench.ground.energy import edge_energies, stroke_residuals

    alpha, beta, pr, pu = point
    er, eu = edge_energies(inst, alpha, beta, pr, pu)
    er = np.where(inst.right_edges, np.nan_to_num(er), 0.0)
    eu = np.where(inst.up_edges, np.nan_to_num(eu), 0.0)
    out = np.zeros((inst.height, inst.width))
    out[:, :-1] += er / 2
    out[:, 1:] += er / 2
    out[:-1, :] += eu / 2
    out[1:, :] += eu / 2
    rs = stroke_residuals(inst, alpha, beta)
    np.add.at(out, (inst.stroke_y, inst.stroke_x), inst.weight * rs ** 2)
    out += np.where(inst.mask, inst.w_beta * np.nan_to_num(beta) ** 2, 0.0)
    return out


def polish_window(win: Window, p_right: np.ndarray, p_up: np.ndarray,
                  start: tuple[np.ndarray, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """The window's angles minimising E_angle with the crop's jumps ``p_right``, ``p_up`` and
    the ring's angles fixed: the polish QP of the crop restricted to the window's pixels
    (GPCG). Returns the crop's (alpha, beta), ring values unchanged."""
    sub = win.sub
    f = quadratic(sub, p_right, p_up)
    n = sub.n_free
    free_pix = win.inner[sub.mask]
    w = np.concatenate([free_pix, free_pix])
    x = np.concatenate([np.nan_to_num(start[0][sub.mask]), np.nan_to_num(start[1][sub.mask])])
    x_r = x[~w]
    Qw = f.Q[w][:, w].tocsr()
    Qwr = f.Q[w][:, ~w]
    c = f.c[w] - Qwr @ x_r
    Qrr = f.Q[~w][:, ~w]
    d = float(f.d - 2 * f.c[~w] @ x_r + x_r @ (Qrr @ x_r))
    g = Quadratic(sp.csr_matrix(Qw), c, d, f.lo[w], f.hi[w])
    xw, _, _ = _gpcg(g, np.clip(x[w], g.lo, g.hi), 1e-9, 10000)
    x = x.copy()
    x[w] = xw
    alpha = np.full(sub.mask.shape, np.nan)
    beta = np.full(sub.mask.shape, np.nan)
    alpha[sub.mask], beta[sub.mask] = x[:n], x[n:]
    return alpha, beta


#: A window solver: (window, seconds) -> (the crop's new point or None, what it said).
SubSolver = Callable[[Window, float], tuple["Point | None", dict]]


def window_model(win: Window, formulation: str):  # -> models.arrays.ArrayModel, x0
    """The window's ``formulation`` (``milp`` or ``miqp_exact``, hull McCormick, tight jump
    bounds) built from arrays on the crop, with the ring's angles and the ring-to-ring jumps
    fixed by their bounds; and the current point as a column vector (a feasible start)."""
    from bendbench.models.arrays import build, tight_point

    sub = win.sub
    model = build(sub, formulation, mccormick="hull", jump_bounds="tight")
    x0 = tight_point(sub, model, win.alpha, win.beta, win.p_right, win.p_up)
    ring = ~win.inner[sub.mask]
    for kind in ("alpha", "beta"):
        f, _ = model.blocks[kind]
        cols = f + np.flatnonzero(ring)
        model.lb[cols] = model.ub[cols] = x0[cols]
    fixed = np.concatenate([win.fixed_right[sub.right_edges], win.fixed_up[sub.up_edges]])
    for kind in ("p1", "p2"):
        f, _ = model.blocks[kind]
        cols = f + np.flatnonzero(fixed)
        model.lb[cols] = model.ub[cols] = x0[cols]
    return model, x0


def _crop_point(win: Window, model, x: np.ndarray) -> Point:  # noqa: ANN001
    from bendbench.models.arrays import point_from_blocks

    a, b, pr, pu = point_from_blocks(win.sub, model, x)
    pr = np.where(win.sub.right_edges, np.round(np.nan_to_num(pr)), 0).astype(np.int64)
    pu = np.where(win.sub.up_edges, np.round(np.nan_to_num(pu)), 0).astype(np.int64)
    # the solver's angles to its tolerance; the ring exactly as it was
    a = np.where(win.inner, np.clip(a, 0.0, HALF_PI), win.alpha)
    b = np.where(win.inner, np.clip(b, -QUARTER_PI, QUARTER_PI), win.beta)
    return a, b, pr, pu


def solve_window_highs(win: Window, time_limit: float) -> tuple[Point | None, dict]:
    """The window's ``milp`` on HiGHS (a fresh ``Highs`` each time: a reused one counts its
    time limit across runs), started at the current point; its jumps, with the window's angles
    polished for E_angle. Returns (crop point or None, what the solver said)."""
    import highspy

    from bendbench.models.arrays import to_highs

    model, x0 = window_model(win, "milp")
    h = to_highs(model)
    h.setOptionValue("time_limit", max(0.05, float(time_limit)))
    h.setOptionValue("threads", 1)
    h.setOptionValue("mip_rel_gap", 1e-4)
    sol = highspy.HighsSolution()
    sol.col_value = x0
    sol.value_valid = True
    h.setSolution(sol)
    h.run()
    info = h.getInfo()
    said = {"status": h.modelStatusToString(h.getModelStatus()),
            "nodes": int(info.mip_node_count)}
    if info.primal_solution_status != 2:
        return None, said
    x = np.asarray(h.getSolution().col_value, dtype=float)
    a, b, pr, pu = _crop_point(win, model, x)
    a, b = polish_window(win, pr, pu, (a, b))
    return (a, b, pr, pu), said


def scip_model(model, x0: np.ndarray | None = None):  # noqa: ANN001, ANN201
    """A pyscipopt model of an array model with a quadratic objective, one epigraph variable a
    square (e_k >= (R_k x - r_k)^2, minimise sum e_k): SCIP then cuts each square separately,
    where one aggregated convex quadratic gets one cut per round. Squares of fixed columns
    only are left out (constants). Returns (SCIP model, its variables in column order); with
    ``x0`` the point is added as a start."""
    import pyscipopt

    m = pyscipopt.Model()
    m.hideOutput()
    lb, ub = model.lb, model.ub
    cols = []
    for k in range(model.n_cols):
        integer = bool(model.integer[k])
        kind = "B" if integer and lb[k] >= 0 and ub[k] <= 1 else "I" if integer else "C"
        cols.append(m.addVar(name=f"x{k}", vtype=kind,
                             lb=None if not np.isfinite(lb[k]) else float(lb[k]),
                             ub=None if not np.isfinite(ub[k]) else float(ub[k])))
    A = model.A.tocsr()
    for row in range(A.shape[0]):
        a, b = A.indptr[row], A.indptr[row + 1]
        expr = pyscipopt.quicksum(float(v) * cols[j] for j, v in zip(A.indices[a:b],
                                                                       A.data[a:b], strict=True))
        if np.isfinite(model.lo[row]):
            m.addCons(expr >= float(model.lo[row]))
        if np.isfinite(model.hi[row]):
            m.addCons(expr <= float(model.hi[row]))
    R, r = model.residuals
    R = R.tocsr()
    fixed = lb == ub
    eps, rows = [], []
    for row in range(R.shape[0]):
        a, b = R.indptr[row], R.indptr[row + 1]
        idx, val = R.indices[a:b], R.data[a:b]
        if fixed[idx].all():
            continue
        lin = pyscipopt.quicksum(float(v) * cols[j] for j, v in zip(idx, val, strict=True))
        lin = lin - float(r[row])
        e = m.addVar(name=f"e{row}", lb=0.0)
        m.addCons(lin * lin <= e)
        eps.append(e)
        rows.append(row)
    m.setObjective(pyscipopt.quicksum(eps), "minimize")
    if x0 is not None:
        s = m.createSol()
        for k, v in enumerate(cols):
            m.setSolVal(s, v, float(x0[k]))
        res = R @ x0 - r
        for e, row in zip(eps, rows, strict=True):
            m.setSolVal(s, e, float(res[row] ** 2))
        m.addSol(s, free=True)
    return m, cols


def solve_window_scip(win: Window, time_limit: float) -> tuple[Point | None, dict]:
    """The window's exact ``miqp_exact`` on SCIP (:func:`scip_model`, started at the current
    point), the window's angles then polished. Returns (crop point or None, what SCIP said)."""
    model, x0 = window_model(win, "miqp_exact")
    m, cols = scip_model(model, x0)
    m.setParam("limits/time", max(0.05, float(time_limit)))
    m.setParam("limits/gap", 1e-4)
    m.setParam("parallel/maxnthreads", 1)
    m.optimize()
    said = {"status": m.getStatus(), "nodes": int(m.getNNodes())}
    if not m.getNSols():
        return None, said
    best = m.getBestSol()
    x = np.array([m.getSolVal(best, v) for v in cols])
    a, b, pr, pu = _crop_point(win, model, x)
    a, b = polish_window(win, pr, pu, (a, b))
    return (a, b, pr, pu), said


@dataclass
class LnsStats:
    """What an LNS run did."""

    sweeps: int = 0
    windows: int = 0
    accepted: int = 0
    proven: int = 0
    descents: int = 0
    stopped: str = ""


def lns(inst: Instance, point: Point, solver: SubSolver, k: int, deadline: float,
        window_time: float, order: str = "sweep",
        trajectory: Trajectory | None = None, t0: float | None = None, unwrap: bool = True
        ) -> tuple[Point, float, LnsStats]:
    """Large-neighbourhood search from ``point``: alternating descent, then sweeps of k x k
    windows (overlapping by half, row-major, or ``order="energy"``: the windows of highest
    energy first), each window's subproblem solved by ``solver`` within ``window_time``
    seconds and accepted when it lowers E_angle (the subproblem's energy change, which equals
    the full one), an alternating descent after every sweep; stops at ``deadline``
    (``time.monotonic()``) or when a sweep improves nothing. E_angle never increases between
    accepted steps. ``unwrap`` is the descent's (:func:`alternate`). Returns the best point,
    its E_angle and the statistics."""
    t0 = time.monotonic() if t0 is None else t0
    alpha, beta = point[0], point[1]
    cur: Point = (alpha, beta, *best_jumps(inst, alpha, beta))  # never worse than the given
    e_cur = energy(inst, *cur).E_angle
    st = LnsStats()
    if trajectory is not None:
        trajectory.add(time.monotonic() - t0, e_cur)
    cur, e_cur, _ = alternate(inst, cur, deadline, trajectory=trajectory, t0=t0,
                                 unwrap=unwrap)
    st.descents += 1
    while time.monotonic() < deadline:
        st.sweeps += 1
        gain = 0.0
        origins = window_origins(inst, k)
        if order == "energy":
            emap = edge_energy_map(inst, cur)
            origins.sort(key=lambda o: -float(emap[o[1]:o[1] + k, o[0]:o[0] + k].sum()))
        for x0, y0 in origins:
            left = deadline - time.monotonic()
            if left <= 0:
                st.stopped = "time limit"
                break
            win = window(inst, cur, x0, y0, k)
            if win.n_inner == 0:
                continue
            st.windows += 1
            part, said = solver(win, min(window_time, left))
            st.proven += said.get("status") in ("optimal", "Optimal", "gaplimit")
            if part is None:
                continue
            e_old = energy(win.sub, win.alpha, win.beta, win.p_right, win.p_up).E_angle
            d = energy(win.sub, *part).E_angle - e_old
            if d < -DESCENT_RTOL * max(abs(e_cur), 1e-12):
                cur = win.embed(cur, part)
                e_cur = energy(inst, *cur).E_angle
                gain -= d
                st.accepted += 1
                if trajectory is not None:
                    trajectory.add(time.monotonic() - t0, e_cur)
        if st.stopped:
            break
        before = e_cur
        cur, e_cur, _ = alternate(inst, cur, deadline, trajectory=trajectory, t0=t0,
                                 unwrap=unwrap)
        st.descents += 1
        if gain <= 0 and not e_cur < before - DESCENT_RTOL * max(abs(before), 1e-12):
            st.stopped = "a full sweep improved nothing"
            break
    if not st.stopped:
        st.stopped = "time limit"
    return cur, e_cur, st
