"""The polish QP as a sparse bounded least-squares problem, and an exact solve of it.

With the jumps p fixed, E_angle is ||A x - b||^2 over x = (alpha, beta) at the free pixels
(in row-major order), with one row per residual:

    sqrt(2) (alpha_i - alpha_j + pi/2 p_ij)        per edge
    sqrt(2) ((-1)^p_ij beta_i - beta_j)            per edge
    sqrt(w_i) (alpha_i + beta_i - theta_i)         per stroke pixel (or the second direction's
                                                   residual where q_i = 1, strokes="either")
    sqrt(w_beta) beta_i                            per free pixel

and the box (1), (2) on x. Everything is built from index arrays, no Python loop over pixels.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any

import highspy
import nlopt
import numpy as np
import scipy.sparse as sp
from scipy.optimize import lsq_linear, minimize
from scipy.sparse.linalg import LinearOperator, cg, splu

from bendbench.algorithms.linsolve import FaceFactor
from bendbench.ground.energy import second_theta, sign_of_parity
from bendbench.ground.instance import Instance


def pixel_index(inst: Instance) -> np.ndarray:
    """(H, W) int array: column of each free pixel's alpha (row-major order), -1 elsewhere."""
    idx = np.full(inst.mask.shape, -1, dtype=np.int64)
    idx[inst.mask] = np.arange(inst.n_free)
    return idx


