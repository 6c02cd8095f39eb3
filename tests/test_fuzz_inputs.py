"""Hostile inputs at every door: devices, FIFOs, links to devices, gzip bombs, huge integers
and floats, lone surrogates, deep nesting and bytes that are not UTF-8, each given as every
file input of the commands that read one. Each case must end in exit 2 with one line on
stderr, write none of the command's outputs, and peak below 1 GiB of resident memory in a
child whose address space is limited too.

The whole product of doors and inputs runs as slow tests (``make test-slow``); the default run
fuzzes the in-process readers with hypothesis and runs one door of each input through the
command line."""

from __future__ import annotations

import gzip
import os
import resource
import subprocess
import sys
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from bendbench.ground.errors import FormatError
from bendbench.ground.instance import read_instance
from bendbench.ground.jsonio import MAX_FILE_BYTES, load_json
from bendbench.ground.solution import read_solution
from bendbench.harness.best import load_best
from bendbench.harness.solution_files import read_solution_file
from bendbench.harness.suites import load_suite
from bendbench.instances import generate

REPO = Path(__file__).resolve().parents[1]
#: The resident memory a hostile input may make a command use.
MEMORY_CAP = 1 << 30


def _run(args: list[str], cwd: Path) -> tuple[int, str, int]:
    """``bendbench ARGS`` in a child with 2 GiB of address space (Python, numpy and their
    mappings take the rest): (exit status, stderr, peak resident bytes)."""
    limit = 2 << 30

    def cap() -> None:
        resource.setrlimit(resource.RLIMIT_AS, (limit, limit))

    proc = subprocess.Popen([sys.executable, "-m", "bendbench.cli", *args], cwd=cwd,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                            preexec_fn=cap)
    try:
        err = proc.stderr.read() if proc.stderr else ""
        _, status, usage = os.wait4(proc.pid, 0)
    finally:
        proc.returncode = 0  # reaped here; Popen must not wait again
    code = os.waitstatus_to_exitcode(status)
    return code, err, usage.ru_maxrss * 1024  # KiB on Linux


