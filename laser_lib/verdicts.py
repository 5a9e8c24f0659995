"""The claims and their verdict rules: one claim's two sides, from the summary tables, to a verdict.

Each claim (``CLAIMS``) compares a LASER action space with a baseline on one task, by rules fixed
before the runs they judge, one object per study (``laser_lib.report_rules``: ``LITERAL`` for the first
study, ``results/literal/``; ``STUDY`` for the second, ``results/``). The tasks are the paper's own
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

import pandas as pd

from laser_lib.configs import ABLATION_VARIANTS
from laser_lib.report_rules import LITERAL, ReportRules

PLANE_SHARE_PARALLEL = 0.9  # Exp4b: "approximately parallel to the xy-plane"
MIN_SEEDS = LITERAL.min_seeds  # the first study's: finished seeds a side needs for a verdict
THRESHOLD = LITERAL.steps_statistic  # the first study's steps statistic: steps_to[0.5x_expert]
RULES_ADDED_LATER = LITERAL.rules_added_later()  # the first study's rules added after results existed
ABLATIONS = ["CDVAE", *ABLATION_VARIANTS]  # LASER and its ablations (paper Sec. V-A; configs.ABLATION_VARIANTS)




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
    study_context: str | None = None  # the second study's note where its tasks differ (else ``context``)

    def context_for(self, rules_name: str) -> str:
        """The note said beside the verdict in the study whose rules are named ``rules_name``."""
        return self.study_context if rules_name == "study" and self.study_context is not None else self.context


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
    # torque spaces' by the suite's +-1 Nm on the literal Door (which cannot open the door) and by 10 Nm per
    # unit action on the calibrated one (envs.DOOR_TORQUE_LIMIT): said beside it
    Claim("LASER vs OSC, Door", "offline", "door", "CDVAE", "osc", "final", "not compared in the paper",
          "OSC's torques reach the Panda's limits (80/12 Nm), the torque spaces' +-1 Nm",
          "OSC's torques reach the Panda's limits (80/12 Nm), the torque spaces' +-10 Nm (10 Nm per unit action, "
          "`envs.DOOR_TORQUE_LIMIT`)"),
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
    verdict, reason = _compare(laser, base, higher_is_better=True, rules=rules)
    if claim.kind == "zero_shot" and "zero_shot" in rules.step0_claims and paper_threshold is not None \
            and _step0_meets(summary, claim, None, rules):
        return (stat, ours, theirs, "not measurable",
                f"the baseline meets the paper's threshold {paper_threshold:g} at step 0 in every seed, so it needs "
                f"no training to reach it; LASER against the baseline: {verdict}: {reason}")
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