def edge_lists(inst: Instance, p_right: np.ndarray, p_up: np.ndarray
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Flat edge arrays (first-end column i, second-end column j, jump p), right edges first."""
    idx = pixel_index(inst)
    ey, ex = np.nonzero(inst.right_edges)
    fy, fx = np.nonzero(inst.up_edges)
    i = np.concatenate([idx[ey, ex], idx[fy, fx]])
    j = np.concatenate([idx[ey, ex + 1], idx[fy + 1, fx]])
    p = np.concatenate([np.asarray(p_right)[ey, ex], np.asarray(p_up)[fy, fx]]).astype(np.int64)
    return i, j, p


def polish_system(inst: Instance, p_right: np.ndarray, p_up: np.ndarray,
                  q: np.ndarray | None = None) -> tuple[sp.csr_matrix, np.ndarray]:
    """The sparse least-squares system (A, b) of the module doc, A of shape (rows, 2|I|).

    ``q`` (shape (S,), 0/1) selects the second direction for stroke pixels (strokes="either").
    """
    n = inst.n_free
    i, j, p = edge_lists(inst, p_right, p_up)
    m = i.size
    r2 = math.sqrt(2.0)
    sgn = sign_of_parity(p)
    idx = pixel_index(inst)
    sc = idx[inst.stroke_y, inst.stroke_x]
    ns = sc.size
    sw = np.sqrt(inst.weight)
    qq = np.zeros(ns, dtype=np.int64) if q is None else np.asarray(q, dtype=np.int64)
    beta_coef = np.where(qq == 1, -1.0, 1.0)
    target = np.where(qq == 1, second_theta(inst.theta) - math.pi / 2, inst.theta)
    rows = np.concatenate([np.arange(m), np.arange(m), m + np.arange(m), m + np.arange(m),
                           2 * m + np.arange(ns), 2 * m + np.arange(ns),
                           2 * m + ns + np.arange(n)])
    cols = np.concatenate([i, j, n + i, n + j, sc, n + sc, n + np.arange(n)])
    vals = np.concatenate([np.full(m, r2), np.full(m, -r2), r2 * sgn, np.full(m, -r2),
                           sw, sw * beta_coef, np.full(n, math.sqrt(inst.w_beta))])
    A = sp.csr_matrix((vals, (rows, cols)), shape=(2 * m + ns + n, 2 * n))
    b = np.concatenate([-r2 * (math.pi / 2) * p, np.zeros(m), sw * target, np.zeros(n)])
    return A, b


def box_bounds(inst: Instance) -> tuple[np.ndarray, np.ndarray]:
    """Lower and upper bounds of x = (alpha, beta), each of shape (2|I|,), radians."""
    n = inst.n_free
    lo = np.concatenate([np.zeros(n), np.full(n, -math.pi / 4)])
    hi = np.concatenate([np.full(n, math.pi / 2), np.full(n, math.pi / 4)])
    return lo, hi


def unpack(inst: Instance, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """alpha, beta of shape (H, W) (NaN outside the mask) from x of shape (2|I|,)."""
    n = inst.n_free
    alpha = np.full(inst.mask.shape, np.nan)
    beta = np.full(inst.mask.shape, np.nan)
    alpha[inst.mask] = x[:n]
    beta[inst.mask] = x[n:]
    return alpha, beta


def polish_exact(inst: Instance, p_right: np.ndarray, p_up: np.ndarray,
                 q: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, float]:
    """Solve the polish QP to optimality with scipy's bounded least squares (small grids).

    Returns alpha, beta (H, W) and the optimal E_angle. Uses BVLS (an exact active-set method)
    up to 4000 variables, the trust-region reflective method beyond.
    """
    A, b = polish_system(inst, p_right, p_up, q)
    lo, hi = box_bounds(inst)
    method = "bvls" if A.shape[1] <= 4000 else "trf"
    res = lsq_linear(A.toarray() if method == "bvls" else A, b, bounds=(lo, hi),
                     method=method, tol=1e-14, lsmr_tol="auto" if method == "trf" else None)
    x = np.clip(res.x, lo, hi)
    alpha, beta = unpack(inst, x)
    r = A @ x - b
    return alpha, beta, float(r @ r)


# ---- the polish at scale ------------------------------------------------------------------------
POLISH_METHODS = ("gpcg", "nlopt_lbfgs", "scipy_lbfgsb", "highs", "exact")
#: The default, chosen by ``benchmarks/polish.py`` (results/polish_methods.md).
DEFAULT_POLISH = "gpcg"


@dataclass(frozen=True)
class PolishResult:
    """A polished field: alpha, beta (H, W), its E_angle, and how it was reached."""

    alpha: np.ndarray
    beta: np.ndarray
    energy: float
    method: str
    iterations: int
    seconds: float
    converged: bool


@dataclass(frozen=True)
class Quadratic:
    """f(x) = x'Qx - 2c'x + d = ||Ax - b||^2 with the box lo <= x <= hi (x = (alpha, beta))."""

    Q: sp.csr_matrix
    c: np.ndarray
    d: float
    lo: np.ndarray
    hi: np.ndarray

    def value(self, x: np.ndarray) -> float:
        """f(x)."""
        return float(x @ (self.Q @ x) - 2 * self.c @ x + self.d)

    def grad(self, x: np.ndarray) -> np.ndarray:
        """The gradient 2 (Qx - c), shape (2|I|,)."""
        return 2.0 * (self.Q @ x - self.c)

    def projected_grad_norm(self, x: np.ndarray, g: np.ndarray) -> float:
        """Infinity norm of the projected gradient (0 exactly at a KKT point)."""
        pg = np.where(x <= self.lo, np.minimum(g, 0.0), np.where(x >= self.hi,
                                                                  np.maximum(g, 0.0), g))
        return float(np.abs(pg).max()) if pg.size else 0.0


def quadratic(inst: Instance, p_right: np.ndarray, p_up: np.ndarray,
              q: np.ndarray | None = None) -> Quadratic:
    """The polish QP of the jumps (and stroke choices ``q``) as a :class:`Quadratic`."""
    A, b = polish_system(inst, p_right, p_up, q)
    At = A.T.tocsr()
    lo, hi = box_bounds(inst)
    return Quadratic((At @ A).tocsr(), At @ b, float(b @ b), lo, hi)


#: Side (pixels) of the blocks whose connected parts are the coarse space's aggregates.
COARSE_BLOCK = 8
#: Below this many free pixels the polish uses plain Jacobi (a coarse solve costs more there).
COARSE_MIN_PIXELS = 2048


def coarse_space(inst: Instance, p_right: np.ndarray, p_up: np.ndarray,
                 block: int = COARSE_BLOCK, extra: int = 0) -> sp.csr_matrix:
    """The coarse space of the two-level preconditioner: a prolongation P of shape
    (2|I| + extra, 2 A), A aggregates.

    An aggregate is a connected part (4-neighbours inside the mask) of a ``block`` x ``block``
    pixel block. Its two coarse vectors are the near-null vectors of the polish QP there: alpha
    constant (the alpha terms are a graph Laplacian), and beta with the gauge signs of the
    jumps, s_j = (-1)^p_ij s_i along the block's edges (the beta terms are a Laplacian with
    those signs), from a spanning forest of the block. ``extra`` trailing variables (greedy's
    real jumps t) get zero rows. Vectorised: label and sign propagation over the edge arrays.
    """
    n = inst.n_free
    i, j, p = edge_lists(inst, p_right, p_up)
    ys, xs = np.nonzero(inst.mask)
    blk = (ys // block) * ((inst.width + block - 1) // block) + xs // block
    intra = blk[i] == blk[j]
    ei, ej = i[intra], j[intra]
    sg = np.where(np.asarray(p)[intra] % 2 == 0, 1.0, -1.0)
    lab = np.arange(n)
    for _ in range(2 * block * block):  # min-label propagation: each part gets its least pixel
        new = lab.copy()
        np.minimum.at(new, ei, lab[ej])
        np.minimum.at(new, ej, lab[ei])
        if np.array_equal(new, lab):
            break
        lab = new
    roots, agg = np.unique(lab, return_inverse=True)
    gauge = np.zeros(n)
    gauge[roots] = 1.0
    for _ in range(2 * block * block):  # signs along a breadth-first forest from the roots
        known_i, known_j = gauge[ei] != 0, gauge[ej] != 0
        a = known_i & ~known_j
        gauge[ej[a]] = gauge[ei[a]] * sg[a]
        b = known_j & ~known_i
        gauge[ei[b]] = gauge[ej[b]] * sg[b]
        if not (a.any() or b.any()):
            break
    gauge[gauge == 0] = 1.0
    na = roots.size
    rows = np.arange(2 * n)
    cols = np.concatenate([agg, na + agg])
    vals = np.concatenate([np.ones(n), gauge])
    return sp.csr_matrix((vals, (rows, cols)), shape=(2 * n + extra, 2 * na))


def _face_preconditioner(qff: sp.csr_matrix, coarse: sp.csr_matrix | None) -> Any:
    """Jacobi, plus (with ``coarse``, the face's rows of P) the additive coarse correction
    P (P' Q_FF P)^-1 P' on the aggregates that keep a free variable."""
    diag = qff.diagonal()
    ok = diag > np.finfo(float).tiny  # a denormal diagonal is no term: 1 / it would overflow
    inv = np.where(ok, 1.0 / np.where(ok, diag, 1.0), 1.0)
    if coarse is None:
        return LinearOperator(qff.shape, matvec=lambda v: inv * v)
    pf = coarse[:, np.flatnonzero(coarse.getnnz(axis=0) > 0)].tocsr()
    pt = pf.T.tocsr()
    ac = (pt @ qff @ pf).tocsc()
    # Aggregates of a part without strokes have a singular alpha block (a free rotation).
    ac = ac + sp.identity(ac.shape[0], format="csc") * (1e-12 * max(float(ac.diagonal().max(
        initial=0.0)), 1.0))
    lu = splu(ac, permc_spec="MMD_AT_PLUS_A")
    return LinearOperator(qff.shape, matvec=lambda v: inv * v + pf @ lu.solve(pt @ v))


def gpcg(f: Quadratic, x: np.ndarray, tol: float, max_iter: int, cg_max_iter: int = 200,
         coarse: sp.csr_matrix | None = None, direct_max: int = 0,
         face: FaceFactor | None = None) -> tuple[np.ndarray, int, bool]:
    """Gradient projection + conjugate gradients (More and Toraldo 1991) on a convex box QP.

    Each outer iteration takes projected-gradient steps (exact step along -g on the free
    variables, then projected backtracking) until the active set stops changing, then runs CG
    on the current face's Newton system Q_FF d = -(Qx - c)_F (Jacobi-preconditioned) and a
    projected backtracking line search along d. Decreases are computed exactly as g's + s'Qs
    (no difference of two large function values, whose round-off would stall the search near
    the optimum). Stops when the
    projected gradient's infinity norm is <= tol, or when an iteration no longer moves x.
    ``cg_max_iter`` caps each CG phase. With ``coarse`` (a prolongation from
    :func:`coarse_space`) the CG phase is preconditioned by Jacobi plus an additive coarse
    correction on the face (two-level additive Schwarz). A face of at most ``direct_max``
    variables is solved exactly instead (:class:`~bendbench.algorithms.linsolve.FaceFactor`:
    one symbolic analysis of Q, a numeric refactorisation per face; ``face``, one made by the
    caller for this Q): for greedy's relaxed solves, where a factorisation costs less than CG's
    iterations.
    """
    lo, hi = f.lo, f.hi
    x = np.clip(x, lo, hi)

    def search(x: np.ndarray, g: np.ndarray, d: np.ndarray, step: float) -> np.ndarray | None:
        """Projected Armijo backtracking along d from x; None when no step decreases f."""
        while step > 1e-14:
            s = np.clip(x + step * d, lo, hi) - x
            gs = float(g @ s)
            if gs < 0 and gs + float(s @ (f.Q @ s)) <= 1e-4 * gs:
                return x + s
            step *= 0.5
        return None

    for it in range(1, max_iter + 1):
        g = f.grad(x)
        if f.projected_grad_norm(x, g) <= tol:
            return x, it, True
        moved = False
        # -- gradient projection phase
        prev_active = None
        for _ in range(8):
            binding = ((x <= lo) & (g > 0)) | ((x >= hi) & (g < 0))
            d = np.where(binding, 0.0, -g)
            curv = 2.0 * float(d @ (f.Q @ d))
            if curv <= 0:
                break
            xn = search(x, g, d, float(d @ d) / curv)
            if xn is None:
                break
            x, moved = xn, True
            g = f.grad(x)
            active = (x <= lo) | (x >= hi)
            if prev_active is not None and np.array_equal(active, prev_active):
                break
            prev_active = active
        # -- conjugate gradient phase on the current face
        free = ~((x <= lo) | (x >= hi))
        if free.any():
            idx = np.flatnonzero(free)
            if idx.size <= direct_max:
                face = face or FaceFactor(f.Q)
                d_f = face.solve(free, -0.5 * g[idx])
            else:
                qff = f.Q[idx][:, idx]
                prec = _face_preconditioner(qff, None if coarse is None else coarse[idx])
                d_f, _ = cg(qff, -0.5 * g[idx], rtol=1e-3, maxiter=cg_max_iter, M=prec)
            d = np.zeros_like(x)
            d[idx] = d_f
            xn = search(x, g, d, 1.0)
            if xn is not None:
                x, moved = xn, True
        if not moved:
            break
    return x, max_iter, f.projected_grad_norm(x, f.grad(x)) <= tol


def _nlopt_lbfgs(f: Quadratic, x: np.ndarray, tol: float, max_iter: int
                 ) -> tuple[np.ndarray, int, bool]:
    n = x.size
    opt = nlopt.opt(nlopt.LD_LBFGS, n)
    opt.set_lower_bounds(f.lo)
    opt.set_upper_bounds(f.hi)
    count = [0]
    best: list[Any] = [np.inf, np.clip(x, f.lo, f.hi)]

    def obj(v: np.ndarray, grad: np.ndarray) -> float:
        count[0] += 1
        qv = f.Q @ v
        if grad.size:
            grad[:] = 2.0 * (qv - f.c)
        val = float(v @ qv - 2 * f.c @ v + f.d)
        if val < best[0]:
            best[0], best[1] = val, v.copy()
        return val

    opt.set_min_objective(obj)
    opt.set_ftol_rel(1e-15)
    opt.set_xtol_rel(0.0)
    opt.set_maxeval(max_iter)
    opt.set_vector_storage(20)
    try:
        xs = opt.optimize(np.clip(x, f.lo, f.hi))
    except (nlopt.RoundoffLimited, nlopt.exception):
        xs = best[1]  # nlopt gives up on degenerate (flat) problems; keep its best point
    xs = np.clip(xs, f.lo, f.hi)
    return xs, count[0], f.projected_grad_norm(xs, f.grad(xs)) <= tol


def _scipy_lbfgsb(f: Quadratic, x: np.ndarray, tol: float, max_iter: int
                  ) -> tuple[np.ndarray, int, bool]:
    def fg(v: np.ndarray) -> tuple[float, np.ndarray]:
        qv = f.Q @ v
        return float(v @ qv - 2 * f.c @ v + f.d), 2.0 * (qv - f.c)

    res = minimize(fg, np.clip(x, f.lo, f.hi), jac=True, method="L-BFGS-B",
                   bounds=list(zip(f.lo, f.hi, strict=True)),
                   options={"maxiter": max_iter, "ftol": 1e-15, "gtol": tol, "maxcor": 20})
    xs = np.clip(res.x, f.lo, f.hi)
    return xs, int(res.nit), f.projected_grad_norm(xs, f.grad(xs)) <= tol


def _highs_qp(f: Quadratic, x: np.ndarray, tol: float, max_iter: int, time_limit: float
              ) -> tuple[np.ndarray, int, bool]:
    n = x.size
    h = highspy.Highs()
    h.setOptionValue("output_flag", False)
    h.setOptionValue("time_limit", float(time_limit))
    lp = highspy.HighsLp()
    lp.num_col_ = n
    lp.num_row_ = 0
    lp.col_cost_ = -2.0 * f.c
    lp.col_lower_ = f.lo
    lp.col_upper_ = f.hi
    lp.offset_ = f.d
    hess = highspy.HighsHessian()
    # HiGHS minimises c'x + 1/2 x'Hx with H lower triangular (column-wise): H = 2Q.
    lower = sp.tril(2.0 * f.Q).tocsc()
    hess.dim_ = n
    hess.format_ = highspy.HessianFormat.kTriangular
    hess.start_ = lower.indptr
    hess.index_ = lower.indices
    hess.value_ = lower.data
    model = highspy.HighsModel()
    model.lp_ = lp
    model.hessian_ = hess
    h.passModel(model)
    h.run()
    xs = np.clip(np.array(h.getSolution().col_value), f.lo, f.hi)
    ok = h.getModelStatus() == highspy.HighsModelStatus.kOptimal
    return xs, int(h.getInfo().qp_iteration_count), ok and f.projected_grad_norm(
        xs, f.grad(xs)) <= max(tol, 1e-6)


def polish(inst: Instance, p_right: np.ndarray, p_up: np.ndarray, q: np.ndarray | None = None,
           start: tuple[np.ndarray, np.ndarray] | None = None, method: str = DEFAULT_POLISH,
           tol: float = 1e-8, max_iter: int = 10000, time_limit: float = 600.0) -> PolishResult:
    """Minimise E_angle over the box (1), (2) with the jumps fixed (the polish QP).

    Args:
        inst: the instance.
        p_right: (H, W-1) integer jumps of right edges.
        p_up: (H-1, W) integer jumps of up edges.
        q: (S,) 0/1 stroke direction choices for strokes="either" (None: the first direction).
        start: (alpha, beta), each (H, W), a starting point (default: alpha = pi/4, beta = 0).
        method: one of POLISH_METHODS.
        tol: target infinity norm of the projected gradient.
        max_iter: iteration (or evaluation) cap of the method.
        time_limit: seconds, for HiGHS.
    """
    if method not in POLISH_METHODS:
        raise ValueError(f"polish method must be one of {POLISH_METHODS}, got {method!r}")
    t0 = time.perf_counter()
    if method == "exact":
        alpha, beta, e = polish_exact(inst, p_right, p_up, q)
        return PolishResult(alpha, beta, e, method, 1, time.perf_counter() - t0, True)
    f = quadratic(inst, p_right, p_up, q)
    n = inst.n_free
    if start is None:
        x0 = np.concatenate([np.full(n, math.pi / 4), np.zeros(n)])
    else:
        x0 = np.concatenate([np.asarray(start[0])[inst.mask], np.asarray(start[1])[inst.mask]])
        x0 = np.nan_to_num(x0, nan=0.0)
    if method == "gpcg":
        coarse = (coarse_space(inst, p_right, p_up) if inst.n_free >= COARSE_MIN_PIXELS
                  else None)
        x, it, ok = gpcg(f, x0, tol, max_iter, coarse=coarse)
    elif method == "nlopt_lbfgs":
        x, it, ok = _nlopt_lbfgs(f, x0, tol, max_iter)
    elif method == "scipy_lbfgsb":
        x, it, ok = _scipy_lbfgsb(f, x0, tol, max_iter)
    else:
        x, it, ok = _highs_qp(f, x0, tol, max_iter, time_limit)
    x = np.clip(x, f.lo, f.hi)  # a method's last step may leave the box by a rounding error
    alpha, beta = unpack(inst, x)
    return PolishResult(alpha, beta, f.value(x), method, it, time.perf_counter() - t0, ok)
