"""The floors of the README ("Where things are") hold: every import of the package, read with
``ast``, goes to its own floor or one below; no two modules import each other (directly or round a
cycle); function-level imports are for optional packages only."""

from __future__ import annotations

import ast
import re
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest
import tomllib

REPO = Path(__file__).resolve().parents[1]

#: Floor of a module, by the longest matching name prefix.
FLOOR_OF = {
    "bendbench.ground": "ground",
    "bendbench.instances": "instances",
    "bendbench.algorithms": "algorithms",
    "bendbench.models": "models",
    "bendbench.runners": "runners",
    "bendbench.harness": "harness",
    "bendbench": "front",
}
#: What each floor may import (ARCHITECTURE.md's table; "models" takes the polish only).
MAY_IMPORT = {
    "ground": {"ground"},
    "instances": {"ground", "instances"},
    "algorithms": {"ground", "algorithms"},
    "models": {"ground", "models", "bendbench.algorithms.polish"},
    "runners": {"ground", "algorithms", "models", "runners"},
    "harness": {"ground", "instances", "algorithms", "models", "runners", "harness"},
    "front": {"ground", "instances", "algorithms", "models", "runners", "harness", "front"},
}
#: Packages a function may import: optional extras (solvers, Dask, executables' wrappers) and
#: the plotting and progress libraries only some commands need.
OPTIONAL = {"pyscipopt", "gurobipy", "cplex", "xpress", "coptpy", "casadi", "SHOTpy", "dask",
            "distributed", "matplotlib", "pandas", "tqdm", "pulp", "swiglpk", "cvxopt", "jinja2"}


@dataclass(frozen=True)
class Import:
    """One import statement: who imports what, where."""

    module: str
    target: str
    line: int
    in_function: bool


def modules() -> dict[str, Path]:
    """Every module of the installed packages (pyproject's package-dir), by dotted name."""
    pp = tomllib.loads((REPO / "pyproject.toml").read_text())
    dirs = pp["tool"]["setuptools"]["package-dir"]
    out: dict[str, Path] = {}
    for pkg, d in dirs.items():
        for f in sorted((REPO / d).rglob("*.py")):
            rel = f.relative_to(REPO / d).with_suffix("")
            parts = [p for p in rel.parts if p != "__init__"]
            out[".".join([pkg, *parts])] = f
    return out


def _imports(name: str, path: Path, known: set[str]) -> list[Import]:
    tree = ast.parse(path.read_text(), str(path))
    is_pkg = path.name == "__init__.py"
    base = name if is_pkg else name.rpartition(".")[0]
    out: list[Import] = []

    def visit(node: ast.AST, in_function: bool) -> None:
        for child in ast.iter_child_nodes(node):
            inner = in_function or isinstance(child, ast.FunctionDef | ast.AsyncFunctionDef
                                              | ast.Lambda)
            targets: list[str] = []
            if isinstance(child, ast.Import):
                targets = [a.name for a in child.names]
            elif isinstance(child, ast.ImportFrom):
                if child.level:
                    parts = base.split(".")
                    parts = parts[:len(parts) - child.level + 1]
                    mod = ".".join(parts + ([child.module] if child.module else []))
                else:
                    mod = child.module or ""
                # ``from pkg import module`` imports the module; else the package itself
                subs = [f"{mod}.{a.name}" for a in child.names if f"{mod}.{a.name}" in known]
                targets = subs or [mod]
            for t in targets:
                out.append(Import(name, t, child.lineno, in_function))
            visit(child, inner)

    visit(tree, False)
    return out


def project_target(t: str, known: set[str]) -> str | None:
    """The project module an import names (its longest known prefix), or None."""
    while t and t not in known:
        t = t.rpartition(".")[0]
    return t or None


def floor(mod: str) -> str:
    """The floor of a project module."""
    best = max((p for p in FLOOR_OF if mod == p or mod.startswith(p + ".")), key=len)
    return FLOOR_OF[best]


@pytest.fixture(scope="module")
def graph() -> tuple[dict[str, Path], list[Import]]:
    mods = modules()
    known = set(mods)
    return mods, [i for n, p in mods.items() for i in _imports(n, p, known)]


def test_the_walker_sees_every_floor(graph: tuple[dict[str, Path], list[Import]]) -> None:
    """The walker reads the real package: every floor has modules and imports."""
    mods, imps = graph
    floors = {floor(m) for m in mods}
    assert floors == set(MAY_IMPORT)
    assert any(floor(i.module) == "harness" and i.target.startswith("bendbench.runners")
               for i in imps)


