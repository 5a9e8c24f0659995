"""Copy results/REPORT.md's claim table into the README's results section (between the markers
``<!-- claims: from results/REPORT.md -->`` and ``<!-- /claims -->``), so the README shows the
committed report's numbers and none of its own (tests/test_analysis.py checks they agree).

    .venv/bin/python tools/readme_results.py   # after rebuilding results/REPORT.md
"""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
START, END = "<!-- claims: from results/REPORT.md -->", "<!-- /claims -->"


def claim_table(report: str) -> str:
    """The report's markdown table whose header starts with ``| claim |``."""
    lines = report.splitlines()
    start = next(i for i, line in enumerate(lines) if line.startswith("| claim |"))
    end = next((i for i in range(start, len(lines)) if not lines[i].startswith("|")), len(lines))
    return "\n".join(lines[start:end])


def main() -> None:
    readme = (ROOT / "README.md").read_text()
    if START not in readme or END not in readme:
        raise SystemExit(f"README.md lacks the markers {START} ... {END}")
    table = claim_table((ROOT / "results/REPORT.md").read_text())
    block = re.compile(re.escape(START) + r".*?" + re.escape(END), re.S)
    (ROOT / "README.md").write_text(block.sub(lambda _: f"{START}\n{table}\n{END}", readme, count=1))
    print(f"README.md: claim table updated ({table.count(chr(10)) - 1} claims)")


if __name__ == "__main__":
    main()
