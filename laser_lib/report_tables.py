"""The report's tables and lines other than the verdicts: provenance and compute, runs not done,
the ablations, the online LASER's health, the tasks' yardsticks, the evaluation swing, the experts
and the KL-weight sweep, each from the committed files under a results root."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from laser_lib.report_rules import LITERAL, ReportRules
from laser_lib.verdicts import ABLATIONS, _budgets, _fmt, _row

REPO = Path(__file__).resolve().parents[1]
# A run whose training started on a dirty tree but whose provenance.json no longer says so (a later
# collection rewrote it): <results>/DIRTY_TRAINING lists it from git history (``dirty_runs``).
DIRTY_TRAINING = "dirty_training.csv"


def _run_files(results: Path, name: str) -> list[Path]:
    """``<results>/<experiment>/<run>/<name>`` for the study's experiments (the ``experiment`` of each
    params file), not other folders there (committed stock experts, legacy results, measurements)."""
    import yaml

    experiments = sorted({yaml.safe_load(p.read_text())["experiment"] for p in (REPO / "params").glob("*.yaml")})
    return [path for e in experiments for path in sorted((results / e).glob(f"*/{name}"))]


def _provenance(results: Path) -> tuple[set[str], float, int]:
    """(git commits, summed run wall seconds, run count) over every run's provenance.json."""
    import json

    commits, wall, n = set(), 0.0, 0
    for path in _run_files(results, "provenance.json"):
        prov = json.loads(path.read_text())
        commits.add(prov.get("git_commit", "")[:10] + ("+dirty" if prov.get("git_dirty") else ""))
        wall += float(prov.get("wall_s", 0))
        n += 1
    return commits, wall, n


def dirty_runs(results: Path) -> list[tuple[str, str, str]]:
    """(experiment/run, commit, where it is recorded) of every run whose training started on a tree with
    uncommitted code changes: those whose ``provenance.json`` says ``git_dirty``, and those listed in
    ``<results>/dirty_training.csv`` (columns run, git_commit, recorded_in, why): runs whose
    provenance.json a later collection rewrote, found in git history (the first study's
    ``experts/wipe-s0``). A run in both is listed once, from its provenance."""
    import json

    out = {}
    for path in _run_files(results, "provenance.json"):
        prov = json.loads(path.read_text())
        if prov.get("git_dirty"):
            run = f"{path.parent.parent.name}/{path.parent.name}"
            out[run] = (run, prov.get("git_commit", "")[:10], "its provenance.json")
    listed = results / DIRTY_TRAINING
    if listed.is_file():
        for r in pd.read_csv(listed, dtype=str).itertuples():
            out.setdefault(r.run, (r.run, r.git_commit[:10], f"`{DIRTY_TRAINING}`: {r.why}"))
    return sorted(out.values())


def dirty_lines(results: Path) -> list[str]:
    """The report's line naming every run whose training started on a dirty tree (``dirty_runs``)."""
    runs = dirty_runs(results)
    if not runs:
        return ["- runs trained on a tree with uncommitted code changes: none"]
    return ["- runs trained on a tree with uncommitted code changes (what the changes were: "
            "`results/measurements/dirty_runs.md`): "
            + "; ".join(f"{run} (commit {commit}; recorded in {where})" for run, commit, where in runs)]


def _training_compute(results: Path) -> tuple[int, float]:
    """(env steps, seconds) of training summed over every finished run's curve: its last row's env_steps and
    wall_s, which the training carries across resumes (time after a run's last checkpoint that a kill
    lost is not counted; evaluations are included, expert-data collection is not)."""
    from laser_lib.curves import read_curve
    from laser_lib.runrecord import finished_run

    steps, seconds = 0, 0.0
    for path in _run_files(results, "curve.csv"):
        if not finished_run(path.parent):
            continue  # a run still training is counted once it finishes (the report is rebuilt then)
        curve = read_curve(path, keys=("env_steps",))
        if len(curve):
            steps += int(curve["env_steps"].iloc[-1])
            seconds += float(curve["wall_s"].iloc[-1]) if "wall_s" in curve else 0.0
    return steps, seconds