def test_every_import_goes_to_its_own_floor_or_below(graph: tuple[dict[str, Path], list[Import]]
                                                     ) -> None:
    mods, imps = graph
    known = set(mods)
    bad = []
    for i in imps:
        t = project_target(i.target, known)
        if t is None or t == "bendbench":
            continue
        src, dst = floor(i.module), floor(t)
        allowed = MAY_IMPORT[src]
        if dst not in allowed and t not in allowed:
            bad.append(f"{mods[i.module].relative_to(REPO)}:{i.line}: {i.module} ({src}) "
                       f"imports {t} ({dst})")
    assert not bad, "imports up a floor:\n" + "\n".join(bad)


def test_function_level_imports_are_for_optional_packages(
        graph: tuple[dict[str, Path], list[Import]]) -> None:
    mods, imps = graph
    bad = [f"{mods[i.module].relative_to(REPO)}:{i.line}: {i.target}" for i in imps
           if i.in_function and i.target.split(".")[0] not in OPTIONAL]
    assert not bad, "function-level imports of required modules:\n" + "\n".join(bad)


def test_the_command_table_names_every_command_module(
        graph: tuple[dict[str, Path], list[Import]]) -> None:
    """The command line imports each subcommand's module by the name in its table (so that a
    call loads that one alone): every module of ``bendbench/commands`` but its shared
    helpers is a row, and each row's module has ``arguments`` and ``run``."""
    mods, _ = graph
    cli = ast.parse(mods["bendbench.cli"].read_text())
    table = next(n.value for n in cli.body if isinstance(n, ast.AnnAssign)
                 and getattr(n.target, "id", "") == "COMMANDS")
    COMMANDS = ast.literal_eval(table)
    shared = {"bendbench.commands", "bendbench.commands.common",
              "bendbench.commands.formulation"}
    commands = {m for m in mods if m.startswith("bendbench.commands")} - shared
    assert {m for m, _ in COMMANDS.values()} == commands
    tree = {m: ast.parse(mods[m].read_text()) for m in commands}
    for m, t in tree.items():
        defined = {n.name for n in t.body if isinstance(n, ast.FunctionDef)}
        assert {"arguments", "run"} <= defined, m


def cycles(edges: dict[str, set[str]], packages: set[str]) -> list[list[str]]:
    """Strongly connected components of more than one module (package ``__init__`` modules,
    which import their own submodules to register them, do not count towards the size)."""
    sys.setrecursionlimit(10000)
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    out: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in edges.get(v, ()):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len([c for c in comp if c not in packages]) > 1:
                out.append(sorted(comp))

    for v in sorted(edges):
        if v not in index:
            visit(v)
    return out


def test_cycles_are_found() -> None:
    """The cycle finder finds a two-module cycle and a longer one, and no false one."""
    assert cycles({"a": {"b"}, "b": {"a"}}, set()) == [["a", "b"]]
    assert cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}, set()) == [["a", "b", "c"]]
    assert cycles({"p": {"p.x"}, "p.x": {"p"}}, {"p"}) == []
    assert cycles({"a": {"b"}, "b": set()}, set()) == []


def test_no_module_cycles(graph: tuple[dict[str, Path], list[Import]]) -> None:
    mods, imps = graph
    known = set(mods)
    edges: dict[str, set[str]] = {m: set() for m in mods}
    for i in imps:
        t = project_target(i.target, known)
        if t is not None and t != i.module and not i.module.startswith(t + "."):
            edges[i.module].add(t)
    packages = {m for m, p in mods.items() if p.name == "__init__.py"}
    found = cycles(edges, packages)
    assert not found, "import cycles: " + "; ".join(" <-> ".join(c) for c in found)


def test_every_module_says_what_it_is_for(graph: tuple[dict[str, Path], list[Import]]) -> None:
    """Every module opens with a docstring whose first line is a sentence."""
    mods, _ = graph
    bad = []
    for name, path in mods.items():
        doc = ast.get_docstring(ast.parse(path.read_text()))
        if not doc or not doc.strip().splitlines()[0].strip():
            bad.append(name)
    assert not bad, f"modules without a first-line docstring: {bad}"


#: The strings only the column-map module may spell: its format, its file suffix, its seal.
COLMAP_WORDS = {"bendbench.colmap/2", ".map.json", "map_sha256"}
COLMAP_MODULE = "bendbench.ground.colmap"


def code_strings(tree: ast.AST) -> list[tuple[int, str]]:
    """Every string constant of code (f-string pieces included), docstrings left out."""
    docs = {id(n.body[0].value) for n in ast.walk(tree)
            if isinstance(n, ast.Module | ast.ClassDef | ast.FunctionDef | ast.AsyncFunctionDef)
            and n.body and isinstance(n.body[0], ast.Expr)
            and isinstance(n.body[0].value, ast.Constant)}
    return [(n.lineno, n.value) for n in ast.walk(tree)
            if isinstance(n, ast.Constant) and isinstance(n.value, str) and id(n) not in docs]


