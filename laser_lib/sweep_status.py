"""How far the runs are, read from the run folders alone: ``describe_runs`` (every run folder's
state and env steps, ``python -m laser_lib.sweep status``), ``profile_progress`` (a profile of
every params file: runs finished, env steps done and left, ``status --profile``) and
``recent_rate`` (how fast runs train on this machine now, ``status --rate``).
"""

from __future__ import annotations

import json
import platform
import time
from pathlib import Path

from laser_lib import runrecord as rr
from laser_lib.runlock import pid_alive, running_info
from laser_lib.sweep_plan import REPO, load_sweep, own_artefacts, repo_path, run_status, unfinished

def steps_evaluated(run_dir: Path) -> int:
    """The last env step of a run folder's curve.csv (0 without one)."""
    import pandas as pd

    curve = run_dir / "curve.csv"
    return int(pd.read_csv(curve)["env_steps"].max()) if curve.is_file() and curve.stat().st_size else 0


def describe_runs(results: str | Path) -> "pd.DataFrame":
    """Every run folder under ``results/<experiment>/``: state and env steps done / budget.

    state: done (its artefacts match their checksums), incomplete (finished, its curve is used, but
    an artefact later runs read is missing, as git-ignored ones are in a fresh clone: the next sweep
    rebuilds it), damaged (finished, but a file it recorded changed: ``runrecord.finished``; its
    curve is not used, the next sweep reruns it), legacy (finished before run identities: the next
    sweep reruns it), failed, running (its process is alive on this host), interrupted (stopped by
    a signal, or started and its process is gone: the next sweep resumes it from its checkpoint) or
    pending.
    """
    import pandas as pd

    rows = []
    for params_file in sorted(repo_path(results).glob("*/*/params.json")):
        run_dir = params_file.parent
        params = json.loads(params_file.read_text())
        status = run_status(run_dir)
        info = running_info(run_dir) if status is None else {}
        if status is not None and status["status"] == "done":
            ident, why = rr.done_identity(run_dir, own_artefacts(run_dir))
            legacy = not (run_dir / rr.REQUEST).is_file()
            broken = None if legacy else rr.damaged(run_dir)
            state = "done" if ident else "legacy" if legacy else "damaged" if broken else "incomplete"
            status = status if ident or legacy else {**status, "error": broken or why}
        elif status is not None:
            state = status["status"]
        elif info:
            alive = info.get("host") == platform.node() and pid_alive(int(info["pid"]), info.get("started"))
            state = "running" if alive else "interrupted"
        else:
            state = "pending"
        steps = steps_evaluated(run_dir)
        rows.append({"experiment": run_dir.parent.name, "run_id": run_dir.name, "state": state,
                     "env_steps": steps, "budget": params.get("total_steps"),
                     "error": (status or {}).get("error", "")[:200]})
    return pd.DataFrame(rows, columns=["experiment", "run_id", "state", "env_steps", "budget", "error"])


def profile_progress(results: str | Path, profile: str, params_dir: str | Path = REPO / "params") -> "pd.DataFrame":
    """How far ``profile`` of every params file is: one row per experiment and a ``total`` row.

    Columns: runs, finished (runs), env_steps_budget (the runs' budgets summed), env_steps_done
    (finished runs' budgets plus the last evaluated step of each unfinished run's curve: a run
    resumes from a checkpoint at or after it), env_steps_left (budget - done). Qualitative runs
    have no budget. Read from the run folders alone, as ``describe_runs``."""
    import pandas as pd

    rows = []
    for params_file in sorted(Path(params_dir).glob("*.yaml")):
        sweep = load_sweep(params_file, profile, results)
        todo = {run.run_id for run in unfinished(sweep)}
        budget = done = 0
        for run in sweep.runs:
            steps = int(run.params.get("total_steps", 0))
            partial = steps_evaluated(run.run_dir) if run.run_id in todo else 0
            budget, done = budget + steps, done + (partial if run.run_id in todo else steps)
        rows.append({"experiment": sweep.experiment, "runs": len(sweep.runs), "finished": len(sweep.runs) - len(todo),
                     "env_steps_budget": budget, "env_steps_done": done})
    table = pd.DataFrame(rows, columns=["experiment", "runs", "finished", "env_steps_budget", "env_steps_done"])
    table.loc[len(table)] = ["total", *table.drop(columns="experiment").sum()]
    return table.assign(env_steps_left=table["env_steps_budget"] - table["env_steps_done"])


RATE_WITHIN_S = 1800.0  # recent_rate's window: curves written in the last 30 min


def recent_rate(results: str | Path, within_s: float = RATE_WITHIN_S, now: float | None = None) -> float | None:
    """Env steps per second a run trains at on this machine now, evaluations and checkpoints
    included: over the curve.csv files below ``results`` written in the last ``within_s`` seconds
    (by mtime; ``now``: epoch s, default the clock), the median of each one's last interval (env
    steps over ``wall_s`` between its last two rows). None when no curve qualifies (a new machine's
    first minutes). The machine changes between sessions and its rate within one (2026-12-24: ~290,
    then ~177 a run, two at a time: results/measurements/concurrency.md), so the campaign's session
    end plans with this rather than a constant alone (tools/campaign.sh)."""
    import numpy as np
    import pandas as pd

    now = time.time() if now is None else now
    rates = []
    for curve in Path(results).rglob("curve.csv"):
        try:
            if now - curve.stat().st_mtime > within_s:
                continue
            rows = pd.read_csv(curve, usecols=["env_steps", "wall_s"]).dropna().tail(2)
        except (OSError, ValueError, pd.errors.ParserError):  # being rewritten, or no such columns
            continue
        if len(rows) == 2:
            steps, wall = rows["env_steps"].diff().iloc[-1], rows["wall_s"].diff().iloc[-1]
            if steps > 0 and wall > 0:
                rates.append(steps / wall)
    return float(np.median(rates)) if rates else None