def _time_left(results: Path, steps_left: int) -> str:
    """The hours ``steps_left`` env steps take at the finished runs' mean training rate (the compute
    line's steps over its seconds), as a sentence; "" before any run has finished. A projection,
    not a measurement: LASER fits and expert-data collection are not in the rate."""
    steps, seconds = _training_compute(results)
    if not (steps and seconds and steps_left):
        return ""
    rate = steps / seconds
    hours = steps_left / rate / 3600
    return (f" At the finished runs' mean training rate ({rate:.0f} env steps/s a run, evaluations included; the "
            f"compute line above) that is ~{hours:.3g} h of training summed over runs, ~{hours / 2:.3g} h of wall "
            "clock for two runs side by side at that rate (`tools/campaign.sh`'s two lanes), LASER fits and "
            "expert-data collection not included.")


def runs_not_done(results: Path, profile: str | None = None, rules: ReportRules | None = None) -> list[str]:
    """Report lines for every run that failed (with its error), so a failure shows in the report
    and not only in its run folder; a count of legacy records; and, with ``profile``, every run that
    profile's params files ask for without a finished run yet (or, when none is left, a line that
    says so). Read from the run records alone (``status.json``), not from processes or git-ignored
    artefacts, so the committed report rebuilds equal from the committed files. Where ``rules`` are
    not ``planned`` (the literal reading), no profile is planned: a line says why."""
    from laser_lib import runrecord as rr
    from laser_lib.sweep_plan import load_sweep, unfinished

    lines, failed, damaged = [], [], []
    legacy = 0
    for params_file in _run_files(results, "params.json"):
        run_dir = params_file.parent
        status = rr.read_json(run_dir / rr.STATUS) or {}
        if status.get("status") == "failed":
            failed.append((run_dir.parent.name, run_dir.name, str(status.get("error", "")).replace("|", "/")))
        elif status.get("status") == "done" and not (run_dir / rr.REQUEST).is_file():
            legacy += 1
        elif why := rr.damaged(run_dir):
            damaged.append((run_dir.parent.name, run_dir.name, why.replace("|", "/")))
    if legacy:
        lines += ["", f"{legacy} run(s) were recorded before run identities (`legacy` in `python -m laser_lib.sweep "
                  "status`): their curves are used as they are; the next sweep reruns them."]
    if failed:
        lines += ["", "## Runs that failed", "", "| experiment | run | error |", "|---|---|---|"]
        lines += [f"| {exp} | {run} | {error} |" for exp, run, error in failed]
    if damaged:
        lines += ["", "## Runs whose record is damaged", "",
                  "They finished, but a file they recorded no longer has its recorded checksum: their curves are not "
                  "used above, and the next sweep reruns them (`python -m laser_lib.sweep status` shows them as "
                  "`damaged`).", "", "| experiment | run | what is wrong |", "|---|---|---|"]
        lines += [f"| {exp} | {run} | {why} |" for exp, run, why in damaged]
    if rules is not None and not rules.planned:
        runs = _run_files(results, "params.json")
        n_experiments = len({path.parent.parent.name for path in runs})
        lines += ["", "## Runs of the literal reading", "",
                  f"The literal reading is complete: the {len(runs)} runs of its {n_experiments} experiments, all that the "
                  "params files' `study` profile then asked for, have finished, and they are not planned again. They ran "
                  "on the suite read literally, whose tasks were then named door, wipe, door_damped and wipe_circles "
                  "and are now `door_literal`, `wipe_literal`, ...; the params files' names now mean the calibrated "
                  "tasks of the second study, so planning them here would ask for other runs "
                  "(`results/literal/README.md`)."]
    elif profile is not None:
        missing, left, asked = [], 0, 0
        params_files = sorted((REPO / "params").glob("*.yaml"))
        for params_file in params_files:
            sweep = load_sweep(params_file, profile, results)
            asked += len(sweep.runs)
            todo = unfinished(sweep)
            if todo:
                steps = sum(int(run.params.get("total_steps", 0)) for run in todo)  # qualitative: none
                left += steps
                missing.append(f"| {sweep.experiment} | {len(todo)} of {len(sweep.runs)} | "
                               f"{f'{steps:,}' if steps else '-'} | {', '.join(r.run_id for r in todo)} |")
        if missing:
            lines += ["", f"## Runs of the `{profile}` profile not finished yet", "",
                      "Not started, still training, or interrupted (they resume): the tables above lack their curves. "
                      f"Their budgets add up to {left:,} env steps of training (a run still training has "
                      "done part of its budget; its curve is not committed until it finishes)." + _time_left(results, left),
                      "", "| experiment | runs | env steps (budgets) | not finished |", "|---|---|---|---|", *missing]
        else:  # said, so a complete study reads as complete, not as a report that left the section out
            lines += ["", f"## Runs of the `{profile}` profile", "", f"All {asked} runs that the "
                      f"{len(params_files)} params files ask for have finished; none is missing."]
    return lines


