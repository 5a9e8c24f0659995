"""The report (``<results>/REPORT.md``), generated from the summary tables: the paper's claims against ours.

Each claim compares a LASER action space with a baseline on one task, by rules fixed before the
runs they judge, one object per study (``laser_lib.report_rules``: ``LITERAL`` for the first study,
``results/literal/``; ``STUDY`` for the second, ``results/``). The tasks are the paper's own
(``laser_lib.paper_tasks``), whose rewards are on the paper's scale, so every claim is also set against
the threshold that does not decide it (the paper's absolute one, Door 100 and Wipe 300, or the relative
one, half the expert's return; ``judge_beside``):

- ``zero_shot`` (Exp1/Exp2 Door): the step-0 return. *reproduced*: LASER's interval lies above the
  baseline's and LASER's estimate reaches the paper's absolute threshold; *direction only*: LASER's
  estimate is higher; else *not reproduced*. The first study: *not measurable on this task* where zero
  actions already reach the threshold (the task's yardstick). The second: *not measurable* where the
  baseline meets the threshold at step 0 in every seed.
- ``steps`` (Exp1/Exp2 Wipe): env steps to reach the deciding threshold (``ReportRules.steps_threshold``;
  the second study: reached = kept for ``ReportRules.sustain`` evaluations). Seeds that never reach it
  count with their last step (censored). *not measurable at this budget*: neither side reached it in any
  seed, or the baseline meets it at step 0 in every seed; *reproduced*: LASER's interval lies below the
  baseline's; *direction only*: LASER's estimate is lower; else *not reproduced*.
- ``final`` (Exp3, and LASER vs OSC, which the paper did not run): the return at the largest budget
  both sides trained to (``claim_budget``; the second study: the mean of a run's last 3 evaluations up
  to it), higher is better, intervals as above.
- Intervals: the first study, IQM and 95% stratified-bootstrap CI; the second, the same with 5 seeds a
  side, else the mean and the seeds' range (every seed of one side beats every seed of the other).
- Every verdict needs ``ReportRules.min_seeds`` finished seeds a side.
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

from laser_lib.report_rules import LITERAL, ReportRules, rules_for

REPO = Path(__file__).resolve().parents[1]


def _run_files(results: Path, name: str) -> list[Path]:
    """``<results>/<experiment>/<run>/<name>`` for the study's experiments (the ``experiment`` of each
    params file), not other folders there (committed stock experts, legacy results, measurements)."""
    import yaml

    experiments = sorted({yaml.safe_load(p.read_text())["experiment"] for p in (REPO / "params").glob("*.yaml")})
    return [path for e in experiments for path in sorted((results / e).glob(f"*/{name}"))]

PLANE_SHARE_PARALLEL = 0.9  # Exp4b: "approximately parallel to the xy-plane"
MIN_SEEDS = LITERAL.min_seeds  # the first study's: finished seeds a side needs for a verdict
THRESHOLD = LITERAL.steps_statistic  # the first study's steps statistic: steps_to[0.5x_expert]
RULES_ADDED_LATER = LITERAL.rules_added_later()  # the first study's rules added after results existed
# A run whose training started on a dirty tree but whose provenance.json no longer says so (a later
# collection rewrote it): <results>/DIRTY_TRAINING lists it from git history (``dirty_runs``).
DIRTY_TRAINING = "dirty_training.csv"


@dataclass(frozen=True)
class Claim:
    name: str  # e.g. "Exp1 Door"
    experiment: str  # results/<experiment>/summary.csv
    task: str
    laser: str  # variant label of the LASER side
    baseline: str  # variant label of the baseline side
    kind: str  # zero_shot | steps | final
    paper: str  # what the paper reports
    context: str = ""  # said in the claim's note, beside the verdict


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
    # torque spaces' by the suite's +-1 Nm on the literal Door, which cannot open the door: said beside it
    Claim("LASER vs OSC, Door", "offline", "door", "CDVAE", "osc", "final", "not compared in the paper",
          "OSC's torques reach the Panda's limits (80/12 Nm), the torque spaces' +-1 Nm"),
    Claim("LASER vs OSC, Wipe", "offline", "wipe", "CDVAE", "osc", "final", "not compared in the paper"),
]

# a summary row's estimate and interval by name: the first study's tables have iqm / ci_low / ci_high
_FIRST_STUDY_COLUMNS = {"iqm": "point", "ci_low": "low", "ci_high": "high"}


def _named(row: pd.Series) -> pd.Series:
    """A summary row with ``point``, ``low``, ``high``, ``estimate`` and ``interval`` (a first-study row,
    iqm / ci_low / ci_high, is an IQM and its 95% CI)."""
    if "point" in row:
        return row
    row = row.rename(_FIRST_STUDY_COLUMNS)
    return pd.concat([row, pd.Series({"estimate": "IQM", "interval": "95% CI"})])


def _row(summary: pd.DataFrame, task: str, variant: str, statistic: str) -> pd.Series | None:
    hit = summary[(summary["task"] == task) & (summary["variant"] == variant) & (summary["statistic"] == statistic)]
    return _named(hit.iloc[0]) if len(hit) else None


def _seeds(n: int) -> str:
    return f"{n} seed" + ("" if n == 1 else "s")


def _num(value: float, steps: bool) -> str:
    """A statistic's value: env steps as 700k (not 7e+05), returns to 3 significant digits."""
    if steps:
        return f"{value / 1e3:.4g}k" if value else "0"
    return f"{value:.3g}"


