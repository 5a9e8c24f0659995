"""Issue 41's choice of the LASER space's settings, by the rule ``params/laser_space.yaml`` states.

The candidates are the latent box SAC acts in (``latent_box_sds``: 0 = the fitted quantile box, else
the encoder means' mean +- that many stds) and the warm-up (``sac_warmup``: uniform in the box, or
LASER's prior), each run with 2 seeds x 100k env steps on each base task (``results/laser_space/``).
The rule, fixed before the runs:

- a run's **area** is the mean return under its evaluation curve over [0, budget] (trapezoids over
  its evaluations, divided by the budget);
- a candidate's **score** on a task is the mean of its seeds' areas divided by the task's expert
  return (the chosen expert's fresh 20-episode return, ``<results>/experts/choice.csv``), and its
  total is the sum over the two tasks;
- the highest total wins; totals equal to 3 significant digits go to the first study's setting
  (0, uniform), then to the wider box (0, then 2, then 1.5), then to the uniform warm-up.

Beside the rule, not part of it (issue 41 item 3, fixed in the params file before Wipe's runs): a
candidate *stops the fall* on a task when its mean over seeds of the return at the budget (each seed's
last ``WINDOW`` evaluations) is at or above the mean of their step-0 returns.

Beside the candidates, not one of them and no part of the rule (added 2026-12-24, after Door's
candidate runs were seen and before Wipe's): the original space over the same [0, budget], from the
experts' curves (``reference_rows``), so a reader sees whether a fall is the LASER space's or the
task's early training.

``python -m laser_lib.laser_space --results results`` writes ``<results>/laser_space/choice.csv``
(one row per candidate and task) and ``choice.md`` and prints them. The choice is made only when
every candidate has every seed finished on both tasks; until then the table says what is pending.
``--profile smoke`` (the tests) reads the candidates, seeds and budget of that profile of
``params/laser_space.yaml`` instead of the study's (``STUDY``).
"""

from __future__ import annotations

import argparse
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from laser_lib import runrecord as rr
from laser_lib.expert_choice import read_choice
from laser_lib.report_rules import STUDY as STUDY_RULES

BUDGET = 100_000  # env steps a candidate trains (params/laser_space.yaml, profile study)
TASKS = ("door", "wipe")  # the base tasks (never the transfer tasks)
SEEDS = (0, 1)
FIRST_STUDY = (0.0, "uniform")  # the first study's setting: ties go to it
KEYS = ["latent_box_sds", "sac_warmup"]
PARAMS = "params/laser_space.yaml"
# a run's return at the budget: the mean of its last WINDOW evaluations (report_rules.STUDY.window, issue
# 42's rule; descriptive here, beside the rule's area: a single 1-episode evaluation is noisy)
WINDOW = STUDY_RULES.window


@dataclass(frozen=True)
class Design:
    """What the selection compares: the candidates, on which tasks, with which seeds, to which budget."""

    tasks: tuple[str, ...] = TASKS  # base tasks whose expert-normalised scores are summed
    boxes: tuple[float, ...] = (0.0, 2.0, 1.5)  # latent_box_sds, widest first (ties go to the wider)
    warmups: tuple[str, ...] = ("uniform", "prior")  # sac_warmup, the first study's first
    seeds: tuple[int, ...] = SEEDS  # every one must have finished before a choice is made
    budget: int = BUDGET  # env steps each run trains; the area spans [0, budget]


STUDY = Design()


def design_of(profile: str, params_file: str | Path = PARAMS) -> Design:
    """The Design of one profile of ``params_file`` (its runs' tasks, boxes, warm-ups, seeds, budget)."""
    from laser_lib.sweep_plan import load_sweep, repo_path

    runs = [r.params for r in load_sweep(repo_path(params_file), profile).runs]
    budgets = {int(p["total_steps"]) for p in runs}
    if len(budgets) != 1:
        raise ValueError(f"{params_file}: profile {profile}: the candidates train to different budgets {sorted(budgets)}")

    def ordered(key, ref):  # the profile's values in the study's order (ties depend on it)
        values = {p[key] for p in runs}
        return tuple(v for v in ref if v in values) + tuple(sorted(values - set(ref)))

    return Design(tasks=ordered("task", TASKS), boxes=ordered("latent_box_sds", STUDY.boxes),
                  warmups=ordered("sac_warmup", STUDY.warmups), seeds=tuple(sorted({int(p["seed"]) for p in runs})),
                  budget=budgets.pop())