def latent_usage_lines(results: Path) -> list[str]:
    """The beta_kl sweep's table (``beta_kl/summary.csv``), for what the paper leaves open."""
    path = results / "beta_kl" / "summary.csv"
    if not path.is_file():
        return []
    usage = pd.read_csv(path)
    lines = ["", "## LASER's KL weight (not in the paper): latent usage and return", "",
             "One CDVAE run per task and weight; active = the rule of Exp4a (`Laser.latent_activity`).", "",
             "| task | beta_kl | active dims | mean KL per dim (nats) | final return | env steps |", "|---|---|---|---|---|---|"]
    lines += [f"| {r.task} | {r.beta_kl:g} | {r.active_dims} of {r.latent_dim} | {r.kl_per_dim.replace(';', ', ')} "
              f"| {r.final_return:.1f} | {r.env_steps:,} |" for r in usage.itertuples()]
    return lines


def ablation_lines(results: Path, rules: ReportRules = LITERAL) -> list[str]:
    """Exp1's ablations (paper Fig. 2; its text states no claim on them): per task, each LASER variant's
    zero-shot return and its return at the largest budget every variant with runs trained to, beside
    the original space and OSC at that budget. No verdict: the paper names no threshold or order."""
    path = results / "offline" / "summary.csv"
    if not path.is_file():
        return []
    summary = pd.read_csv(path)
    lines = []
    for task in sorted(summary["task"].unique()):
        variants = [v for v in ABLATIONS if _budgets(summary, task, v)]
        if not variants:
            continue
        common = set.intersection(*(_budgets(summary, task, v) for v in variants))
        if not common:
            continue
        budget = max(common)
        rows = [(v, _row(summary, task, v, "zero_shot"), _row(summary, task, v, f"return@{budget}"))
                for v in [*variants, "osc", "original"]]
        if not lines:
            lines = ["", "## Exp1: LASER's ablations (paper Fig. 2)", "",
                     "The paper plots the ablations (C: state-conditioned decoder, D: dynamics loss, VAE: KL term) "
                     "without a claim in its text, so there is no verdict here: "
                     + ("IQM [95% CI] over seeds." if not rules.named_intervals else
                        f"IQM [95% CI] over {rules.ci_seeds} seeds or more, else the mean [range] of the seeds."), ""]
        lines += [f"{task}: return at {budget:,} env steps, the largest budget every LASER variant with runs trained to.", "",
                  "| variant | zero-shot return | return at the budget |", "|---|---|---|"]
        lines += [f"| {v} | {_fmt(zero)} | {_fmt(at)} |" for v, zero, at in rows if zero is not None or at is not None]
        lines.append("")
    return lines[:-1] if lines else lines


