#!/usr/bin/env python3
"""Every figure of README's "Measured results" tables appears in docs/results.md (written by scripts/bench.sh).

  readme_results_check.py --root CHECKOUT         check README.md against docs/results.md
  readme_results_check.py --root CHECKOUT --self-test
                                                  the check finds the figures and names one that is missing

A figure is a number in a table row of README's "## Measured results" section, outside `code`; it is present
when docs/results.md holds the same number with no digit, point or minus sign touching it.
"""

import argparse
import pathlib
import re
import sys

NUMBER = re.compile(r"(?<![\w.])-?\d+(?:\.\d+)?")


def without_code(line):
    """The line with every `code` span blanked (same length, so positions hold)."""
    return re.sub(r"`[^`]*`", lambda m: " " * len(m.group(0)), line)


def readme_figures(readme_text):
    """(figure, row) for every number in the table rows of the "Measured results" section."""
    section = re.search(r"^## Measured results\n(.*?)(?=^## |\Z)", readme_text, re.S | re.M)
    if not section:
        raise ValueError('README.md has no "## Measured results" section')
    figures = []
    for line in section.group(1).splitlines():
        if not line.startswith("|") or re.fullmatch(r"[|\-: ]+", line):
            continue
        cells = [c.strip() for c in line.strip("|").split("|")]
        if cells and cells[0] in ("pipeline", "stage"):  # header rows name columns, not figures
            continue
        text = without_code(line)
        figures += [(m.group(0), cells[0]) for m in NUMBER.finditer(text)]
    return figures


def missing_figures(readme_text, results_text):
    present = set(m.group(0) for m in NUMBER.finditer(results_text))
    return [(f, row) for f, row in readme_figures(readme_text) if f not in present]


def check(root):
    readme = (root / "README.md").read_text()
    results_path = root / "docs" / "results.md"
    if not results_path.exists():
        print("docs/results.md is missing: run scripts/bench.sh")
        return 1
    figures = readme_figures(readme)
    if len(figures) < 10:
        print(f"README's results tables hold only {len(figures)} figures; the parser or the tables broke")
        return 1
    missing = missing_figures(readme, results_path.read_text())
    for f, row in missing:
        print(f"README figure {f} (row '{row}') is not in docs/results.md")
    if missing:
        print("run scripts/bench.sh and copy the head of docs/results.md into README's results table")
        return 1
    print(f"all {len(figures)} figures of README's results tables are in docs/results.md")
    return 0


def self_test(root):
    readme = (root / "README.md").read_text()
    figures = readme_figures(readme)
    if len(figures) < 10:
        print(f"self-test: only {len(figures)} figures found in README's results tables")
        return 1
    # A results text of exactly README's figures is complete.
    results = " ".join(f for f, _ in figures)
    if missing_figures(readme, results):
        print("self-test: a results text holding every figure was reported incomplete")
        return 1
    # The last figure of the last table row, changed: exactly that figure must be named.
    lines = readme.split("\n")
    start = lines.index("## Measured results")
    end = next((j for j in range(start + 1, len(lines)) if lines[j].startswith("## ")), len(lines))
    last_row = max(i for i in range(start, end) if lines[i].startswith("|") and NUMBER.search(without_code(lines[i])))
    row_text = lines[last_row]
    m = list(NUMBER.finditer(without_code(row_text)))[-1]
    changed = m.group(0) + "7"
    lines[last_row] = row_text[:m.start()] + changed + row_text[m.end():]
    named = missing_figures("\n".join(lines), results)
    if [f for f, _ in named] != [changed]:
        print(f"self-test: with {m.group(0)} changed to {changed}, the check named {named}")
        return 1
    # A figure inside a longer number does not count as present (12.5 is not in 112.5 or 12.55).
    if not missing_figures("## Measured results\n| stage | a |\n|---|---|\n| x | 12.5 ms |\n", "112.5 12.55"):
        print("self-test: 12.5 was taken as present in '112.5 12.55'")
        return 1
    print("self-test passed")
    return 0


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--root", required=True, type=pathlib.Path)
    ap.add_argument("--self-test", action="store_true")
    a = ap.parse_args()
    return self_test(a.root) if a.self_test else check(a.root)


if __name__ == "__main__":
    sys.exit(main())
