"""Raster sketch import: weights, masks, orientation, and theta against known tangents."""

from __future__ import annotations

import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from PIL import Image, ImageDraw

from bendbench.cli import main
from bendbench.ground.errors import FormatError
from bendbench.ground.instance import read_instance
from bendbench.instances.sketch import (
    import_sketch,
    layer_files,
    list_layers,
    sketches_dir,
    structure_tensor_theta,
)

TOL_DEG = 2.5  # degrees; a structure tensor at these scales, on 3 px strokes


def _err(a: np.ndarray, b: np.ndarray | float) -> np.ndarray:
    """Angle differences mod pi, in degrees."""
    return np.degrees(np.abs(np.mod(a - b + math.pi / 2, math.pi) - math.pi / 2))


@pytest.mark.parametrize("deg", [0, 17, 45, 90, 123, 160])
def test_theta_of_a_straight_line(deg: int, tmp_path: Path) -> None:
    t, c, half = math.radians(deg), 80, 70
    im = Image.new("L", (160, 160), 255)
    # image rows run downward: the y-up direction (cos t, sin t) is (cos t, -sin t) on screen
    ImageDraw.Draw(im).line([(c - half * math.cos(t), c + half * math.sin(t)),
                             (c + half * math.cos(t), c - half * math.sin(t))], fill=0, width=3)
    im.save(tmp_path / "l.png")
    inst = import_sketch(tmp_path / "l.png")
    x, y = inst.stroke_x, inst.stroke_y
    inner = np.hypot(x - c, y - (159 - c)) < half - 8  # away from the line's ends
    assert inner.sum() > 100
    assert _err(inst.theta[inner], t).max() < TOL_DEG


@pytest.mark.parametrize("r", [20, 40, 60])
def test_theta_of_a_circle_is_its_tangent(r: int, tmp_path: Path) -> None:
    im = Image.new("L", (160, 160), 255)
    ImageDraw.Draw(im).ellipse([80 - r, 80 - r, 80 + r, 80 + r], outline=0, width=3)
    im.save(tmp_path / "c.png")
    inst = import_sketch(tmp_path / "c.png")
    phi = np.arctan2(inst.stroke_y - 79, inst.stroke_x - 80)  # centre row 80 is y = 79
    assert _err(inst.theta, phi + math.pi / 2).max() < TOL_DEG


def test_weights_mask_and_orientation(tmp_path: Path) -> None:
    grey = np.full((6, 8), 255, np.uint8)
    grey[0, 1] = 0          # black, top row of the image
    grey[5, 6] = 128        # mid grey, bottom row
    grey[3, 3] = 250        # lighter than 0.95: not a stroke
    Image.fromarray(grey).save(tmp_path / "s.png")
    mask = np.full((6, 8), 255, np.uint8)
    mask[:, 7] = 0
    Image.fromarray(mask).save(tmp_path / "m.png")
    inst = import_sketch(tmp_path / "s.png", tmp_path / "m.png")
    assert (inst.width, inst.height, inst.n_free) == (8, 6, 6 * 7)
    got = {(int(x), int(y)): float(w) for x, y, w in zip(inst.stroke_x, inst.stroke_y,
                                                        inst.weight, strict=True)}
    assert set(got) == {(1, 5), (6, 0)}  # image row 0 is the top: y = H - 1
    assert got[(1, 5)] == pytest.approx(1.0)
    assert got[(6, 0)] == pytest.approx(((1 - 128 / 255) - 0.05) / 0.95)
    small = import_sketch(tmp_path / "s.png", tmp_path / "m.png", downsample=2)
    assert (small.width, small.height) == (4, 3)