DIVERGED_REC_RATIO = 10.0  # online_health: final rec loss over the run's lowest; set after s1-s2 were seen


def online_health(curves: pd.DataFrame) -> pd.DataFrame:
    """Exp3: one row per online run from its curve's laser_* columns (``laser_lib.online``): the
    final return, the reconstruction loss (Eq. 1) at the end, its lowest and its peak (with the env
    step of the peak), the largest final KL of a latent dim (Eq. 3, nats), the latent box's final mean
    half-width (it starts at ``PRIOR_BOX``) and the final share of decoded action entries at the box's
    edge. ``diverged``: the final rec loss is over ``DIVERGED_REC_RATIO`` x the run's lowest.
    Descriptive: no verdict reads it."""
    rows = []
    for run_id, run in curves[curves["action_space"] == "online"].groupby("run_id"):
        run = run.sort_values("env_steps")
        rec = run["laser_rec"].dropna()
        if rec.empty:
            continue
        end = run.iloc[-1]
        kl = [float(v) for v in str(end["laser_kl_dims"]).split(";")]
        rows.append({"run_id": run_id, "task": end["task"], "seed": int(end["seed"]),
                     "env_steps": int(end["env_steps"]), "final_return": float(end["return_mean"]),
                     "rec_end": float(rec.iloc[-1]), "rec_min": float(rec.min()), "rec_peak": float(rec.max()),
                     "rec_peak_at": int(run.loc[rec.idxmax(), "env_steps"]), "kl_dim_max": max(kl),
                     "box_end": float(end["laser_box_halfwidth"]), "edge_end": float(end["laser_edge_frac"]),
                     "diverged": bool(rec.iloc[-1] > DIVERGED_REC_RATIO * rec.min())})
    return pd.DataFrame(rows)


def online_health_lines(results: Path) -> list[str]:
    """The report's Exp3 table of each finished online run's LASER at its end (``online_health``)."""
    from laser_lib.curves import load_curves
    from laser_lib.laser import PRIOR_BOX

    curves = load_curves(results, "online")
    health = online_health(curves) if not curves.empty and "laser_rec" in curves else pd.DataFrame()
    if health.empty:
        return []
    a_std = {r: _smallest_action_std(results / "online" / r / "laser_final.pt") for r in health["run_id"]}
    lines = ["", "## Exp3: the online LASER at the end of each run", "",
             "Descriptive (no verdict reads it; added after the Wipe runs were seen): the online LASER's losses "
             "and latent box from each run's curve. *diverged*: the final reconstruction loss is over "
             f"{DIVERGED_REC_RATIO:g}x the lowest the run logged. The latent box starts at +-{PRIOR_BOX:g} and is "
             "refit to the encoder's means, so a diverged encoder widens it; edge = share of the actor's decoded "
             "action entries within 1% of the action box's edge; smallest action std = the smallest std of an "
             "action entry in the normaliser of the run's `laser_final.pt`, which Eq. 1's squared error is divided "
             "by (squared). Exp3's verdicts count every run as it ended, diverged or not.", "",
             "| run | env steps | final return | rec loss: end / lowest / peak (at) | largest KL of a dim at the end "
             "(nats) | latent box half-width at the end | edge at the end | smallest action std at the end "
             "| diverged |",
             "|---|---|---|---|---|---|---|---|---|"]
    lines += [f"| {r.run_id} | {r.env_steps:,} | {r.final_return:.1f} | {r.rec_end:.3g} / {r.rec_min:.3g} / "
              f"{r.rec_peak:.3g} ({round(r.rec_peak_at / 1e3)}k) | {r.kl_dim_max:.3g} | {r.box_end:.3g} | "
              f"{100 * r.edge_end:.3g}% | {a_std[r.run_id]:.2g} | {'yes' if r.diverged else 'no'} |"
              for r in health.itertuples()]
    return lines


