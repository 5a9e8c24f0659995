"""The expert choice as ``python -m laser_lib.experts`` wrote it (``<experts_root>/choice.csv``):
which seed is each base task's expert, and which seeds it still waits for.
"""

from __future__ import annotations

from pathlib import Path

import pandas as pd


def read_choice(experts_root: str | Path) -> pd.DataFrame | None:
    """``<experts_root>/choice.csv`` with ``seeds_pending`` as text ("" where nothing is pending, also
    in a file written before that column existed); None when there is no choice file."""
    path = Path(experts_root) / "choice.csv"
    if not path.is_file():
        return None
    table = pd.read_csv(path, dtype={"seeds_pending": str})
    table["seeds_pending"] = table["seeds_pending"].fillna("") if "seeds_pending" in table else ""
    return table


def task_choice(experts_root: str | Path, task: str) -> tuple[int | None, str]:
    """(the seed ``choice.csv`` marks as ``task``'s expert, the seeds it lists as not finished, e.g.
    "1, 2"): (None, "") when there is no choice file or no row for ``task``; (None, "1, 2") while the
    choice waits for those seeds."""
    table = read_choice(experts_root)
    if table is None:
        return None, ""
    rows = table[table["task"] == task]
    chosen = rows[rows["expert"].astype(bool)]
    return (int(chosen["seed"].iloc[0]) if len(chosen) else None), (rows["seeds_pending"].iloc[0] if len(rows) else "")


def chosen_seed(experts_root: str | Path, task: str) -> int | None:
    """The seed ``<experts_root>/choice.csv`` marks as ``task``'s expert (``task_choice``); None when
    there is no choice file or it has no expert row for ``task``."""
    return task_choice(experts_root, task)[0]
