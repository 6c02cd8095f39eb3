"""The results site (``bendbench report`` -> OUT/site/): every link and picture resolves inside
the site, a failed build leaves the previous site whole, and a real browser (headless
Chromium) loads the smoke suite's site without errors."""

from __future__ import annotations

import os
import shutil
from html.parser import HTMLParser
from pathlib import Path
from urllib.parse import unquote, urlparse

import numpy as np
import pytest

from bendbench.harness import site as site_mod
from bendbench.harness.bench import run_suite
from bendbench.harness.collection import export_collection
from bendbench.harness.columns import fmt
from bendbench.harness.pictures import label
from bendbench.harness.report import report
from bendbench.harness.suites import load_suite
from conftest import built_once

#: The smoke suite's methods that need no external solver and finish in seconds.
QUICK = ["greedy", "corner", "smooth_complex", "highs"]


class Links(HTMLParser):
    """Every href and src of a page, and the text of its table cells."""

    def __init__(self) -> None:
        super().__init__()
        self.targets: list[str] = []
        self.cells: list[str] = []
        self._in_td = False

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        for k, v in attrs:
            if k in ("href", "src") and v:
                self.targets.append(v)
        self._in_td = tag == "td"
        if self._in_td:
            self.cells.append("")

    def handle_endtag(self, tag: str) -> None:
        if tag == "td":
            self._in_td = False

    def handle_data(self, data: str) -> None:
        if self._in_td:
            self.cells[-1] += data


@pytest.fixture(scope="module")
def smoke_out() -> Path:
    """The smoke suite's quick methods, run once, reported with the site (built once for
    every worker: the tests copy it before they change it)."""
    def build(out: Path) -> Path:
        run_suite(load_suite("smoke"), out, jobs=2, solvers=QUICK, quiet=True)
        report(out)
        return out

    return built_once("site-smoke", build)


def _pages(site: Path) -> list[Path]:
    return sorted(site.rglob("*.html"))


def test_every_link_and_picture_resolves_inside_the_site(smoke_out: Path) -> None:
    site = (smoke_out / "site").resolve()
    pages = _pages(site)
    names = {p.stem for p in (site / "instances").glob("*.html")}
    assert "index.html" in {p.name for p in pages}
    # one page per instance of the run, each reachable from the index
    index = Links()
    index.feed((site / "index.html").read_text())
    assert names == {Path(t).stem for t in index.targets if t.startswith("instances/")}
    assert len(names) == 4
    for page in pages:
        links = Links()
        links.feed(page.read_text())
        for t in links.targets:
            u = urlparse(t)
            assert not u.scheme and not u.netloc, f"{page.name}: non-local link {t}"
            target = (page.parent / unquote(u.path)).resolve()
            assert target.is_file(), f"{page.name}: broken link {t}"
            assert site in target.parents, f"{page.name}: {t} leaves the site"


def test_instance_page_lists_every_method_and_the_status(smoke_out: Path) -> None:
    page = smoke_out / "site" / "instances" / "mixed-8-s1.html"
    links = Links()
    links.feed(page.read_text())
    for m in ("greedy", "corner", "smooth_complex"):
        assert m in links.cells
    assert any(c.startswith("highs/milp") for c in links.cells)
    text = page.read_text()
    assert "best known E_angle" in text and ("certified" in text or "open" in text)
    assert (smoke_out / "site" / "img" / "mixed-8-s1-fields.png").stat().st_size > 1000


def test_failed_build_keeps_the_previous_site(smoke_out: Path, tmp_path: Path,
                                              monkeypatch: pytest.MonkeyPatch) -> None:
    out = tmp_path / "out"
    shutil.copytree(smoke_out, out)
    before = {p.relative_to(out): p.read_bytes() for p in (out / "site").rglob("*")
              if p.is_file()}

    def broken(*args: object, **kw: object) -> None:
        raise RuntimeError("disk full")

    monkeypatch.setattr(site_mod, "picture_fields", broken)
    with pytest.raises(RuntimeError):
        report(out)
    after = {p.relative_to(out): p.read_bytes() for p in (out / "site").rglob("*")
             if p.is_file()}
    assert after == before
    assert not [p for p in out.iterdir() if p.name.startswith(".site-")]


