"""Issue 38's check of the online LASER's fix, from its validation runs' curves alone.

The validation runs (``params/online.yaml``, profile ``validation``: ``results/validation/online/``)
train the online LASER of every later run on the base tasks. A finished run **passes** when

- it did not diverge by the report's own rule (``report_tables.online_health``): its final
  reconstruction loss (Eq. 1) is at most ``DIVERGED_REC_RATIO`` (10) x the lowest it logged;
- every evaluation's reconstruction loss after warm-up is under ``REC_LIMIT`` (10; issue 38); after
  warm-up = every evaluation at which the curve logs one (the online LASER's first update comes
  at ``laser_starts`` env steps, before the first evaluation after step 0);
- its curve holds the normaliser columns (``NORMALISER_COLUMNS``) at each of those evaluations.

And whether the action std floor the Exp3 runs have (``online.OnlineConfig.action_std_floor``, 0.1 of
the action box's half-width, 1 on these tasks; added after these runs began, which ran without it)
would have bound anywhere in the run: ``floor_binds``, the smallest action std logged below it. A refit
every 10k env steps and an evaluation every 10k log each refit's normaliser; where it never binds, the
run's numbers are those of the floored LASER.

Beside it, descriptive (issue 38 decides no claim): the run's return at each 100k env steps (the
mean of its last 3 evaluations up to then, ``report_rules.STUDY.window``) and the original space's
at the same steps, the same task's experts (``results/experts``): their mean and range over the
seeds whose curves reach that step, finished or still training (their count is given).

``python -m laser_lib.validation --results results`` writes ``<results>/validation/online/check.csv``
and ``check.md`` and prints the table.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import pandas as pd

from laser_lib import runrecord as rr
from laser_lib.analysis import _return_at
from laser_lib.curves import load_curves, read_curve
from laser_lib.online import OnlineConfig
from laser_lib.report_rules import STUDY
from laser_lib.report_tables import DIVERGED_REC_RATIO

REC_LIMIT = 10.0  # issue 38: every evaluation's reconstruction loss after warm-up under this
NORMALISER_COLUMNS = ("laser_action_std_min", "laser_action_std_max", "laser_state_std_min",
                      "laser_state_std_max", "laser_rec_weight_max")  # issue 38's item 1 (online.py)
STEP = 100_000  # returns are compared every STEP env steps
ACTION_HALF_WIDTH = 1.0  # the action box of door and wipe is [-1, 1] per entry (envs)
FLOOR = OnlineConfig().action_std_floor * ACTION_HALF_WIDTH  # the Exp3 runs' smallest action std


def check_run(run: pd.DataFrame) -> dict:
    """One online run's curve (rows of one run_id) -> its issue-38 check: rec loss at the end, its
    lowest and largest after warm-up, whether it diverged, the normaliser columns' extremes over the
    run (smallest action std, largest weight of an action entry in Eq. 1) and ``passes``."""
    run = run.sort_values("env_steps")
    rec = run["laser_rec"].dropna()
    if rec.empty:
        raise ValueError(f"{run['run_id'].iloc[0]}: no reconstruction loss on its curve (not an online run?)")
    after = run.loc[rec.index]
    missing = [c for c in NORMALISER_COLUMNS if c not in run or after[c].isna().any()]
    diverged = bool(rec.iloc[-1] > DIVERGED_REC_RATIO * rec.min())
    rec_max = float(rec.max())
    return {"run_id": run["run_id"].iloc[0], "task": run["task"].iloc[0], "seed": int(run["seed"].iloc[0]),
            "env_steps": int(run["env_steps"].max()), "rec_end": float(rec.iloc[-1]), "rec_min": float(rec.min()),
            "rec_max_after_warmup": rec_max, "end_over_lowest": float(rec.iloc[-1] / rec.min()),
            "diverged": diverged,
            "action_std_min": float(after["laser_action_std_min"].min()) if not missing else np.nan,
            "rec_weight_max": float(after["laser_rec_weight_max"].max()) if not missing else np.nan,
            "normaliser_columns": not missing,
            "floor_binds": bool(after["laser_action_std_min"].min() < FLOOR) if not missing else True,
            "passes": not diverged and rec_max < REC_LIMIT and not missing}


def expert_curves(results: Path, task: str) -> list[pd.DataFrame]:
    """The curves of ``task``'s experts (``<results>/experts/<task>-s*``), finished or still training."""
    return [read_curve(p) for p in sorted(Path(results, "experts").glob(f"{task}-s*/curve.csv"))]


