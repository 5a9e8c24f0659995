"""The second study's report rules (issue 42, ``report_rules.STUDY``) on small synthetic curve frames,
beside the first study's (``LITERAL``), which must keep giving the numbers its report was built with."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from laser_lib import analysis, report
from laser_lib.report_rules import LITERAL, STUDY, rules_for


def curves(runs: dict[str, list[float]], task: str = "wipe", every: int = 100) -> pd.DataFrame:
    """One curve per run id ('<variant>-s<seed>'), an evaluation every ``every`` env steps from 0."""
    rows = []
    for run_id, returns in runs.items():
        variant, seed = run_id.rsplit("-s", 1)
        rows += [{"run_id": run_id, "task": task, "variant": variant, "seed": int(seed), "env_steps": i * every,
                  "return_mean": r} for i, r in enumerate(returns)]
    return pd.DataFrame(rows)


def stat(summary: pd.DataFrame, variant: str, statistic: str) -> pd.Series:
    return summary.set_index(["variant", "statistic"]).loc[(variant, statistic)]


def test_the_rules_are_picked_by_profile_then_root():
    assert rules_for("results/literal", "literal") is LITERAL and rules_for("anywhere", "literal") is LITERAL
    assert rules_for("results", "study") is STUDY and rules_for("results/quick", "quick") is STUDY
    assert rules_for("/tmp/x/literal") is LITERAL and rules_for("/tmp/x/results") is STUDY
    assert rules_for("results/literal", "study") is LITERAL  # the literal root is never judged otherwise
    assert (STUDY.steps_statistic, LITERAL.steps_statistic) == ("steps_to[paper]", report.THRESHOLD)


def test_reaching_a_threshold_means_keeping_it_for_three_evaluations():
    """A run that touches the threshold once and drops has not reached it (the first study's rule says
    it has); one that keeps it reaches it where it began to; two evaluations above it at the end do not."""
    runs = {"touch-s0": [0, 10, 2, 3, 2, 1],       # at 100 once, then below
            "keep-s0": [0, 10, 2, 10, 11, 12],     # kept from 300
            "late-s0": [0, 1, 2, 3, 10, 10],       # two above at the end: not three
            "start-s0": [10, 10, 10, 1, 1, 1]}     # kept from step 0
    thresholds = {"paper": {"wipe": 10.0}}
    study = analysis.summarise(curves(runs), thresholds=thresholds, reps=100, rules=STUDY)
    literal = analysis.summarise(curves(runs), thresholds=thresholds, reps=100, rules=LITERAL)
    steps = {v: (stat(study, v, "steps_to[paper]")["point"], stat(study, v, "steps_to[paper]")["reached"])
             for v in ("touch", "keep", "late", "start")}
    assert steps == {"touch": (500, 0), "keep": (300, 1), "late": (500, 0), "start": (0, 1)}
    assert stat(literal, "touch", "steps_to[paper]")["iqm"] == 100  # the first study's: the first touch
    assert stat(literal, "late", "steps_to[paper]")["reached"] == 1


def test_a_runs_return_at_a_budget_is_the_mean_of_its_last_three_evaluations():
    frame = curves({"a-s0": [0, 3, 6, 9, 30, 100]})  # evaluations at 0, 100, ..., 500
    study = analysis.summarise(frame, budgets=[400, 450, 500, 600], reps=100, rules=STUDY)
    assert stat(study, "a", "return@400")["point"] == pytest.approx((6 + 9 + 30) / 3)
    assert stat(study, "a", "return@450")["point"] == pytest.approx((6 + 9 + 30) / 3)  # the last 3 up to 450
    assert stat(study, "a", "return@500")["point"] == pytest.approx((9 + 30 + 100) / 3)
    assert "return@600" not in set(study["statistic"])  # the run stopped before 600
    assert stat(study, "a", "zero_shot")["point"] == 0  # step 0 alone
    literal = analysis.summarise(frame, budgets=[400], reps=100, rules=LITERAL)
    assert stat(literal, "a", "return@400")["iqm"] == 30  # the first study's: the last evaluation


def test_three_seeds_get_the_mean_and_range_five_the_iqm_and_its_ci():
    three = {f"x-s{s}": [v] for s, v in enumerate([1.0, 2.0, 9.0])}
    five = {f"x-s{s}": [v] for s, v in enumerate([1.0, 2.0, 3.0, 4.0, 50.0])}
    row3 = stat(analysis.summarise(curves(three), reps=200, rules=STUDY), "x", "zero_shot")
    assert (row3["estimate"], row3["interval"]) == ("mean", "range")
    assert (row3["point"], row3["low"], row3["high"]) == (4.0, 1.0, 9.0)
    row5 = stat(analysis.summarise(curves(five), reps=200, rules=STUDY), "x", "zero_shot")
    assert (row5["estimate"], row5["interval"]) == ("IQM", "95% CI")
    assert (row5["point"], row5["low"], row5["high"]) == analysis.iqm_ci([1.0, 2.0, 3.0, 4.0, 50.0], reps=200)
    assert row5["point"] != row5["mean"] == 12.0  # the IQM trims the outlier, the mean does not
    assert "mean [range] of 3 seeds" in report._fmt(row3) and "95% CI" not in report._fmt(row3)
    # the first study's tables stay as they were: IQM and CI columns, whatever the seeds
    assert list(analysis.summarise(curves(three), reps=200).columns) == analysis.SUMMARY_COLUMNS


def _final(laser: list[float], base: list[float]) -> pd.DataFrame:
    runs = {**{f"online-s{s}": [0.0, v] for s, v in enumerate(laser)},
            **{f"original-s{s}": [0.0, v] for s, v in enumerate(base)}}
    return analysis.summarise(curves(runs), budgets=[100], reps=500, rules=STUDY)


def test_with_three_seeds_a_verdict_needs_every_seed_of_one_side_to_beat_every_seed_of_the_other():
    claim = next(c for c in report.CLAIMS if c.name == "Exp3 online Wipe")
    apart = report.judge(claim, _final([10, 11, 12], [7, 8, 9]), None, rules=STUDY)
    assert apart[3] == "reproduced" and "every seed of LASER beats every seed of the baseline" in apart[4]
    # the means as far apart, but one seed of the baseline beats one of LASER's: direction only
    overlap = report.judge(claim, _final([8.5, 11, 13.5], [7, 8, 9]), None, rules=STUDY)
    assert overlap[3] == "reproduced in direction only" and "ranges overlap" in overlap[4]
    assert "95% CI" not in overlap[1] + overlap[2] + overlap[4]
    assert report.judge(claim, _final([7, 8, 9], [10, 11, 12]), None, rules=STUDY)[3] == "not reproduced"
    # the first study's rule on the same curves: its 95% CI over 3 seeds is their range, the same verdicts
    literal = analysis.summarise(curves({**{f"online-s{s}": [0.0, v] for s, v in enumerate([8.5, 11, 13.5])},
                                         **{f"original-s{s}": [0.0, v] for s, v in enumerate([7, 8, 9])}}),
                                 budgets=[100], reps=500)
    assert report.judge(claim, literal, None)[3] == "reproduced in direction only"


def test_with_five_seeds_a_verdict_needs_the_cis_apart():
    claim = next(c for c in report.CLAIMS if c.name == "Exp3 online Wipe")
    apart = report.judge(claim, _final([20, 21, 22, 23, 24], [1, 2, 3, 4, 5]), None, rules=STUDY)
    assert apart[3] == "reproduced" and "LASER's 95% CI lies above" in apart[4]
    # LASER's IQM far higher, but two of its seeds below the baseline's: the CIs overlap
    mixed = report.judge(claim, _final([1, 2, 30, 31, 32], [3, 4, 5, 6, 7]), None, rules=STUDY)
    assert mixed[3] == "reproduced in direction only" and "CIs overlap" in mixed[4]
    # 5 against 3 seeds: the 3-seed side has no CI, so the seeds' ranges decide
    uneven = report.judge(claim, _final([20, 21, 22, 23, 24], [1, 2, 3]), None, rules=STUDY)
    assert uneven[3] == "reproduced" and "every seed of LASER" in uneven[4]


def test_a_claim_whose_baseline_meets_the_threshold_at_step_0_in_every_seed_is_not_measurable():
    """Even where the baseline does not keep it (so it has not reached it by the sustained rule), a
    step-0 value at the threshold in every seed leaves nothing for LASER to speed up."""
    steps_claim = next(c for c in report.CLAIMS if c.name == "Exp1 Wipe")
    runs = {**{f"CDVAE-s{s}": [400, 400, 400, 400] for s in range(3)},
            **{f"original-s{s}": [300 + s, 10, 10, 350, 350, 350] for s in range(3)}}
    summary = analysis.summarise(curves(runs), budgets=[300], thresholds={"paper": {"wipe": 300.0}}, reps=100,
                                 rules=STUDY)
    assert stat(summary, "original", "steps_to[paper]")["point"] == 300  # kept from 300, not from 0
    stat_, _, _, verdict, reason = report.judge(steps_claim, summary, 300.0, rules=STUDY)
    assert (stat_, verdict) == ("steps_to[paper]", "not measurable at this budget") and "step 0" in reason
    # one seed below at step 0: measurable, and the step-0 values are reported as zero-shot, not as reaching
    runs["original-s0"] = [299, 10, 10, 350, 350, 350]
    summary = analysis.summarise(curves(runs), budgets=[300], thresholds={"paper": {"wipe": 300.0}}, reps=100,
                                 rules=STUDY)
    _, _, _, verdict, reason = report.judge(steps_claim, summary, 300.0, rules=STUDY)
    assert verdict == "reproduced" and "the baseline 2/3 seeds at or above the threshold at step 0" in reason

    zero_claim = next(c for c in report.CLAIMS if c.name == "Exp1 Door")
    door = {**{f"CDVAE-s{s}": [150 + s, 150] for s in range(3)}, **{f"original-s{s}": [100 + s, 0] for s in range(3)}}
    summary = analysis.summarise(curves(door, task="door"), thresholds={"paper": {"door": 100.0}}, reps=100,
                                 rules=STUDY)
    assert report.judge(zero_claim, summary, 100.0, rules=STUDY)[3] == "not measurable"
    door["original-s1"] = [99, 0]
    summary = analysis.summarise(curves(door, task="door"), thresholds={"paper": {"door": 100.0}}, reps=100,
                                 rules=STUDY)
    assert report.judge(zero_claim, summary, 100.0, rules=STUDY)[3] == "reproduced"  # 150-152 vs 99-102


def test_the_zero_actions_rule_is_the_first_studys_only():
    claim = next(c for c in report.CLAIMS if c.name == "Exp1 Door")
    door = {**{f"CDVAE-s{s}": [150 + s] for s in range(3)}, **{f"original-s{s}": [10 + s] for s in range(3)}}
    study = analysis.summarise(curves(door, task="door"), thresholds={"paper": {"door": 100.0}}, reps=100,
                               rules=STUDY)
    assert report.judge(claim, study, 100.0, zero_return=250.0, rules=STUDY)[3] == "reproduced"
    literal = analysis.summarise(curves(door, task="door"), thresholds={"paper": {"door": 100.0}}, reps=100)
    assert report.judge(claim, literal, 100.0, zero_return=250.0)[3] == "not measurable on this task"


def test_a_verdict_needs_three_seeds_a_side_in_the_second_study():
    claim = next(c for c in report.CLAIMS if c.name == "Exp3 online Wipe")
    verdict = report.judge(claim, _final([20, 21], [1, 2, 3]), None, rules=STUDY)[3]
    assert verdict == "not measured (too few seeds)"
    assert np.isfinite(_final([20, 21], [1, 2, 3])["point"]).all()


def test_a_second_study_report_names_its_intervals_and_thresholds(tmp_path):
    """build_study on a small root by the second study's rules: the verdict table a line a claim, notes
    under it, no '95% CI' over 3 seeds, the paper's threshold deciding and the relative one beside."""
    results = tmp_path / "results"
    for seed in range(3):
        for exp, variant, name, returns in (
                ("experts", "original", f"wipe-s{seed}", [24.0, 100.0 + seed, 310.0, 320.0, 330.0, 330.0]),
                ("offline", "CDVAE", f"wipe-CDVAE-s{seed}", [24.0, 305.0, 310.0, 320.0, 330.0, 330.0])):
            run = results / exp / name
            run.mkdir(parents=True)
            pd.DataFrame({"run_id": name, "task": "wipe", "action_space": variant, "variant": variant, "seed": seed,
                          "env_steps": [0, 100, 200, 300, 400, 500], "return_mean": returns, "success_rate": 0.0,
                          "episodes": 1}).to_csv(run / "curve.csv", index=False)
    analysis.build_study(results, reps=100)
    text = (results / "REPORT.md").read_text()
    row = next(line for line in text.splitlines() if line.startswith("| Exp1 Wipe |"))
    assert row.endswith("| 500 | reproduced (2) |") and "env steps to 300: 0.1k vs 0.2k" in row
    note = next(line for line in text.splitlines() if line.startswith("2. **Exp1 Wipe**"))
    assert "(`steps_to[paper]`)" in note and "mean [range] of 3 seeds" in note and "95% CI" not in note
    assert "every seed of LASER beats every seed of the baseline" in note
    assert "Against the relative threshold (half the expert's return): steps to 165" in note
    assert "3/3 seeds at or above the threshold at step 0" not in note and "LASER 0/3 and the baseline 0/3" in note
    summary = pd.read_csv(results / "offline/summary.csv")
    assert {"estimate", "interval", "point"} <= set(summary.columns) and "iqm" not in summary.columns


