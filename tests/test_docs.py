"""The front door holds: a short README whose recipes run as written, whose headline table is
the committed run's, and docs that name only commands and flags that exist."""

from __future__ import annotations

import argparse
import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

from bendbench.cli import build_parser

REPO = Path(__file__).resolve().parents[1]
README = REPO / "README.md"
DOCS = sorted((REPO / "docs").glob("*.md"))
MAX_README_LINES = 250


def subcommands() -> dict[str, set[str]]:
    """Each bendbench subcommand with the option strings it takes."""
    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    out = {name: {s for a in p._actions for s in a.option_strings}
           for name, p in sub.choices.items()}
    out[""] = {s for a in parser._actions for s in a.option_strings}  # bendbench's own
    return out


def command_lines(text: str) -> list[str]:
    """Every ``bendbench COMMAND ...`` in a text: code blocks' lines (continuations joined)
    and inline code spans."""
    text = re.sub(r"\\\n\s*", " ", text)
    blocks = re.findall(r"```[a-z]*\n(.*?)```", text, re.S)
    prose = re.sub(r"```[a-z]*\n.*?```", "", text, flags=re.S)
    spans = re.findall(r"`([^`\n]*bendbench [^`\n]*)`", prose)
    lines = [ln.split(" #")[0] for b in blocks for ln in b.splitlines()]  # comments left
    return [m.group(0) for s in spans + lines
            for m in re.finditer(r"(?<![\w/.-])bendbench (?:[a-z][a-z-]*|--[a-z-]+)[^`|;#]*", s)]


def test_the_readme_is_short_and_names_every_doc() -> None:
    text = README.read_text()
    assert len(text.splitlines()) <= MAX_README_LINES
    for d in DOCS:
        if d.name != "README.md":
            assert f"docs/{d.name}" in text, d.name


def test_docs_name_only_commands_and_flags_that_exist() -> None:
    known = subcommands()
    bad = []
    for path in [README, *DOCS, REPO / "ARCHITECTURE.md"]:
        for line in command_lines(path.read_text()):
            cmd = line.split()[1]
            if cmd.startswith("--"):
                if cmd not in known[""]:
                    bad.append(f"{path.name}: {line[:80]!r}: bendbench has no {cmd}")
                continue
            if cmd not in known:
                bad.append(f"{path.name}: {line[:80]!r}: no command {cmd!r}")
                continue
            for flag in re.findall(r"(?<![\w-])(--[a-z][a-z0-9-]*)", line):
                if flag not in known[cmd]:
                    bad.append(f"{path.name}: {line[:80]!r}: {cmd} has no {flag}")
    assert not bad, "\n".join(bad)


def test_the_checker_catches_a_flag_that_does_not_exist() -> None:
    known = subcommands()
    line, = command_lines("run `bendbench solve x.json --solver corner --no-such-flag`")
    assert "--no-such-flag" not in known["solve"] and "--solver" in known["solve"]
    assert line.startswith("bendbench solve")


def test_the_headline_table_is_the_committed_runs() -> None:
    sys.path.insert(0, str(REPO / "benchmarks"))
    try:
        import headline
    finally:
        sys.path.pop(0)
    text = README.read_text()
    block = text.split(headline.START, 1)[1].split(headline.END, 1)[0].strip()
    assert block == headline.table(REPO / "results")


def recipe(title: str) -> list[str]:
    """The command lines of the README's recipe under the heading ``### title``."""
    text = README.read_text()
    section = text.split(f"### {title}\n", 1)[1]
    code = re.search(r"```sh\n(.*?)```", section, re.S)
    assert code is not None, title
    return [ln for ln in code.group(1).splitlines() if ln.strip()]


def run_recipe(lines: list[str], tmp: Path) -> None:
    """Run a recipe's lines in ``tmp`` (the repository's instances/ linked in) with this
    Python's bendbench; a browser line is left out."""
    os.symlink(REPO / "instances", tmp / "instances")
    for line in lines:
        argv = shlex.split(line)
        if argv[:3] == ["python3", "-m", "webbrowser"]:
            assert (tmp / argv[3]).is_file(), line
            continue
        if argv[0] == "bendbench":
            argv = [sys.executable, "-m", "bendbench", *argv[1:]]
        elif argv[0] in ("python", "python3"):
            argv = [sys.executable, *argv[1:]]
        res = subprocess.run(argv, cwd=tmp, capture_output=True, text=True, timeout=600)
        assert res.returncode == 0, f"{line}\n{res.stdout[-800:]}\n{res.stderr[-800:]}"


def test_recipe_your_sketch_to_its_best_field(tmp_path: Path) -> None:
    run_recipe(recipe("Your sketch to its best field, with a bound"), tmp_path)
    assert (tmp_path / "chair.png").stat().st_size > 0
    assert any((tmp_path / "bounds" / "records").glob("*.jsonl"))


def test_recipe_a_collection_for_your_solver(tmp_path: Path) -> None:
    pytest.importorskip("highspy")
    run_recipe(recipe("A collection for your solver"), tmp_path)
    assert (tmp_path / "mine" / "records" / "external.jsonl").read_text().count("\n") == 1
    assert (tmp_path / "x.json").is_file()


@pytest.mark.slow
def test_recipe_a_benchmark_run_to_its_site(tmp_path: Path) -> None:
    run_recipe(recipe("A benchmark run to its site"), tmp_path)


def test_the_committed_site_links_to_the_docs() -> None:
    """Every page of results/site (inside the repository) links to docs/README.md, and the
    link resolves."""
    site = REPO / "results" / "site"
    pages = sorted(site.rglob("*.html"))
    assert pages
    for page in pages:
        hrefs = re.findall(r'href="([^"]*docs/README\.md)"', page.read_text())
        assert hrefs, page.name
        assert all((page.parent / h).resolve() == REPO / "docs" / "README.md" for h in hrefs)
