"""results/REPORT.md, generated from the summary tables: the paper's claims against ours.

Each claim compares a LASER action space with a baseline on one task, with a rule fixed here
before any quick-profile result existed (so nothing is tuned after seeing results). The tasks are the
paper's own (``laser_lib.paper_tasks``), whose rewards are on the paper's scale, so every claim is also
set against the paper's absolute threshold (Door 100, Wipe 300; ``judge_absolute``):

- ``zero_shot`` (Exp1/Exp2 Door): the step-0 return. *reproduced*: LASER's 95% CI lies above the
  baseline's and LASER's IQM reaches the paper's absolute threshold (100; see ``RULES_ADDED_LATER``:
  on robosuite 1.5's stock tasks, which lack the paper's reward scale, it was the relative one);
  *direction only*: LASER's IQM is higher; else *not reproduced*. *not measurable on this task*
  (rule added later): zero actions already reach the threshold there (the task's yardstick).
- ``steps`` (Exp1/Exp2 Wipe): env steps to reach the relative threshold. Seeds that never reach
  it count with their last step (censored). *not measurable at this budget*: neither side reached
  it in any seed, or (rule added after the first quick run, see ``RULES_ADDED_LATER``) the
  baseline meets it at step 0 in every seed; *reproduced*: LASER's CI lies below the baseline's;
  *direction only*: LASER's IQM is lower; else *not reproduced*.
- ``final`` (Exp3, and LASER vs OSC, which the paper did not run): the return at the largest
  budget both sides trained to (``claim_budget``), higher is better, CIs as above.
- Every verdict needs ``MIN_SEEDS`` finished seeds a side (rule added later, ``RULES_ADDED_LATER``).
- Exp4a: the number of active latent dims (``Laser.latent_activity``): 2 of 4 as in the paper is
  *reproduced*, 1 or 3 *direction only* (fewer than 4), 4 *not reproduced*.
- Exp4b: the share of end-effector displacement in the table plane: *reproduced* when LASER's CI
  lies above the original space's and its IQM is at least 0.9 ("approximately parallel");
  *direction only* when its IQM is higher; else *not reproduced*.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import pandas as pd

REPO = Path(__file__).resolve().parents[1]


def _run_files(results: Path, name: str) -> list[Path]:
    """``<results>/<experiment>/<run>/<name>`` for the study's experiments (the ``experiment`` of each
    params file), not other folders there (committed stock experts, legacy results, measurements)."""
    import yaml

    experiments = sorted({yaml.safe_load(p.read_text())["experiment"] for p in (REPO / "params").glob("*.yaml")})
    return [path for e in experiments for path in sorted((results / e).glob(f"*/{name}"))]

PLANE_SHARE_PARALLEL = 0.9  # Exp4b: "approximately parallel to the xy-plane"
MIN_SEEDS = 2  # finished seeds a side needs for a verdict: a 95% CI over one seed is a single point
THRESHOLD = "steps_to[0.5x_expert]"
# Verdict rules changed after results existed; the report prints each, so none is silent.
RULES_ADDED_LATER = [
    "after the first quick run (2026-12-12): a steps-to-threshold claim whose baseline meets the "
    "threshold at step 0 in every seed is *not measurable at this budget* (it read *not reproduced* "
    "before): an untrained policy already reaches the threshold, so no speed-up can show.",
    "when the study moved to the paper's own tasks (2026-12-13), before any run on them: the zero-shot "
    "claims need LASER's IQM to reach the paper's absolute threshold (100), the number the claim names; "
    "on robosuite 1.5's stock tasks, which lack the paper's reward scale, half the expert's final "
    "return stood in for it.",
    "when the first study runs finished (2026-12-13), before any study verdict was committed: a claim "
    f"needs {MIN_SEEDS} finished seeds a side for a verdict, else it reads *not measured (too few seeds)*: "
    "the first rebuild read *reproduced* for Exp3 Wipe from one run a side, whose 95% CIs are single "
    "points. A 'final' claim compares both sides at the largest budget both trained to (it took the "
    "experiment's longest before, which set a shorter run's end against a longer run's).",
    "when the yardsticks of the paper's tasks were measured (2026-12-13), before any offline or transfer "
    "run on them: a zero-shot claim on a task where zero actions already reach the paper's threshold "
    "(`tools/task_scale.py`: Door and Door damped score 250 against 100) is *not measurable on this task*; "
    "its reason still gives LASER's zero-shot return against the baseline's.",
]


@dataclass(frozen=True)
class Claim:
    name: str  # e.g. "Exp1 Door"
    experiment: str  # results/<experiment>/summary.csv
    task: str
    laser: str  # variant label of the LASER side
    baseline: str  # variant label of the baseline side
    kind: str  # zero_shot | steps | final
    paper: str  # what the paper reports


CLAIMS = [
    Claim("Exp1 Door", "offline", "door", "CDVAE", "original", "zero_shot",
          "LASER > 100 zero-shot; the original space needs 500k steps to reach 100"),
    Claim("Exp1 Wipe", "offline", "wipe", "CDVAE", "original", "steps",
          "300 at 600k steps with LASER vs 1.5M in the original space"),
    Claim("Exp2 Door damped", "transfer", "door_damped", "CDVAE", "original", "zero_shot",
          "100 zero-shot with LASER vs > 200k steps in the original space"),
    Claim("Exp2 Wipe circles", "transfer", "wipe_circles", "CDVAE", "original", "steps",
          "300 at 600k steps with LASER vs 1.4M in the original space"),
    Claim("Exp3 online Door", "online", "door", "online", "original", "final",
          "online LASER converges faster than the original space"),
    Claim("Exp3 online Wipe", "online", "wipe", "online", "original", "final",
          "online LASER converges faster than the original space"),
    # OSC's joint torques are bounded by the Panda's actuator limits (80/12 Nm, robosuite's OSC_POSE), the
    # torque spaces' by the suite's +-1 Nm, which cannot open the door (README): said beside the claim
    Claim("LASER vs OSC, Door", "offline", "door", "CDVAE", "osc", "final",
          "not compared in the paper; OSC's torques reach the Panda's limits (80/12 Nm), the torque spaces' +-1 Nm"),
    Claim("LASER vs OSC, Wipe", "offline", "wipe", "CDVAE", "osc", "final", "not compared in the paper"),
]


def _row(summary: pd.DataFrame, task: str, variant: str, statistic: str) -> pd.Series | None:
    hit = summary[(summary["task"] == task) & (summary["variant"] == variant) & (summary["statistic"] == statistic)]
    return hit.iloc[0] if len(hit) else None


def _seeds(n: int) -> str:
    return f"{n} seed" + ("" if n == 1 else "s")


def _num(value: float, steps: bool) -> str:
    """A statistic's value: env steps as 700k (not 7e+05), returns to 3 significant digits."""
    if steps:
        return f"{value / 1e3:.4g}k" if value else "0"
    return f"{value:.3g}"


