"""Copy the committed report's tables (and Exp4's lines) into the README's results section, each
between its markers (``<!-- claims: from results/REPORT.md -->`` ... ``<!-- /claims -->``, and the
same for each block of ``BLOCKS``), so the README shows the committed report's numbers and none of
its own (tests/test_analysis.py checks they agree). The committed report is ``REPORT``: the first
study's (``results/literal/REPORT.md``) until the second study has one of its own.

    .venv/bin/python tools/readme_results.py   # after rebuilding results/literal/REPORT.md
"""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
REPORT = ROOT / "results/literal/REPORT.md"  # the report the README's blocks copy
# block -> (how its first line starts, how each further line starts): a table, or Exp4's list; None:
# every line up to the next section ("## "), e.g. the numbered notes under the claims' table
BLOCKS = {"claims": ("| claim |", "|"), "claim_notes": ("Notes, by the number", None),
          "experts": ("| task | seed | env steps |", "|"),
          "online_health": ("| run | env steps | final return | rec loss", "|"),
          "exp4": ("- Exp4", "- Exp4"), "beta_kl": ("| task | beta_kl |", "|")}


# blocks the README may leave out (no markers: not copied): the claims' notes are long for a front page
OPTIONAL = {"claim_notes"}


def markers(block: str) -> tuple[str, str]:
    return f"<!-- {block}: from results/REPORT.md -->", f"<!-- /{block} -->"


def report_block(report: str, first: str, further: str | None = "|") -> str:
    """The report's lines from the first that starts with ``first`` on while they start with
    ``further`` (a markdown table: its header, then rows starting with "|"), or with ``further``
    None up to the next section heading, less trailing blank lines; '' when none does."""
    lines = report.splitlines()
    start = next((i for i, line in enumerate(lines) if line.startswith(first)), None)
    if start is None:
        return ""
    ended = (lambda line: line.startswith("## ")) if further is None else (lambda line: not line.startswith(further))
    end = next((i for i in range(start + 1, len(lines)) if ended(lines[i])), len(lines))
    return "\n".join(lines[start:end]).rstrip("\n")


def blocks(report: str) -> dict[str, str]:
    """Each README block as it must read: its markers around the report's lines."""
    out = {}
    for block, (first, further) in BLOCKS.items():
        start, end = markers(block)
        table = report_block(report, first, further)
        out[block] = f"{start}\n{table}\n{end}" if table else f"{start}\n{end}"
    return out


def main() -> None:
    readme = (ROOT / "README.md").read_text()
    for block, text in blocks(REPORT.read_text()).items():
        start, end = markers(block)
        if start not in readme or end not in readme:
            if block in OPTIONAL:
                continue
            raise SystemExit(f"README.md lacks the markers {start} ... {end}")
        readme = re.sub(re.escape(start) + r".*?" + re.escape(end), lambda _: text, readme, count=1, flags=re.S)
        print(f"README.md: {block} updated ({max(text.count(chr(10)) - 1, 0)} lines)")
    (ROOT / "README.md").write_text(readme)


if __name__ == "__main__":
    main()
