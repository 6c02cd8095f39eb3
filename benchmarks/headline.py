"""The README's headline table, from the committed run's ``results/methods.csv``.

Usage: python benchmarks/headline.py [--results results] [--write README.md]

One row per method with a verified point: on how many instances it is best among the methods
that ran there (``best_on`` of ``compared_on``), its median gap to the best known E_angle, the
shifted geometric mean of its time (shift 10 s) and how many cells it proved optimal for
E_angle; sorted by best-on share, then by time. With ``--write`` the table replaces the block
between ``<!-- headline -->`` and ``<!-- /headline -->`` of that file (a test checks the
README's block is this table).
"""

from __future__ import annotations

import argparse
import csv
import sys
from pathlib import Path

START, END = "<!-- headline -->", "<!-- /headline -->"


def _float(x: str) -> float | None:
    try:
        return float(x)
    except ValueError:
        return None


def table(results: Path) -> str:
    """The markdown table of ``results/methods.csv``."""
    with open(results / "methods.csv", newline="") as fh:
        rows = [r for r in csv.DictReader(fh) if int(r["verified"] or 0) > 0]

    def key(r: dict[str, str]) -> tuple[float, float]:
        share = int(r["best_on"]) / max(1, int(r["compared_on"]))
        return (-share, _float(r["sgm_time_s"]) or 0.0)

    lines = ["| method | best on | median gap to best known | time (SGM, s) | "
             "proved E_angle optimal |", "|---|---:|---:|---:|---:|"]
    for r in sorted(rows, key=key):
        gap = _float(r["median_gap_to_best"])
        gap_s = "-" if gap is None else ("inf" if gap == float("inf") else f"{100 * gap:.3g}%")
        sgm = _float(r["sgm_time_s"])
        lines.append(f"| `{r['method']}` | {r['best_on']} / {r['compared_on']} | {gap_s} | "
                     f"{'-' if sgm is None else f'{sgm:.3g}'} | {r['optimal_E_angle']} |")
    return "\n".join(lines)


def replace_block(text: str, block: str) -> str:
    """``text`` with the block between the markers replaced by ``block``."""
    head, _, rest = text.partition(START)
    _, _, tail = rest.partition(END)
    return f"{head}{START}\n{block}\n{END}{tail}"


def main(argv: list[str] | None = None) -> int:
    """Print the table, or write it into a file's block."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--results", default=str(Path(__file__).resolve().parents[1] / "results"))
    ap.add_argument("--write", help="a file with the headline markers (README.md)")
    args = ap.parse_args(argv)
    block = table(Path(args.results))
    if args.write:
        p = Path(args.write)
        text = p.read_text()
        if START not in text or END not in text:
            print(f"{p}: no {START} ... {END} block", file=sys.stderr)
            return 2
        p.write_text(replace_block(text, block))
    else:
        print(block)
    return 0


if __name__ == "__main__":
    sys.exit(main())