def _fmt(row: pd.Series | None) -> str:
    """'iqm [ci_low, ci_high] (n seeds...)'; a steps-to-threshold row (it has ``reached``) in env steps."""
    if row is None:
        return "n/a"
    n, steps = int(row["seeds"]), pd.notna(row["reached"])
    reached = ""
    if steps:
        reached = f", reached in {int(row['reached'])}/{n}"
        if int(row["reached"]) < n:
            reached += "; a seed that did not reach it counts with its run's last step"
    values = [_num(row[k], steps) for k in ("iqm", "ci_low", "ci_high")]
    return f"{values[0]} [{values[1]}, {values[2]}] ({_seeds(n)}{reached})"


def _budgets(summary: pd.DataFrame, task: str, variant: str) -> set[int]:
    """The budgets B with a ``return@B`` row for (task, variant): those its runs trained to."""
    rows = summary[(summary["task"] == task) & (summary["variant"] == variant)]
    return {int(s.split("@")[1]) for s in rows["statistic"] if s.startswith("return@")}


def claim_budget(claim: Claim, summary: pd.DataFrame) -> int | None:
    """The env-step budget a claim compares at: step 0 for a zero-shot claim, else the largest budget
    both sides trained to (their runs may differ in length: a longer run is not set against a shorter
    one's end). None when no budget has runs of both sides."""
    if claim.kind == "zero_shot":
        return 0
    common = _budgets(summary, claim.task, claim.laser) & _budgets(summary, claim.task, claim.baseline)
    return max(common) if common else None


