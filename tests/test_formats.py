"""Instance and solution files: round trips, every rejection, atomic writes, the CLI's errors."""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from bendbench.ground.errors import FormatError
from bendbench.ground.instance import read_instance
from bendbench.ground.jsonio import atomic_open
from bendbench.ground.solution import Solution, read_solution
from bendbench.instances import generate
from conftest import random_point, run_main, tiny


def masked_instance() -> Any:
    mask = np.array([[1, 1, 1], [1, 0, 1]], dtype=bool)  # row y = 0 first
    return tiny(3, 2, [(0, 0, 0.25, 1.0), (2, 1, 2.0, 0.5)], mask=mask, name="masked")


def test_instance_round_trip(tmp_path: Path) -> None:
    inst = generate("mixed", 12, 9, seed=4, mask="blob", noise=0.1, gaps=0.1, w_beta=0.01)
    path = tmp_path / "i.json"
    inst.write(path)
    back = read_instance(path)
    assert (back.name, back.width, back.height, back.w_beta) == (inst.name, 12, 9, 0.01)
    np.testing.assert_array_equal(back.mask, inst.mask)
    for a in ("stroke_x", "stroke_y", "theta", "weight"):
        np.testing.assert_array_equal(getattr(back, a), getattr(inst, a))
    assert back.source == inst.source
    back.write(tmp_path / "j.json")
    assert (tmp_path / "j.json").read_bytes() == path.read_bytes()


def test_mask_rows_start_at_y0(tmp_path: Path) -> None:
    inst = masked_instance()
    inst.write(tmp_path / "m.json")
    obj = json.loads((tmp_path / "m.json").read_text())
    assert obj["mask"] == ["111", "101"]
    assert "mask" not in tiny(2, 2, []).to_json()  # a full mask is omitted


def test_solution_round_trip(tmp_path: Path, rng: np.random.Generator) -> None:
    inst = masked_instance()
    alpha, beta, pr, pu = random_point(inst, rng, p_range=3)
    sol = Solution(inst.name, alpha, beta, pr, pu, formulation="milp", solver="highs",
                   status="optimal", objective=1.5, bound=1.25, time_s=0.5,
                   extra={"note": "x"})
    sol.write(tmp_path / "s.json", inst)
    obj = json.loads((tmp_path / "s.json").read_text())
    assert obj["alpha"][4] is None and obj["beta"][4] is None  # (1, 1) is not free
    assert len(obj["p_right"]) == 2 * 2 and len(obj["p_up"]) == 3 * 1
    assert obj["p_up"][1] is None and obj["p_right"][2] is None
    back = read_solution(tmp_path / "s.json", inst)
    np.testing.assert_array_equal(back.alpha, alpha)
    np.testing.assert_array_equal(back.beta, beta)
    np.testing.assert_array_equal(back.p_right, pr)
    np.testing.assert_array_equal(back.p_up, pu)
    assert (back.formulation, back.solver, back.status) == ("milp", "highs", "optimal")
    assert (back.objective, back.bound, back.time_s, back.extra) == (1.5, 1.25, 0.5, {"note": "x"})


# ---- rejections: each case edits a valid file and names the field it must blame ------------
def valid_instance_obj() -> dict[str, Any]:
    return masked_instance().to_json()


def dump(obj: dict[str, Any]) -> str:
    """JSON text; the string "@1e400" becomes the literal 1e400, which parses as infinity."""
    return json.dumps(obj).replace('"@1e400"', "1e400")


def _set(path: str, value: Any) -> Any:
    def edit(obj: dict[str, Any]) -> None:
        *head, last = path.split(".")
        for k in head:
            obj = obj[k]
        obj[last] = value
    return edit


def _delete(path: str) -> Any:
    def edit(obj: dict[str, Any]) -> None:
        *head, last = path.split(".")
        for k in head:
            obj = obj[k]
        del obj[last]
    return edit