def test_cli_import_sketch_and_bad_input(tmp_path: Path) -> None:
    Image.new("L", (20, 10), 255).save(tmp_path / "blank.png")
    im = Image.new("L", (20, 10), 255)
    ImageDraw.Draw(im).line([(2, 5), (18, 5)], fill=0, width=2)
    im.save(tmp_path / "s.png")
    Image.new("L", (20, 12), 255).save(tmp_path / "m_wrong.png")
    out = tmp_path / "i.json"
    assert main(["import-sketch", str(tmp_path / "s.png"), "--mask", str(tmp_path / "blank.png"),
                 "-o", str(out)]) == 0
    assert read_instance(out).n_strokes > 0
    assert main(["import-sketch", str(tmp_path / "s.png"), "--mask",
                 str(tmp_path / "m_wrong.png"), "-o", str(tmp_path / "bad.json")]) == 2
    (tmp_path / "junk.png").write_text("not a png")
    assert main(["import-sketch", str(tmp_path / "junk.png"), "-o",
                 str(tmp_path / "bad.json")]) == 2
    assert not (tmp_path / "bad.json").exists()
    with pytest.raises(FormatError, match="downsample"):
        import_sketch(tmp_path / "s.png", downsample=0)


def test_real_sketches_import_with_the_documented_pixel_counts() -> None:
    root = sketches_dir()
    counts = {"bag/l1": 95779, "bag/l2": 49086, "bracelet/l1": 134593, "chair/l1": 60625,
              "coffee/l2": 67579, "stool/l1": 118124}  # sketches/README.md
    assert set(counts) <= set(list_layers(root))
    for ref, n in counts.items():
        inst = import_sketch(*layer_files(root, ref))
        assert inst.n_free == n
        assert 0 < inst.n_strokes < n


def test_the_repository_carries_its_sketches_and_reads_nothing_outside_it(monkeypatch) -> None:
    """A clone anywhere has the same instance set: the sketches ship in the package, the default
    suite has both of its sketch instances without any environment, and no tracked file refers
    to a folder beside the checkout."""
    import subprocess

    from bendbench.harness.suites import load_suite

    monkeypatch.delenv("BENDBENCH_SKETCHES", raising=False)
    root = sketches_dir()
    assert root == Path(__file__).resolve().parents[1] / "instances" / "sketches"
    assert "sketches/bendfields/*/*.png" in (root.parents[1] / "pyproject.toml").read_text()
    names = {s.name for s in load_suite("default").instances}
    assert {"sketch-chair-l1-d4", "sketch-bag-l2-d4"} <= names
    repo = root.parents[1]
    tracked = subprocess.run(["git", "ls-files"], cwd=repo, capture_output=True, text=True)
    if tracked.returncode != 0:
        pytest.skip("not a git checkout")
    outside = "../" + "shared"  # split so that this file does not match itself
    hits = [f for f in tracked.stdout.split() if not f.startswith("results/")
            and (repo / f).is_file() and (repo / f).suffix in {".py", ".json", ".md", ".toml",
                                                               ".cff", ".html", ""}
            and outside in (repo / f).read_text(errors="replace")]
    assert hits == []


def test_an_unusable_sketch_folder_is_a_clear_error(monkeypatch, tmp_path) -> None:
    monkeypatch.setenv("BENDBENCH_SKETCHES", str(tmp_path))
    with pytest.raises(FormatError, match="bendfields"):
        sketches_dir()


def _line_art(path: Path, invert: bool = False) -> None:
    im = Image.new("L", (64, 48), 0 if invert else 255)
    d = ImageDraw.Draw(im)
    d.arc([6, 6, 58, 42], 20, 300, fill=255 if invert else 0, width=2)
    d.line([(4, 44), (60, 4)], fill=255 if invert else 0, width=1)
    im.save(path)


