"""Shared test helpers (`from conftest import ...`): what a fresh clone of HEAD holds, for the tests
that rebuild committed tables from committed files.

They read git's HEAD, not the work tree: a running campaign rewrites tracked files (a run's
status.json while its expert data is collected again on a new machine), so a test reading the work
tree then fails on a file that is briefly missing, and an uncommitted edit is not what a clone holds.
"""
from __future__ import annotations

import io
import subprocess
import tarfile
from pathlib import Path
from typing import Callable

REPO = Path(__file__).resolve().parents[1]


def committed_names(under: str) -> list[str]:
    """The repository paths of HEAD's files below ``under`` (a folder or a file; [] when absent)."""
    out = subprocess.run(["git", "ls-tree", "-r", "--name-only", "HEAD", "--", under], cwd=REPO,
                         capture_output=True, text=True, check=True).stdout
    return out.split()


def export_committed(paths: list[str], dest: Path, root: str = "",
                     keep: Callable[[str], bool] = lambda name: True) -> list[str]:
    """Write HEAD's files below ``paths`` that ``keep`` accepts (it gets the repository path) to
    ``dest``, at their paths relative to ``root`` ('' keeps the repository path); return those paths."""
    present = [p for p in paths if committed_names(p)]
    if not present:
        return []
    tar = subprocess.run(["git", "archive", "--format=tar", "HEAD", "--", *present], cwd=REPO,
                         capture_output=True, check=True).stdout
    written = []
    with tarfile.open(fileobj=io.BytesIO(tar)) as archive:
        for member in archive.getmembers():
            if not member.isfile() or not keep(member.name):
                continue
            name = member.name
            member.name = str(Path(name).relative_to(root)) if root else name
            archive.extract(member, dest, filter="data")
            written.append(name)
    return written