def _smallest_action_std(path: Path) -> float:
    """The smallest per-entry std of the action normaliser of a saved LASER (NaN when absent)."""
    from laser_lib.laser import Laser

    return float(Laser.load(path).action_std.min()) if path.is_file() else float("nan")


# The yardsticks of each reading's tasks (tools/task_scale.py): the first study's table names its
# literal tasks door, wipe, ...; the second's names the calibrated ones so (the literal ones *_literal).
YARDSTICKS = {"literal": "task_scale.csv", "study": "yardsticks.csv"}


def task_scale_path(results: Path) -> Path | None:
    """The yardsticks of the tasks ``results`` ran on (``tools/task_scale.py``; ``YARDSTICKS`` by its
    reading, ``report_rules.rules_for``): ``<results>/measurements/<name>``, else the committed one
    (a quick or smoke root has none of its own; the yardsticks are the tasks', whatever profile
    trains on them); None when neither exists."""
    from laser_lib.report_rules import rules_for

    name = YARDSTICKS["literal" if rules_for(results, None).name == "literal" else "study"]
    for path in (results / "measurements" / name, REPO / "results" / "measurements" / name):
        if path.is_file():
            return path
    return None


def zero_action_returns(results: Path) -> dict[str, float]:
    """Task -> mean return of zero actions (``task_scale_path``; empty without one)."""
    path = task_scale_path(results)
    if path is None:
        return {}
    return _zero_actions(pd.read_csv(path))


def _zero_actions(scale: pd.DataFrame) -> dict[str, float]:
    """Task -> mean return of zero actions, from a ``task_scale.csv`` table."""
    zero = scale[scale["policy"] == "zero actions"]
    return dict(zip(zero["task"], zero["return_mean"].astype(float)))


def evaluation_swing(curves: pd.DataFrame) -> pd.DataFrame:
    """Per task: the median over runs of a run's mean |change of return| between consecutive
    evaluations (``swing``) and the number of runs (``runs``). Descriptive only: no verdict reads it."""
    per_run = (curves.sort_values("env_steps").groupby(["task", "run_id"])["return_mean"]
               .apply(lambda r: r.diff().abs().mean()).dropna().rename("swing").reset_index())
    return per_run.groupby("task")["swing"].agg(swing="median", runs="size").reset_index()


def evaluation_swing_lines(results: Path, rules: ReportRules = LITERAL) -> list[str]:
    """The report's line on how far a run's return moves from one evaluation to the next, over the
    finished runs of every experiment (none when there are none)."""
    from laser_lib.curves import load_curves

    frames = [load_curves(results, d.name) for d in sorted(results.iterdir()) if (d / "summary.csv").is_file()]
    frames = [f for f in frames if not f.empty]
    if not frames:
        return []
    swing = evaluation_swing(pd.concat(frames, ignore_index=True))
    return ["- evaluation swing (descriptive; no verdict uses it): a run's mean change of return between consecutive "
            "evaluations, median over the finished runs: "
            + ", ".join(f"{r.task} {r.swing:.3g} ({r.runs} runs)" for r in swing.itertuples())
            + (". A 'final' claim compares one evaluation per seed: a difference below this is within a run's own "
               "swing." if rules.window == 1 else f". A 'final' claim compares the mean of a seed's last {rules.window} "
               "evaluations, whose swing is smaller than this.")]