def _is_steps(row: pd.Series) -> bool:
    return pd.notna(row.get("reached")) and not str(row.get("statistic", "")).startswith("step0[")


def _fmt(row: pd.Series | None) -> str:
    """'point [low, high] (n seeds...)'; a steps-to-threshold row (it has ``reached``) in env steps. A
    row other than an IQM and its 95% CI (the second study's, under 5 seeds) names its estimate."""
    if row is None:
        return "n/a"
    row = _named(row)
    n, steps = int(row["seeds"]), _is_steps(row)
    reached = ""
    if steps:
        reached = f", reached in {int(row['reached'])}/{n}"
        if int(row["reached"]) < n:
            reached += "; a seed that did not reach it counts with its run's last step"
    values = [_num(row[k], steps) for k in ("point", "low", "high")]
    what = "" if row["estimate"] == "IQM" else f"{row['estimate']} [{row['interval']}] of "
    return f"{values[0]} [{values[1]}, {values[2]}] ({what}{_seeds(n)}{reached})"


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


def claim_statistic(claim: Claim, summary: pd.DataFrame, rules: ReportRules = LITERAL) -> str:
    """The summary statistic a claim is decided on."""
    if claim.kind == "zero_shot":
        return "zero_shot"
    if claim.kind == "steps":
        return rules.steps_statistic
    budget = claim_budget(claim, summary)
    # no budget yet: one side has no finished run (the row then reads "runs missing")
    return f"return@{budget}" if budget is not None else "final return"


def compare(laser: pd.Series, base: pd.Series, higher_is_better: bool, rules: ReportRules = LITERAL) -> str:
    """Verdict from two summary rows (iqm, ci_low, ci_high) of the same statistic."""
    return _compare(laser, base, higher_is_better, rules)[0]