def test_pictures_survive_a_report_without_solution_files(smoke_out: Path,
                                                         tmp_path: Path) -> None:
    """A clean checkout has the records and the site but not the solution files: a report
    there keeps the pictures the site had, and says so."""
    out = tmp_path / "out"
    shutil.copytree(smoke_out, out)
    shutil.rmtree(out / "solutions")
    before = (out / "site" / "img" / "arcs-4-s1-fields.png").read_bytes()
    report(out)
    assert (out / "site" / "img" / "arcs-4-s1-fields.png").read_bytes() == before
    assert "drawn by an earlier report" in (out / "site" / "instances" / "arcs-4-s1.html"
                                           ).read_text()


def test_instance_pages_link_the_collection_model_files(smoke_out: Path,
                                                        tmp_path: Path) -> None:
    out = tmp_path / "out"
    shutil.copytree(smoke_out, out)
    coll = tmp_path / "collection"
    export_collection("smoke", coll, formulations=["milp"], formats=("lp",), which="default",
                      max_free_pixels=16)
    report(out, collection=coll)
    page = out / "site" / "instances" / "arcs-4-s1.html"
    links = Links()
    links.feed(page.read_text())
    models = [t for t in links.targets if t.endswith(".lp")]
    assert models, "no model file linked"
    for t in models:
        assert (page.parent / t).resolve().is_file()
        assert coll.resolve() in (page.parent / t).resolve().parents
    # a larger instance, left out of the collection, links none
    other = (out / "site" / "instances" / "mixed-8-s1-wb1.html").read_text()
    assert ".lp\"" not in other


def test_sort_labels_and_numbers() -> None:
    assert label("highs/milp[jump_bounds=tight,mccormick=hull]", 20).split("\n") == [
        "highs/milp[", "jump_bounds=tight,", "mccormick=hull]"]
    assert fmt(16384.0) == "16384" and fmt(0.123456, 3) == "0.123"
    assert fmt(float("nan")) == "-" and fmt(None) == "-"


def _chromium() -> str | None:
    return os.environ.get("BENDBENCH_CHROMIUM") or shutil.which("chromium") or shutil.which(
        "chromium-browser")


