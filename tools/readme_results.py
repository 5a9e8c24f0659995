"""Copy results/REPORT.md's tables into the README's results section, each between its markers
(``<!-- claims: from results/REPORT.md -->`` ... ``<!-- /claims -->``, and the same for
``experts`` and ``online_health``), so the README shows the committed report's numbers and none of its own
(tests/test_analysis.py checks they agree).

    .venv/bin/python tools/readme_results.py   # after rebuilding results/REPORT.md
"""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TABLES = {"claims": "| claim |", "experts": "| task | seed | env steps |",
          "online_health": "| run | env steps | final return | rec loss"}  # block -> its table's header start


def markers(block: str) -> tuple[str, str]:
    return f"<!-- {block}: from results/REPORT.md -->", f"<!-- /{block} -->"


def report_table(report: str, header: str) -> str:
    """The report's markdown table whose header line starts with ``header`` ('' when it has none)."""
    lines = report.splitlines()
    start = next((i for i, line in enumerate(lines) if line.startswith(header)), None)
    if start is None:
        return ""
    end = next((i for i in range(start, len(lines)) if not lines[i].startswith("|")), len(lines))
    return "\n".join(lines[start:end])


def blocks(report: str) -> dict[str, str]:
    """Each README block as it must read: its markers around the report's table."""
    out = {}
    for block, header in TABLES.items():
        start, end = markers(block)
        table = report_table(report, header)
        out[block] = f"{start}\n{table}\n{end}" if table else f"{start}\n{end}"
    return out


def main() -> None:
    readme = (ROOT / "README.md").read_text()
    for block, text in blocks((ROOT / "results/REPORT.md").read_text()).items():
        start, end = markers(block)
        if start not in readme or end not in readme:
            raise SystemExit(f"README.md lacks the markers {start} ... {end}")
        readme = re.sub(re.escape(start) + r".*?" + re.escape(end), lambda _: text, readme, count=1, flags=re.S)
        print(f"README.md: {block} table updated ({max(text.count(chr(10)) - 3, 0)} rows)")
    (ROOT / "README.md").write_text(readme)


if __name__ == "__main__":
    main()