def test_only_the_ground_writes_column_maps(graph: tuple[dict[str, Path], list[Import]]
                                            ) -> None:
    """A column map's format, its ``.map.json`` name and its seal are spelled in
    ``bendbench.ground.colmap`` alone: every writer and reader goes through it."""
    mods, _ = graph
    assert {w for _, w in code_strings(ast.parse(mods[COLMAP_MODULE].read_text()))
            } >= COLMAP_WORDS  # the rule looks at the real spellings
    bad = [f"{mods[name].relative_to(REPO)}:{line}: {text!r}"
           for name, path in mods.items() if name != COLMAP_MODULE
           for line, text in code_strings(ast.parse(path.read_text()))
           if text in COLMAP_WORDS or text.endswith(".map.json")]
    assert not bad, "column maps spelled outside the ground:\n" + "\n".join(bad)


#: Keys only a run record has (its energies before and after the polish): a dict display with
#: one of them is a record built by hand.
RECORD_KEYS = {"raw", "polished"}
RECORDS_MODULE = "bendbench.harness.records"
RECORD_BUILDERS = {"run_record", "make_record"}


def test_only_the_harness_builds_records(graph: tuple[dict[str, Path], list[Import]]) -> None:
    """A record is built by ``records.run_record`` and ``records.make_record`` alone, and
    those are called from the harness only: no other module spells a record as a dict."""
    mods, _ = graph
    bad = []
    seen_calls = 0
    for name, path in mods.items():
        tree = ast.parse(path.read_text())
        for node in ast.walk(tree):
            if isinstance(node, ast.Dict) and name != RECORDS_MODULE and RECORD_KEYS & {
                    k.value for k in node.keys if isinstance(k, ast.Constant)}:
                bad.append(f"{mods[name].relative_to(REPO)}:{node.lineno}: a record by hand")
            if isinstance(node, ast.Call):
                fn = node.func
                called = fn.attr if isinstance(fn, ast.Attribute) else getattr(fn, "id", "")
                if called in RECORD_BUILDERS:
                    seen_calls += 1
                    if floor(name) != "harness":
                        bad.append(f"{mods[name].relative_to(REPO)}:{node.lineno}: {called}")
    assert seen_calls >= 6  # verify, solve (twice), cells (twice), external, bounds
    assert not bad, "records built outside the records module:\n" + "\n".join(bad)


#: The sizes a reader can hold in mind: lines of a module and of a function.
MAX_MODULE_LINES, MAX_FUNCTION_LINES = 500, 80


def test_modules_and_functions_stay_readable(graph: tuple[dict[str, Path], list[Import]]
                                             ) -> None:
    """No module of the package, models, runners or instances is over 500 lines, and no
    function over 80 (decorators and docstring included)."""
    mods, _ = graph
    bad = []
    for path in mods.values():
        text = path.read_text()
        n = len(text.splitlines())
        if n > MAX_MODULE_LINES:
            bad.append(f"{path.relative_to(REPO)}: {n} lines")
        for node in ast.walk(ast.parse(text)):
            if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
                first = min([node.lineno] + [d.lineno for d in node.decorator_list])
                size = node.end_lineno - first + 1
                if size > MAX_FUNCTION_LINES:
                    bad.append(f"{path.relative_to(REPO)}:{node.lineno}: {node.name}, {size} lines")
    assert len(mods) > 90  # the walker sees the package, models, runners and instances
    assert not bad, "too long:\n" + "\n".join(bad)


if __name__ == "__main__":  # a quick listing: python tests/test_architecture.py
    ms = modules()
    for imp in (i for n, p in ms.items() for i in _imports(n, p, set(ms))):
        print(imp)
    sys.exit(0)


#: A measured figure in prose: seconds or a percentage with decimals, or "measured" and a number
#: in one sentence. A docstring says what code computes; figures live in results/*.md, which it
#: may name.
MEASURED = re.compile(r"\b\d+\.\d+ ?(s|%)(?!\w)|\bmeasured\b[^.;:]*\d")


def test_docstrings_carry_no_measured_figures(graph: tuple[dict[str, Path], list[Import]]
                                              ) -> None:
    assert MEASURED.search("in 10 s it took 26.9 s") and MEASURED.search("0.3% lower")
    assert MEASURED.search("measured on mixed-8-s1") and not MEASURED.search("shift 10 s")
    mods, _ = graph
    bad = []
    for path in mods.values():
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Module | ast.ClassDef | ast.FunctionDef
                          | ast.AsyncFunctionDef):
                doc = ast.get_docstring(node) or ""
                for m in MEASURED.finditer(doc):
                    bad.append(f"{path.relative_to(REPO)}: {getattr(node, 'name', 'module')}: "
                               f"{doc[max(0, m.start() - 40):m.end() + 20]!r}")
    assert not bad, "measured figures in docstrings:\n" + "\n".join(bad)
