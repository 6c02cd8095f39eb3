"""CHOLMOD's rank-k update of a factorisation against a new numeric factorisation, on the polish
system of a real sketch: whether greedy's rounds could update one factor instead of refactoring.

Usage: python benchmarks/updown.py [--sketch sketch-chair-l1] [--edges 10 170 340]
       [--repeats 3] [--out FILE.md]

A round of faithful greedy stitches about 170 edges on chair l1 (46,484 stitched over 278
rounds). Each stitched edge adds two rank-1 terms to the system (its alpha and its beta
difference), so a round is a rank-2k update for k edges. For each k: the system without k
random edges' terms is factored; then (a) its factor is updated by those terms
(``Factor.update_inplace``: CHOLMOD's ``cholmod_updown``) and (b) the whole system is
factored numerically from a kept symbolic analysis of its pattern (``Factor.cholesky_inplace``),
the refactorisation greedy makes. Medians over the repeats, one BLAS thread; the solves of
both factors agree to the printed relative difference.

Needs scikit-sparse, which exposes ``cholmod_updown`` (cvxopt does not); it has no wheel
here: ``apt-get install libsuitesparse-dev`` and ``pip install scikit-sparse==0.4.15``
(0.5 needs SuiteSparse 7; Debian 12 has 5.12). Without it this script says so and exits 2.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time

import numpy as np
import scipy.sparse as sp
from benchkit import made_by, publish
from threadpoolctl import threadpool_limits

from bendbench.algorithms.polish import edge_lists, quadratic
from bendbench.instances.sketch import full_size_layers

#: Each edge term 2 (u_i - u_j)^2 is the rank-1 term c c' with c = sqrt(2) (e_i - e_j).
SQRT2 = float(np.sqrt(2.0))


def main() -> int:
    """Time update against refactorisation for each edge count; print a Markdown table."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sketch", default="sketch-chair-l1")
    ap.add_argument("--edges", type=int, nargs="+", default=[10, 170, 340])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--out")
    args = ap.parse_args()
    try:
        from sksparse.cholmod import analyze, cholesky
    except ImportError:
        print("updown.py: needs scikit-sparse (see its docstring)", file=sys.stderr)
        return 2
    threadpool_limits(1)
    layers = [i for i in full_size_layers() if i.name == args.sketch]
    if not layers:
        print(f"updown.py: no sketch layer {args.sketch!r}", file=sys.stderr)
        return 2
    inst = layers[0]
    H, W = inst.height, inst.width
    zr, zu = np.zeros((H, W - 1), int), np.zeros((H - 1, W), int)
    Q = quadratic(inst, zr, zu).Q.tocsc()
    i, j, _ = edge_lists(inst, zr, zu)
    n, N = inst.n_free, Q.shape[0]
    rng = np.random.default_rng(0)
    rows = ["| edges k | rank 2k | update (s) | refactorisation (s) | update / refactorisation "
            "| relative difference |", "|---:|---:|---:|---:|---:|---:|"]
    for k in args.edges:
        upd, ref, diff = [], [], 0.0
        for _ in range(args.repeats):
            pick = rng.choice(i.size, size=k, replace=False)
            r = np.concatenate([i[pick], j[pick], n + i[pick], n + j[pick]])
            c = np.concatenate([np.arange(k), np.arange(k), k + np.arange(k), k + np.arange(k)])
            v = SQRT2 * np.concatenate([np.ones(k), -np.ones(k), np.ones(k), -np.ones(k)])
            C = sp.csc_matrix((v, (r, c)), shape=(N, 2 * k))
            shift = sp.identity(N, format="csc") * 1e-9
            Q0 = (Q - C @ C.T + shift).tocsc()
            Q1 = (Q + shift).tocsc()
            F = cholesky(Q0, ordering_method="amd")
            G = analyze(Q1, ordering_method="amd")  # the whole system's pattern, as greedy's
            t = time.perf_counter()
            F.update_inplace(C)
            upd.append(time.perf_counter() - t)
            t = time.perf_counter()
            G.cholesky_inplace(Q1)
            ref.append(time.perf_counter() - t)
            b = rng.normal(size=N)
            x1, x2 = F(b), G(b)
            diff = max(diff, float(np.abs(x1 - x2).max() / np.abs(x2).max()))
        u, f = statistics.median(upd), statistics.median(ref)
        rows.append(f"| {k} | {2 * k} | {u:.3f} | {f:.3f} | {u / f:.2f} | {diff:.1e} |")
        print(rows[-1], file=sys.stderr, flush=True)
    text = "\n".join([
        "# CHOLMOD rank-k update against refactorisation", "",
        f"{made_by()}, one BLAS thread; {args.sketch}'s polish system "
        f"({N} unknowns); medians over {args.repeats} repeats (see the script's docstring).",
        "", *rows, ""])
    return publish(text, args.out)

if __name__ == "__main__":
    raise SystemExit(main())
