"""Curves -> tidy tables -> summary statistics and figures.

- ``curves.load_curves(results, experiment)``: every finished run's curve.csv of an experiment in one
  tidy DataFrame (one row per run x evaluation), written as ``curves.parquet`` by ``aggregate``.
- ``summarise(curves, budgets, thresholds)``: per task x variant, IQM and 95% stratified-bootstrap
  CI over seeds (rliable, fixed random state) of the zero-shot return (step 0), the return at
  fixed budgets (the last evaluation at or before each budget) and the env steps to reach each
  threshold. A seed that never reaches a threshold counts with its last evaluated step, a lower
  bound, and the ``reached`` column says how many seeds did: the statistic is then censored.
- ``plot_curves``: the paper's Figs. 2-4 (IQM curve and CI band per variant, a panel per task).
- ``build_study``: every table and figure of a results folder, and the report (``report``);
  ``python -m laser_lib.analysis``.

The IQM and its CI are ``stats.iqm_ci``; the thresholds ``thresholds``; figure captions ``captions``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Iterable

import numpy as np
import pandas as pd

from laser_lib.captions import place_caption, save_png
from laser_lib.captions import steps_k as _steps_k
from laser_lib.curves import load_curves, original_space_curves, read_curve, study_curves
from laser_lib.experts import expert_summary
from laser_lib.runrecord import finished_run
from laser_lib.stats import BOOTSTRAP_REPS, curve_bands, iqm_ci, side_statistic
from laser_lib.thresholds import BASE, EXPERT_FRACTION, PAPER_THRESHOLDS

REPO = Path(__file__).resolve().parents[1]


def _return_at(run: pd.DataFrame, budget: int, window: int = 1) -> float:
    """The run's return at ``budget`` env steps: the mean of its last ``window`` evaluations at or
    before it (``ReportRules.window``; 1: the last one); NaN when the run stopped before ``budget``
    (its return there is not known: a shorter run is not compared there)."""
    before = run[run["env_steps"] <= budget]
    if not len(before) or run["env_steps"].max() < budget:
        return np.nan
    if window == 1:
        return float(before["return_mean"].iloc[-1])
    return float(before["return_mean"].iloc[-window:].mean())


def _steps_to(run: pd.DataFrame, threshold: float, sustain: int = 1) -> tuple[float, bool]:
    """(env steps, reached): the first evaluation from which ``sustain`` evaluations in a row are at
    or above ``threshold`` (``ReportRules.sustain``; 1: the first at or above it); a run that never
    does counts with its last evaluated step (censored), and so does one whose last evaluations are
    above it but fewer than ``sustain``."""
    if sustain == 1:
        hit = run[run["return_mean"] >= threshold]
        if len(hit):
            return float(hit["env_steps"].iloc[0]), True
        return float(run["env_steps"].iloc[-1]), False  # censored: not reached within the run
    above = (run["return_mean"] >= threshold).to_numpy()
    for i in range(len(above) - sustain + 1):
        if above[i:i + sustain].all():
            return float(run["env_steps"].iloc[i]), True
    return float(run["env_steps"].iloc[-1]), False


SUMMARY_COLUMNS = ["task", "variant", "statistic", "iqm", "ci_low", "ci_high", "seeds", "reached", "values"]
# With ReportRules.named_intervals: each row says what its estimate and interval are (issue 42: never a
# "95% CI" over 3 seeds), with the seeds' mean and range beside for the every-seed rule.
NAMED_COLUMNS = ["task", "variant", "statistic", "estimate", "point", "interval", "low", "high", "mean", "min",
                 "max", "seeds", "reached", "values"]


def summarise(curves: pd.DataFrame, budgets: Iterable[int] = (),
              thresholds: dict[str, dict[str, float]] | None = None, reps: int = BOOTSTRAP_REPS,
              rules=None) -> pd.DataFrame:
    """One row per (task, variant, statistic): iqm, ci_low, ci_high, seeds, reached, values.

    Statistics: ``zero_shot`` (return at step 0), ``return@<budget>`` (over the runs that trained to
    that budget; none: no row) and ``steps_to[<name>]`` for each threshold ``{name: {task: return}}``
    (e.g. the paper's absolute 100 on Door, or a fraction of the expert's final return); a task
    missing from a threshold's dict gets no such row.

    ``rules`` (``report_rules.ReportRules``; default the first study's, ``LITERAL``) says how a run
    reaches a threshold (``sustain``) and what its return at a budget is (``window``). With
    ``rules.named_intervals`` the columns are ``NAMED_COLUMNS`` (each side's estimate and interval by
    its seeds, ``side_statistic``), and ``step0[<name>]`` rows count in ``reached`` the seeds whose
    step-0 return is at or above each threshold (a step-0 value alone is zero-shot, not reaching).
    """
    from laser_lib.report_rules import LITERAL

    rules = rules or LITERAL
    thresholds = thresholds or {}
    rows = []
    for (task, variant), group in curves.groupby(["task", "variant"], sort=True):
        runs = [r.sort_values("env_steps") for _, r in group.groupby("run_id")]
        zero = [_return_at(r[r["env_steps"] == 0], 0) for r in runs]
        stats: dict[str, tuple[list[float], int | None]] = {"zero_shot": (zero, None)}
        for b in budgets:
            stats[f"return@{int(b)}"] = ([_return_at(r, int(b), rules.window) for r in runs], None)
        for name, per_task in thresholds.items():
            if task not in per_task:
                continue
            hits = [_steps_to(r, per_task[task], rules.sustain) for r in runs]
            stats[f"steps_to[{name}]"] = ([h[0] for h in hits], sum(h[1] for h in hits))
            if rules.named_intervals:
                stats[f"step0[{name}]"] = (zero, sum(bool(z >= per_task[task]) for z in zero if np.isfinite(z)))
        for stat, (values, reached) in stats.items():
            values = [v for v in values if np.isfinite(v)]  # runs that stopped before a budget have none there
            if not values:
                continue
            if rules.named_intervals:
                rows.append({"task": task, "variant": variant, "statistic": stat,
                             **side_statistic(values, rules, reps=reps), "seeds": len(values), "reached": reached,
                             "values": ";".join(f"{v:.4g}" for v in values)})
                continue
            iqm, lo, hi = iqm_ci(values, reps=reps)
            rows.append({"task": task, "variant": variant, "statistic": stat, "iqm": iqm, "ci_low": lo,
                         "ci_high": hi, "seeds": len(values), "reached": reached,
                         "values": ";".join(f"{v:.4g}" for v in values)})
    return pd.DataFrame(rows, columns=NAMED_COLUMNS if rules.named_intervals else SUMMARY_COLUMNS)


def evaluation_caption(curves: pd.DataFrame) -> str:
    """What each point of a curve is: the mean return of N deterministic evaluation episodes, N per
    task where the tasks differ (the study: Door 1, Wipe 20)."""
    per_task = curves.dropna(subset=["episodes"]).groupby("task")["episodes"].unique() if "episodes" in curves else []
    if not len(per_task) or any(len(e) != 1 for e in per_task):
        return "each point a deterministic evaluation of the policy"
    counts = {task: int(e[0]) for task, e in per_task.items()}
    n = set(counts.values())
    what = f"{min(n)}" if len(n) == 1 else ", ".join(f"{c} ({task})" for task, c in counts.items())
    return f"each point the mean return of {what} deterministic evaluation episode{'' if n == {1} else 's'}"


def curves_caption(curves: pd.DataFrame, what: str, zero_actions: bool = False, rules=None) -> str:
    """The caption under a curve figure: what it shows, how many seeds, what the line and band are
    (by ``rules``: ``curve_bands``), and with ``zero_actions`` the dashed line of ``plot_curves``."""
    seeds = curves.groupby(["task", "variant"])["seed"].nunique()
    if seeds.max() == 1:
        body = "one run per action space (no band: a single seed)"
    elif rules is not None and rules.named_intervals:
        n_seeds = f"{seeds.min()}" if seeds.min() == seeds.max() else f"{seeds.min()}-{seeds.max()}"
        body = (f"{n_seeds} seeds per action space (n in the legend); with {rules.ci_seeds} seeds or more, line: "
                "interquartile mean over seeds, band: its 95% stratified-bootstrap CI; with fewer, line: the "
                "seeds' mean, band: their range (lowest to highest seed); a variant with one seed has no band")
    else:
        n_seeds = f"{seeds.min()}" if seeds.min() == seeds.max() else f"{seeds.min()}-{seeds.max()}"
        body = (f"{n_seeds} seeds per action space (n in the legend); line: interquartile "
                "mean over seeds, band: its 95% stratified-bootstrap CI; a variant with one seed has no band")
    dashed = "; dashed: the return of zero actions (tools/task_scale.py)" if zero_actions else ""
    return f"{what}: {evaluation_caption(curves)}; {body}{dashed}."


def plot_curves(curves: pd.DataFrame, title: str = "", path: str | Path | None = None, reps: int = 500,
                caption: str | None = None, zero_actions: dict[str, float] | None = None,
                own_panel: Iterable[str] = (), rules=None):
    """Return curves, one panel per task: IQM over seeds with its 95% CI band per variant (a single
    run's line is that run's return), with ``caption`` (default ``curves_caption``) under the panels
    and, per task in ``zero_actions``, a dashed line at the return of holding still (the yardstick of
    ``tools/task_scale.py``: on Door it is 250, above the paper's threshold of 100). Variants in
    ``own_panel`` get a panel of their own beside their task's (a row per task then): OSC, whose
    Door returns are ~10x the torque spaces', would flatten every other curve. A variant keeps its
    colour in every panel. ``rules``: the line and band by ``curve_bands`` (the second study's: under 5
    seeds the mean and the seeds' range)."""
    import matplotlib

    matplotlib.use("Agg") if path is not None else None
    import matplotlib.pyplot as plt

    bands = curve_bands(curves, reps=reps, rules=rules)
    over_seeds = "return (IQM over seeds)" if rules is None or not rules.named_intervals else "return over seeds"
    tasks = sorted(bands["task"].unique())
    own = [v for v in own_panel if v in set(bands["variant"])]
    colour = {v: f"C{i}" for i, v in enumerate(sorted(bands["variant"].unique()))}
    panels = []  # (task, its bands, title); with own: a row per task, its own-scale panel second
    for task in tasks:
        in_task = bands[bands["task"] == task]
        apart = in_task["variant"].isin(own)
        panels.append((task, in_task[~apart], task))
        if own:  # empty where the task has none of them
            panels.append((task, in_task[apart], f"{task}: {', '.join(own)} (own scale)"))
    rows, cols = (len(tasks), 2) if own else (1, len(tasks))
    fig, axes = plt.subplots(rows, cols, figsize=(5 * cols, 4.0 * rows), squeeze=False)
    for ax, (task, panel, name) in zip(axes.flat, panels):
        if panel.empty:
            ax.set_axis_off()
            continue
        for variant, g in panel.groupby("variant"):
            ax.plot(g["env_steps"], g["iqm"], color=colour[variant], label=f"{variant} (n={g['seeds'].max()})")
            if g["seeds"].max() > 1:
                ax.fill_between(g["env_steps"], g["ci_low"], g["ci_high"], color=colour[variant], alpha=0.2)
        if zero_actions and task in zero_actions:
            ax.axhline(zero_actions[task], color="grey", linestyle="--", linewidth=1, label="zero actions")
        single = panel["seeds"].max() == 1
        ax.set(title=name, xlabel="env steps", ylabel="return (one run)" if single else over_seeds)
        ax.xaxis.set_major_formatter(plt.FuncFormatter(_steps_k))
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle(title)
    if caption is None:
        caption = curves_caption(curves, title or "return curves", zero_actions=bool(set(zero_actions or {}) & set(tasks)),
                                 rules=rules)
        if own:
            caption = caption[:-1] + (f"; {', '.join(own)} in a panel of its own beside each task's, on its own "
                                      "y scale, which would flatten the other curves.")
    place_caption(fig, caption, top=0.95 if rows > 1 else 1.0)
    if path is not None:
        Path(path).parent.mkdir(parents=True, exist_ok=True)
        save_png(fig, path, dpi=120)
    return fig


def plot_ablations(curves: pd.DataFrame, path: Path | None, zero_actions: dict[str, float], reps: int = 500,
                   rules=None):
    """Exp1's ablation figure from ``split_ablations``' second frame: a row per task, its curves
    (IQM over seeds, light 95% CI bands: nine variants overlap) beside each variant's IQM [95% CI]
    at its last step, the budget, whose labels name the curves in their colours (no legend over
    the data). ``rules``: line, band and bars by ``curve_bands`` (the second study's: under 5 seeds the
    mean and the seeds' range)."""
    import matplotlib

    matplotlib.use("Agg") if path is not None else None
    import matplotlib.pyplot as plt
    from laser_lib.verdicts import ABLATIONS

    bands = curve_bands(curves, reps=reps, rules=rules)
    named = rules is not None and rules.named_intervals
    tasks = sorted(bands["task"].unique())
    order = [v for v in [*ABLATIONS, "original"] if v in set(bands["variant"])]
    colour = {v: f"C{i}" for i, v in enumerate(order)}
    fig, axes = plt.subplots(len(tasks), 2, figsize=(11, 3.8 * len(tasks)), squeeze=False,
                             gridspec_kw={"width_ratios": [2, 1]})
    for (ax_curves, ax_end), task in zip(axes, tasks):
        in_task = bands[bands["task"] == task]
        last = in_task[in_task["env_steps"] == in_task.groupby("variant")["env_steps"].transform("max")]
        last = last.set_index("variant")
        names = [v for v in order if v in last.index]
        for y, variant in enumerate(names):
            g = in_task[in_task["variant"] == variant]
            ax_curves.plot(g["env_steps"], g["iqm"], color=colour[variant], linewidth=1.3)
            if g["seeds"].max() > 1:
                ax_curves.fill_between(g["env_steps"], g["ci_low"], g["ci_high"], color=colour[variant], alpha=0.08)
            end = last.loc[variant]
            ax_end.errorbar(end["iqm"], y, xerr=[[end["iqm"] - end["ci_low"]], [end["ci_high"] - end["iqm"]]],
                            fmt="o", color=colour[variant], capsize=3)
        if task in zero_actions:
            ax_curves.axhline(zero_actions[task], color="grey", linestyle="--", linewidth=1)
            ax_end.axvline(zero_actions[task], color="grey", linestyle="--", linewidth=1)
        ax_curves.set(title=task, xlabel="env steps", ylabel="return over seeds" if named else "return (IQM over seeds)")
        ax_curves.xaxis.set_major_formatter(plt.FuncFormatter(_steps_k))
        budget = int(last["env_steps"].max())
        ax_end.set_yticks(range(len(names)), [f"{v} (n={int(last.loc[v, 'seeds'])})" for v in names], fontsize=8)
        for label, variant in zip(ax_end.get_yticklabels(), names):
            label.set_color(colour[variant])
        ax_end.set(title=f"{task}: at {budget / 1e3:g}k env steps",
                   xlabel="return: mean [range], IQM [95% CI] from 5 seeds" if named else "return: IQM [95% CI]",
                   ylim=(len(names) - 0.5, -0.5))
        for ax in (ax_curves, ax_end):
            ax.grid(alpha=0.3)
    fig.suptitle("offline: LASER's ablations")
    caption = curves_caption(curves, "offline: LASER and its ablations (C: state-conditioned decoder, D: dynamics loss, "
                             "VAE: KL term; paper Sec. V-A) beside the original space, each task to the budget every "
                             "LASER variant trained to (fig2_offline has LASER's and the original space's whole curves)",
                             zero_actions=bool(set(zero_actions) & set(tasks)), rules=rules)
    caption = (caption.replace("(n in the legend)", "(n beside each name, right)")[:-1]
               + ("; right: each variant's line and band at that budget" if named else
                  "; right: each variant's IQM and 95% CI at that budget") + ", named in its curve's colour.")
    place_caption(fig, caption, top=0.95 if len(tasks) > 1 else 0.97)
    if path is not None:
        save_png(fig, path, dpi=120)
    return fig


def aggregate(results: str | Path, experiment: str, budgets: Iterable[int] = (),
              thresholds: dict[str, dict[str, float]] | None = None) -> dict[str, pd.DataFrame]:
    """Write ``<results>/<experiment>/curves.parquet`` and ``summary.csv``; return both frames."""
    curves = load_curves(results, experiment)
    if curves.empty:
        raise FileNotFoundError(f"no curves under {Path(results, experiment)}")
    out = Path(results, experiment)
    curves.to_parquet(out / "curves.parquet", index=False)
    summary = summarise(curves, budgets, thresholds)
    summary.to_csv(out / "summary.csv", index=False)
    return {"curves": curves, "summary": summary}


def plot_laser_history(history: pd.DataFrame, path: str | Path | None = None):
    """LASER fit: train/val loss terms per epoch (log scale)."""
    import matplotlib.pyplot as plt

    terms = ["loss", "rec", "dyn", "kl"]
    fig, axes = plt.subplots(1, len(terms), figsize=(3.2 * len(terms), 2.8))
    for ax, term in zip(axes, terms):
        for split, g in history.groupby("split"):
            ax.plot(g["epoch"], g[term], label=split)
        ax.set(title=term, xlabel="epoch", yscale="log")
    axes[0].legend()
    fig.tight_layout()
    if path is not None:
        save_png(fig, path, dpi=120)
    return fig


def plot_online_losses(curve: pd.DataFrame, path: str | Path | None = None):
    """Online LASER: mean loss terms on replay batches between evaluations (empty for other runs)."""
    import matplotlib.pyplot as plt

    cols = [c for c in ("laser_rec", "laser_dyn", "laser_kl") if c in curve and curve[c].notna().any()]
    fig, ax = plt.subplots(figsize=(5, 3))
    for c in cols:
        ax.plot(curve["env_steps"], curve[c], "o-", label=c)
    ax.set(xlabel="env steps", ylabel="loss (normalised units)", yscale="log" if cols else "linear",
           title="online LASER losses" if cols else "no online LASER in this run")
    if cols:
        ax.legend()
    fig.tight_layout()
    if path is not None:
        save_png(fig, path, dpi=120)
    return fig


# --------------------------------------------------------------------------------------------
# The study's tables and figures from the results folder: ``python -m laser_lib.analysis``
# --------------------------------------------------------------------------------------------

BUDGET_FRACTIONS = (0.25, 0.5, 1.0)  # budgets at which returns are tabulated: shares of each task's longest run
FIGURES = {"offline": "fig2_offline.png", "transfer": "fig3_transfer.png", "online": "fig4_online.png"}
BOTH_STUDIES_FIGURE = "claims_both_studies.png"  # the second study's root: the literal reading beside it
# Variants drawn on a panel of their own: OSC (not in the paper) opens the Door, which the +-1 Nm
# torque spaces cannot (docs/tasks.md), so its returns (~3,000) would flatten the paper's curves (~250).
OWN_PANEL = ("osc",)
# Exp1's ablations (paper Fig. 2) in a figure of their own: the study trains them 100k env steps
# (params/offline.yaml), a sixth of the original space's 600k, so on fig2_offline's axis their
# seven curves would crowd its first sixth under LASER's and the original space's.
ABLATION_FIGURE = "fig2_ablations.png"


def _expert_runs(results: Path) -> list[Path]:
    """Each base task's expert run: the seed ``laser_lib.experts`` chose (``experts/choice.csv``)
    where a choice was made, else seed 0."""
    from laser_lib.expert_choice import read_choice
    from laser_lib.runrecord import parse_run_name, run_name

    table = read_choice(results / "experts")
    chosen = {} if table is None else {row.task: row.seed for row in table[table["expert"]].itertuples()}
    runs = [results / "experts" / run_name(task, seed=seed) for task, seed in chosen.items()]
    return runs + [d for d in sorted((results / "experts").glob("*-s0")) if parse_run_name(d.name)[0] not in chosen]


def expert_final_returns(results: Path) -> dict[str, float]:
    """Base task -> final evaluated return of its expert run (``_expert_runs``): its own curve.csv,
    or for a reused committed expert the curve beside that policy (expert_source.json)."""
    import json

    from laser_lib.runrecord import parse_run_name

    out = {}
    for run_dir in _expert_runs(results):
        curve_path = run_dir / "curve.csv"
        source = run_dir / "expert_source.json"
        if not curve_path.is_file() and source.is_file():
            reused = Path(json.loads(source.read_text())["reused"])  # relative to the repository root
            curve_path = (reused if reused.is_absolute() else REPO / reused).parent / "curve.csv"
        if curve_path.is_file():
            curve = read_curve(curve_path, keys=("env_steps", "return_mean"))
            if len(curve):
                out[parse_run_name(run_dir.name)[0]] = float(curve["return_mean"].iloc[-1])
    return out


def split_ablations(curves: pd.DataFrame) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Exp1's curves as (the claims' figure, the ablations' figure). A task with a LASER ablation
    (a variant of ``report.ABLATIONS`` other than CDVAE) leaves the first its ablations, and gives
    the second LASER's variants and the original space up to the last step every LASER variant of
    the task reached (``env_steps``, the ablations' budget). A task without ablations is in the first
    alone; the second is empty when no task has any."""
    from laser_lib.verdicts import ABLATIONS

    claims, ablations = [], []
    for _, g in curves.groupby("task"):
        laser = g[g["variant"].isin(ABLATIONS)]
        if not set(laser["variant"]) - {"CDVAE"}:
            claims.append(g)
            continue
        end = laser.groupby("variant")["env_steps"].max().min()
        claims.append(g[~g["variant"].isin(ABLATIONS) | (g["variant"] == "CDVAE")])
        ablations.append(g[g["variant"].isin([*ABLATIONS, "original"]) & (g["env_steps"] <= end)])
    join = lambda parts: pd.concat(parts, ignore_index=True) if parts else curves.iloc[:0]  # noqa: E731
    return join(claims), join(ablations)


def plt_close(fig) -> None:
    """Close a saved figure (a study build makes several; open figures hold memory)."""
    import matplotlib.pyplot as plt

    plt.close(fig)


def latent_usage(results: str | Path) -> pd.DataFrame:
    """The beta_kl sweep (``params/beta_kl.yaml``), one row per run: task, beta_kl, seed, active dims
    (of the latent size), mean KL per dim (";"-joined, nats), and the final evaluated return."""
    rows = []
    for run_dir in sorted(Path(results, "beta_kl").glob("*-s*")):
        activity, curve = run_dir / "latent_activity.csv", run_dir / "curve.csv"
        if not (activity.is_file() and curve.is_file() and finished_run(run_dir)):
            continue
        act, cur = pd.read_csv(activity), read_curve(curve)
        if cur.empty:
            continue
        rows.append({"task": cur["task"].iloc[0], "beta_kl": float(act["beta_kl"].iloc[0]),
                     "seed": int(cur["seed"].iloc[0]), "active_dims": int(act["active"].sum()),
                     "latent_dim": len(act), "kl_per_dim": ";".join(f"{v:.4g}" for v in act["mean_kl"]),
                     "env_steps": int(cur["env_steps"].iloc[-1]), "final_return": float(cur["return_mean"].iloc[-1])})
    columns = ["task", "beta_kl", "seed", "active_dims", "latent_dim", "kl_per_dim", "env_steps", "final_return"]
    return pd.DataFrame(rows, columns=columns).sort_values(["task", "beta_kl", "seed"], ignore_index=True)


def plot_latent_usage(usage: pd.DataFrame, path: str | Path | None = None):
    """The beta_kl sweep: mean KL per latent dim (bars, one group per weight) and the final return
    against the weight, one row of panels per task."""
    import matplotlib

    matplotlib.use("Agg") if path is not None else None
    import matplotlib.pyplot as plt

    tasks = sorted(usage["task"].unique())
    betas = sorted(usage["beta_kl"].unique())  # one colour and bar slot per weight, in every panel
    width = 0.8 / len(betas)
    fig, axes = plt.subplots(len(tasks), 2, figsize=(9, 3.2 * len(tasks) + 0.9), squeeze=False)
    for (ax_kl, ax_ret), task in zip(axes, tasks):
        runs = usage[usage["task"] == task]
        for i, beta in enumerate(betas):
            of_beta = runs[runs["beta_kl"] == beta]
            if of_beta.empty:
                continue
            kl = np.array([float(v) for v in of_beta["kl_per_dim"].iloc[0].split(";")])
            ax_kl.bar(np.arange(len(kl)) + (i - (len(betas) - 1) / 2) * width, kl, width, color=f"C{i}")
        ax_kl.set(title=f"{task}: LASER latent usage", xlabel="latent dim", ylabel="mean KL (nats)", yscale="log")
        ax_ret.plot(runs["beta_kl"], runs["final_return"], "o")
        ax_ret.set(title=f"{task}: SAC in that space", xlabel="beta_kl", ylabel="final return (one run)", xscale="log")
        ax_ret.grid(alpha=0.3)
    # one legend above the panels, off the bars (issue 19, item 6: legends off the data)
    fig.legend([plt.Rectangle((0, 0), 1, 1, color=f"C{i}") for i in range(len(betas))],
               [f"beta_kl {b:g}" for b in betas], loc="upper center", ncol=len(betas), fontsize=8, frameon=False)
    place_caption(fig, "One CDVAE per task and KL weight (seed 0), fitted on the expert's data; left: mean over the "
                  "data of KL(N(mu, sigma) || N(0, 1)) per latent dim; right: SAC's last evaluation in that space.",
                  top=1 - 0.3 / fig.get_figheight())
    if path is not None:
        Path(path).parent.mkdir(parents=True, exist_ok=True)
        save_png(fig, path, dpi=120)
    return fig


def tabulated_budgets(curves: pd.DataFrame) -> list[int]:
    """Env-step budgets at which returns are tabulated: ``BUDGET_FRACTIONS`` of each task's longest
    run, and where each (task, variant)'s runs end (so the claims compare two sides at the largest
    budget both reached: e.g. Wipe's CDVAE at 700k against OSC at 300k compares at 300k)."""
    longest = curves.groupby("task")["env_steps"].max()
    ends = curves.groupby(["task", "variant"])["env_steps"].max()
    return sorted({int(f * n) for n in longest for f in BUDGET_FRACTIONS} | {int(n) for n in ends})


def build_study(results: str | Path = "results", reps: int = BOOTSTRAP_REPS,
                profile: str | None = None) -> dict[str, pd.DataFrame]:
    """Aggregate every experiment found under ``results``: curves.parquet, summary.csv, figures, and
    REPORT.md (which, given the ``profile`` the runs were made with, lists its runs not finished); in
    the second study also issue 41's tables: the LASER space's candidates and choice (that profile's
    design, ``laser_space.write_choice``) and the head start (``head_start.csv``)."""
    import shutil

    import matplotlib

    matplotlib.use("Agg")
    results = Path(results)
    if not results.is_dir():  # a mistyped root would otherwise get an empty report of its own
        raise FileNotFoundError(f"results folder not found: {results}")
    figures = results / "figures"
    figures.mkdir(parents=True, exist_ok=True)
    experts = expert_final_returns(results)
    thresholds = {"paper": PAPER_THRESHOLDS,
                  f"{EXPERT_FRACTION:g}x_expert": {t: EXPERT_FRACTION * experts[b] for t, b in BASE.items() if b in experts}}
    from laser_lib.report import write_report, zero_action_returns
    from laser_lib.report_rules import LITERAL, rules_for

    rules = rules_for(results, profile)  # the first study's (results/literal) or the second's
    zero = zero_action_returns(results)  # the yardstick line in every curve figure
    out = {}
    for experiment, fig_name in FIGURES.items():
        curves = study_curves(results, experiment)
        if curves.empty:
            continue
        budgets = tabulated_budgets(curves)
        summary = summarise(curves, budgets, thresholds, reps=reps, rules=rules)
        curves.to_parquet(results / experiment / "curves.parquet", index=False)
        summary.to_csv(results / experiment / "summary.csv", index=False)
        drawn, ablations = split_ablations(curves) if experiment == "offline" else (curves, curves.iloc[:0])
        plt_close(plot_curves(drawn, title=f"{experiment}: SAC return by action space", path=figures / fig_name,
                              zero_actions=zero, own_panel=OWN_PANEL, rules=None if rules is LITERAL else rules))
        if not ablations.empty:
            plt_close(plot_ablations(ablations, figures / ABLATION_FIGURE, zero, reps,
                                     rules=None if rules is LITERAL else rules))
        out[experiment] = summary
    expert_curves = load_curves(results, "experts")
    if not expert_curves.empty:  # the experts' own curves (issue 19: with their returns on the paper's scale)
        expert_summary(expert_curves).to_csv(results / "experts" / "summary.csv", index=False)
        # one line per seed: a task's expert is one of them (the best fresh evaluation), not their IQM
        per_seed = expert_curves.assign(variant="seed " + expert_curves["seed"].astype(str))
        caption = ("experts: " + evaluation_caption(expert_curves) + "; each line one original-space "
                   "SAC run (its seed in the legend); the task's expert is the seed with the best fresh evaluation "
                   "(REPORT.md); dashed: the return of zero actions.")
        plt_close(plot_curves(per_seed, title="experts: original-space SAC (the study's expert runs)",
                              path=figures / "experts.png", reps=reps, caption=caption, zero_actions=zero))
    if rules is not LITERAL and (results / "literal").is_dir():  # issue 42: both readings, claim by claim
        from laser_lib.both_studies import plot_both_studies

        plt_close(plot_both_studies(results / "literal", results, figures / BOTH_STUDIES_FIGURE, reps=reps))
    if rules is not LITERAL and (results / "laser_space").is_dir():  # issue 41's table of candidates and its choice
        from laser_lib import laser_space

        laser_space.write_choice(results, laser_space.STUDY if profile in (None, "study") else laser_space.design_of(profile))
    if rules is not LITERAL:  # issue 41: which LASER-space runs keep their step-0 return, both readings
        from laser_lib import head_start

        rows = head_start.both_rows(results, results / "literal")
        rows.to_csv(results / head_start.TABLE, index=False)
        plt_close(head_start.plot_head_start(rows, results / "literal", results, figures / head_start.FIGURE))
    usage = latent_usage(results)
    if not usage.empty:
        usage.to_csv(results / "beta_kl" / "summary.csv", index=False)
        plt_close(plot_latent_usage(usage, figures / "beta_kl_latent_usage.png"))
    for fig in sorted((results / "qualitative").glob("*/*.png")):
        shutil.copy2(fig, figures / fig.name)
    write_report(results, experts, profile)
    return out


def main(argv: list[str] | None = None) -> None:
    import argparse

    parser = argparse.ArgumentParser(prog="python -m laser_lib.analysis", description=build_study.__doc__)
    parser.add_argument("--results", default="results")
    parser.add_argument("--profile", default=None, help="the profile the runs were made with (the report lists "
                        "its runs not finished yet)")
    args = parser.parse_args(argv)
    for experiment, summary in build_study(args.results, profile=args.profile).items():
        print(f"== {experiment}")
        print(summary.drop(columns="values").to_string(index=False))


if __name__ == "__main__":
    import sys

    try:
        main()
    except (FileNotFoundError, ValueError) as err:  # a missing folder, a malformed curve: the message says it
        print(f"error: {type(err).__name__}: {err}", file=sys.stderr)
        sys.exit(2)
