"""Which expert: whether each expert run's curve has flattened, and which seed is the task's expert.

Issue 19 (item 2) asks for experts that are experts: original-space SAC trained until its curve has
flattened, and of its seeds the best by a fresh evaluation. Both are judged here from the expert
runs' files (``results/experts/<task>-s<seed>/``):

- **flattened**: the last ``FLAT_LAST`` evaluations of the run's curve (20 episodes each in the
  study profile) all lie within ``FLAT_TOLERANCE`` of their mean;
- **fresh evaluation**: the run's final policy (``model_final.zip``), deterministic, on
  ``episodes`` episodes from reset seeds ``FRESH_SEED``, ``FRESH_SEED + 1``, ... (seeds no training
  evaluation used), on the run's own task;
- **the expert**: of a task's seeds, the one with the highest fresh return (offline and transfer
  take it as ``expert_seed``; set it in their params file, where a reader sees it).

``python -m laser_lib.experts --results results`` writes ``<results>/experts/choice.csv`` and
``choice.md`` (one row per run) and prints them; a task gets its expert once every seed the
``--profile`` (default ``study``) asks for has finished.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import pandas as pd

from laser_lib import runrecord as rr
from laser_lib.expert_choice import chosen_seed, read_choice
from laser_lib.envs import PROGRESS_UNITS, family
from laser_lib.thresholds import PAPER_THRESHOLDS

FLAT_LAST = 3  # evaluations at the end of the curve that must agree
FLAT_TOLERANCE = 0.10  # ... each within this fraction of their mean
FRESH_SEED = 50_000  # first reset seed of the fresh evaluation (training evaluations start at seed + 10,000)


def flattened(returns: np.ndarray, last: int = FLAT_LAST, tolerance: float = FLAT_TOLERANCE) -> tuple[bool, float]:
    """(flattened, largest relative deviation) of the last ``last`` evaluation returns (n,).

    Deviation = max |r_i - mean| / |mean| over those returns; flattened = deviation <= tolerance.
    Fewer than ``last`` evaluations: (False, nan).
    """
    returns = np.asarray(returns, dtype=float)
    if returns.ndim != 1:
        raise ValueError(f"returns must be 1-D, got shape {returns.shape}")
    if len(returns) < last:
        return False, float("nan")
    tail = returns[-last:]
    if not np.all(np.isfinite(tail)):
        raise ValueError(f"returns contain NaN or inf: {tail}")
    mean = tail.mean()
    deviation = float(np.max(np.abs(tail - mean)) / abs(mean)) if mean != 0 else float("inf")
    return deviation <= tolerance, deviation


def fresh_evaluation(run_dir: Path, episodes: int = 20) -> dict[str, float]:
    """The run's final policy on ``episodes`` fresh episodes of its task (``agents.evaluate``, with
    the task's progress: Door's hinge angle, Wipe's markers wiped)."""
    from stable_baselines3 import SAC

    from laser_lib.agents import evaluate
    from laser_lib.envs import make_env

    policy = run_dir / "model_final.zip"
    if not policy.is_file():
        raise FileNotFoundError(f"{run_dir}: no model_final.zip (run not finished, or rebuild it with the sweep)")
    task = json.loads((run_dir / "params.json").read_text())["task"]
    env = make_env(task, seed=FRESH_SEED)
    try:
        return evaluate(SAC.load(policy, device="cpu"), env, episodes=episodes, seed=FRESH_SEED, progress=True)
    finally:
        env.close()


def expert_summary(curves: pd.DataFrame) -> pd.DataFrame:
    """One row per expert run (finished runs' curves): final and best evaluation return (and where),
    final success rate, whether the curve has flattened (``flattened``) and the paper's
    threshold for its task."""
    rows = []
    for (task, seed), run in curves.groupby(["task", "seed"]):
        run = run.sort_values("env_steps")
        flat, deviation = flattened(run["return_mean"].to_numpy())
        best = run.loc[run["return_mean"].idxmax()]
        rows.append({"task": task, "seed": int(seed), "env_steps": int(run["env_steps"].iloc[-1]),
                     "final_return": run["return_mean"].iloc[-1], "best_return": best["return_mean"],
                     "best_at": int(best["env_steps"]), "final_success_rate": run["success_rate"].iloc[-1],
                     "flattened": flat, "last3_deviation": deviation,
                     "paper_threshold": PAPER_THRESHOLDS.get(task, float("nan"))})
    return pd.DataFrame(rows)


def pending_seeds(results: str | Path, profile: str) -> dict[str, list[int]]:
    """Task -> the seeds ``params/experts.yaml``'s ``profile`` asks for whose run has not finished
    (every task of the profile, ``[]`` once all of its seeds have)."""
    from laser_lib.sweep_plan import REPO, load_sweep, unfinished

    sweep = load_sweep(REPO / "params" / "experts.yaml", profile, results)
    pending: dict[str, list[int]] = {run.config["task"]: [] for run in sweep.runs}
    for run in unfinished(sweep):
        pending.setdefault(run.config["task"], []).append(int(run.config["seed"]))
    return pending


