"""Issue 41's question asked of every finished LASER-space run: does SAC keep what the decoder gives
it at step 0?

SAC's untrained actor acts at the latent box's centre, which decodes to about the expert's conditional
mean (issue 41), so a LASER space's step-0 return is the decoder's, not SAC's: the head start. Each
finished run of ``HEAD_START_EXPERIMENTS`` whose curve says ``action_space == "laser"`` (not the online
LASER, whose decoder is untrained at step 0) gives one row:

- ``return_0``: its step-0 evaluation; ``return_end``: its return at its end by its study's rule (the
  mean of its last ``ReportRules.window`` evaluations: 1 in the first study, 3 in the second);
- ``ends_below``: ``return_end < return_0``; ``best_at_0``: no later evaluation above ``return_0``;
  ``lowest``: its lowest evaluation;
- ``edge_frac_end``, ``absz_end``: where it acts at its last evaluation (``policy_stats``: the share of
  latent entries beyond 0.9 of the box's half-width, the mean |z| in encoder-mean stds); NaN on curves
  that do not log them (the first study's);
- its setting from its ``params.json`` (``latent_box_sds``, ``sac_warmup``; a run recorded before those
  knobs has the first study's: the quantile box, the uniform warm-up).

``run_rows(root)`` gives the rows of one results root and ``both_rows(study, literal)`` both readings'
(``analysis.build_study`` writes them to ``<study>/head_start.csv``); ``counts(rows)`` counts them by
experiment, task, variant group and setting; ``section_lines(study, rules)`` is the report's section
from that table; ``plot_head_start(rows, literal, study, path)`` the figure: each base task's offline
CDVAE curves seed by seed, the first study (its setting) left, the second (the chosen setting) right.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from laser_lib import runrecord as rr
from laser_lib.configs import ABLATION_VARIANTS
from laser_lib.curves import load_curves
from laser_lib.report_rules import ReportRules, rules_for

HEAD_START_EXPERIMENTS = ("offline", "transfer", "laser_space")  # the experiments SAC runs in a fixed LASER space
BASE_TASKS = ("door", "wipe")  # the figure's rows: Exp1's tasks
ROW_COLUMNS = ["experiment", "run_id", "task", "variant", "group", "setting", "seed", "env_steps", "return_0", "lowest",
               "return_end", "ends_below", "best_at_0", "edge_frac_end", "absz_end"]
COUNT_KEYS = ["experiment", "task", "group", "setting"]
TABLE = "head_start.csv"  # both_rows's table, under the second study's root (analysis.build_study)
FIGURE = "head_start.png"  # plot_head_start's figure, under <root>/figures


def setting_label(params: dict) -> str:
    """A run's LASER-space setting in words, from its params.json (the first study's when it has none)."""
    box = params.get("latent_box_sds")
    box = 0.0 if box is None else float(box)
    warmup = params.get("sac_warmup") or "uniform"
    return f"{'quantile box' if box == 0 else f'+-{box:g} sd box'}, {warmup} warm-up"


def _last(run: pd.DataFrame, column: str) -> float:
    return float(run[column].iloc[-1]) if column in run and pd.notna(run[column].iloc[-1]) else np.nan


def run_rows(results: str | Path, rules: ReportRules | None = None) -> pd.DataFrame:
    """One row per finished LASER-space run under ``results`` (``ROW_COLUMNS``; the module docstring says
    what each is); ``rules`` default to the root's (``report_rules.rules_for``). A curve without a
    step-0 evaluation is a ValueError naming its run (it cannot say what the head start was)."""
    results = Path(results)
    window = (rules or rules_for(results)).window
    rows = []
    for experiment in HEAD_START_EXPERIMENTS:
        curves = load_curves(results, experiment)
        if curves.empty or "action_space" not in curves:
            continue
        for run_id, run in curves[curves["action_space"] == "laser"].groupby("run_id", sort=True):
            run = run.sort_values("env_steps")
            if run["env_steps"].iloc[0] != 0:
                raise ValueError(f"{results / experiment / run_id}: its curve has no step-0 evaluation")
            returns = run["return_mean"].to_numpy(float)
            end = float(returns[-window:].mean())
            variant = str(run["variant"].iloc[0])
            rows.append({"experiment": experiment, "run_id": str(run_id), "task": str(run["task"].iloc[0]),
                         "variant": variant,
                         "group": "ablations" if variant in ABLATION_VARIANTS else variant,
                         "setting": setting_label(rr.read_json(results / experiment / run_id / "params.json") or {}),
                         "seed": int(run["seed"].iloc[0]), "env_steps": int(run["env_steps"].iloc[-1]),
                         "return_0": float(returns[0]), "lowest": float(returns.min()), "return_end": end,
                         "ends_below": bool(end < returns[0]),
                         "best_at_0": bool(returns[1:].max(initial=-np.inf) <= returns[0]),
                         "edge_frac_end": _last(run, "eval_latent_edge_frac"),
                         "absz_end": _last(run, "eval_latent_absz")})
    return pd.DataFrame(rows, columns=ROW_COLUMNS)


def counts(rows: pd.DataFrame) -> pd.DataFrame:
    """``run_rows``'s rows per experiment, task, variant group and setting: runs, how many end below
    their step-0 return and how many peak at step 0, the longest run's env steps, and the means over
    runs of the step-0, lowest and end returns and of where they act at the end."""
    if rows.empty:
        return pd.DataFrame(columns=[*COUNT_KEYS, "runs", "ends_below", "best_at_0", "env_steps", "return_0",
                                     "lowest", "return_end", "edge_frac_end", "absz_end"])
    return rows.groupby(COUNT_KEYS, sort=False).agg(
        runs=("seed", "size"), ends_below=("ends_below", "sum"), best_at_0=("best_at_0", "sum"),
        env_steps=("env_steps", "max"), return_0=("return_0", "mean"), lowest=("lowest", "mean"),
        return_end=("return_end", "mean"), edge_frac_end=("edge_frac_end", "mean"),
        absz_end=("absz_end", "mean")).reset_index()


def both_rows(study: str | Path, literal: str | Path | None = None) -> pd.DataFrame:
    """Both readings' rows in one table, a ``study`` column first ("second", "literal"); the literal
    reading's left out where its root is not there."""
    frames = [run_rows(study).assign(study="second")]
    if literal is not None and Path(literal).is_dir():
        frames.append(run_rows(literal).assign(study="literal"))
    frames = [f for f in frames if not f.empty]
    if not frames:
        return pd.DataFrame(columns=["study", *ROW_COLUMNS])
    both = pd.concat(frames, ignore_index=True)
    return both[["study", *ROW_COLUMNS]]