def compare(laser: pd.Series, base: pd.Series, higher_is_better: bool) -> str:
    """Verdict from two summary rows (iqm, ci_low, ci_high) of the same statistic."""
    return _compare(laser, base, higher_is_better)[0]


def _compare(laser: pd.Series, base: pd.Series, higher_is_better: bool) -> tuple[str, str]:
    """(verdict, reason) from two summary rows of the same statistic."""
    side = "above" if higher_is_better else "below"
    if higher_is_better:
        disjoint, better = laser["ci_low"] > base["ci_high"], laser["iqm"] > base["iqm"]
    else:
        disjoint, better = laser["ci_high"] < base["ci_low"], laser["iqm"] < base["iqm"]
    steps = pd.notna(laser.get("reached"))
    ci = (f"[{_num(laser['ci_low'], steps)}, {_num(laser['ci_high'], steps)}] vs "
          f"[{_num(base['ci_low'], steps)}, {_num(base['ci_high'], steps)}]")
    if disjoint:
        return "reproduced", f"LASER's 95% CI lies {side} the baseline's: {ci}"
    if better:
        return ("reproduced in direction only",
                f"LASER's IQM is {'higher' if higher_is_better else 'lower'} but the CIs overlap "
                f"({int(laser['seeds'])} vs {int(base['seeds'])} seeds): {ci}")
    return ("not reproduced", f"the baseline's IQM is as good or better: {_num(base['iqm'], steps)} vs LASER "
                              f"{_num(laser['iqm'], steps)}")


def judge_absolute(claim: Claim, summary: pd.DataFrame) -> str:
    """One claim against the paper's absolute threshold (``analysis.PAPER_THRESHOLDS``): LASER's and the
    baseline's env steps to reach it (IQM, CI, seeds that reached it), and for zero-shot claims
    LASER's step-0 IQM against it."""
    from laser_lib.thresholds import PAPER_THRESHOLDS

    threshold = PAPER_THRESHOLDS.get(claim.task)
    if threshold is None:
        return "n/a (no paper threshold for this task)"
    stat = "steps_to[paper]"
    laser, base = _row(summary, claim.task, claim.laser, stat), _row(summary, claim.task, claim.baseline, stat)
    text = f"steps to {threshold:g}: LASER {_fmt(laser)}, baseline {_fmt(base)}"
    if claim.kind == "zero_shot":
        zero = _row(summary, claim.task, claim.laser, "zero_shot")
        if zero is not None:
            text = (f"LASER zero-shot {zero['iqm']:.3g} {'>=' if zero['iqm'] >= threshold else '<'} "
                    f"{threshold:g}; " + text)
    return text


def _returns_at_budget(claim: Claim, summary: pd.DataFrame) -> str:
    """Context for a steps-to-threshold claim: both sides' return at the largest budget both trained
    to. Reaching a threshold first (e.g. LASER's untrained policy at step 0) says nothing of where a
    run ends, so the reader sees that too; '' when a side has no such row."""
    budget = claim_budget(claim, summary)
    stat = f"return@{budget}"
    laser, base = _row(summary, claim.task, claim.laser, stat), _row(summary, claim.task, claim.baseline, stat)
    if budget is None or laser is None or base is None:
        return ""
    ends = "higher" if laser["iqm"] > base["iqm"] else "lower" if laser["iqm"] < base["iqm"] else "the same"
    return (f"; the return at {budget:,} env steps: LASER {_fmt(laser)} vs baseline {_fmt(base)}, LASER's IQM "
            f"{ends} (descriptive; the verdict is unchanged)")


