"""A screenshot of a results site page in headless Chromium, for the README.

    python benchmarks/site_screenshot.py results/site/index.html -o results/site_screenshot.png

Needs the dev extra's playwright and the system's Chromium (Debian package ``chromium``);
``--width`` sets the browser window's width in CSS pixels, ``--height`` the height of the
shot (the top of the page).
"""

from __future__ import annotations

import argparse
import io
import shutil
import sys
from pathlib import Path


def main(argv: list[str] | None = None) -> int:
    """Take the screenshot; 2 with one line when Chromium or playwright is missing."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("page", help="an HTML file of the site")
    ap.add_argument("-o", "--output", required=True, help="the PNG to write")
    ap.add_argument("--width", type=int, default=1200)
    ap.add_argument("--height", type=int, default=900)
    args = ap.parse_args(argv)
    exe = shutil.which("chromium") or shutil.which("chromium-browser")
    page = Path(args.page)
    if exe is None or not page.is_file():
        print(f"site_screenshot: error: {'no Chromium here' if exe is None else 'no page'} "
              f"({args.page})", file=sys.stderr)
        return 2
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        print("site_screenshot: error: playwright is not installed (the dev extra)",
              file=sys.stderr)
        return 2
    from PIL import Image

    from bendbench.ground.jsonio import atomic_write_with

    with sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=exe, args=["--no-sandbox"])
        tab = browser.new_page(viewport={"width": args.width, "height": args.height})
        tab.goto(page.resolve().as_uri())
        tab.wait_for_load_state("load")
        shot = tab.screenshot(full_page=False)
        browser.close()
    img = Image.open(io.BytesIO(shot)).convert("RGB").quantize(colors=128)
    atomic_write_with(args.output, lambda tmp: img.save(tmp, format="PNG", optimize=True))
    print(args.output)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