def _compare(laser: pd.Series, base: pd.Series, higher_is_better: bool,
             rules: ReportRules = LITERAL) -> tuple[str, str]:
    """(verdict, reason) from two summary rows of the same statistic. Where both sides have
    ``rules.ci_seeds`` seeds, their estimates and 95% CIs; else (the second study under 5 seeds a side)
    their means and the seeds' ranges: *reproduced* only when every seed of LASER beats every seed of the
    baseline."""
    laser, base = _named(laser), _named(base)
    side = "above" if higher_is_better else "below"
    by_ci = min(int(laser["seeds"]), int(base["seeds"])) >= rules.ci_seeds
    point, low, high, what, estimate = ("point", "low", "high", "CI", "IQM") if by_ci else \
        ("mean", "min", "max", "range", "mean")
    if higher_is_better:
        disjoint, better = laser[low] > base[high], laser[point] > base[point]
    else:
        disjoint, better = laser[high] < base[low], laser[point] < base[point]
    steps = _is_steps(laser)
    ci = (f"[{_num(laser[low], steps)}, {_num(laser[high], steps)}] vs "
          f"[{_num(base[low], steps)}, {_num(base[high], steps)}]")
    if disjoint:
        if by_ci:
            return "reproduced", f"LASER's 95% CI lies {side} the baseline's: {ci}"
        return "reproduced", f"every seed of LASER beats every seed of the baseline (the seeds' ranges): {ci}"
    if better:
        return ("reproduced in direction only",
                f"LASER's {estimate} is {'higher' if higher_is_better else 'lower'} but the {what}s overlap "
                f"({int(laser['seeds'])} vs {int(base['seeds'])} seeds): {ci}")
    return ("not reproduced", f"the baseline's {estimate} is as good or better: {_num(base[point], steps)} vs LASER "
                              f"{_num(laser[point], steps)}")


def judge_absolute(claim: Claim, summary: pd.DataFrame) -> str:
    """One claim against the paper's absolute threshold (``analysis.PAPER_THRESHOLDS``): LASER's and the
    baseline's env steps to reach it (IQM, CI, seeds that reached it), and for zero-shot claims
    LASER's step-0 IQM against it."""
    from laser_lib.analysis import PAPER_THRESHOLDS

    threshold = PAPER_THRESHOLDS.get(claim.task)
    if threshold is None:
        return "n/a (no paper threshold for this task)"
    stat = "steps_to[paper]"
    laser, base = _row(summary, claim.task, claim.laser, stat), _row(summary, claim.task, claim.baseline, stat)
    text = f"steps to {threshold:g}: LASER {_fmt(laser)}, baseline {_fmt(base)}"
    if claim.kind == "zero_shot":
        zero = _row(summary, claim.task, claim.laser, "zero_shot")
        if zero is not None:
            text = (f"LASER zero-shot {zero['point']:.3g} {'>=' if zero['point'] >= threshold else '<'} "
                    f"{threshold:g}; " + text)
    return text


def judge_beside(claim: Claim, summary: pd.DataFrame, rules: ReportRules = LITERAL,
                 relative: dict[str, float] | None = None) -> tuple[str, str]:
    """(what, text): the claim against the threshold that does not decide it. The first study: the
    paper's absolute one (``judge_absolute``); the second: the relative one (``relative``: task ->
    half its expert's return), the env steps to reach it of both sides."""
    if rules.steps_threshold == "relative":
        return "against the paper's threshold", judge_absolute(claim, summary)
    threshold = (relative or {}).get(claim.task)
    stat = rules.beside_statistic
    laser, base = _row(summary, claim.task, claim.laser, stat), _row(summary, claim.task, claim.baseline, stat)
    if threshold is None or (laser is None and base is None):
        return "against the relative threshold", "n/a (no expert return for this task yet)"
    return ("against the relative threshold (half the expert's return)",
            f"steps to {threshold:.3g}: LASER {_fmt(laser)}, baseline {_fmt(base)}")


def _returns_at_budget(claim: Claim, summary: pd.DataFrame) -> str:
    """Context for a steps-to-threshold claim: both sides' return at the largest budget both trained
    to. Reaching a threshold first (e.g. LASER's untrained policy at step 0) says nothing of where a
    run ends, so the reader sees that too; '' when a side has no such row."""
    budget = claim_budget(claim, summary)
    stat = f"return@{budget}"
    laser, base = _row(summary, claim.task, claim.laser, stat), _row(summary, claim.task, claim.baseline, stat)
    if budget is None or laser is None or base is None:
        return ""
    ends = "higher" if laser["point"] > base["point"] else "lower" if laser["point"] < base["point"] else "the same"
    return (f"; the return at {budget:,} env steps: LASER {_fmt(laser)} vs baseline {_fmt(base)}, LASER's "
            f"{laser['estimate']} {ends} (descriptive; the verdict is unchanged)")


