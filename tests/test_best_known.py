"""The committed best-known values hold against a plain multi-start written apart from the
project's search (issue: best known values that a plain multi-start cannot beat).

The independent search: 30 starts, each uniform in the box (every pixel on its own, or one
cross for the whole grid), its best jumps (each edge's term (4) least over {-1, 0, 1}, computed
here from the energy's edge terms), then alternating descent (the polish QP with the jumps
fixed, then the best jumps again) while E_angle drops. No point it finds may lie below
results/best.json's E_angle of its instance by more than 1e-6 relative. The default run checks
the two instances the issue names and one of 4x4, 8x8 and 16x16; the slow run every
instance.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from bendbench.algorithms.polish import polish
from bendbench.ground.energy import edge_energies, energy
from bendbench.ground.instance import Instance
from bendbench.harness.best import load_best
from bendbench.harness.identity import shipped_loaders
from bendbench.harness.rescore import committed_path

#: This test's own seed (not the project search's).
SEED = 20261223
STARTS = 30
RTOL = 1e-6
#: Checked in the default run: the issue's two, and one instance of each grid size.
QUICK = ("arcs-12-s1", "spiral-32-s1-wb1", "crossing-4-s1", "mixed-8-s1", "ellipse-16-s1")


def _best_jumps(inst: Instance, a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    costs = [edge_energies(inst, a, b, np.full(inst.right_edges.shape, p),
                           np.full(inst.up_edges.shape, p)) for p in (0, 1, -1)]
    r = np.array((0, 1, -1))[np.argmin(np.stack([c[0] for c in costs]), axis=0)]
    u = np.array((0, 1, -1))[np.argmin(np.stack([c[1] for c in costs]), axis=0)]
    return np.where(inst.right_edges, r, 0), np.where(inst.up_edges, u, 0)


def plain_multistart(inst: Instance, seed: int, whole: bool) -> float:
    """The least E_angle of :data:`STARTS` descended uniform starts (module doc)."""
    rng = np.random.default_rng(seed)
    shape = inst.mask.shape
    best = math.inf
    for _ in range(STARTS):
        size = () if whole else shape
        a = np.where(inst.mask, rng.uniform(0, math.pi / 2, size), np.nan)
        b = np.where(inst.mask, rng.uniform(-math.pi / 4, math.pi / 4, size), np.nan)
        pr, pu = _best_jumps(inst, a, b)
        e = energy(inst, a, b, pr, pu).E_angle
        for _ in range(200):
            pol = polish(inst, pr, pu, start=(a, b))
            a, b = pol.alpha, pol.beta
            pr, pu = _best_jumps(inst, a, b)
            new = energy(inst, a, b, pr, pu).E_angle
            if not new < e - 1e-12 * max(e, 1.0):
                e = min(e, new)
                break
            e = new
        best = min(best, e)
    return best


def _committed() -> dict:
    path = committed_path()
    assert path is not None
    return load_best(path)["instances"]


def _check(key: str) -> None:
    entry = _committed()[key]
    load = shipped_loaders().get(key)
    assert load is not None, f"no shipped suite or library makes {key}"
    inst = load()
    assert inst.content_sha256 == entry["sha256"]
    for whole in (False, True):
        found = plain_multistart(inst, SEED, whole)
        assert found >= entry["E_angle"] * (1 - RTOL) - 1e-12, (key, whole, found,
                                                               entry["E_angle"])


@pytest.mark.parametrize("key", QUICK)
def test_a_plain_multistart_finds_nothing_below_the_best_known(key: str) -> None:
    _check(key)


def _all_keys() -> list[str]:
    return sorted(k for k in _committed() if k not in QUICK)


@pytest.mark.slow
@pytest.mark.parametrize("key", _all_keys())
def test_a_plain_multistart_finds_nothing_below_any_best_known(key: str) -> None:
    _check(key)


if __name__ == "__main__":  # the figures README quotes: python tests/test_best_known.py KEY...
    import sys

    committed = _committed()
    for key in sys.argv[1:]:
        inst = shipped_loaders()[key]()
        found = [plain_multistart(inst, SEED, whole) for whole in (False, True)]
        print(f"{key}: per pixel {found[0]:.4g}, one cross {found[1]:.4g}, best known "
              f"{committed[key]['E_angle']:.4g}")