def curve_area(steps: np.ndarray, returns: np.ndarray, budget: int = BUDGET) -> float:
    """Mean return under the evaluation curve over [0, budget]: trapezoids over the evaluations at
    ``steps`` (env steps, increasing, the first at 0) up to ``budget``, divided by ``budget``.
    A curve that ends before ``budget`` or does not start at 0 is refused (it would not be comparable)."""
    steps, returns = np.asarray(steps, float), np.asarray(returns, float)
    if steps.shape != returns.shape or steps.ndim != 1 or len(steps) < 2:
        raise ValueError(f"steps and returns must be two 1-d arrays of one length >= 2, got {steps.shape}, {returns.shape}")
    if not np.all(np.isfinite(returns)):
        raise ValueError("returns hold NaN or inf")
    if steps[0] != 0 or steps[-1] < budget or np.any(np.diff(steps) <= 0):
        raise ValueError(f"a curve must start at 0, increase, and reach the budget {budget}: steps {steps.tolist()}")
    keep = steps <= budget
    s, r = steps[keep], returns[keep]
    if s[-1] < budget:  # the evaluation after the budget: interpolate the return at the budget
        i = np.searchsorted(steps, budget)
        r_b = np.interp(budget, steps[i - 1:i + 1], returns[i - 1:i + 1])
        s, r = np.append(s, budget), np.append(r, r_b)
    return float(np.sum((s[1:] - s[:-1]) * (r[1:] + r[:-1]) / 2) / budget)


def run_rows(results: str | Path, budget: int = BUDGET) -> pd.DataFrame:
    """One row per finished run of ``<results>/laser_space``: task, latent_box_sds, sac_warmup,
    seed, return at 0, lowest, at the budget (the mean of its last ``WINDOW`` evaluations at or before
    it, the second study's rule), whether that is below its step-0 return, area."""
    rows = []
    for run_dir in sorted((Path(results) / "laser_space").glob("*-s*")):
        ok, _ = rr.finished(run_dir)
        params = rr.read_json(run_dir / "params.json")
        if not ok or params is None or not (run_dir / "curve.csv").is_file():
            continue
        curve = pd.read_csv(run_dir / "curve.csv")
        rows.append({"task": params["task"], "latent_box_sds": float(params["latent_box_sds"]),
                     "sac_warmup": params["sac_warmup"], "seed": int(params["seed"]),
                     **_curve_rows(curve, budget)})
    return pd.DataFrame(rows, columns=["task", *KEYS, "seed", "return_0", "return_lowest", "return_at_budget",
                                       "ends_below_start", "area"])


def expert_returns(results: str | Path) -> dict[str, float]:
    """{task: the chosen expert's fresh return} from ``<results>/experts/choice.csv``; a task without
    a chosen expert is missing."""
    table = read_choice(Path(results) / "experts")
    if table is None:
        return {}
    chosen = table[table["expert"].astype(bool)]
    return {row.task: float(row.fresh_return_mean) for row in chosen.itertuples()}


def candidates(runs: pd.DataFrame, experts: dict[str, float], design: Design = STUDY) -> pd.DataFrame:
    """Per candidate and task: seeds finished, mean return at 0 / lowest / at the budget / area over
    seeds, the score (mean area / expert return; NaN where seeds or the expert are missing) and
    ``stops_fall`` (issue 41 item 3: the mean return at the budget at or above the mean step-0 return;
    None until every seed has finished)."""
    rows = []
    for box in design.boxes:
        for warmup in design.warmups:
            for task in design.tasks:
                g = runs[(runs.task == task) & (runs.latent_box_sds == box) & (runs.sac_warmup == warmup)]
                done = sorted(int(s) for s in g.seed)
                row = {"latent_box_sds": box, "sac_warmup": warmup, "task": task, "seeds": ", ".join(map(str, done)),
                       "below_start": int(g["ends_below_start"].sum()) if "ends_below_start" in g else 0,
                       **{c: float(g[c].mean()) if len(g) else np.nan
                          for c in ("return_0", "return_lowest", "return_at_budget", "area")}}
                expert = experts.get(task, np.nan)
                if np.isfinite(expert) and expert <= 0:
                    raise ValueError(f"{task}'s expert return is {expert}: a score divided by it would flip its sign")
                complete = set(done) >= set(design.seeds)
                row["expert_return"] = expert
                row["score"] = row["area"] / expert if complete else np.nan
                # item 3 (params/laser_space.yaml): the mean return at the budget at or above the mean step-0 return
                row["stops_fall"] = bool(row["return_at_budget"] >= row["return_0"]) if complete else None
                rows.append(row)
    return pd.DataFrame(rows)