def test_an_inverted_sketch_is_refused_and_read_with_invert(tmp_path: Path,
                                                            capsys: pytest.CaptureFixture[str]
                                                            ) -> None:
    _line_art(tmp_path / "dark.png", invert=True)
    _line_art(tmp_path / "light.png")
    out = tmp_path / "i.json"
    assert main(["import-sketch", str(tmp_path / "dark.png"), "-o", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--invert" in err[0] and "inverted" in err[0]
    assert not out.exists()
    assert main(["import-sketch", str(tmp_path / "dark.png"), "--invert", "-o", str(out)]) == 0
    inverted = read_instance(out)
    plain = import_sketch(tmp_path / "light.png")
    assert inverted.n_strokes == plain.n_strokes > 0
    assert np.array_equal(inverted.stroke_x, plain.stroke_x)
    assert np.allclose(inverted.weight, plain.weight)


def test_coverage_over_the_limit_names_the_flags_and_the_threshold_moves_it(tmp_path: Path
                                                                           ) -> None:
    grey = np.full((20, 20), 0.9)  # a light grey sheet: every pixel below 0.95
    grey[5:8, :] = 0.0
    Image.fromarray((grey * 255).astype(np.uint8)).save(tmp_path / "grey.png")
    with pytest.raises(FormatError, match=r"--max-coverage 0.5: a lower --threshold"):
        import_sketch(tmp_path / "grey.png")
    inst = import_sketch(tmp_path / "grey.png", threshold=0.5)
    assert inst.n_strokes == 60  # the three dark rows only
    assert np.allclose(inst.weight, 1.0)  # (threshold - grey) / threshold at grey 0
    assert import_sketch(tmp_path / "grey.png", max_coverage=1.0).n_strokes == 400


def test_solve_without_a_solver_says_which_to_use(tmp_path: Path,
                                                  capsys: pytest.CaptureFixture[str]) -> None:
    _line_art(tmp_path / "s.png")
    assert main(["import-sketch", str(tmp_path / "s.png"), "-o", str(tmp_path / "i.json")]) == 0
    capsys.readouterr()
    out = tmp_path / "f.json"
    assert main(["solve", str(tmp_path / "i.json"), "--time-limit", "5", "-o", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--solver corner" in err[0] and "--solver multistart" in err[0]
    assert not out.exists()


@pytest.mark.parametrize("chunk", ["ztxt", "itxt", "iccp"])
def test_png_chunk_bombs_are_one_line_and_exit_2(chunk: str, tmp_path: Path,
                                                 capsys: pytest.CaptureFixture[str]) -> None:
    """A text or colour-profile chunk that decompresses to megabytes (built here)."""
    from PIL import PngImagePlugin

    im = Image.new("L", (20, 10), 255)
    info = PngImagePlugin.PngInfo()
    big = "A" * (3 << 20)
    path = tmp_path / f"{chunk}.png"
    if chunk == "ztxt":
        info.add_text("bomb", big, zip=True)
        im.save(path, pnginfo=info)
    elif chunk == "itxt":
        info.add_itxt("bomb", big, zip=True)
        im.save(path, pnginfo=info)
    else:
        im.save(path, icc_profile=big.encode())
    out = tmp_path / "i.json"
    code = main(["import-sketch", str(path), "-o", str(out)])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and "not a readable image" in err[0]
    assert not out.exists()


def _line_drawing(size: int, invert: bool = False) -> Image.Image:
    """Crisp 1 px arcs and a 2 px line, not antialiased (a clean sketch), black on white."""
    im = Image.new("L", (size, size), 0 if invert else 255)
    d, ink, s = ImageDraw.Draw(im), 255 if invert else 0, size / 256
    for j in range(6):
        d.arc([s * (20 + 10 * j), s * (30 + 8 * j), s * (230 - 6 * j), s * (220 - 9 * j)],
              10 + 20 * j, 200 + 15 * j, fill=ink, width=1)
    d.line([s * 10, s * 240, s * 250, s * 20], fill=ink, width=2)
    return im


@pytest.mark.parametrize("quality", [50, 75, 90])
@pytest.mark.parametrize("invert", [False, True])
def test_a_jpeg_of_a_clean_drawing_has_the_png_s_strokes(quality: int, invert: bool,
                                                         tmp_path: Path) -> None:
    im = _line_drawing(200, invert)  # 200: the last blocks are partial
    im.save(tmp_path / "s.png")
    im.convert("RGB").save(tmp_path / "s.jpg", quality=quality)
    png = import_sketch(tmp_path / "s.png", invert=invert)
    jpg = import_sketch(tmp_path / "s.jpg", invert=invert)
    assert abs(jpg.n_strokes / png.n_strokes - 1) <= 0.05
    if quality <= 75:  # the ringing that is read as background: as decoded, far more strokes
        raw = import_sketch(tmp_path / "s.jpg", invert=invert, dering_jpeg=False)
        assert raw.n_strokes > 1.2 * png.n_strokes


def test_dering_recovers_the_coefficients_and_only_lightens(tmp_path: Path) -> None:
    from bendbench.instances.sketch import _dct_blocks, dering, load_strokes
    _line_drawing(120).convert("RGB").save(tmp_path / "s.jpg", quality=60)
    grey, table = load_strokes(tmp_path / "s.jpg")
    assert table is not None and table.shape == (8, 8)
    # where the decoder clipped nothing, the luma's coefficients sit on the file's
    # quantisation grid (off it by the decoder's rounding to 8 bits, far less than half a step)
    yy, xx = np.mgrid[0:120, 0:120]
    wave = 0.5 + 0.3 * np.sin(xx / 7.0) * np.cos(yy / 5.0)
    Image.fromarray(np.uint8(np.round(255 * wave))).save(tmp_path / "w.jpg", quality=60)
    smooth, table_w = load_strokes(tmp_path / "w.jpg")
    assert table_w is not None and smooth.min() > 0.1 and smooth.max() < 0.9
    c = _dct_blocks(smooth - 128 / 255) / table_w
    assert np.abs(c - np.round(c)).max() < 0.25
    out = dering(grey, table)
    assert (out >= grey).all() and ((out == grey) | (out == 1.0)).all()
    assert (out > grey).any()
    flat = np.full((40, 40), 0.7)  # no block overshoots: nothing changes
    assert (dering(flat, table) == flat).all()
    assert load_strokes(tmp_path / "s.jpg")[1] is not None
    Image.open(tmp_path / "s.jpg").save(tmp_path / "s.png")
    assert load_strokes(tmp_path / "s.png")[1] is None  # a PNG is read as it is


def test_stroke_angles_do_not_depend_on_the_processors_simd() -> None:
    """The same image gives the same angles, bit for bit, with NumPy's AVX-512 loops switched
    off (another machine's dispatch): an instance's digest is of its bits, and a sketch
    imported elsewhere must be the same instance. np.arctan2's AVX-512 loop differs from
    the scalar one in the last bit. Without AVX-512 here both runs would take the same loops:
    skipped."""
    try:
        from numpy._core._multiarray_umath import __cpu_features__ as have
    except ImportError:  # NumPy 1.x
        from numpy.core._multiarray_umath import __cpu_features__ as have

    wide = [k for k in ("X86_V4", "AVX512_SPR", "AVX512_ICL", "AVX512_CNL", "AVX512_CLX",
                        "AVX512_SKX", "AVX512F") if have.get(k)]
    if not wide:
        pytest.skip("no AVX-512 on this machine: NumPy dispatches the same loops either way")
    rng = np.random.default_rng(3)
    dark = rng.random((48, 40))
    here = structure_tensor_theta(dark).tobytes().hex()
    code = ("import sys, numpy as np\n"
            "from bendbench.instances.sketch import structure_tensor_theta\n"
            "dark = np.random.default_rng(3).random((48, 40))\n"
            "sys.stdout.write(structure_tensor_theta(dark).tobytes().hex())\n")
    env = {**os.environ, "NPY_DISABLE_CPU_FEATURES": " ".join(wide)}
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                         timeout=120, check=True).stdout
    assert out == here