def judge(claim: Claim, summary: pd.DataFrame, paper_threshold: float | None,
          zero_return: float | None = None) -> tuple[str, str, str, str, str]:
    """(statistic, ours for LASER, ours for the baseline, verdict, reason) of one claim; zero-shot
    claims need LASER's IQM at or above ``paper_threshold`` (the paper's absolute one) to be reproduced,
    and are not measurable on a task where zero actions (``zero_return``, the task's yardstick) reach it."""
    if claim.kind == "zero_shot":
        stat = "zero_shot"
    elif claim.kind == "steps":
        stat = THRESHOLD
    else:
        budget = claim_budget(claim, summary)
        # no budget yet: one side has no finished run (the row then reads "runs missing")
        stat = f"return@{budget}" if budget is not None else "final return"
    laser, base = _row(summary, claim.task, claim.laser, stat), _row(summary, claim.task, claim.baseline, stat)
    if laser is None or base is None:
        return stat, _fmt(laser), _fmt(base), "not measured (runs missing)", "no runs of one side"
    ours, theirs = _fmt(laser), _fmt(base)
    if min(laser["seeds"], base["seeds"]) < MIN_SEEDS:
        return (stat, ours, theirs, "not measured (too few seeds)",
                f"{_seeds(int(laser['seeds']))} of LASER and {_seeds(int(base['seeds']))} of the baseline finished; "
                f"a verdict needs {MIN_SEEDS} a side (rule added later, see above)")
    if claim.kind == "steps":
        if (laser["reached"] or 0) == 0 and (base["reached"] or 0) == 0:
            return stat, ours, theirs, "not measurable at this budget", "neither side reached the threshold"
        if base["ci_high"] == 0 and base["reached"] == base["seeds"]:
            return (stat, ours, theirs, "not measurable at this budget",
                    "the baseline meets the threshold at step 0 in every seed (rule added later, see above)")
        verdict, reason = _compare(laser, base, higher_is_better=False)
        reason += _returns_at_budget(claim, summary)
    else:
        verdict, reason = _compare(laser, base, higher_is_better=True)
        if claim.kind != "zero_shot" and zero_return is not None and max(laser["iqm"], base["iqm"]) < zero_return:
            # context, not a rule: the verdict stands; a reader should know neither side beats doing nothing
            reason += (f"; both IQMs are below the return of zero actions ({zero_return:.4g}): neither "
                       "space's policy does better than doing nothing (descriptive; the verdict is unchanged)")
        if claim.kind == "zero_shot" and paper_threshold is not None and zero_return is not None \
                and zero_return >= paper_threshold:
            return (stat, ours, theirs, "not measurable on this task",
                    f"zero actions score {zero_return:.4g}, at or above the paper's threshold {paper_threshold:g}, "
                    f"so reaching it shows nothing learnt (rule added later, see above); LASER against the "
                    f"baseline: {verdict}: {reason}")
        if claim.kind == "zero_shot" and verdict == "reproduced" and paper_threshold is not None \
                and laser["iqm"] < paper_threshold:
            # better, but below the threshold the paper's claim names
            verdict = "reproduced in direction only"
            reason = (f"LASER's CI lies above the baseline's, but its IQM {laser['iqm']:.3g} is below the "
                      f"paper's threshold {paper_threshold:g}")
    return stat, ours, theirs, verdict, reason


def latent_dims_verdict(active: int) -> str:
    return {2: "reproduced", 1: "reproduced in direction only", 3: "reproduced in direction only"}.get(
        active, "not reproduced")


def plane_verdict(laser: tuple[float, float, float], original: tuple[float, float, float]) -> str:
    if laser[1] > original[2] and laser[0] >= PLANE_SHARE_PARALLEL:
        return "reproduced"
    return "reproduced in direction only" if laser[0] > original[0] else "not reproduced"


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


