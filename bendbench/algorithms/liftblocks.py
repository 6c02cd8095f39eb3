"""The lift bound on blocks: each block of a tiling as an instance of its own, its lift bound
(:func:`~bendbench.algorithms.faceindex.lift_bound`) against the reference's energy there,
the blocks' bounds summed and combined with the fold (``bendbench bound --method
lift-blocks``)."""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from bendbench.ground.energy import energy
from bendbench.ground.instance import Instance

from .decompose import tile_blocks
from .faceindex import lift_bound
from .foldbound import fold_bound, split_bound


@dataclass(frozen=True)
class LiftBlocks:
    """:func:`lift_blocks`' answer: each block's bound (K,), whether each reached its share of
    the reference (K,), their sum, the fold and blocks combined (``split``, at shares
    ``lam``), and each block's figures."""

    bounds: np.ndarray
    reached: np.ndarray
    plain: float
    split: float
    lam: np.ndarray
    figures: list[dict[str, Any]]


def sub_instance(inst: Instance, block: np.ndarray, k: int) -> tuple[Instance, tuple[slice,
                                                                                     slice]]:
    """Block ``k`` of ``block`` (n,) as an instance of its own: its pixels (within their
    bounding box), its strokes, w_beta; the edges to other blocks left out. With the box's
    (rows, columns) slices."""
    ys, xs = np.nonzero(inst.mask)
    mine = block == k
    y0, y1, x0, x1 = ys[mine].min(), ys[mine].max() + 1, xs[mine].min(), xs[mine].max() + 1
    mask = np.zeros((y1 - y0, x1 - x0), dtype=bool)
    mask[ys[mine] - y0, xs[mine] - x0] = True
    idx = np.full(inst.mask.shape, -1, dtype=np.int64)
    idx[inst.mask] = block
    keep = idx[inst.stroke_y, inst.stroke_x] == k
    sub = Instance(name=f"{inst.name}-block{k}", width=int(x1 - x0), height=int(y1 - y0),
                   mask=mask, stroke_x=inst.stroke_x[keep] - x0,
                   stroke_y=inst.stroke_y[keep] - y0, theta=inst.theta[keep],
                   weight=inst.weight[keep], w_beta=inst.w_beta)
    return sub, (slice(int(y0), int(y1)), slice(int(x0), int(x1)))


def lift_blocks(inst: Instance, shape: tuple[int, int], ref: tuple[np.ndarray, ...],
                time_limit: float) -> LiftBlocks:
    """The lift bound on each block of ``shape`` (:func:`~bendbench.algorithms.decompose.
    tile_blocks`) as an instance of its own (the edges between blocks left out: each >= 0,
    so the blocks' minima sum to at most min E_angle), each against the reference point's
    energy on it with an even share of the time left, at least its fold bound; their sum,
    and the fold and the blocks combined (:func:`~bendbench.algorithms.foldbound.split_bound`:
    a block's own minimum is its plain subproblem's, whose copies of the cut edges are free)."""
    t0 = time.perf_counter()
    block = tile_blocks(inst, shape)
    K = int(block.max()) + 1
    alpha, beta, pr, pu = ref
    bounds, reached, figures = np.zeros(K), np.zeros(K, dtype=bool), []
    for k in range(K):
        sub, (ry, rx) = sub_instance(inst, block, k)
        share = (time_limit - (time.perf_counter() - t0)) / (K - k)
        if sub.n_strokes == 0:
            figures.append({"block": k})
            continue
        point = (np.where(sub.mask, alpha[ry, rx], 0.0), np.where(sub.mask, beta[ry, rx], 0.0),
                 pr[ry, rx.start:rx.stop - 1],
                 pu[ry.start:ry.stop - 1, rx])
        U = energy(sub, *point).E_angle
        fb = fold_bound(sub).bound
        out = lift_bound(sub, U, fb, max(share, 1e-3))
        bounds[k] = max(fb, out.bound)
        reached[k] = bounds[k] >= U * (1 - 1e-4) - 1e-12
        figures.append({"block": k, "upper": U, "fold_bound": fb, **out.figures})
    split = split_bound(inst, block, bounds)
    return LiftBlocks(bounds, reached, float(bounds.sum()), split.bound, split.lam,
                      figures)