INSTANCE_CASES = {
    "missing_format": (_delete("format"), "format"),
    "wrong_format": (_set("format", "bendbench.instance/9"), "format"),
    "missing_name": (_delete("name"), "name"),
    "missing_width": (_delete("width"), "width"),
    "missing_strokes": (_delete("strokes"), "strokes"),
    "missing_strokes_theta": (_delete("strokes.theta"), "strokes.theta"),
    "width_string": (_set("width", "3"), "width"),
    "width_bool": (_set("width", True), "width"),
    "width_float": (_set("width", 3.0), "width"),
    "height_zero": (_set("height", 0), "height"),
    "name_number": (_set("name", 5), "name"),
    "unknown_field": (_set("colour", "red"), "colour"),
    "mask_rows": (_set("mask", ["111"]), "mask"),
    "mask_row_length": (_set("mask", ["111", "10"]), "mask"),
    "mask_characters": (_set("mask", ["111", "1x1"]), "mask"),
    "strokes_lengths": (_set("strokes.y", [0]), "strokes.y"),
    "stroke_x_float": (_set("strokes.x", [0.5, 2]), "strokes.x"),
    "theta_string": (_set("strokes.theta", ["0.1", 2.0]), "strokes.theta"),
    "stroke_outside_grid": (_set("strokes.x", [3, 2]), "strokes"),
    "stroke_negative": (_set("strokes.y", [-1, 1]), "strokes"),
    "stroke_outside_mask": (_set("strokes.x", [1, 1]), "strokes"),
    "stroke_duplicate": (lambda o: o["strokes"].update(x=[0, 0], y=[0, 0]), "strokes"),
    "weight_zero": (_set("strokes.weight", [0.0, 1.0]), "strokes.weight"),
    "weight_negative": (_set("strokes.weight", [1.0, -2.0]), "strokes.weight"),
    "theta_not_wrapped": (_set("strokes.theta", [0.1, 3.0]), "strokes.theta"),
    "theta_huge_is_inf": (_set("strokes.theta", [0.1, "@1e400"]), "strokes.theta"),
    "w_beta_negative": (_set("w_beta", -1.0), "w_beta"),
    "source_not_object": (_set("source", []), "source"),
}


@pytest.mark.parametrize("case", sorted(INSTANCE_CASES))
def test_instance_rejected(case: str, tmp_path: Path) -> None:
    edit, field = INSTANCE_CASES[case]
    obj = valid_instance_obj()
    edit(obj)
    path = tmp_path / "bad.json"
    path.write_text(dump(obj))
    with pytest.raises(FormatError) as info:
        read_instance(path)
    err = info.value
    assert err.path == str(path) and err.field == field
    assert str(err).startswith(f"{path}: {field}: ") and "\n" not in str(err)


@pytest.mark.parametrize("text,what", [
    ('{"format": "bendbench.instance/1", ', "bad JSON"),
    ('{"format": "bendbench.instance/1", "width": NaN}', "NaN"),
    ('{"format": "bendbench.instance/1", "width": Infinity}', "Infinity"),
    ('{"format": "bendbench.instance/1", "format": "x"}', "twice"),
    ("[1, 2]", "object"),
])
def test_instance_rejected_bad_json(text: str, what: str, tmp_path: Path) -> None:
    path = tmp_path / "bad.json"
    path.write_text(text)
    with pytest.raises(FormatError, match=what) as info:
        read_instance(path)
    assert info.value.path == str(path)


def test_missing_file_rejected(tmp_path: Path) -> None:
    with pytest.raises(FormatError, match="cannot read"):
        read_instance(tmp_path / "nope.json")


def valid_solution_obj() -> dict[str, Any]:
    inst = masked_instance()
    alpha, beta, pr, pu = random_point(inst, np.random.default_rng(0))
    return Solution(inst.name, alpha, beta, pr, pu, status="feasible").to_json(inst)


def _at(key: str, index: int, value: Any) -> Any:
    def edit(obj: dict[str, Any]) -> None:
        obj[key][index] = value
    return edit


SOLUTION_CASES = {
    "missing_alpha": (_delete("alpha"), "alpha"),
    "missing_status": (_delete("status"), "status"),
    "wrong_instance": (_set("instance", "other"), "instance"),
    "alpha_length": (lambda o: o["alpha"].pop(), "alpha"),
    "p_right_length": (lambda o: o["p_right"].append(0), "p_right"),
    "p_up_not_list": (_set("p_up", 3), "p_up"),
    "alpha_null_inside": (_at("alpha", 0, None), "alpha"),
    "alpha_outside_mask": (_at("alpha", 4, 0.1), "alpha"),
    "alpha_below_box": (_at("alpha", 0, -0.01), "alpha"),
    "alpha_above_box": (_at("alpha", 1, math.pi / 2 + 1e-6), "alpha"),
    "beta_outside_box": (_at("beta", 2, 0.8), "beta"),
    "beta_inf": (_at("beta", 2, "@1e400"), "beta"),
    "jump_fraction": (_at("p_right", 0, 0.5), "p_right"),
    "jump_float": (_at("p_up", 0, 1.0), "p_up"),
    "jump_on_missing_edge": (_at("p_up", 1, 0), "p_up"),
    "jump_null_on_edge": (_at("p_right", 0, None), "p_right"),
    "alpha_bool": (_at("alpha", 0, True), "alpha"),
    "alpha_string": (_at("alpha", 0, "0.1"), "alpha"),
    "jump_bool": (_at("p_right", 0, True), "p_right"),
    "jump_too_large": (_at("p_right", 0, 2 ** 21), "p_right"),
    "objective_string": (_set("objective", "1.0"), "objective"),
    "status_number": (_set("status", 3), "status"),
    "unknown_field": (_set("gamma", []), "gamma"),
}