@pytest.fixture(scope="module")
def world(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """A good instance, solution and exported model to put beside each hostile input."""
    from bendbench.cli import main

    root = tmp_path_factory.mktemp("world")
    inst = generate("arcs", 3, seed=1)
    inst.write(root / "i.json")
    assert main(["solve", str(root / "i.json"), "--solver", "greedy", "--time-limit", "10",
                 "-o", str(root / "s.json")]) == 0
    assert main(["export", str(root / "i.json"), "--formulation", "milp", "--format", "mps",
                 "-o", str(root / "m.mps")]) == 0
    return {"root": root, "instance": root / "i.json", "solution": root / "s.json",
            "model": root / "m.mps"}


def _bomb(path: Path) -> None:
    """A gzip file of a few hundred KiB that decompresses to past the read cap: one member of
    a MiB of spaces, repeated (gzip readers decompress concatenated members as one stream)."""
    member = gzip.compress(b" " * (1 << 20), compresslevel=9, mtime=0)
    path.write_bytes(member * ((MAX_FILE_BYTES >> 20) + 8))


HOSTILE = ("device", "fifo", "link-to-device", "gzip-bomb", "huge-int", "huge-float",
           "surrogate", "deep", "not-utf8")


def make_hostile(kind: str, folder: Path, stem: str) -> Path:
    """A hostile input of ``kind`` in ``folder`` (``/dev/zero`` itself for ``device``)."""
    p = folder / f"{stem}.json"
    if kind == "device":
        return Path("/dev/zero")
    if kind == "fifo":
        os.mkfifo(p)
    elif kind == "link-to-device":
        p.symlink_to("/dev/urandom")
    elif kind == "gzip-bomb":
        _bomb(p)
    elif kind == "huge-int":
        p.write_text('{"format": "bendbench.instance/1", "width": ' + "9" * 5000 + "}")
    elif kind == "huge-float":
        p.write_text('{"format": "bendbench.best/3", "instances": {"x": {"E_angle": 1'
                     + "0" * 400 + ".5}}}")
    elif kind == "surrogate":
        p.write_text('{"format": "bendbench.instance/1", "name": "\\ud800", "width": 2, '
                     '"height": 2, "strokes": {"x": [], "y": [], "theta": [], "weight": []}}')
    elif kind == "deep":
        p.write_text("[" * 100_000 + "]" * 100_000)
    elif kind == "not-utf8":
        p.write_bytes(b"\xff\xfe\x00{" + os.urandom(64))
    return p


#: The command lines with one file input each: {hostile} is the input, {out} an output.
DOORS = {
    "instance": ["evaluate", "{hostile}", "{solution}"],
    "solution": ["evaluate", "{instance}", "{hostile}"],
    "records": ["report", "--out", "{out}", "--records", "{hostile}", "--no-plots", "--no-site"],
    "suite": ["bench", "--suite", "{hostile}", "--out", "{out}", "--quiet"],
    "best": ["export-collection", "--suite", "smoke", "--best", "{hostile}", "-o", "{out}",
             "--max-free-pixels", "9", "--quiet"],
    "model-solution": ["import-solution", "{model}", "{hostile}", "-o", "{out}/x.json",
                       "--no-record"],
    "start": ["solve", "{instance}", "--solver", "greedy", "--time-limit", "5", "--start",
              "{hostile}", "-o",
              "{out}/x.json"],
    "sketch": ["import-sketch", "{hostile}", "-o", "{out}/x.json"],
}


def _check_door(door: str, kind: str, world: dict[str, Path], tmp_path: Path) -> None:
    hostile = make_hostile(kind, tmp_path, "hostile")
    out = tmp_path / "out"
    args = [a.format(hostile=hostile, out=out, **{k: str(v) for k, v in world.items()})
            for a in DOORS[door]]
    code, err, peak = _run(args, tmp_path)
    lines = err.strip().splitlines()
    assert code == 2 and len(lines) == 1 and "Traceback" not in err, (door, kind, code,
                                                                      err[-400:])
    assert len(lines[0]) < 600, lines[0][:200]
    assert peak < MEMORY_CAP, (door, kind, peak)
    made = sorted(p.name for p in out.rglob("*") if p.is_file()) if out.exists() else []
    assert not [m for m in made if not m.startswith(".")], (door, kind, made)


#: One door per input in the default run: every input kind, spread over the doors.
QUICK = [("instance", "device"), ("solution", "fifo"), ("records", "link-to-device"),
         ("suite", "gzip-bomb"), ("instance", "huge-int"), ("best", "huge-float"),
         ("instance", "surrogate"), ("model-solution", "deep"), ("sketch", "not-utf8")]


@pytest.mark.parametrize("door, kind", QUICK)
def test_each_hostile_input_is_one_line_and_little_memory(door: str, kind: str,
                                                          world: dict[str, Path],
                                                          tmp_path: Path) -> None:
    _check_door(door, kind, world, tmp_path)


@pytest.mark.slow
@pytest.mark.parametrize("door", list(DOORS))
@pytest.mark.parametrize("kind", HOSTILE)
def test_every_door_refuses_every_hostile_input(door: str, kind: str, world: dict[str, Path],
                                                tmp_path: Path) -> None:
    if (door, kind) in QUICK:
        pytest.skip("in the default run")
    _check_door(door, kind, world, tmp_path)


# ---- the readers in process, fuzzed --------------------------------------------------------
READERS = {
    "instance": read_instance,
    "solution": lambda p: read_solution(p, generate("arcs", 3, seed=1)),
    "suite": lambda p: load_suite(str(p)),
    "best": load_best,
    "json": load_json,
    "external solution": read_solution_file,
}

_numbers = st.one_of(
    st.tuples(st.integers(min_value=20, max_value=6000), st.text("0123456789", min_size=1,
                                                                  max_size=30)).map(
        lambda t: ("9" + t[1] * (t[0] // len(t[1]) + 1))[:t[0]]),
    st.integers(min_value=310, max_value=2000).map(lambda n: "1" + "0" * n + ".5"),
    st.sampled_from(["1e999", "-1e999", "NaN", "Infinity", "1" * 41]),
)
_surrogate_text = st.text(alphabet=st.characters(min_codepoint=0xD800, max_codepoint=0xDFFF),
                          min_size=1, max_size=4).map(
    lambda s: "".join(f"\\u{ord(c):04x}" for c in s))


@settings(max_examples=120, deadline=None)
@given(reader=st.sampled_from(list(READERS)), number=_numbers, sur=_surrogate_text,
       key=st.sampled_from(["width", "name", "E_angle", "time_limit", "alpha"]))
def test_huge_numbers_and_surrogates_are_format_errors(reader: str, number: str, sur: str,
                                                       key: str, tmp_path_factory) -> None:
    """A document of each format with a huge number or a lone surrogate where a field is:
    a FormatError (never OverflowError, ValueError or UnicodeError), one short line."""
    d = tmp_path_factory.mktemp("f")
    heads = {"instance": '"format": "bendbench.instance/1"',
             "solution": '"format": "bendbench.solution/1"',
             "suite": '"format": "bendbench.suite/1"', "best": '"format": "bendbench.best/3"',
             "json": '"format": "x"', "external solution": '"format": "x"'}
    for text in ("{" + heads[reader] + f', "{key}": {number}' + "}",
                 "{" + heads[reader] + f', "{key}": "{sur}", "{sur}": 1' + "}"):
        p = d / "x.json"
        p.write_text(text)
        try:
            READERS[reader](p)
        except FormatError as exc:
            assert "\n" not in str(exc) and len(str(exc)) < 600
            str(exc).encode("utf-8")  # printable: no lone surrogate reaches the error line
        else:
            assert reader in ("json", "external solution"), (reader, text[:80])


@settings(max_examples=150, deadline=None)
@given(counts=st.lists(st.integers(min_value=-10**25, max_value=10**25), min_size=1,
                       max_size=12),
       body=st.lists(st.sampled_from(["0.5", "-1", "1e999", "nan", "x", ""]), max_size=6))
def test_ampl_solution_headers_of_any_counts_are_format_errors(counts: list[int],
                                                               body: list[str],
                                                               tmp_path_factory) -> None:
    """AMPL .sol files with negative, huge or missing counts in their Options block: a
    solution or a FormatError, never an IndexError or a huge allocation."""
    p = tmp_path_factory.mktemp("a") / "x.sol"
    p.write_text("msg\n\nOptions\n" + "\n".join(str(c) for c in counts + body) + "\n")
    try:
        sol = read_solution_file(p, "ampl")
    except FormatError as exc:
        assert "\n" not in str(exc)
    else:
        assert sol.by_order is not None and len(sol.by_order) <= len(body)


@pytest.mark.parametrize("family", ["arcs", "lines", "crossing", "spiral", "waves"])
def test_a_long_thin_grid_is_sized_before_it_is_drawn(family: str, tmp_path: Path) -> None:
    """2 x 16384 passes the grid's own caps, but the family's curves span its diagonal: the
    samples are counted from the curves' lengths first, and the command ends in one line with
    little memory instead of drawing them (the probe saw 12 GB)."""
    code, err, rss = _run(["generate", "--family", family, "--size", "2x16384", "-o",
                           str(tmp_path / "g.json")], tmp_path)
    assert code == 2 and "samples" in err and err.strip().count("\n") == 0, err
    assert rss < MEMORY_CAP and not (tmp_path / "g.json").exists()


def test_a_bound_on_a_grid_past_its_cap_is_refused_at_once(tmp_path: Path) -> None:
    """A 4096x4096 grid reached 24 GB before the kernel killed the bound: the free pixels are
    counted first."""
    inst = tmp_path / "i.json"
    generate("lines", 1024, 512, seed=1).write(inst)
    code, err, rss = _run(["bound", str(inst), "--method", "fold", "--time-limit", "60",
                           "--out", str(tmp_path / "out"), "--quiet"], tmp_path)
    assert code == 2 and "free pixels" in err and err.strip().count("\n") == 0, err
    assert rss < MEMORY_CAP