def _step0_meets(summary: pd.DataFrame, claim: Claim, base: pd.Series, rules: ReportRules) -> bool:
    """Whether the baseline meets the deciding threshold at step 0 in every seed: the second study's
    ``step0[...]`` row counts the seeds whose step-0 return is at or above it; the first study's tables
    have none, and there (a run reaches a threshold at its first evaluation at or above it) a steps row
    whose every seed reached it at step 0 says the same."""
    stat = rules.steps_statistic if claim.kind == "steps" else "steps_to[paper]"
    step0 = _row(summary, claim.task, claim.baseline, stat.replace("steps_to[", "step0["))
    if step0 is not None:
        return int(step0["reached"]) == int(step0["seeds"])
    return base is not None and base["high"] == 0 and base["reached"] == base["seeds"]


def _zero_shot_seeds(summary: pd.DataFrame, claim: Claim, rules: ReportRules) -> str:
    """The second study's steps claims: how many seeds of each side are at or above the threshold at
    step 0 (a step-0 value alone is zero-shot, reported as such, not as reaching); '' without the rows."""
    stat = rules.steps_statistic.replace("steps_to[", "step0[")
    laser, base = _row(summary, claim.task, claim.laser, stat), _row(summary, claim.task, claim.baseline, stat)
    if laser is None or base is None:
        return ""
    return (f"; zero-shot (the step-0 return alone, not reaching): LASER {int(laser['reached'])}/{int(laser['seeds'])} "
            f"and the baseline {int(base['reached'])}/{int(base['seeds'])} seeds at or above the threshold at step 0")