def test_the_osc_door_note_names_each_studys_torque_scale():
    from laser_lib.envs import DOOR_TORQUE_LIMIT

    claim = next(c for c in report.CLAIMS if c.name == "LASER vs OSC, Door")
    assert "+-1 Nm" in claim.context_for(LITERAL.name)  # the suite read literally
    study = claim.context_for(STUDY.name)
    assert f"+-{DOOR_TORQUE_LIMIT:g} Nm" in study and "+-1 Nm" not in study  # the calibrated Door
    other = next(c for c in report.CLAIMS if c.name == "Exp1 Door")
    assert other.context_for(STUDY.name) == other.context  # no study note: the claim's own


def test_the_wipe_claims_say_how_many_markers_the_experts_wipe(tmp_path):
    """The second study's Wipe notes carry the most markers a Wipe expert wiped in its fresh
    evaluation (experts/choice.csv), read from the file: none before a choice records them, and the
    Door notes never."""
    results = tmp_path / "results"
    (results / "experts").mkdir(parents=True)
    assert report.wipe_markers_note(results) == ""  # no choice yet
    pd.DataFrame({"task": ["door", "wipe", "wipe"], "seed": [0, 0, 1], "fresh_return_mean": [3000.0, 351.6, 323.3],
                  "fresh_return_std": 1.0, "fresh_episodes": 20, "fresh_success_rate": 0.0,
                  "fresh_progress_final": [0.8, 0.0, 1.0], "fresh_progress_max": [0.9, 0.0, 1.5],
                  "progress_unit": ["hinge angle (rad)", "markers wiped", "markers wiped"],
                  "expert": [True, True, False], "seeds_pending": ""}
                 ).to_csv(results / "experts" / "choice.csv", index=False)
    note = report.wipe_markers_note(results)
    assert "the 2 Wipe experts wipe at most 1.5 markers an episode" in note and "up to 352" in note
    assert "measures pressing" not in note  # experts that wipe: the count, not the reading
    no_marker = pd.read_csv(results / "experts" / "choice.csv").assign(fresh_progress_max=0.0)
    no_marker.to_csv(results / "experts" / "choice.csv", index=False)
    assert "the 2 Wipe experts wipe no marker in" in report.wipe_markers_note(results)
    assert "measures pressing, not wiping" in report.wipe_markers_note(results)
    no_marker.assign(fresh_progress_max=[0.9, 0.0, 1.5]).to_csv(results / "experts" / "choice.csv", index=False)
    for seed in range(3):  # a second-study root with Exp1 Wipe's two sides, as the test above
        for exp, variant, name in (("experts", "original", f"wipe-s{seed}"), ("offline", "CDVAE", f"wipe-CDVAE-s{seed}")):
            run = results / exp / name
            run.mkdir(parents=True)
            pd.DataFrame({"run_id": name, "task": "wipe", "action_space": variant, "variant": variant, "seed": seed,
                          "env_steps": [0, 100, 200, 300], "return_mean": [97.0, 150.0, 310.0, 320.0],
                          "success_rate": 0.0, "episodes": 1}).to_csv(run / "curve.csv", index=False)
    analysis.build_study(results, reps=100)
    lines = (results / "REPORT.md").read_text().splitlines()
    wipe = next(line for line in lines if line.startswith("2. **Exp1 Wipe**"))
    door = next(line for line in lines if line.startswith("1. **Exp1 Door**"))
    assert note in wipe and note not in door
    assert note not in "".join(report.verdict_lines(results, LITERAL, {}, {}))  # the first study's: none
    assert "Markers wiped at the last evaluation" not in wipe  # no curve logs progress_max

    # the LASER runs' curves log the markers (progress_max, since 2026-12-24), the experts' do not
    for seed, wiped in enumerate((0.0, 2.0, 1.0)):
        path = results / "offline" / f"wipe-CDVAE-s{seed}" / "curve.csv"
        pd.read_csv(path).assign(progress_max=[0.0, 0.0, 5.0, wiped]).to_csv(path, index=False)
    from laser_lib.verdicts import CLAIMS

    exp1_wipe = next(c for c in CLAIMS if c.name == "Exp1 Wipe")
    assert report.claim_markers_note(results, exp1_wipe) == (
        "Markers wiped at the last evaluation (`progress_max`, mean [range] over runs): LASER (CDVAE) 1 [0, 2] over "
        "3 runs; baseline (original) not logged (curves written before the column).")  # the last row's, not the peak 5
    lines = "\n".join(report.verdict_lines(results, STUDY, {}, {}))
    assert report.claim_markers_note(results, exp1_wipe) in lines