def _curve_rows(curve: pd.DataFrame, budget: int) -> dict:
    """A curve's return at 0, lowest, at the budget (its last ``WINDOW`` evaluations at or before
    it), whether that is below step 0, and its area over [0, budget] (``curve_area``)."""
    upto = curve[curve.env_steps <= budget]
    at = float(upto.return_mean.iloc[-WINDOW:].mean())
    return {"return_0": float(curve.return_mean.iloc[0]), "return_lowest": float(upto.return_mean.min()),
            "return_at_budget": at, "ends_below_start": bool(at < curve.return_mean.iloc[0]),
            "area": curve_area(curve.env_steps.to_numpy(), curve.return_mean.to_numpy(), budget)}


def _expert_curves(results: str | Path, task: str, budget: int) -> dict[int, pd.DataFrame]:
    """{seed: curve} of ``task``'s finished expert runs (``<results>/experts/<task>-s<seed>``) whose
    curves reach ``budget``: the original space's reference (``reference_rows``, the figure)."""
    curves = {}
    for run_dir in sorted((Path(results) / "experts").glob(f"{task}-s*")):
        if rr.finished(run_dir)[0] and (run_dir / "curve.csv").is_file():
            curve = pd.read_csv(run_dir / "curve.csv")
            if curve.env_steps.iloc[-1] >= budget:
                curves[int(run_dir.name.rsplit("-s", 1)[1])] = curve
    return curves


def reference_rows(results: str | Path, experts: dict[str, float], design: Design = STUDY) -> pd.DataFrame:
    """The original space beside the candidates (not one of them): per base task, over the finished
    expert runs (``<results>/experts/<task>-s<seed>``) whose curves reach the budget, the means of
    ``_curve_rows``'s values over [0, budget], the area over the expert return, and whether the mean
    return at the budget is at or above the mean step-0 return. The experts evaluate on their own
    schedule (study profile: door 1 episode every 10k, as the candidates; wipe 3 every 25k, the
    candidates 1 every 10k), so on wipe the lowest is over fewer evaluations and the return at the
    budget spans 50k-100k. A task with no such run is left out."""
    rows = []
    for task in design.tasks:
        curves = _expert_curves(results, task, design.budget)
        values = [_curve_rows(curve, design.budget) for curve in curves.values()]
        if not values:
            continue
        mean = pd.DataFrame(values).mean()
        expert = experts.get(task, np.nan)
        rows.append({"task": task, "seeds": ", ".join(map(str, sorted(curves))),
                     "below_start": int(sum(v["ends_below_start"] for v in values)),
                     **{c: float(mean[c]) for c in ("return_0", "return_lowest", "return_at_budget", "area")},
                     "expert_return": expert, "score": float(mean["area"]) / expert,
                     "stops_fall": bool(mean["return_at_budget"] >= mean["return_0"])})
    return pd.DataFrame(rows, columns=["task", "seeds", "below_start", "return_0", "return_lowest",
                                       "return_at_budget", "area", "expert_return", "score", "stops_fall"])


