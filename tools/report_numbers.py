"""Check that a rebuilt report states every number of an earlier one (issue 40: only the layout changes).

    .venv/bin/python tools/report_numbers.py OLD.md NEW.md [--rename "OLD HEADING=NEW HEADING"]

Each number and each 'value [low, high]' of each table row of OLD (keyed by its section heading, its
table's place in the section and its first cell) must be found, at least as often, in NEW's row of
that key together with the numbered note that row's verdict points to ("... (3) |" -> "3. **<claim>**
..."); the numbers of OLD's other lines, in NEW's same section. Prints what is missing and exits 1,
else prints the count of numbers checked and exits 0.
"""

from __future__ import annotations

import re
import sys
from collections import Counter
from pathlib import Path

NUMBER = re.compile(r"(?<![\w.])-?\d[\d,]*(?:\.\d+)?(?:e[+-]\d+)?k?(?![\w])")


INTERVAL = re.compile(r"(?<![\w.])-?\d[\d.,]*(?:e[+-]\d+)?k? \[[^\]]*\]")  # "196 [62.5, 311]"


def numbers(text: str) -> Counter:
    """The numbers of ``text``, and each statistic with its interval as one more item: a value moved
    out of its interval (or another one beside it) would otherwise pass on another copy of it."""
    return Counter(n.rstrip(",") for n in NUMBER.findall(text)) + Counter(INTERVAL.findall(text))


def units(report: str) -> tuple[dict[tuple, str], dict[str, str]]:
    """(table rows keyed by (section, k-th table of the section, first cell, k-th such row), with the
    note their verdict points to appended; the other text by section)."""
    rows, other, section, table, previous = {}, {}, "", -1, ""
    lines = report.splitlines()
    notes = {m.group(1): line for line in lines if (m := re.match(r"^(\d+)\. \*\*", line))}
    for line in lines:
        if line.startswith("## "):
            section, table = line, -1
        elif line.startswith("|"):
            if not previous.startswith("|"):
                table += 1
            if not set(line) <= set("|-: "):
                first = line.split("|")[1].strip()
                ref = re.search(r"\((\d+)\) \|\s*$", line)
                key = (section, table, first, sum(k[:3] == (section, table, first) for k in rows))
                rows[key] = line + ("\n" + notes[ref.group(1)] if ref else "")
        elif not re.match(r"^\d+\. \*\*", line):
            other[section] = other.get(section, "") + line + "\n"
        previous = line
    return rows, other


def missing(old: str, new: str, rename: dict[str, str] | None = None) -> tuple[list[str], int]:
    """(what OLD states that NEW does not, numbers checked); ``rename``: OLD's section heading -> NEW's."""
    for before, after in (rename or {}).items():
        old = old.replace(before, after)
    old_rows, old_other = units(old)
    new_rows, new_other = units(new)
    problems, checked = [], 0
    for key, text in old_rows.items():
        want = numbers(text)
        checked += sum(want.values())
        lost = want - numbers(new_rows.get(key, ""))
        if lost:
            problems.append(f"{key[0] or '(top)'}, table {key[1] + 1}, row {key[2]} ({key[3] + 1}): {dict(lost)}")
    for section, text in old_other.items():
        want = numbers(text)
        checked += sum(want.values())
        lost = want - numbers(new_other.get(section, ""))
        if lost:
            problems.append(f"{section or '(top)'} (text): {dict(lost)}")
    return problems, checked


def main() -> None:
    import argparse

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("old")
    parser.add_argument("new")
    parser.add_argument("--rename", action="append", default=[], help="OLD HEADING=NEW HEADING")
    args = parser.parse_args()
    rename = dict(r.split("=", 1) for r in args.rename)
    problems, checked = missing(Path(args.old).read_text(), Path(args.new).read_text(), rename)
    for p in problems:
        print("missing:", p)
    print(f"{checked} numbers of {args.old} checked against {args.new}: {len(problems)} unit(s) with a number missing")
    sys.exit(1 if problems else 0)


if __name__ == "__main__":
    main()