def runs_not_done(results: Path, profile: str | None = None) -> list[str]:
    """Report lines for every run that failed (with its error), so a failure shows in the report
    and not only in its run folder; a count of legacy records; and, with ``profile``, every run that
    profile's params files ask for without a finished run yet (or, when none is left, a line that
    says so). Read from the run records alone (``status.json``), not from processes or git-ignored
    artefacts, so the committed report rebuilds equal from the committed files."""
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
    if profile is not None:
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


ABLATIONS = ["CDVAE", "CDAE", "CVAE", "CAE", "DVAE", "DAE", "VAE", "AE"]  # LASER and its ablations (paper Sec. V-A)


def ablation_lines(results: Path) -> list[str]:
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
                     "without a claim in its text, so there is no verdict here: IQM [95% CI] over seeds.", ""]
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


def task_scale_path(results: Path) -> Path | None:
    """The tasks' yardsticks (``tools/task_scale.py``): ``<results>/measurements/task_scale.csv``, else
    the committed study's (a quick or smoke root has none of its own; the yardsticks are the tasks',
    whatever profile trains on them); None when neither exists."""
    for path in (results / "measurements" / "task_scale.csv", REPO / "results" / "measurements" / "task_scale.csv"):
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


def evaluation_swing_lines(results: Path) -> list[str]:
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
            + ". A 'final' claim compares one evaluation per seed: a difference below this is within a run's own "
            "swing."]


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
        keep = ["task", "seed", "fresh_return_mean", "fresh_return_std", "fresh_episodes", "expert", "seeds_pending"]
        table = table.merge(fresh[[c for c in keep if c in fresh]], on=["task", "seed"], how="left")
    lines = ["", "## The experts", "",
             f"Original-space SAC (`params/experts.yaml`, finished runs). Flattened: the last {FLAT_LAST} evaluations "
             f"within {FLAT_TOLERANCE:.0%} of their mean. Fresh: the final policy on new episodes "
             "(`python -m laser_lib.experts`); a task's expert is its best fresh return.", "",
             "| task | seed | env steps | final evaluation | best (at) | flattened (last-3 deviation) | success (final) "
             "| fresh evaluation | expert | paper's threshold |",
             "|---|---|---|---|---|---|---|---|---|---|"]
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
                     f"| {r.final_success_rate:.0%} | {fresh_s} | {expert} | {r.paper_threshold:g} |")
    return lines