def _cell(value: float, fmt: str = ".4g") -> str:
    return "n/a" if pd.isna(value) else format(value, fmt)


def section_lines(results: str | Path, rules: ReportRules) -> list[str]:
    """The report's section from ``<results>/head_start.csv`` (``both_rows``'s table, as
    ``analysis.build_study`` writes it): a line per study, experiment, task, variant group and
    setting; [] when the table is not there or holds no run."""
    path = Path(results) / TABLE
    rows = pd.read_csv(path) if path.is_file() else pd.DataFrame()
    if rows.empty:
        return []
    lines = ["", "## The head start (issue 41): does SAC in LASER's space keep its step-0 return?", "",
             "SAC's untrained actor acts at the latent box's centre, which decodes to about the expert's conditional "
             "mean: a LASER space's step-0 return is the decoder's. A run *ends below* step 0 when its return at its end "
             f"(the mean of its last {rules.window} evaluations here; the first study's last one) is below its step-0 "
             "evaluation, and *peaks at step 0* when no later evaluation is above it. Each run's setting is its "
             "params.json's (the second study's offline and transfer runs: `params/laser_space.yaml`'s choice, "
             "`results/laser_space/choice.md`; laser_space: the candidates). Where it acts at its last evaluation: the "
             "share of latent entries beyond 0.9 of the box's half-width, and the mean |z| in encoder-mean stds (the "
             "first study logged neither). The literal reading's tasks are its own (its door, wipe, ... are now "
             "`door_literal`, `wipe_literal`, ...: `results/literal/README.md`). Per run: `head_start.csv`; Door's and Wipe's Exp1 runs seed by seed: "
             "`figures/head_start.png`.", "",
             "| study | experiment | task | variants | setting | runs | ends below step 0 | peaks at step 0 | env steps "
             "| return at 0 | lowest | at the end | latent beyond 0.9 | mean abs z |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for study in ("second", "literal"):
        for r in counts(rows[rows["study"] == study].drop(columns="study")).itertuples():
            lines.append(f"| {study} | {r.experiment} | {r.task} | {r.group} | {r.setting} | {r.runs} | "
                         f"{r.ends_below} of {r.runs} | {r.best_at_0} of {r.runs} | {r.env_steps:,} | "
                         f"{_cell(r.return_0)} | {_cell(r.lowest)} | {_cell(r.return_end)} | "
                         f"{_cell(r.edge_frac_end, '.2f')} | {_cell(r.absz_end, '.2f')} |")
    from laser_lib.laser_space import report_lines  # the choice these runs' settings come from

    return lines + report_lines(results)


def plot_head_start(rows: pd.DataFrame, literal: str | Path, study: str | Path, path: str | Path | None = None):
    """A row per base task (Door, Wipe), the first study's offline CDVAE runs left and the second's
    right: each seed's evaluation curve, its step-0 return as a dotted line in its colour, the count of
    runs that end below it in the title. ``rows``: ``both_rows``'s table. Writes ``path`` when given."""
    import matplotlib

    matplotlib.use("Agg") if path is not None else None
    import matplotlib.pyplot as plt

    from laser_lib.captions import place_caption, save_png, steps_k

    roots = {"literal": Path(literal), "second": Path(study)}
    names = {"literal": "first study (the suite read literally)", "second": "second study (calibrated tasks)"}
    fig, axes = plt.subplots(len(BASE_TASKS), 2, figsize=(10, 3.4 * len(BASE_TASKS)), squeeze=False)
    for ax_row, task in zip(axes, BASE_TASKS):
        for ax, (name, root) in zip(ax_row, roots.items()):
            runs = rows[(rows["study"] == name) & (rows["experiment"] == "offline") & (rows["task"] == task)
                        & (rows["variant"] == "CDVAE")]
            curves = load_curves(root, "offline") if len(runs) else pd.DataFrame()
            for i, r in enumerate(runs.itertuples()):
                curve = curves[(curves["task"] == task) & (curves["variant"] == "CDVAE") & (curves["seed"] == r.seed)]
                ax.plot(curve["env_steps"], curve["return_mean"], color=f"C{i}", linewidth=1.2, label=f"seed {r.seed}")
                ax.axhline(r.return_0, color=f"C{i}", linestyle=":", linewidth=1)
            if runs.empty:
                ax.text(0.5, 0.5, "no runs yet", transform=ax.transAxes, ha="center", va="center", color="grey")
                ax.set(xticks=[], yticks=[])
                title = f"{task}, {names[name]}"
            else:
                title = (f"{task}, {names[name]}\n{', '.join(sorted(set(runs['setting'])))}: "
                         f"{int(runs['ends_below'].sum())} of {len(runs)} end below step 0")
                ax.legend(fontsize=7)
            ax.set_title(title, fontsize=9)
            ax.xaxis.set_major_formatter(plt.FuncFormatter(steps_k))
            ax.set(xlabel="env steps", ylabel="return")
            ax.grid(alpha=0.3)
    fig.suptitle("The head start: SAC in the CDVAE space (Exp1), seed by seed")
    place_caption(fig, "Each line one offline CDVAE run's evaluation return; dotted, in its colour, its step-0 return "
                  "(the untrained actor at the latent box's centre: the decoder's head start). A run ends below step 0 "
                  "when the mean of its last evaluations (the second study: 3, the first: 1) is below that line. Each "
                  "column on its own tasks and return scale; the setting is each run's own (params.json).", top=0.95)
    if path is not None:
        Path(path).parent.mkdir(parents=True, exist_ok=True)
        save_png(fig, path, dpi=110)
    return fig
