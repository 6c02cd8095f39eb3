"""Windowed improvement (a large-neighbourhood search): window subproblems and the LNS loop.

A *window*: the k x k pixels with lower-left corner (x0, y0). Its subproblem frees the window's
angles and the jumps of every edge with an end in the window, and fixes everything else; it is
the instance cropped to the window and a ring of one pixel around it, with the ring's angles
and the ring-to-ring jumps fixed at their current values. Every term of E_angle that involves a
free variable lies inside the crop, so the subproblem's energy minus the full E_angle is a
constant (tested): minimising it is minimising E_angle over the window.

The loop (:func:`lns`) takes a window solver (:data:`SubSolver`, for example HiGHS or SCIP on
the window's exact model: ``bendbench.runners.windows``) and accepts a window's answer when it
lowers E_angle, with an alternating descent after each sweep.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from bendbench.algorithms.descent import DESCENT_RTOL, Point, Trajectory, alternate
from bendbench.algorithms.polish import Quadratic, gpcg, quadratic
from bendbench.ground.energy import best_jumps, edge_energies, energy, stroke_residuals
from bendbench.ground.instance import Instance

HALF_PI = math.pi / 2
QUARTER_PI = math.pi / 4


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
    xw, _, _ = gpcg(g, np.clip(x[w], g.lo, g.hi), 1e-9, 10000)
    x = x.copy()
    x[w] = xw
    alpha = np.full(sub.mask.shape, np.nan)
    beta = np.full(sub.mask.shape, np.nan)
    alpha[sub.mask], beta[sub.mask] = x[:n], x[n:]
    return alpha, beta


#: A window solver: (window, seconds) -> (the crop's new point or None, what it said).
SubSolver = Callable[[Window, float], tuple["Point | None", dict]]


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
        trajectory: Trajectory | None = None, t0: float | None = None, unwrap: bool = True,
        max_windows: int | None = None) -> tuple[Point, float, LnsStats]:
    """Large-neighbourhood search from ``point``: alternating descent, then sweeps of k x k
    windows (overlapping by half, row-major, or ``order="energy"``: the windows of highest
    energy first), each window's subproblem solved by ``solver`` within ``window_time``
    seconds and accepted when it lowers E_angle (the subproblem's energy change, which equals
    the full one), an alternating descent after every sweep; stops at ``deadline``
    (``time.monotonic()``), after ``max_windows`` windows (a budget of work, not of time:
    with sub-solves that stop on node limits the run is the same every time), or when a sweep
    improves nothing. E_angle never increases between accepted steps. ``unwrap`` is the
    descent's (:func:`alternate`). Returns the best point,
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
            if max_windows is not None and st.windows >= max_windows:
                st.stopped = "window budget"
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