def test_a_real_browser_loads_the_site(smoke_out: Path, tmp_path: Path) -> None:
    exe = _chromium()
    if exe is None:
        pytest.skip("no Chromium here (Debian package chromium; .ci/run installs it)")
    sync_api = pytest.importorskip("playwright.sync_api",
                                   reason="playwright is not installed (the dev extra)")
    from PIL import Image

    site = (smoke_out / "site").resolve()
    with sync_api.sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=exe, headless=True,
                                     args=["--no-sandbox", "--disable-gpu"])
        try:
            for rel in ("index.html", "instances/mixed-8-s1.html"):
                page = browser.new_page(viewport={"width": 1280, "height": 900})
                errors: list[str] = []
                page.on("console", lambda m, e=errors: e.append(m.text)
                        if m.type == "error" else None)
                page.on("pageerror", lambda exc, e=errors: e.append(str(exc)))
                page.on("requestfailed", lambda r, e=errors: e.append(f"failed: {r.url}"))
                page.goto((site / rel).as_uri())
                page.wait_for_load_state("load")
                assert errors == [], f"{rel}: {errors}"
                broken = page.evaluate(
                    "Array.from(document.images).filter(i => !i.complete || "
                    "i.naturalWidth === 0).map(i => i.src)")
                assert broken == [], f"{rel}: images that did not load: {broken}"
                hrefs = page.evaluate("Array.from(document.links).map(a => a.href)")
                for h in hrefs:
                    assert h.startswith("file://") and Path(unquote(urlparse(h).path)).is_file(), h
                assert page.evaluate("document.images.length") >= 2
                # a laptop's window: no table cut off, the page never scrolls sideways
                assert page.evaluate("document.documentElement.scrollWidth") <= 1280, rel
                # the docs are linked from a site inside the repository only (results/site)
                # the sort script runs: a click on a header orders the first table
                page.click("table.sortable thead th:nth-child(1)")
                assert page.evaluate("document.querySelector('table.sortable th').className"
                                     ) == "asc"
                shot = tmp_path / (rel.replace("/", "_") + ".png")
                page.screenshot(path=str(shot), full_page=True)
                img = np.asarray(Image.open(shot).convert("L"), dtype=float)
                drawn = float((img < 235).mean())
                assert drawn > 0.03, f"{rel}: only {drawn:.1%} of the screenshot is not blank"
                page.close()
                # a phone's viewport: the page never scrolls sideways (wide tables scroll
                # inside themselves)
                narrow = browser.new_page(viewport={"width": 420, "height": 800})
                narrow.goto((site / rel).as_uri())
                narrow.wait_for_load_state("load")
                width = narrow.evaluate("document.documentElement.scrollWidth")
                assert width <= 420, f"{rel}: {width} px wide in a 420 px viewport"
                narrow.close()
        finally:
            browser.close()


def test_a_record_solution_is_read_inside_out_only(tmp_path: Path) -> None:
    """A record's solution_file is read only when it resolves inside OUT: the same valid
    solution one folder up (``../s.json``) or absolute is not read; a missing one is None."""
    from bendbench.ground.jsonio import write_json
    from bendbench.ground.solution import Solution
    from conftest import tiny

    inst = tiny(3, 2, [(0, 0, 0.3, 1.0)], name="t")
    sol = Solution("t", np.full((2, 3), 0.4), np.zeros((2, 3)), np.zeros((2, 2), int),
                   np.zeros((1, 3), int))
    out = tmp_path / "out"
    out.mkdir()
    write_json(out / "s.json", sol.to_json(inst))
    write_json(tmp_path / "s.json", sol.to_json(inst))
    got = site_mod.record_solution(out, {"solution_file": "s.json"}, inst)
    assert got is not None and np.allclose(got.alpha, 0.4)
    for f in ("../s.json", str(tmp_path / "s.json"), "gone.json", 7):
        assert site_mod.record_solution(out, {"solution_file": f}, inst) is None


def test_pages_showing_a_sketch_carry_bendfields_citation(tmp_path: Path) -> None:
    """The chair layer downsampled by 16 under greedy: its sketch page (with BendFields'
    reference hatching), its instance page and the leaderboard cite BendFields, and
    summary.md credits its sketch picture."""
    import json

    from bendbench.instances.sketch import CREDIT

    suite = tmp_path / "one-sketch.json"
    suite.write_text(json.dumps({
        "format": "bendbench.suite/1", "name": "one-sketch", "description": "chair at 1/16",
        "time_limit": 30, "instances": [{"sketch": "chair/l1", "downsample": 16}],
        "methods": [{"solver": "greedy"}]}))
    out = tmp_path / "out"
    run_suite(load_suite(str(suite)), out, jobs=1, quiet=True)
    report(out)
    site = out / "site"
    for page in (site / "sketches" / "sketch-chair-l1-d16.html",
                 site / "instances" / "sketch-chair-l1-d16.html", site / "index.html"):
        text = page.read_text()
        assert "doi:10.1145/2710026" in text and "Iarussi" in text, page
    assert CREDIT in (out / "summary.md").read_text()
    page = (site / "sketches" / "sketch-chair-l1-d16.html").read_text()
    assert "BendFields&#39; reference" in page