def yardstick_lines(results: Path, thresholds: dict[str, float], relative: dict[str, float]) -> list[str]:
    """The tasks' yardsticks (``tools/task_scale.py``: zero, random and scripted policies), and
    which thresholds (the paper's; ``relative``: the expert-relative ones, by base task: a transfer
    task's is its base task's) a policy that does nothing already reaches here."""
    from laser_lib.configs import base_task

    path = task_scale_path(results)
    if path is None:
        return []
    scale = pd.read_csv(path)
    shown = path.relative_to(results) if path.is_relative_to(results) else path.relative_to(REPO)
    lines = [f"- yardsticks (`tools/task_scale.py`, `{shown}`; mean return over "
             f"{int(scale['episodes'].max())} episodes): "
             + "; ".join(f"{task}: " + ", ".join(f"{r.policy} {r.return_mean:.4g}" for r in rows.itertuples())
                         for task, rows in scale.groupby("task", sort=False))]
    for task, zero in _zero_actions(scale).items():  # the table read above, not the file again
        passed = [f"{name} {value:.4g}" for name, value in (("the paper's threshold", thresholds.get(task)),
                                                             ("the relative threshold", relative.get(base_task(task))))
                  if value is not None and zero >= value]
        if passed:
            lines.append(f"  - {task}: zero actions score {zero:.4g}, at or above {' and '.join(passed)}: "
                         "reaching it here shows nothing learnt")
    return lines


def expert_lines(results: Path) -> list[str]:
    """The experts' table (``experts/summary.csv``, and the fresh evaluation and choice of
    ``experts/choice.csv`` where ``python -m laser_lib.experts`` has run)."""
    from laser_lib.expert_choice import read_choice
    from laser_lib.experts import FLAT_LAST, FLAT_TOLERANCE

    path = results / "experts" / "summary.csv"
    if not path.is_file():
        return []
    table = pd.read_csv(path)
    fresh = read_choice(results / "experts")
    if fresh is not None:
        keep = ["task", "seed", "fresh_return_mean", "fresh_return_std", "fresh_episodes", "fresh_success_rate",
                "fresh_progress_final", "fresh_progress_max", "progress_unit", "expert", "seeds_pending"]
        table = table.merge(fresh[[c for c in keep if c in fresh]], on=["task", "seed"], how="left")
    # the fresh episodes in the task's own terms (issue 42: Door's experts open the door, Wipe's wipe
    # markers), where the choice recorded them (the first study's choice did not)
    progress = "fresh_progress_final" in table and table["fresh_progress_final"].notna().any()
    lines = ["", "## The experts", "",
             f"Original-space SAC (`params/experts.yaml`, finished runs). Flattened: the last {FLAT_LAST} evaluations "
             f"within {FLAT_TOLERANCE:.0%} of their mean. Fresh: the final policy on new episodes "
             "(`python -m laser_lib.experts`); a task's expert is its best fresh return."
             + (" Fresh success: the share of fresh episodes with the task's success at any step (Door: the hinge "
                "within 0.05 rad of its 1.04 rad goal and still); progress: the mean over the fresh episodes of "
                "the hinge angle (Door) or the markers wiped (Wipe) at the episode's end, and of its largest value "
                "in the episode." if progress else ""), "",
             "| task | seed | env steps | final evaluation | best (at) | flattened (last-3 deviation) | success (final) "
             "| fresh evaluation |" + (" fresh success | progress: end / largest |" if progress else "")
             + " expert | paper's threshold |",
             "|---|---|---|---|---|---|---|---|" + ("---|---|" if progress else "") + "---|---|"]
    for r in table.itertuples():
        has_fresh = "fresh_return_mean" in table and pd.notna(r.fresh_return_mean)
        # Door's episodes are all alike: an sd of 1e-14 is the float sum's rounding, shown as 0
        sd = f"{r.fresh_return_std:.3g}" if has_fresh and r.fresh_return_std > 1e-9 else "0"
        fresh_s = f"{r.fresh_return_mean:.4g} +- {sd} ({int(r.fresh_episodes)} episodes)" if has_fresh else "not yet"
        pending = r.seeds_pending if has_fresh else ""
        expert = "not chosen yet" if not has_fresh else (
            f"not chosen yet (seeds {pending} not finished)" if pending else ("yes" if r.expert else "no"))
        lines.append(f"| {r.task} | {r.seed} | {r.env_steps / 1e3:g}k | {r.final_return:.4g} | {r.best_return:.4g} "
                     f"({r.best_at / 1e3:g}k) | {'yes' if r.flattened else 'no'} ({r.last3_deviation:.0%}) "
                     f"| {r.final_success_rate:.0%} | {fresh_s} |" + (_progress_cells(r) if progress else "")
                     + f" {expert} | {r.paper_threshold:g} |")
    return lines


