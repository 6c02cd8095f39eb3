"""Bounded reads: only regular files, caps that hold as bytes are read and decompressed, sizes
checked before allocation, numbers capped at parse time, error lines that stay short. Each
hostile input gives exit 2 and one line from the command line."""

from __future__ import annotations

import gzip
import json
import os
import resource
import subprocess
import sys
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from bendbench.ground.errors import FormatError, shorten
from bendbench.ground.jsonio import loads, read_bytes, read_text

REPO = Path(__file__).resolve().parents[1]


def _cli(args: list[str], cwd: Path, mem_gib: float = 1.0) -> subprocess.CompletedProcess:
    """``bendbench ARGS`` in a child limited to ``mem_gib`` of address space."""
    limit = int(mem_gib * 2**30) + 2**30  # Python, numpy and PIL's own mappings

    def cap() -> None:
        resource.setrlimit(resource.RLIMIT_AS, (limit, limit))

    return subprocess.run([sys.executable, "-m", "bendbench.cli", *args], cwd=cwd,
                          capture_output=True, text=True, timeout=60, preexec_fn=cap)


def _one_line_exit_2(res: subprocess.CompletedProcess) -> str:
    assert res.returncode == 2, (res.returncode, res.stderr[-500:])
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in res.stderr, res.stderr[-500:]
    return lines[0]


def test_devices_are_refused_as_every_input(tmp_path: Path) -> None:
    """/dev/zero as each input of four commands (the CLI: exit 2, one line, no output), and
    every device in process."""
    for dev in ("/dev/zero", "/dev/urandom", "/dev/null"):
        with pytest.raises(FormatError, match="not a regular file"):
            read_bytes(dev)
    inst = REPO / "instances" / "library" / "arcs-8-s1.json"
    for args in (["evaluate", "/dev/zero", "/dev/zero"], ["evaluate", str(inst), "/dev/zero"],
                 ["import-sketch", "/dev/zero", "-o", "x.json"],
                 ["report", "--records", "/dev/zero"]):
        line = _one_line_exit_2(_cli(args, tmp_path))
        assert "not a regular file" in line, (args, line)
    assert not (tmp_path / "x.json").exists()


def test_a_fifo_is_refused_without_waiting(tmp_path: Path) -> None:
    fifo = tmp_path / "f"
    os.mkfifo(fifo)
    line = _one_line_exit_2(_cli(["evaluate", str(fifo), str(fifo)], tmp_path))
    assert "FIFO" in line
    with pytest.raises(FormatError, match="FIFO"):
        read_bytes(fifo)


def test_a_symlink_to_a_device_is_refused(tmp_path: Path) -> None:
    link = tmp_path / "best.json"
    link.symlink_to("/dev/zero")
    with pytest.raises(FormatError, match="device"):
        read_text(link)


def test_a_gzip_bomb_stops_at_the_cap(tmp_path: Path) -> None:
    bomb = tmp_path / "bomb.json.gz"
    with gzip.open(bomb, "wb") as fh:
        for _ in range(64):
            fh.write(b" " * (1 << 20))  # 64 MiB of spaces in about 64 KiB
    assert bomb.stat().st_size < 1 << 20
    with pytest.raises(FormatError, match="decompresses to more than"):
        read_text(bomb, limit=1 << 20)


def test_a_file_larger_than_its_cap_is_refused_as_it_is_read(tmp_path: Path) -> None:
    big = tmp_path / "big.json"
    big.write_bytes(b"[" + b"0," * 1000 + b"0]")
    with pytest.raises(FormatError, match="more than the 100 bytes"):
        read_bytes(big, limit=100)


@pytest.mark.parametrize("text, what", [
    ('{"a": ' + "9" * 5000 + "}", "integer of 5000 characters"),
    ('{"a": 1' + "0" * 400 + ".5}", "number of 403 characters"),
])
def test_numbers_are_capped_at_parse_time(text: str, what: str) -> None:
    with pytest.raises(FormatError, match=what):
        loads(text, "x.json")


@settings(max_examples=200, deadline=None)
@given(st.text(max_size=300))
def test_any_text_is_json_or_one_clean_error(text: str) -> None:
    try:
        loads(text, "fuzz.json")
    except FormatError as exc:
        line = str(exc)
        assert "\n" not in line and len(line) < 1200 and line.isprintable()


@settings(max_examples=50, deadline=None)
@given(st.integers(min_value=21, max_value=6000), st.sampled_from("123456789"))
def test_huge_integers_never_reach_python_s_digit_limit(digits: int, lead: str) -> None:
    with pytest.raises(FormatError, match="64-bit"):
        loads('{"width": ' + lead + "0" * (digits - 1) + "}")


def test_error_lines_shorten_what_they_quote() -> None:
    long = "x" * 10**6
    err = FormatError(f"bad value {long!r}", long, long)
    assert len(str(err)) < 1200 and "characters" in str(err)
    assert shorten("a\ud800b", 50) == "a\\ud800b"  # a lone surrogate is escaped


def test_grids_and_images_are_sized_before_they_are_allocated(tmp_path: Path) -> None:
    line = _one_line_exit_2(_cli(["generate", "--family", "arcs", "--size", "100000",
                                  "-o", "g.json"], tmp_path))
    assert "16384" in line and not (tmp_path / "g.json").exists()
    from PIL import Image

    Image.new("1", (20000, 100)).save(tmp_path / "wide.png")  # 20000 > 16384 a side
    line = _one_line_exit_2(_cli(["import-sketch", "wide.png", "-o", "s.json"], tmp_path))
    assert "20000 x 100" in line and not (tmp_path / "s.json").exists()


@pytest.mark.parametrize("flag, value", [("--sigma", "0"), ("--sigma", "-1"),
                                         ("--sigma", "nan"), ("--rho", "1e308")])
def test_structure_tensor_scales_are_checked(flag: str, value: str, tmp_path: Path) -> None:
    png = REPO / "instances" / "sketches" / "bendfields" / "chair" / "l1.png"
    line = _one_line_exit_2(_cli(["import-sketch", str(png), flag, value, "-o", "s.json"],
                                 tmp_path))
    assert flag in line and not (tmp_path / "s.json").exists()


def test_a_records_file_is_read_like_any_other(tmp_path: Path) -> None:
    recs = tmp_path / "r.jsonl"
    recs.write_text(json.dumps({"cell": "x"}) + "\n")
    from bendbench.harness.records import read_records

    assert read_records(recs)[0] == [{"cell": "x"}]
    (tmp_path / "link.jsonl").symlink_to("/dev/zero")
    with pytest.raises(FormatError, match="device"):
        read_records(tmp_path / "link.jsonl")