def choose(results: str | Path = "results", episodes: int = 20,
           pending: dict[str, list[int]] | None = None, tasks: list[str] | None = None) -> pd.DataFrame:
    """One row per finished expert run with its policy: ``expert_summary``'s columns (final
    and best evaluation, flattened and its deviation), the fresh evaluation (return mean/std, success
    rate), ``expert`` (True on the task's best seed by fresh return, the lowest seed on a tie) and
    ``seeds_pending``: a task with seeds in ``pending`` (task -> seeds not finished) gets no expert
    yet, since the best of its seeds is not known (issue 19: the best of its seeds). ``tasks``: only
    these tasks' runs (default: all)."""
    from laser_lib.curves import load_curves

    curves = load_curves(results, "experts")  # finished runs only
    if tasks is not None and not curves.empty:
        curves = curves[curves["task"].isin(tasks)]
    if curves.empty:
        return pd.DataFrame()
    table = expert_summary(curves)
    run_dirs = [Path(results, "experts", rr.run_name(row.task, seed=row.seed)) for row in table.itertuples()]
    has_policy = [(d / "model_final.zip").is_file() for d in run_dirs]
    table = table[has_policy].reset_index(drop=True)
    if table.empty:
        return table
    fresh = pd.DataFrame([fresh_evaluation(d, episodes) for d, ok in zip(run_dirs, has_policy) if ok])
    table = table.assign(fresh_return_mean=fresh["return_mean"], fresh_return_std=fresh["return_std"],
                         fresh_success_rate=fresh["success_rate"], fresh_progress_final=fresh.get("progress_final", np.nan),
                         fresh_progress_max=fresh.get("progress_max", np.nan),
                         progress_unit=[PROGRESS_UNITS[family(t)[0]] for t in table["task"]], fresh_episodes=episodes)
    # ties (Door's episodes are deterministic) go to the lowest seed
    table = table.sort_values(["task", "seed"], ignore_index=True)
    table["expert"] = table.index.isin(table.groupby("task")["fresh_return_mean"].idxmax())
    waiting = {task: ", ".join(map(str, seeds)) for task, seeds in (pending or {}).items() if seeds}
    table["seeds_pending"] = table["task"].map(waiting).fillna("")
    table.loc[table["seeds_pending"] != "", "expert"] = False
    return table


def write_choice(table: pd.DataFrame, results: str | Path) -> Path:
    """``choice.csv`` and ``choice.md`` under ``<results>/experts``; returns the markdown path."""
    out = Path(results, "experts")
    out.mkdir(parents=True, exist_ok=True)
    table.to_csv(out / "choice.csv", index=False)
    lines = [f"# Expert choice (`python -m laser_lib.experts`): flattened = the last {FLAT_LAST} evaluations "
             f"within {FLAT_TOLERANCE:.0%} of their mean; expert = the best fresh return of a task's seeds", "",
             "| " + " | ".join(table.columns) + " |", "|" + "---|" * len(table.columns)]
    lines += ["| " + " | ".join(f"{v:.4g}" if isinstance(v, float) else str(v) for v in row) + " |"
              for row in table.itertuples(index=False)]
    (out / "choice.md").write_text("\n".join(lines) + "\n")
    return out / "choice.md"


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--results", default="results")
    parser.add_argument("--episodes", type=int, default=20)
    parser.add_argument("--profile", default="study", help="the profile of params/experts.yaml whose seeds "
                        "must all have finished before a task's expert is chosen")
    parser.add_argument("--when-complete", action="store_true", help="choose only for the tasks whose seeds "
                        "have all finished and that choice.csv names no expert for, keeping its rows of the "
                        "others (the campaign's passes: a fresh evaluation of a task's experts costs minutes; "
                        "Door's LASER runs need not wait for Wipe's experts)")
    args = parser.parse_args(argv)
    pending = pending_seeds(args.results, args.profile)
    tasks = None
    if args.when_complete:
        tasks = [task for task, seeds in sorted(pending.items())
                 if not seeds and chosen_seed(Path(args.results, "experts"), task) is None]
        if not tasks:
            print("expert choice: nothing to choose now: " + "; ".join(
                f"{task}: seeds {', '.join(map(str, seeds))} not finished" if seeds else f"{task}: chosen"
                for task, seeds in sorted(pending.items())))
            return
    table = choose(args.results, args.episodes, pending, tasks)
    if table.empty:
        raise SystemExit(f"no finished expert run under {args.results}/experts")
    kept = read_choice(Path(args.results, "experts")) if tasks is not None else None
    if kept is not None:  # the tasks chosen before keep their rows (their choice is what their LASERs read)
        table = pd.concat([kept[~kept["task"].isin(tasks)], table], ignore_index=True).sort_values(
            ["task", "seed"], ignore_index=True)
    print(write_choice(table, args.results).read_text())


if __name__ == "__main__":
    main()