@pytest.mark.parametrize("case", sorted(SOLUTION_CASES))
def test_solution_rejected(case: str, tmp_path: Path) -> None:
    edit, field = SOLUTION_CASES[case]
    obj = valid_solution_obj()
    edit(obj)
    path = tmp_path / "bad_sol.json"
    path.write_text(dump(obj))
    with pytest.raises(FormatError) as info:
        read_solution(path, masked_instance())
    assert info.value.path == str(path) and info.value.field == field
    assert "\n" not in str(info.value)


def test_arrays_read_at_once_equal_those_read_element_by_element() -> None:
    """The solution reader takes plain numbers and nulls at once; other element types (here
    numpy's floats, a subclass of float) go element by element: the same arrays either way."""
    from bendbench.ground.solution import solution_from_json

    inst = masked_instance()
    obj = valid_solution_obj()
    plain = solution_from_json(obj, inst)
    boxed = dict(obj, alpha=[None if a is None else np.float64(a) for a in obj["alpha"]],
                 beta=[None if b is None else np.float64(b) for b in obj["beta"]])
    other = solution_from_json(boxed, inst)
    for a, b in ((plain.alpha, other.alpha), (plain.beta, other.beta),
                 (plain.p_right, other.p_right), (plain.p_up, other.p_up)):
        assert a.dtype == b.dtype and np.array_equal(a, b, equal_nan=True)


def test_box_tolerance_accepts_solver_roundoff(tmp_path: Path) -> None:
    obj = valid_solution_obj()
    obj["alpha"][0] = -1e-12
    obj["beta"][0] = math.pi / 4 + 1e-12
    path = tmp_path / "s.json"
    path.write_text(json.dumps(obj))
    assert read_solution(path, masked_instance()).alpha[0, 0] == -1e-12


def test_interrupted_write_leaves_old_file_and_no_partial(tmp_path: Path) -> None:
    path = tmp_path / "out.json"
    path.write_text("old")
    with pytest.raises(RuntimeError), atomic_open(path) as fh:
        fh.write("half of a new fi")
        raise RuntimeError("interrupted")
    assert path.read_text() == "old"
    assert sorted(os.listdir(tmp_path)) == ["out.json"]


def test_failed_serialisation_writes_nothing(tmp_path: Path) -> None:
    inst = masked_instance()
    alpha, beta, pr, pu = random_point(inst, np.random.default_rng(0))
    alpha[0, 0] = np.nan  # not writable: a free pixel without a value
    with pytest.raises(FormatError, match="alpha"):
        Solution(inst.name, alpha, beta, pr, pu).write(tmp_path / "s.json", inst)
    assert os.listdir(tmp_path) == []




def test_cli_rejects_bad_instance_with_one_line_and_status_2(tmp_path: Path) -> None:
    obj = valid_instance_obj()
    obj["strokes"]["weight"] = [1.0, 0.0]
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(obj))
    sol = tmp_path / "sol.json"
    sol.write_text(json.dumps(valid_solution_obj()))
    res = run_main("evaluate", str(bad), str(sol))
    assert res.returncode == 2
    assert res.stdout == ""
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in res.stderr
    assert lines[0].startswith(f"bendbench: error: {bad}: strokes.weight: ")


def test_cli_rejects_bad_solution(tmp_path: Path) -> None:
    inst = tmp_path / "i.json"
    masked_instance().write(inst)
    obj = valid_solution_obj()
    obj["p_right"][0] = 0.5
    sol = tmp_path / "s.json"
    sol.write_text(json.dumps(obj))
    res = run_main("evaluate", str(inst), str(sol), "--json")
    assert res.returncode == 2 and "Traceback" not in res.stderr
    assert f"{sol}: p_right: " in res.stderr
