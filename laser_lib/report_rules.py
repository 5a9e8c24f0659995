"""The rules a study's report decides its claims by, one object per study (no laser_lib import).

``analysis.summarise`` computes the statistics the rules name (how a run reaches a threshold, its
return at a budget, which estimate and interval a side gets); ``report.judge`` turns two sides'
statistics into a verdict by them. Two instances, each fixed before the first run it judges:

- ``LITERAL``: the first study's (``results/literal/``, the suite read literally), as its report
  was built; its numbers do not change. The rules it gained after results existed are in
  ``added_later`` and printed in its report.
- ``STUDY``: the second study's (``results/``, issue 42, "The report's rules"): the paper's
  thresholds decide, reaching a threshold means keeping it, a run's return at a budget is the mean
  of its last evaluations, and what a side's statistic is depends on its number of seeds.

``rules_for(results, profile)`` picks one: ``LITERAL`` for a root named ``literal`` (``make figures
FIGURES_FROM=results/literal``, whose profile is then ``literal``) or the profile ``literal``, else
``STUDY``.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

LITERAL_ADDED_LATER = (
    "after the first quick run (2026-12-12): a steps-to-threshold claim whose baseline meets the "
    "threshold at step 0 in every seed is *not measurable at this budget* (it read *not reproduced* "
    "before): an untrained policy already reaches the threshold, so no speed-up can show.",
    "when the study moved to the paper's own tasks (2026-12-13), before any run on them: the zero-shot "
    "claims need LASER's IQM to reach the paper's absolute threshold (100), the number the claim names; "
    "on robosuite 1.5's stock tasks, which lack the paper's reward scale, half the expert's final "
    "return stood in for it.",
    "when the first study runs finished (2026-12-13), before any study verdict was committed: a claim "
    "needs {min_seeds} finished seeds a side for a verdict, else it reads *not measured (too few seeds)*: "
    "the first rebuild read *reproduced* for Exp3 Wipe from one run a side, whose 95% CIs are single "
    "points. A 'final' claim compares both sides at the largest budget both trained to (it took the "
    "experiment's longest before, which set a shorter run's end against a longer run's).",
    "when the yardsticks of the paper's tasks were measured (2026-12-13), before any offline or transfer "
    "run on them: a zero-shot claim on a task where zero actions already reach the paper's threshold "
    "(`tools/task_scale.py`: Door and Door damped score 250 against 100) is *not measurable on this task*; "
    "its reason still gives LASER's zero-shot return against the baseline's.",
)


@dataclass(frozen=True)
class ReportRules:
    """How curves become statistics and statistics verdicts, for one study.

    - ``steps_threshold``: the threshold whose env steps decide a steps-to-threshold claim, ``"relative"``
      (``EXPERT_FRACTION`` x the expert's final return) or ``"paper"`` (Door 100, Wipe 300); the other is
      reported beside it. A zero-shot claim always needs LASER's estimate at the paper's threshold.
    - ``sustain``: a run reaches a threshold at the first evaluation from which ``sustain`` evaluations
      in a row are at or above it (1: the first evaluation at or above it). A run whose last evaluations
      are above it but fewer than ``sustain`` has not reached it.
    - ``window``: a run's return at a budget is the mean of its last ``window`` evaluations at or before
      the budget (1: the last one); a run that stopped before the budget has none there.
    - ``ci_seeds``: a side with at least this many seeds gets the IQM and its 95% stratified-bootstrap
      CI (rliable, fixed random state); a side with fewer gets the mean and the seeds' range, named so.
      A verdict needs the intervals apart: CIs where both sides have ``ci_seeds``, else the ranges
      (every seed of one side beats every seed of the other); else it is at most *direction only*.
    - ``min_seeds``: the finished seeds a side needs for any verdict.
    - ``zero_actions_rule``: a zero-shot claim on a task where zero actions reach the paper's threshold
      is *not measurable on this task*.
    - ``step0_claims``: the claim kinds that are *not measurable* when the baseline meets the deciding
      threshold at step 0 in every seed.
    - ``planned``: whether the report lists the profile's runs not finished yet (``runs_not_done``); the
      literal reading is complete and not planned again (its task names now mean other tasks).
    - ``named_intervals``: the summary tables name each row's estimate and interval (``estimate``,
      ``point``, ``interval``, ``low``, ``high``, with the seeds' ``mean``, ``min``, ``max``) and count the
      seeds at or above each threshold at step 0 (``step0[<threshold>]`` rows); False: the first study's
      columns (``iqm``, ``ci_low``, ``ci_high``), kept so that its committed tables rebuild equal.
    - ``added_later``: rules added after results existed (each printed in the report).
    """

    name: str
    steps_threshold: str
    sustain: int
    window: int
    ci_seeds: int
    min_seeds: int
    zero_actions_rule: bool
    step0_claims: tuple[str, ...]
    planned: bool
    named_intervals: bool
    added_later: tuple[str, ...] = ()

    @property
    def steps_statistic(self) -> str:
        """The summary statistic a steps-to-threshold claim is decided on."""
        return "steps_to[0.5x_expert]" if self.steps_threshold == "relative" else "steps_to[paper]"

    @property
    def beside_statistic(self) -> str:
        """The other threshold's steps statistic, reported beside the deciding one."""
        return "steps_to[paper]" if self.steps_threshold == "relative" else "steps_to[0.5x_expert]"

    def interval(self, seeds: int) -> tuple[str, str]:
        """(estimate, interval) that a side with ``seeds`` seeds is stated with."""
        return ("IQM", "95% CI") if seeds >= self.ci_seeds else ("mean", "range")

    def rules_added_later(self) -> list[str]:
        return [rule.format(min_seeds=self.min_seeds) for rule in self.added_later]


LITERAL = ReportRules(name="literal", steps_threshold="relative", sustain=1, window=1, ci_seeds=2, min_seeds=2,
                      zero_actions_rule=True, step0_claims=("steps",), planned=False,
                      named_intervals=False, added_later=LITERAL_ADDED_LATER)
STUDY = ReportRules(name="study", steps_threshold="paper", sustain=3, window=3, ci_seeds=5, min_seeds=3,
                    zero_actions_rule=False, step0_claims=("zero_shot", "steps"), planned=True,
                    named_intervals=True)


def rules_for(results: str | Path, profile: str | None = None) -> ReportRules:
    """``LITERAL`` for a root named ``literal`` (whatever the profile: its runs were judged so) or the
    profile ``literal``; else ``STUDY``."""
    return LITERAL if Path(results).name == "literal" or profile == "literal" else STUDY