def _progress_cells(r) -> str:
    """" 90% | 1.04 / 1.05 hinge angle (rad) |" for an expert row with its fresh progress, else dashes."""
    if pd.isna(getattr(r, "fresh_progress_final", np.nan)):
        return " - | - |"
    return (f" {r.fresh_success_rate:.0%} | {r.fresh_progress_final:.3g} / {r.fresh_progress_max:.3g} "
            f"{r.progress_unit} |")


def wipe_markers_note(results: Path) -> str:
    """A sentence for the Wipe claims of the second study: the most markers any Wipe expert wiped in
    its fresh evaluation (``experts/choice.csv``, mean over its episodes of the largest count) beside
    their best fresh return, since on the calibrated Wipe (horizon 1000) the per-step terms alone can
    pay the paper's 300 (``results/measurements/wipe_markers.md``, 2026-12-24); "" before the choice
    has recorded Wipe's markers."""
    from laser_lib.expert_choice import read_choice
    from laser_lib.thresholds import PAPER_THRESHOLDS

    fresh = read_choice(results / "experts")
    if fresh is None or "fresh_progress_max" not in fresh:
        return ""
    wipe = fresh[(fresh["task"] == "wipe") & fresh["fresh_progress_max"].notna()]
    if wipe.empty:
        return ""
    markers, best = float(wipe["fresh_progress_max"].max()), float(wipe["fresh_return_mean"].max())
    wiped = "no marker" if markers == 0 else f"at most {markers:.2g} markers an episode"
    return (f"Wipe's threshold and markers: the {len(wipe)} Wipe experts wipe {wiped} in their fresh evaluations "
            f"(`results/experts/choice.md`) at fresh returns up to {best:.3g}; on this Wipe the per-step terms "
            f"(chiefly the force term, for pressing the tool on the table) pay the paper's {PAPER_THRESHOLDS['wipe']:g} "
            "without a marker wiped (`results/measurements/wipe_markers.md`)"
            # the reading holds while the experts wipe under one marker an episode, as measured
            + (", so a Wipe return here measures pressing, not wiping." if markers < 1 else "."))


def claim_markers_note(results: Path, claim) -> str:
    """A sentence for a Wipe-based claim of the second study: the markers each side's runs wipe at
    their last evaluation (``progress_max`` of the curve's last row: the mean over its episodes of the
    most markers wiped; curves log it since 2026-12-24, agents.CURVE_COLUMNS), the mean and range over
    the finished runs whose last row has it; a side with none says so. "" when neither side has one."""
    from laser_lib.curves import study_curves

    curves = study_curves(results, claim.experiment)
    if curves.empty or "progress_max" not in curves:
        return ""
    last = curves[curves["task"] == claim.task].sort_values("env_steps").groupby("run_id").tail(1)
    sides = {(side, variant): last.loc[last["variant"] == variant, "progress_max"].dropna()
             for side, variant in (("LASER", claim.laser), ("baseline", claim.baseline))}
    if all(logged.empty for logged in sides.values()):
        return ""
    parts = [f"{side} ({variant}) " + (f"{logged.mean():.2g} [{logged.min():.2g}, {logged.max():.2g}] over "
                                       f"{len(logged)} run{'s' * (len(logged) != 1)}" if len(logged)
                                       else "not logged (curves written before the column)")
             for (side, variant), logged in sides.items()]
    return "Markers wiped at the last evaluation (`progress_max`, mean [range] over runs): " + "; ".join(parts) + "."