def choose(table: pd.DataFrame) -> tuple[tuple[float, str] | None, pd.DataFrame]:
    """(the chosen (latent_box_sds, sac_warmup), or None while any candidate's score is missing;
    the candidates' totals, best first by the rule, ties as the module docstring says). ``table`` is
    ``candidates``'s: its rows come in the design's order, which the ties follow."""
    tasks = table["task"].nunique()
    totals = table.groupby(KEYS, sort=False)["score"].agg(lambda s: s.sum(min_count=tasks) if s.notna().all()
                                                            else np.nan).reset_index(name="total")
    box_rank = {b: i for i, b in enumerate(dict.fromkeys(table["latent_box_sds"]))}
    totals["total_3sig"] = [float(f"{t:.3g}") if np.isfinite(t) else np.nan for t in totals.total]
    totals["_key"] = [(-t3, (b, w) != FIRST_STUDY, box_rank[b], w != "uniform")
                      for t3, b, w in zip(totals.total_3sig, totals.latent_box_sds, totals.sac_warmup)]
    if totals.total.isna().any():
        return None, totals.drop(columns="_key")
    totals = totals.iloc[sorted(range(len(totals)), key=lambda i: totals["_key"].iloc[i])].drop(columns="_key")
    best = totals.iloc[0]
    return (float(best.latent_box_sds), str(best.sac_warmup)), totals.reset_index(drop=True)


def fall_lines(table: pd.DataFrame, design: Design = STUDY) -> list[str]:
    """Issue 41 item 3 under ``candidates``'s table: what *stops the fall* means, and for each task on
    which every candidate has been judged and none stops it, a line that says so."""
    lines = ["", f"A candidate *stops the fall* on a task when its mean return at {design.budget:,} (each seed's last "
             f"{WINDOW} evaluations) is at or above its mean step-0 return (issue 41 item 3, params/laser_space.yaml)."]
    for task in design.tasks:
        judged = table[(table.task == task) & table.stops_fall.notna()]
        if len(judged) == len(design.boxes) * len(design.warmups) and not judged.stops_fall.astype(bool).any():
            lines.append(f"**No candidate stops the fall on {task}.**")
    return lines