def expert_sources(results: str | Path, tasks: list[str]) -> list[str]:
    """One line per expert curve ``check`` reads for ``tasks``: its run, whether it has finished, its
    last evaluation (a run still training has its curve committed only when it finishes, so a check
    that reads it says so)."""
    lines = []
    for task in tasks:
        for path in sorted(Path(results, "experts").glob(f"{task}-s*/curve.csv")):
            done = rr.finished_run(path.parent)
            last = int(read_curve(path)["env_steps"].max())
            lines.append(f"`experts/{path.parent.name}`: {'finished' if done else 'still training'}, last "
                         f"evaluation at {last:,} env steps" + ("" if done else " (its curve is not committed yet)"))
    return lines


def check(results: str | Path) -> pd.DataFrame:
    """Every finished validation run's check (``check_run``) with its returns and the original space's
    (``<results>/experts``) every ``STEP`` env steps: one row per run and step."""
    results = Path(results)
    curves = load_curves(results / "validation", "online")
    if curves.empty:
        return pd.DataFrame()
    rows, experts_of = [], {}  # experts_of: task -> its experts' curves, read once for all its runs
    for run_id, run in curves[curves["action_space"] == "online"].groupby("run_id"):
        verdict = check_run(run)
        steps = list(range(STEP, verdict["env_steps"] + 1, STEP))
        if verdict["task"] not in experts_of:
            experts_of[verdict["task"]] = expert_curves(results, verdict["task"])
        experts = experts_of[verdict["task"]]
        run = run.sort_values("env_steps")
        for step in steps:
            value = _return_at(run, step, window=STUDY.window)
            there = [r for r in (_return_at(c, step, window=STUDY.window) for c in experts) if np.isfinite(r)]
            rows.append({**verdict, "at_steps": step, "return_at": value,
                         "original_mean": float(np.mean(there)) if there else np.nan,
                         "original_min": float(np.min(there)) if there else np.nan,
                         "original_max": float(np.max(there)) if there else np.nan,
                         "original_seeds": len(there)})
    return pd.DataFrame(rows)


def markdown(table: pd.DataFrame, sources: tuple[str, ...] | list[str] = ()) -> str:
    """The check as markdown: one line per run (its verdict), then its returns beside the original's,
    then the expert curves read (``expert_sources``)."""
    if table.empty:
        return "No validation run has finished.\n"
    runs = table.drop_duplicates("run_id")
    lines = [f"# Issue 38: the online LASER's validation runs ({len(runs)} finished, "
             f"{int(runs['passes'].sum())} pass)", "",
             f"Passes: not diverged (final rec loss <= {DIVERGED_REC_RATIO:g}x the run's lowest), every "
             f"evaluation's rec loss after warm-up < {REC_LIMIT:g}, and the normaliser columns on the curve.", "",
             f"The floor of {FLOOR:g} (Exp3's `laser_action_std_floor` x the half-width 1) binds where the smallest "
             "action std fell below it; these runs ran without it.", "",
             "| run | env steps | rec: end / lowest / largest after warm-up | end / lowest | smallest action std "
             "| largest Eq. 1 weight | floor binds | passes |", "|---|---|---|---|---|---|---|---|"]
    lines += [f"| {r.run_id} | {r.env_steps:,} | {r.rec_end:.3g} / {r.rec_min:.3g} / {r.rec_max_after_warmup:.3g} "
              f"| {r.end_over_lowest:.2f} | {r.action_std_min:.2g} | {r.rec_weight_max:.3g} | "
              f"{'yes' if r.floor_binds else 'no'} | {'yes' if r.passes else 'no'} |" for r in runs.itertuples()]
    lines += ["", f"Returns (mean of the last {STUDY.window} evaluations up to each step) beside the original "
              "space's, the same task's experts (mean [min, max] over the seeds whose curves reach the step; "
              "descriptive, no claim):", "",
              "| run | env steps | online LASER | original space | its seeds |", "|---|---|---|---|---|"]
    lines += [f"| {r.run_id} | {r.at_steps // 1000}k | {r.return_at:.1f} | "
              + (f"{r.original_mean:.1f} [{r.original_min:.1f}, {r.original_max:.1f}]" if r.original_seeds else "-")
              + f" | {r.original_seeds} |" for r in table.itertuples()]
    if sources:
        lines += ["", "The original space's curves read:", "", *[f"- {line}" for line in sources]]
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--results", default="results", help="the results root (its validation/online runs)")
    args = parser.parse_args(argv)
    table = check(args.results)
    out = Path(args.results, "validation", "online")
    text = markdown(table, expert_sources(args.results, sorted(table["task"].unique())) if not table.empty else [])
    if not table.empty:
        table.to_csv(out / "check.csv", index=False)
        (out / "check.md").write_text(text)
    print(text)


if __name__ == "__main__":
    main()
