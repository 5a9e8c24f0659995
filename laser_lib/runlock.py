"""Who is executing a run: its folder's ``run.lock`` (``flock``, held by the executing process and
released when it ends, however it ends) and ``running.json`` (pid, host, start time), and whether
that process is alive. The sweep's planning, execution and status read them.
"""

from __future__ import annotations

import fcntl
import json
import os
import time
from pathlib import Path
from typing import Any

LOCK = "run.lock"  # in each run folder: held by the process executing the run (``hold``)
RUNNING = "running.json"  # in each run folder while it executes: pid, host, start time


def running_info(run_dir: Path) -> dict[str, Any]:
    """The run's running.json (pid, host, started), or {} when it has none: never started, or finished
    (the executing process removes it at the end, possibly between a check and a read)."""
    try:
        return json.loads((run_dir / RUNNING).read_text())
    except FileNotFoundError:
        return {}


def hold(run_dir: Path):
    """``run_dir/run.lock`` opened and exclusively locked (the run is this process's while the file
    stays open), or None when another process holds it. flock, not a pid file: the lock goes with
    its process, so a killed sweep leaves nothing stale behind."""
    run_dir.mkdir(parents=True, exist_ok=True)
    lock = open(run_dir / LOCK, "a")  # noqa: SIM115 - held open for the run's whole execution
    try:
        fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        lock.close()
        return None
    return lock


def held_elsewhere(run_dir: Path) -> bool:
    """Is another process executing the run in ``run_dir`` now (its ``run.lock`` taken)? The lock is
    probed and let go at once; a folder without a lock file (never started) is not held."""
    if not (run_dir / LOCK).exists():
        return False
    lock = hold(run_dir)
    if lock is None:
        return True
    lock.close()  # closing the file releases the flock
    return False


def pid_alive(pid: int, started: str | None = None) -> bool:
    """Whether process ``pid`` runs on this host (a killed, not yet reaped zombie does not) and, given
    ``started`` (running.json's local ``%Y-%m-%dT%H:%M:%S``), began by then: after a reboot or a new
    session the number may belong to another process (seen: a kernel worker thread)."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    try:  # Linux: the state letter follows the parenthesised command name; field 22 the start time
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
        if fields[0] == "Z":
            return False
        if started is None:
            return True
        boot = next(float(line.split()[1]) for line in Path("/proc/stat").read_text().splitlines()
                    if line.startswith("btime"))
        began = boot + int(fields[19]) / os.sysconf("SC_CLK_TCK")
        return began <= time.mktime(time.strptime(started, "%Y-%m-%dT%H:%M:%S")) + 5  # 5 s: rounding, clock
    except (OSError, IndexError, ValueError, StopIteration):
        return True
