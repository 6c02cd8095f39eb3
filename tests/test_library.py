"""The committed instance library regenerates byte for byte and its manifest is right."""

from __future__ import annotations

import hashlib
from collections import Counter

import pytest

from bendbench.ground.instance import read_instance
from bendbench.instances.library import LIBRARY, LIBRARY_DIR, check, read_manifest, spec_name


def test_library_regenerates_byte_identically() -> None:
    assert check() == []


def test_manifest_describes_committed_files() -> None:
    rows = read_manifest()
    assert [r["name"] for r in rows] == [spec_name(s) for s in LIBRARY]
    for r in rows:
        path = LIBRARY_DIR / f"{r['name']}.json"
        assert hashlib.sha256(path.read_bytes()).hexdigest() == r["sha256"]
        inst = read_instance(path)
        assert inst.name == r["name"]
        assert (inst.width, inst.height) == (int(r["width"]), int(r["height"]))
        assert inst.n_free == int(r["free_pixels"])
        assert inst.n_strokes == int(r["stroke_pixels"]) > 0
        assert inst.n_edges == int(r["edges"])


def test_library_spans_families_and_sizes() -> None:
    fams = Counter(s["family"] for s in LIBRARY)
    sizes = {s["width"] for s in LIBRARY}
    assert len(fams) >= 7 and min(fams.values()) >= 4
    assert min(sizes) == 8 and max(sizes) == 256
    assert 30 <= len(LIBRARY) <= 60
    assert {"disc", "blob"} <= {s["mask"] for s in LIBRARY}


@pytest.mark.parametrize("name", [spec_name(s) for s in LIBRARY if s["width"] <= 16])
def test_small_library_instances_have_edges(name: str) -> None:
    inst = read_instance(LIBRARY_DIR / f"{name}.json")
    assert inst.n_edges > 0