def reference_lines(reference: pd.DataFrame, design: Design, num) -> list[str]:
    """choice.md's lines for ``reference_rows``'s table ([] when it is empty); ``num`` formats a number."""
    if reference.empty:
        return []
    lines = ["", f"Beside the candidates, not one of them and no part of the rule: the original space over the same "
             f"0-{design.budget:,} env steps, the experts' first {design.budget:,} (their own evaluations: door 1 "
             "episode every 10k as the candidates', wipe 3 every 25k, so there its lowest is over 5 evaluations and its "
             "return at the budget spans 50k-100k). Added after Door's candidate runs were seen, before Wipe's: it "
             "says whether a fall is the LASER space's or the task's early training.", "",
             f"| space | task | seeds | return at 0 | lowest | at {design.budget:,} (last {WINDOW}) | ends below step 0 "
             "| stops the fall | area | expert | area / expert |", "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in reference.itertuples():
        n = len(r.seeds.split(", "))
        lines.append(f"| original (experts) | {r.task} | {r.seeds} | {num(r.return_0)} | {num(r.return_lowest)} | "
                     f"{num(r.return_at_budget)} | {r.below_start} of {n} | {'yes' if r.stops_fall else 'no'} | "
                     f"{num(r.area)} | {num(r.expert_return)} | {num(r.score)} |")
    return lines


def report_lines(results: str | Path, design: Design = STUDY) -> list[str]:
    """REPORT.md's lines on issue 41's choice, from ``<results>/laser_space/choice.{json,csv}`` as
    ``write_choice`` wrote them: the choice, the chosen candidate on each task (return at 0, lowest,
    at the budget, seeds ending below step 0, whether it stops the fall), and for a task where no
    candidate stops the fall, what issue 41 proposes next; [] before a choice is made."""
    out = Path(results) / "laser_space"
    choice = rr.read_json(out / "choice.json") if (out / "choice.json").is_file() else None
    if not choice or choice.get("pending") or not (out / "choice.csv").is_file():
        return []
    table = pd.read_csv(out / "choice.csv")
    chosen = table[(table.latent_box_sds == choice["latent_box_sds"]) & (table.sac_warmup == choice["sac_warmup"])]
    per_task = [f"{r.task} {r.return_0:.4g} at 0, lowest {r.return_lowest:.4g}, {r.return_at_budget:.4g} at "
                f"the budget ({r.below_start} of {len(str(r.seeds).split(', '))} seeds below step 0; "
                f"{'stops' if r.stops_fall else 'does not stop'} the fall)" for r in chosen.itertuples()]
    lines = ["", f"Issue 41's choice (`results/laser_space/choice.md`, by the rule `params/laser_space.yaml` wrote "
             f"before its runs; the original and OSC spaces have no such knob): latent_box_sds "
             f"{choice['latent_box_sds']:g}, sac_warmup {choice['sac_warmup']}, the setting of every second-study "
             f"LASER run outside the candidates. The chosen candidate: {'; '.join(per_task)}."]
    for task in design.tasks:
        judged = table[table.task == task]
        if len(judged) and not judged.stops_fall.astype(bool).any():
            lines += ["", f"**No candidate stops the fall on {task}** (choice.md, with the original space over the "
                         "same env steps beside them). Issue 41 proposes next, rather than a larger search, "
                         "a critic warm-up (the actor held at its step-0 policy while the critic learns from it) or a "
                         "pull of the actor's latent toward LASER's prior; neither is run here (`docs/study2.md`)."]
    return lines


def write_choice(results: str | Path, design: Design = STUDY) -> tuple[tuple[float, str] | None, Path]:
    """Build the table, choose, and write ``<results>/laser_space/choice.{csv,md,json}``."""
    out = Path(results) / "laser_space"
    out.mkdir(parents=True, exist_ok=True)
    experts = expert_returns(results)
    table = candidates(run_rows(results, design.budget), experts, design)
    reference = reference_rows(results, experts, design)
    choice, totals = choose(table)
    table.to_csv(out / "choice.csv", index=False)
    lines = ["# Issue 41: the LASER space's settings (`python -m laser_lib.laser_space`)", "",
             f"The rule (params/laser_space.yaml, fixed before the runs): the highest sum over {' and '.join(design.tasks)} of "
             f"the mean over seeds {list(design.seeds)} of the area under the evaluation curve (0-{design.budget:,} env "
             "steps, as a mean return) divided by the task's expert return. This tuning is the LASER space's "
             "alone: the original and OSC spaces have no such knob.", "",
             f"| latent_box_sds | sac_warmup | task | seeds | return at 0 | lowest | at {design.budget:,} (last {WINDOW}) | ends below "
             "step 0 | stops the fall | area | expert | score |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]

    def num(x: float) -> str:  # "-" where a candidate has no finished seed (or no expert) yet
        return "-" if pd.isna(x) else f"{x:.4g}"

    for r in table.itertuples():
        stops = "-" if r.stops_fall is None or pd.isna(r.stops_fall) else ("yes" if r.stops_fall else "no")
        lines.append(f"| {r.latent_box_sds:g} | {r.sac_warmup} | {r.task} | {r.seeds or '-'} | {num(r.return_0)} | "
                     f"{num(r.return_lowest)} | {num(r.return_at_budget)} | {r.below_start} of "
                     f"{len(r.seeds.split(', ')) if r.seeds else 0} | {stops} | {num(r.area)} | {num(r.expert_return)} | "
                     f"{num(r.score)} |")
    lines += fall_lines(table, design)
    lines += reference_lines(reference, design, num)
    lines += ["", "Totals (best first):", "", "| latent_box_sds | sac_warmup | total |", "|---|---|---|"]
    lines += [f"| {r.latent_box_sds:g} | {r.sac_warmup} | {num(r.total)} |" for r in totals.itertuples()]
    lines += ["", f"**Choice: latent_box_sds {choice[0]:g}, sac_warmup {choice[1]}**" if choice else
              "**No choice yet**: some candidate lacks a finished seed or a task's expert is not chosen."]
    if plot_candidates(results, choice, design, out / "candidates.png", reference=True) is not None:
        lines += ["", "![each candidate's evaluation curves](candidates.png)"]
    (out / "choice.md").write_text("\n".join(lines) + "\n")
    (out / "choice.json").write_text(json.dumps({"latent_box_sds": choice[0], "sac_warmup": choice[1]}
                                                if choice else {"pending": True}))
    return choice, out / "choice.md"


def plot_candidates(results: str | Path, choice: tuple[float, str] | None, design: Design = STUDY,
                    path: str | Path | None = None, reference: bool = False):
    """A panel per base task: each candidate's return over its seeds' evaluations (mean; its seeds'
    range shaded for the chosen one and the first study's setting), the chosen bold, the first
    study's (0, uniform) dashed; with ``reference``, the original space's (the experts' mean over
    [0, budget], ``reference_rows``) in dark grey. Returns the figure, or None before any candidate has
    finished."""
    import matplotlib

    matplotlib.use("Agg") if path is not None else None
    import matplotlib.pyplot as plt

    from laser_lib.captions import place_caption, save_png, steps_k
    from laser_lib.curves import load_curves

    curves = load_curves(results, "laser_space")
    if curves.empty:
        return None
    params = {p.parent.name: rr.read_json(p) or {} for p in (Path(results) / "laser_space").glob("*/params.json")}
    curves = curves.assign(latent_box_sds=[float(params.get(r, {}).get("latent_box_sds", np.nan)) for r in curves.run_id],
                           sac_warmup=[params.get(r, {}).get("sac_warmup") for r in curves.run_id])
    fig, axes = plt.subplots(1, len(design.tasks), figsize=(5.5 * len(design.tasks), 4), squeeze=False)
    for ax, task in zip(axes[0], design.tasks):
        for i, (box, warmup) in enumerate((b, w) for b in design.boxes for w in design.warmups):
            g = curves[(curves.task == task) & (curves.latent_box_sds == box) & (curves.sac_warmup == warmup)]
            if g.empty:
                continue
            band = g.groupby("env_steps")["return_mean"].agg(["mean", "min", "max"]).reset_index()
            chosen, first = (box, warmup) == choice, (box, warmup) == FIRST_STUDY
            label = f"box {'quantile' if box == 0 else f'+-{box:g} sd'}, {warmup}" + (" (chosen)" if chosen else "")
            ax.plot(band.env_steps, band["mean"], color=f"C{i}", linewidth=2.5 if chosen else 1.2,
                    linestyle="--" if first else "-", label=label + (" (first study's)" if first else ""))
            if chosen or first:
                ax.fill_between(band.env_steps, band["min"], band["max"], color=f"C{i}", alpha=0.15)
        experts = _expert_curves(results, task, design.budget) if reference and ax.lines else {}
        if experts:  # their mean per evaluation step up to the budget
            mean = pd.concat(c[c.env_steps <= design.budget] for c in experts.values()).groupby("env_steps")["return_mean"].mean()
            ax.plot(mean.index, mean.to_numpy(), color="0.25", linestyle=":", linewidth=2,
                    label=f"original space (the experts' first {design.budget // 1000}k, {len(experts)} seeds)")
        ax.set(title=task, xlabel="env steps", ylabel=f"return (mean of seeds {list(design.seeds)})")
        ax.xaxis.set_major_formatter(plt.FuncFormatter(steps_k))
        ax.grid(alpha=0.3)
        if ax.lines:
            ax.legend(fontsize=7)
        else:
            ax.text(0.5, 0.5, "no candidate finished yet", transform=ax.transAxes, ha="center", va="center",
                    color="grey")
            ax.set(xticks=[], yticks=[])
    fig.suptitle("Issue 41: SAC in the CDVAE space under each latent box and warm-up")
    place_caption(fig, "Each line a candidate's mean evaluation return over its seeds (one deterministic episode "
                  "an evaluation); bold: the choice by the rule of params/laser_space.yaml (the highest sum over "
                  "the base tasks of the expert-normalised area under these curves); dashed: the first study's "
                  "setting (the quantile box, uniform warm-up); shaded: those two's seeds' range; dark grey dotted, where "
                  "shown: SAC in the original space (the experts' mean over their seeds, their own evaluations), "
                  "no candidate.", top=0.93)
    if path is not None:
        save_png(fig, path, dpi=110)
        plt.close(fig)
    return fig


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--results", default="results")
    parser.add_argument("--profile", default="study", help=f"the profile of {PARAMS} whose candidates are compared")
    args = parser.parse_args(argv)
    if not Path(args.results).is_dir():  # a mistyped root would otherwise get a choice table of its own
        parser.error(f"results folder not found: {args.results}")
    _, path = write_choice(args.results, STUDY if args.profile == "study" else design_of(args.profile))
    print(path.read_text())


if __name__ == "__main__":
    main()
