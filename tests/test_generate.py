"""Synthetic sketches: determinism, theta wrapping and exact tangents, holes, masks, options."""

from __future__ import annotations

import hashlib
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import ndimage

from bendbench.ground.errors import FormatError
from bendbench.ground.instance import THETA_HI, THETA_LO, read_instance, wrap_theta
from bendbench.instances import FAMILIES, generate
from bendbench.instances.geometry import MASKS, ellipse_arc, rasterise, segment
from bendbench.instances.library import instance_bytes
from conftest import run_main

REQUIRED = {"lines", "arcs", "ellipse", "waves", "crossing", "spiral", "mixed"}


def test_required_families_registered() -> None:
    assert REQUIRED <= set(FAMILIES)
    assert {"full", "disc", "blob"} <= set(MASKS)


@pytest.mark.parametrize("family", sorted(REQUIRED))
def test_same_arguments_same_bytes_other_seed_other_bytes(family: str) -> None:
    a = instance_bytes(generate(family, 24, seed=7, mask="blob", noise=0.05, gaps=0.1))
    b = instance_bytes(generate(family, 24, seed=7, mask="blob", noise=0.05, gaps=0.1))
    c = instance_bytes(generate(family, 24, seed=8, mask="blob", noise=0.05, gaps=0.1))
    assert a == b
    assert a != c


def test_cli_generate_matches_library_function(tmp_path: Path) -> None:
    out = tmp_path / "w.json"
    res = subprocess.run([sys.executable, "-m", "bendbench", "generate", "--family", "waves",
                          "--size", "20x12", "--seed", "3", "--mask", "disc", "-o", str(out)],
                         capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr
    want = instance_bytes(generate("waves", 20, 12, seed=3, mask="disc"))
    assert hashlib.sha256(out.read_bytes()).digest() == hashlib.sha256(want).digest()
    inst = read_instance(out)
    assert (inst.width, inst.height) == (20, 12) and inst.name == "waves-20x12-disc-s3"


def test_cli_generate_unknown_family_is_status_2(tmp_path: Path) -> None:
    res = run_main("generate", "--family", "zigzag", "--size", "8", "-o",
                   str(tmp_path / "x.json"))
    assert res.returncode == 2 and "zigzag" in res.stderr
    assert not (tmp_path / "x.json").exists()


@pytest.mark.parametrize("kw,field", [({"mask": "star"}, "--mask"), ({"noise": -1.0}, "--noise"),
                                      ({"gaps": 1.0}, "--gaps"), ({"w_beta": -1.0}, "--w-beta")])
def test_bad_generator_options(kw: dict, field: str) -> None:
    with pytest.raises(FormatError) as info:
        generate("lines", 8, **kw)
    assert info.value.field == field


@settings(max_examples=200, deadline=None)
@given(st.floats(-1e3, 1e3))
def test_wrap_theta_range_and_congruence(t: float) -> None:
    w = float(wrap_theta(t))
    assert THETA_LO <= w < THETA_HI
    k = (t - w) / math.pi
    assert abs(k - round(k)) < 1e-9


@pytest.mark.parametrize("family", sorted(REQUIRED))
def test_generated_theta_wrapped(family: str) -> None:
    inst = generate(family, 48, seed=5, noise=0.3)
    assert inst.n_strokes > 0
    assert (inst.theta >= THETA_LO).all() and (inst.theta < THETA_HI).all()


def angle_diff_mod_pi(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    d = np.mod(a - b + math.pi / 2, math.pi) - math.pi / 2
    return np.abs(d)


def test_circle_theta_is_exact_tangent() -> None:
    W = H = 64
    cx, cy, r = 30.3, 33.7, 21.0
    s = rasterise([ellipse_arc(cx, cy, r, r, 0.0, 0.0, 2 * math.pi)], W, H,
                  np.ones((H, W), bool))
    # The tangent was taken at a sample inside the pixel, within 1/sqrt(2) of its centre, so it
    # is perpendicular to the radius through the centre up to asin(0.71 / (r - 0.71)).
    px, py = s.x + 0.5, s.y + 0.5
    radial = np.arctan2(py - cy, px - cx)
    err = angle_diff_mod_pi(s.theta, radial + math.pi / 2)
    assert err.max() <= math.asin(0.71 / (r - 0.71)) + 1e-12
    # and every pixel it crosses is near the circle
    dist = np.hypot(px - cx, py - cy)
    assert np.abs(dist - r).max() <= 0.71


@settings(max_examples=40, deadline=None)
@given(st.floats(0, 2 * math.pi), st.floats(3, 18), st.floats(20, 44), st.floats(20, 44))
def test_rasterised_curve_has_no_holes(t0: float, r: float, cx: float, cy: float) -> None:
    W = H = 64
    s = rasterise([ellipse_arc(cx, cy, r, r * 0.7, 0.4, t0, t0 + 4.0)], W, H,
                  np.ones((H, W), bool))
    img = np.zeros((H, W), bool)
    img[s.y, s.x] = True
    _, n = ndimage.label(img, structure=np.ones((3, 3)))
    assert n == 1


def test_segment_pixels_are_8_connected_and_thin() -> None:
    s = rasterise([segment(1.2, 2.7, 30.9, 17.1)], 32, 32, np.ones((32, 32), bool))
    img = np.zeros((32, 32), bool)
    img[s.y, s.x] = True
    assert ndimage.label(img, structure=np.ones((3, 3)))[1] == 1
    assert set(s.x.tolist()) == set(range(1, 31))  # every column crossed, none skipped
    assert np.allclose(s.theta, math.atan2(17.1 - 2.7, 30.9 - 1.2), atol=1e-12)


@pytest.mark.parametrize("mask", ["disc", "blob"])
def test_masks_are_connected_and_strokes_inside(mask: str) -> None:
    inst = generate("crossing", 40, seed=3, mask=mask)
    assert 0.2 < inst.mask.mean() < 0.9
    assert ndimage.label(inst.mask)[1] == 1
    assert inst.mask[inst.stroke_y, inst.stroke_x].all()


def test_gaps_remove_stroke_pixels_only() -> None:
    full = generate("waves", 48, seed=2)
    gapped = generate("waves", 48, seed=2, gaps=0.3)
    a = set(zip(full.stroke_x.tolist(), full.stroke_y.tolist(), strict=True))
    b = set(zip(gapped.stroke_x.tolist(), gapped.stroke_y.tolist(), strict=True))
    assert b < a and len(b) < 0.85 * len(a)


def test_noise_is_bounded_and_changes_theta() -> None:
    clean = generate("arcs", 48, seed=2)
    noisy = generate("arcs", 48, seed=2, noise=0.2)
    np.testing.assert_array_equal(clean.stroke_x, noisy.stroke_x)
    d = angle_diff_mod_pi(noisy.theta, clean.theta)
    assert d.max() <= 0.2 + 1e-11 and d.mean() > 0.05
