"""Column maps, one per model and small: every formulation's columns go into runs and come back
the same, a model's formats share one map, and the map is smaller than its model gzipped."""

from __future__ import annotations

import gzip
import json
from pathlib import Path

import numpy as np
import pytest

from bendbench.ground import colruns
from bendbench.ground.colmap import map_path, read
from bendbench.ground.errors import FormatError
from bendbench.ground.solution import Solution
from bendbench.instances import generate
from bendbench.models import FORMULATIONS
from bendbench.models.export import export
from bendbench.models.writer import refusal
from conftest import map_view


def _instance(size: int = 6):  # a mask and strokes: not every pixel or edge has its columns
    return generate("mixed", size, seed=2, mask="disc")


@pytest.mark.parametrize("name", sorted(FORMULATIONS))
def test_every_formulations_columns_come_back_from_their_runs(name: str, tmp_path: Path
                                                              ) -> None:
    """Each file's columns, as the writer listed them, are what its map's runs give back (in
    the file's order for .nl), in a handful of runs: about one per kind and edge direction."""
    inst = _instance()
    f = FORMULATIONS[name]
    opts = {"jump_bounds": "free"} if "jump_bounds" in f.options else {}
    sol = None
    if f.fixed_jumps:
        zero = np.where(inst.mask, 0.0, np.nan)
        sol = Solution(inst.name, zero, zero, np.zeros((inst.height, inst.width - 1), int),
                       np.zeros((inst.height - 1, inst.width), int))
    written = 0
    for fmt in ("nl", "mps", "lp"):
        if refusal(f, fmt):
            continue
        out = export(inst, name, fmt, tmp_path / f"m.{fmt}", opts, sol)
        view = read(tmp_path / f"m.{fmt}")
        raw = json.loads(map_path(tmp_path / f"m.{fmt}").read_text())["files"][fmt]["columns"]
        assert len(view["columns"]) == out["columns"]
        assert colruns.decode(raw, inst.width, inst.height) == view["columns"]
        kinds = {(c["kind"], c.get("edge")) for c in view["columns"]}
        assert len(raw) <= len(kinds) + 2, (fmt, len(raw), len(kinds))
        written += 1
    assert written
    whole = json.loads((tmp_path / "m.map.json").read_text())
    assert sorted(whole["files"]) == sorted(fmt for fmt in ("nl", "mps", "lp")
                                            if not refusal(f, fmt))


def test_runs_give_back_any_order_and_names_outside_the_rule(tmp_path: Path) -> None:
    """Columns out of row-major order start new runs (order kept), a name the rule does not
    give goes as it is, numbered columns count up; by name the order is free."""
    cols = [{"name": "alpha_1_0", "kind": "alpha", "x": 1, "y": 0},
            {"name": "alpha_0_0", "kind": "alpha", "x": 0, "y": 0},
            {"name": "p1_up_2_1", "kind": "p1", "edge": "up", "x": 2, "y": 1},
            {"name": "odd", "kind": "alpha", "x": 0, "y": 1},
            {"name": "epi_3", "kind": "epi"}, {"name": "epi_4", "kind": "epi"},
            {"name": "ONE_VAR_CONSTANT", "kind": "constant"}]
    runs = colruns.encode(cols, 3, 2, by_name=False)
    assert colruns.decode(runs, 3, 2) == cols and len(runs) == 6
    by_name = colruns.encode(cols, 3, 2, by_name=True)
    back = colruns.decode(by_name, 3, 2)
    assert sorted(map(json.dumps, back)) == sorted(map(json.dumps, cols))
    assert len(by_name) == 5  # the two alpha columns in one run


def test_a_models_formats_share_one_map_and_another_model_starts_it_again(tmp_path: Path
                                                                          ) -> None:
    """Exports of one model to m.mps, m.lp and m.nl leave one map with three entries, each
    file read back with its own; exporting another model to m.lp starts the map again, so
    the earlier m.mps no longer has a map entry and is refused."""
    inst = _instance()
    for fmt in ("mps", "lp", "nl"):
        export(inst, "miqp_exact", fmt, tmp_path / f"m.{fmt}", {"mccormick": "hull"})
    assert sorted(p.name for p in tmp_path.iterdir()) == ["m.lp", "m.map.json", "m.mps", "m.nl"]
    for fmt in ("mps", "lp", "nl"):
        assert read(tmp_path / f"m.{fmt}")["file_format"] == fmt
    export(inst, "miqp_exact", "lp", tmp_path / "m.lp", {"mccormick": "paper"})
    assert read(tmp_path / "m.lp")["options"]["mccormick"] == "paper"
    with pytest.raises(FormatError, match="no entry for 'm.mps'"):
        read(tmp_path / "m.mps")
    assert map_view(tmp_path / "m.lp")["options"]["mccormick"] == "paper"


def test_a_map_is_smaller_than_its_model_gzipped(tmp_path: Path) -> None:
    """On an 8x8 grid, every formulation's one map is smaller than the smallest of its
    formats gzipped."""
    inst = generate("mixed", 8, seed=1)
    for name, f in sorted(FORMULATIONS.items()):
        if f.fixed_jumps:
            continue
        sizes = []
        for fmt in ("nl", "mps", "lp"):
            if refusal(f, fmt):
                continue
            path = tmp_path / f"{name}.{fmt}"
            export(inst, name, fmt, path, {})
            sizes.append(len(gzip.compress(path.read_bytes())))
        mp = tmp_path / f"{name}.map.json"
        assert mp.stat().st_size < min(sizes), (name, mp.stat().st_size, sizes)
