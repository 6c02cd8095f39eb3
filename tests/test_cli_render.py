"""evaluate --json reports the energy code's numbers; render draws both directions."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from PIL import Image

from bendbench.ground.energy import energy
from bendbench.ground.solution import Solution
from bendbench.harness.render import render
from bendbench.instances import generate
from conftest import random_point, run_main


def test_evaluate_json_equals_energy(tmp_path: Path, rng: np.random.Generator) -> None:
    inst = generate("spiral", 10, seed=1, mask="disc")
    alpha, beta, pr, pu = random_point(inst, rng, p_range=2)
    inst.write(tmp_path / "i.json")
    Solution(inst.name, alpha, beta, pr, pu).write(tmp_path / "s.json", inst)
    res = run_main("evaluate", str(tmp_path / "i.json"), str(tmp_path / "s.json"), "--json")
    assert res.returncode == 0, res.stderr
    out = json.loads(res.stdout)
    assert list(out) == ["E_angle", "E_smooth", "E_strokes", "E_beta", "E_L1"]
    e = energy(inst, alpha, beta, pr, pu).as_dict()
    assert all(out[k] == e[k] for k in out)  # exact: JSON floats round-trip


def _colour_fraction(path: Path, rgb: tuple[int, int, int]) -> float:
    img = np.asarray(Image.open(path).convert("RGB")).astype(int)
    return float((np.abs(img - np.array(rgb)).sum(-1) < 40).mean())


def test_render_draws_both_cross_directions(tmp_path: Path, rng: np.random.Generator) -> None:
    inst = generate("arcs", 24, seed=1)
    alpha, beta, pr, pu = random_point(inst, rng)
    render(inst, tmp_path / "plain.png")
    render(inst, tmp_path / "field.png", Solution(inst.name, alpha, beta, pr, pu))
    red, blue = (0xD6, 0x27, 0x28), (0x1F, 0x77, 0xB4)
    assert _colour_fraction(tmp_path / "plain.png", red) == 0
    assert _colour_fraction(tmp_path / "plain.png", blue) == 0
    assert _colour_fraction(tmp_path / "field.png", red) > 0.002
    assert _colour_fraction(tmp_path / "field.png", blue) > 0.002


def test_render_cli_refuses_non_png(tmp_path: Path) -> None:
    generate("lines", 8, seed=1).write(tmp_path / "i.json")
    res = run_main("render", str(tmp_path / "i.json"), "-o", str(tmp_path / "x.jpg"))
    assert res.returncode == 2 and not (tmp_path / "x.jpg").exists()


def test_evaluate_either_strokes_never_exceeds_first(tmp_path: Path,
                                                     rng: np.random.Generator) -> None:
    inst = generate("crossing", 12, seed=2)
    alpha, beta, pr, pu = random_point(inst, rng)
    inst.write(tmp_path / "i.json")
    Solution(inst.name, alpha, beta, pr, pu).write(tmp_path / "s.json", inst)
    outs = {}
    for mode in ("first", "either"):
        res = run_main("evaluate", str(tmp_path / "i.json"), str(tmp_path / "s.json"),
                       "--json", "--strokes", mode)
        assert res.returncode == 0, res.stderr
        outs[mode] = json.loads(res.stdout)
    assert outs["either"]["E_smooth"] == outs["first"]["E_smooth"]
    assert outs["either"]["E_strokes"] < outs["first"]["E_strokes"]


def test_streamlines_follow_the_field_and_stay_in_the_mask() -> None:
    import math

    import numpy as np

    from bendbench.harness.render import streamlines
    from bendbench.instances import generate

    inst = generate("arcs", 40, seed=1, mask="disc")
    a0 = 0.3
    alpha = np.where(inst.mask, a0, np.nan)
    beta = np.where(inst.mask, 0.1, np.nan)  # sheared: directions a0 + 0.1 and a0 + pi/2 - 0.1
    lines = streamlines(inst, np.nan_to_num(alpha), np.nan_to_num(beta), spacing=4)
    # a disc 40 pixels across, lines 4 apart: about ten long lines of each family
    assert len(lines) >= 12
    assert np.median([len(line) for line in lines]) * 0.5 > 15  # long lines, not dashes
    dirs = np.array([a0 + 0.1, a0 + math.pi / 2 - 0.1])
    family: dict[int, list[np.ndarray]] = {0: [], 1: []}
    for line in lines:
        seg = np.diff(line, axis=0)
        ang = np.arctan2(seg[:, 1], seg[:, 0])
        d = np.abs(np.mod(ang[:, None] - dirs[None, :] + math.pi / 2, math.pi) - math.pi / 2)
        assert d.min(axis=1).max() < 1e-9  # every step along one of the two directions
        ix, iy = np.floor(line[:, 0]).astype(int), np.floor(line[:, 1]).astype(int)
        assert inst.mask[iy, ix].all()
        family[int(np.argmin(d[0]))].append(line)
    # evenly spaced: points of two lines of one family stay at least spacing / 2 apart
    from scipy.spatial import cKDTree

    for group in family.values():
        for a in range(len(group)):
            others = [g for b, g in enumerate(group) if b != a]
            if others:
                dist, _ = cKDTree(np.concatenate(others)).query(group[a])
                assert dist.min() >= 2.0 - 1e-9


def test_render_hatching_needs_a_solution(tmp_path: Path) -> None:
    from bendbench.cli import main

    inst = tmp_path / "i.json"
    assert main(["generate", "--family", "arcs", "--size", "16", "--seed", "1", "-o",
                 str(inst)]) == 0
    assert main(["render", str(inst), "--style", "hatching", "-o",
                 str(tmp_path / "h.png")]) == 2
    assert not (tmp_path / "h.png").exists()


def test_a_hatching_spacing_too_fine_for_the_grid_is_refused_before_drawing(
        tmp_path: Path) -> None:
    """--spacing 1e-4 asked for 23.8 GiB: the spacing is checked against the grid first."""
    from bendbench.cli import main

    inst = tmp_path / "i.json"
    assert main(["generate", "--family", "arcs", "--size", "8", "-o", str(inst)]) == 0
    sol = tmp_path / "s.json"
    assert main(["solve", str(inst), "--solver", "corner", "--time-limit", "10", "-o",
                 str(sol)]) == 0
    for bad in ("1e-4", "0.2", "inf"):
        assert main(["render", str(inst), str(sol), "--style", "hatching", "--spacing", bad,
                     "-o", str(tmp_path / "h.png")]) == 2
    assert not (tmp_path / "h.png").exists()