def write_report(results: str | Path, expert_returns: dict[str, float], profile: str | None = None) -> Path:
    """Write results/REPORT.md from the summary tables and Exp4's tables; return its path. With
    ``profile``, the report lists that profile's runs that are not finished yet."""
    from laser_lib.stats import iqm_ci
    from laser_lib.thresholds import EXPERT_FRACTION, PAPER_THRESHOLDS

    results = Path(results)
    claimed = {claim.task for claim in CLAIMS}  # the thresholds of the tasks the claims are on
    thresholds = {task: value for task, value in PAPER_THRESHOLDS.items() if task in claimed}
    zero_returns = zero_action_returns(results)
    commits, wall, n_runs = _provenance(results)
    trained_steps, trained_s = _training_compute(results)
    lines = ["# LASER reproduction: report", "",
             "Generated by `python -m laser_lib.analysis` from the tables under `results/`; do not edit by hand.", "",
             f"- runs: {n_runs}, code commit(s): {', '.join(sorted(commits)) or 'n/a'}"
             + (" (+dirty: the run started from a tree with uncommitted code changes; its provenance.json names "
                "them since 2026-12-18, `measurements/dirty_runs.md` says what they were before)"
                if any(c.endswith("+dirty") for c in commits) else ""),
             f"- compute: {trained_steps / 1e6:.2f}M env steps of training in {trained_s / 3600:.2f} h (summed over runs, "
             f"across resumes); run wall time of each run's last sitting, collection included: {wall / 3600:.2f} h",
             "- tasks: the paper's own Door and Wipe (`laser_lib.paper_tasks`), rewards on the paper's scale;",
             "  absolute thresholds (the paper's): " + ", ".join(f"{t} {v:g}" for t, v in thresholds.items()),
             *yardstick_lines(results, thresholds, {t: EXPERT_FRACTION * r for t, r in expert_returns.items()}),
             f"- relative threshold: {EXPERT_FRACTION:g} x the expert's final return per base task: "
             + ", ".join(f"{t} {EXPERT_FRACTION * r:.3g}" for t, r in sorted(expert_returns.items())),
             "- statistics: IQM over seeds with a 95% stratified-bootstrap CI (rliable, fixed random state).",
             *evaluation_swing_lines(results),
             "- chosen by us, not given in the paper: network sizes, learning rates, SAC settings, LASER epochs,",
             "  the online schedule, the latent box, and how the suite's tasks were carried over to robosuite 1.5",
             "  (`laser_lib/paper_tasks.py`); see `params/` and `laser_lib/`.",
             "- verdict rules are fixed in `laser_lib/report.py`, written before any result existed, except:",
             *[f"  - rule added {rule}" for rule in RULES_ADDED_LATER], "",
             "| claim | paper | statistic | LASER (ours) | baseline (ours) | budget (env steps) | verdict | reason "
             "| against the paper's threshold |",
             "|---|---|---|---|---|---|---|---|---|"]
    for claim in CLAIMS:
        path = results / claim.experiment / "summary.csv"
        if not path.is_file():
            lines.append(f"| {claim.name} | {claim.paper} | | | | | not measured | no {claim.experiment} runs | |")
            continue
        summary = pd.read_csv(path)
        budget = claim_budget(claim, summary)
        stat, ours, theirs, verdict, reason = judge(claim, summary, PAPER_THRESHOLDS.get(claim.task),
                                                    zero_returns.get(claim.task))
        lines.append(f"| {claim.name} | {claim.paper} | {stat} | {ours} ({claim.laser}) | {theirs} "
                     f"({claim.baseline}) | {'n/a' if budget is None else f'{budget:,}'} | {verdict} | {reason} "
                     f"| {judge_absolute(claim, summary)} |")
    lines += ablation_lines(results)
    lines += online_health_lines(results)
    lines += expert_lines(results)
    lines += ["", "## Exp4: the latent space on Wipe", ""]
    if not list((results / "qualitative").glob("*/latent_activity.csv")):
        lines.append("No qualitative run yet.")
    for qual in sorted((results / "qualitative").glob("*/")):
        activity, alignment = qual / "latent_activity.csv", qual / "plane_alignment.csv"
        if activity.is_file():
            act = pd.read_csv(activity)
            n_active = int(act["active"].sum())
            lines.append(f"- Exp4a ({qual.name}): {n_active} of {len(act)} latent dims active "
                         f"(paper: 2 of 4) -> {latent_dims_verdict(n_active)}; mean KL per dim: "
                         + ", ".join(f"{v:.3g}" for v in act["mean_kl"]))
        if alignment.is_file():
            al = pd.read_csv(alignment)
            stats = {k: iqm_ci(g["plane_share"]) for k, g in al.groupby("action_space")}
            if {"LASER", "original"} <= set(stats):
                lines.append(f"- Exp4b ({qual.name}): share of end-effector displacement in the table plane, "
                             f"LASER {stats['LASER'][0]:.3f} [{stats['LASER'][1]:.3f}, {stats['LASER'][2]:.3f}] vs "
                             f"original {stats['original'][0]:.3f} [{stats['original'][1]:.3f}, "
                             f"{stats['original'][2]:.3f}] (paper: approximately parallel to the table) -> "
                             f"{plane_verdict(stats['LASER'], stats['original'])}")
    lines += latent_usage_lines(results)
    lines += runs_not_done(results, profile)
    lines += ["", "## Figures", ""] + [f"- `figures/{p.name}`" for p in sorted((results / "figures").glob("*.png"))]
    out = results / "REPORT.md"
    out.write_text("\n".join(lines) + "\n")
    return out