def judge(claim: Claim, summary: pd.DataFrame, paper_threshold: float | None,
          zero_return: float | None = None, rules: ReportRules = LITERAL) -> tuple[str, str, str, str, str]:
    """(statistic, ours for LASER, ours for the baseline, verdict, reason) of one claim by ``rules``;
    zero-shot claims need LASER's estimate at or above ``paper_threshold`` (the paper's absolute one) to
    be reproduced. The first study's: not measurable on a task where zero actions (``zero_return``, the
    task's yardstick) reach it; the second's: not measurable where the baseline meets it at step 0 in
    every seed."""
    stat = claim_statistic(claim, summary, rules)
    laser, base = _row(summary, claim.task, claim.laser, stat), _row(summary, claim.task, claim.baseline, stat)
    if laser is None or base is None:
        return stat, _fmt(laser), _fmt(base), "not measured (runs missing)", "no runs of one side"
    ours, theirs = _fmt(laser), _fmt(base)
    later = " (rule added later, see above)" if rules.added_later else ""
    if min(laser["seeds"], base["seeds"]) < rules.min_seeds:
        return (stat, ours, theirs, "not measured (too few seeds)",
                f"{_seeds(int(laser['seeds']))} of LASER and {_seeds(int(base['seeds']))} of the baseline finished; "
                f"a verdict needs {rules.min_seeds} a side{later}")
    if claim.kind == "steps":
        if (laser["reached"] or 0) == 0 and (base["reached"] or 0) == 0:
            return stat, ours, theirs, "not measurable at this budget", "neither side reached the threshold"
        if "steps" in rules.step0_claims and _step0_meets(summary, claim, base, rules):
            return (stat, ours, theirs, "not measurable at this budget",
                    f"the baseline meets the threshold at step 0 in every seed{later}")
        verdict, reason = _compare(laser, base, higher_is_better=False, rules=rules)
        reason += _returns_at_budget(claim, summary) + _zero_shot_seeds(summary, claim, rules)
        return stat, ours, theirs, verdict, reason
    if claim.kind == "zero_shot" and "zero_shot" in rules.step0_claims and paper_threshold is not None \
            and _step0_meets(summary, claim, None, rules):
        return (stat, ours, theirs, "not measurable",
                f"the baseline meets the paper's threshold {paper_threshold:g} at step 0 in every seed, so LASER's "
                "zero-shot return cannot beat its need for training")
    verdict, reason = _compare(laser, base, higher_is_better=True, rules=rules)
    if claim.kind != "zero_shot" and zero_return is not None and max(laser["point"], base["point"]) < zero_return:
        # context, not a rule: the verdict stands; a reader should know neither side beats doing nothing
        reason += (f"; both {laser['estimate']}s are below the return of zero actions ({zero_return:.4g}): neither "
                   "space's policy does better than doing nothing (descriptive; the verdict is unchanged)")
    if claim.kind == "zero_shot" and rules.zero_actions_rule and paper_threshold is not None \
            and zero_return is not None and zero_return >= paper_threshold:
        return (stat, ours, theirs, "not measurable on this task",
                f"zero actions score {zero_return:.4g}, at or above the paper's threshold {paper_threshold:g}, "
                f"so reaching it shows nothing learnt{later}; LASER against the "
                f"baseline: {verdict}: {reason}")
    if claim.kind == "zero_shot" and verdict == "reproduced" and paper_threshold is not None \
            and laser["point"] < paper_threshold:
        # better, but below the threshold the paper's claim names
        verdict = "reproduced in direction only"
        reason = (f"LASER's {'CI' if laser['estimate'] == 'IQM' else 'range'} lies above the baseline's, but its "
                  f"{laser['estimate']} {laser['point']:.3g} is below the paper's threshold {paper_threshold:g}")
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
    from laser_lib.analysis import finished_run, read_curve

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
    from laser_lib.sweep import load_sweep, unfinished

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
        n_runs, n_files = len(_run_files(results, "params.json")), len(list((REPO / "params").glob("*.yaml")))
        lines += ["", "## Runs of the literal reading", "",
                  f"The literal reading is complete: the {n_runs} runs that the {n_files} params files' `study` profile "
                  "asked for then have finished, and they are not planned again. They ran "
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


ABLATIONS = ["CDVAE", "CDAE", "CVAE", "CAE", "DVAE", "DAE", "VAE", "AE"]  # LASER and its ablations (paper Sec. V-A)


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
    from laser_lib.analysis import load_curves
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


def evaluation_swing_lines(results: Path, rules: ReportRules = LITERAL) -> list[str]:
    """The report's line on how far a run's return moves from one evaluation to the next, over the
    finished runs of every experiment (none when there are none)."""
    from laser_lib.analysis import load_curves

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
    from laser_lib.experiments import base_task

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
    from laser_lib.experts import FLAT_LAST, FLAT_TOLERANCE, read_choice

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


def _ours(claim: Claim, stat: str, summary: pd.DataFrame, rules: ReportRules, relative: dict[str, float]) -> str:
    """The verdict table's short 'ours' cell: LASER's and the baseline's estimates, e.g.
    'zero-shot return 196 vs 162 (CDVAE vs original)' (the claim's note has their intervals);
    ``relative``: task -> the relative threshold."""
    from laser_lib.analysis import PAPER_THRESHOLDS

    laser, base = _row(summary, claim.task, claim.laser, stat), _row(summary, claim.task, claim.baseline, stat)
    if laser is None or base is None:
        return "n/a"
    steps = _is_steps(laser)
    pair = f"{_num(laser['point'], steps)} vs {_num(base['point'], steps)}"
    if claim.kind == "zero_shot":
        what = "zero-shot return"
    elif claim.kind == "steps":
        threshold = relative.get(claim.task) if rules.steps_threshold == "relative" else PAPER_THRESHOLDS.get(claim.task)
        what = "env steps to " + ("?" if threshold is None else f"{threshold:.3g}") + ":"
    else:
        what = "return"
    return f"{what} {pair} ({claim.laser} vs {claim.baseline})"


def verdict_lines(results: Path, rules: ReportRules, expert_returns: dict[str, float],
                  zero_returns: dict[str, float]) -> list[str]:
    """The claims: a table of one line each (claim, paper, ours, budget, verdict) and, under it, a
    numbered note per claim with the statistic, both sides' intervals, the verdict's reason, the
    threshold that does not decide it and what else the claim needs said."""
    from laser_lib.analysis import BASE, EXPERT_FRACTION, PAPER_THRESHOLDS

    relative = {t: EXPERT_FRACTION * expert_returns[b] for t, b in BASE.items() if b in expert_returns}
    table = ["| claim | paper | ours: LASER vs baseline | budget (env steps) | verdict |", "|---|---|---|---|---|"]
    notes = []
    for n, claim in enumerate(CLAIMS, 1):
        path = results / claim.experiment / "summary.csv"
        if not path.is_file():
            table.append(f"| {claim.name} | {claim.paper} | n/a | n/a | not measured ({n}) |")
            notes.append(f"{n}. **{claim.name}**: no {claim.experiment} runs.")
            continue
        summary = pd.read_csv(path)
        budget = claim_budget(claim, summary)
        stat, ours, theirs, verdict, reason = judge(claim, summary, PAPER_THRESHOLDS.get(claim.task),
                                                    zero_returns.get(claim.task), rules=rules)
        table.append(f"| {claim.name} | {claim.paper} | {_ours(claim, stat, summary, rules, relative)} | "
                     f"{'n/a' if budget is None else f'{budget:,}'} | {verdict} ({n}) |")
        what, beside = judge_beside(claim, summary, rules, relative)
        if rules.steps_threshold == "paper" and claim.kind != "steps":  # the deciding threshold's steps too
            beside = f"{beside}. Against the paper's threshold: {judge_absolute(claim, summary)}"
        notes.append(f"{n}. **{claim.name}** (`{stat}`): LASER ({claim.laser}) {ours}; baseline ({claim.baseline}) "
                     f"{theirs}. Why *{verdict}*: {reason}. {what[0].upper() + what[1:]}: {beside}."
                     + (f" {claim.context}." if claim.context else ""))
    return ["", *table, "", "Notes, by the number after each verdict:", "", *notes]


def write_report(results: str | Path, expert_returns: dict[str, float], profile: str | None = None) -> Path:
    """Write ``<results>/REPORT.md`` from the summary tables and Exp4's tables by the rules of its study
    (``report_rules.rules_for``: the literal reading's under ``results/literal``, else the second
    study's); return its path. With ``profile``, the report lists that profile's runs that are not
    finished yet (not for the literal reading, which is not planned again)."""
    from laser_lib.analysis import EXPERT_FRACTION, PAPER_THRESHOLDS, iqm_ci

    results = Path(results)
    rules = rules_for(results, profile)
    claimed = {claim.task for claim in CLAIMS}  # the thresholds of the tasks the claims are on
    thresholds = {task: value for task, value in PAPER_THRESHOLDS.items() if task in claimed}
    zero_returns = zero_action_returns(results)
    commits, wall, n_runs = _provenance(results)
    trained_steps, trained_s = _training_compute(results)
    literal = rules.name == "literal"
    root = "results/literal/" if literal else "results/"
    if literal:
        title = ["# LASER reproduction: report of the first study (the suite read literally)", "",
                 f"Generated by `python -m laser_lib.analysis --results results/literal --profile literal` (`make figures "
                 f"FIGURES_FROM=results/literal`) from the tables under `{root}`; do not edit by hand. The tasks "
                 "named door, wipe, door_damped and wipe_circles here are the literal reading's, now "
                 "`door_literal`, `wipe_literal`, ... (`results/literal/README.md`)."]
        statistics = ("- statistics: IQM over seeds with a 95% stratified-bootstrap CI (rliable, fixed random state). "
                      "With 3 seeds a side, as here, the IQM trims no seed (it is the mean) and the CI is the seeds' "
                      "[min, max]; the second study names them so (`report_rules.STUDY`, issue 42).")
        rules_line = ["- verdict rules are fixed in `laser_lib/report.py` (`report_rules.LITERAL`), written before any "
                      "result existed, except:", *[f"  - rule added {rule}" for rule in rules.rules_added_later()]]
    else:
        title = ["# LASER reproduction: report", "",
                 f"Generated by `python -m laser_lib.analysis` from the tables under `{root}`; do not edit by hand."]
        statistics = (f"- statistics: a side with {rules.ci_seeds} seeds or more, the IQM over seeds and its 95% "
                      "stratified-bootstrap CI (rliable, fixed random state), and a verdict needs the CIs apart; a "
                      f"side with fewer, the mean and the seeds' range (not a CI), and a verdict is at most *direction "
                      "only* unless every seed of one side beats every seed of the other. A run's return at a budget: "
                      f"the mean of its last {rules.window} evaluations up to it. A run reaches a threshold at the first "
                      f"evaluation from which {rules.sustain} in a row are at or above it; a step-0 value alone is "
                      "zero-shot.")
        rules_line = ["- verdict rules are fixed in `laser_lib/report_rules.py` (`STUDY`) and `laser_lib/report.py`, "
                      "before the second study's first run: the paper's thresholds decide, the relative one is "
                      "reported beside; a claim whose baseline meets the threshold at step 0 in every seed is "
                      f"*not measurable*; a verdict needs {rules.min_seeds} finished seeds a side."]
    lines = [*title, "",
             f"- runs: {n_runs}, code commit(s): {', '.join(sorted(commits)) or 'n/a'}"
             + (" (+dirty: the run started from a tree with uncommitted code changes; its provenance.json names "
                "them since 2026-12-18, `results/measurements/dirty_runs.md` says what they were before)"
                if any(c.endswith("+dirty") for c in commits) else ""),
             *dirty_lines(results),
             f"- compute: {trained_steps / 1e6:.2f}M env steps of training in {trained_s / 3600:.2f} h (summed over runs, "
             f"across resumes); run wall time of each run's last sitting, collection included: {wall / 3600:.2f} h",
             "- tasks: the paper's own Door and Wipe (`laser_lib.paper_tasks`), rewards on the paper's scale;",
             "  absolute thresholds (the paper's): " + ", ".join(f"{t} {v:g}" for t, v in thresholds.items()),
             *yardstick_lines(results, thresholds, {t: EXPERT_FRACTION * r for t, r in expert_returns.items()}),
             f"- relative threshold: {EXPERT_FRACTION:g} x the expert's final return per base task: "
             + ", ".join(f"{t} {EXPERT_FRACTION * r:.3g}" for t, r in sorted(expert_returns.items())),
             statistics,
             *evaluation_swing_lines(results, rules),
             "- chosen by us, not given in the paper: network sizes, learning rates, SAC settings, LASER epochs,",
             "  the online schedule, the latent box, and how the suite's tasks were carried over to robosuite 1.5",
             "  (`laser_lib/paper_tasks.py`); see `params/` and `laser_lib/`.",
             *rules_line,
             *verdict_lines(results, rules, expert_returns, zero_returns)]
    lines += ablation_lines(results, rules)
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
    lines += runs_not_done(results, profile, rules)
    lines += ["", "## Figures", ""] + [f"- `figures/{p.name}`" for p in sorted((results / "figures").glob("*.png"))]
    out = results / "REPORT.md"
    out.write_text("\n".join(lines) + "\n")
    return out
