"""Pure maths of the aggregation and the report's verdict rules, on small synthetic tables."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from laser_lib import analysis, report, report_tables
from laser_lib.curves import load_curves, read_curve
from laser_lib.runrecord import finished_run
from laser_lib.stats import iqm, iqm_ci


def synthetic_curves() -> pd.DataFrame:
    """Two variants x 4 seeds on one task: 'fast' reaches 10 at step 200, 'slow' never does."""
    rows = []
    for variant, slope in (("fast", 0.05), ("slow", 0.01)):
        for seed in range(4):
            for steps in (0, 100, 200, 300):
                rows.append({"run_id": f"{variant}-s{seed}", "task": "door", "variant": variant, "seed": seed,
                             "env_steps": steps, "return_mean": slope * steps + 0.1 * seed})
    return pd.DataFrame(rows)


def test_iqm_ci_is_the_interquartile_mean_with_a_fixed_random_state():
    values = [1.0, 2.0, 3.0, 4.0, 100.0, -50.0, 2.5, 3.5]
    iqm, lo, hi = iqm_ci(values, reps=300)
    x = np.sort(values)
    assert iqm == pytest.approx(x[2:6].mean())  # the middle half of 8 values
    assert lo <= iqm <= hi
    assert iqm_ci(values, reps=300) == (iqm, lo, hi)  # same table twice
    assert np.isnan(iqm_ci([])[0])


def test_fast_iqm_is_rliables_bit_for_bit():
    """stats.iqm replaces rliable's aggregate_iqm inside the bootstrap (speed); the tables must not
    move: on resamples of every size the study uses, with ties and a (runs x 1) shape as the
    bootstrap passes them, the two are equal exactly, and so is a whole interval."""
    from rliable import metrics

    rng = np.random.default_rng(0)
    for n in range(1, 13):
        for _ in range(300):
            x = rng.normal(size=(n, 1)) * 10.0 ** rng.integers(-3, 4)
            if n > 2:  # bootstrap resamples repeat seeds
                x[rng.integers(n)] = x[rng.integers(n)]
            assert iqm(x) == metrics.aggregate_iqm(x), x
    values = rng.normal(size=5) * 1000
    assert iqm_ci(values, reps=300) == iqm_ci(values, reps=300, aggregate=metrics.aggregate_iqm)


def test_summary_returns_at_budgets_and_censored_steps_to_threshold():
    summary = analysis.summarise(synthetic_curves(), budgets=[150, 300], thresholds={"ten": {"door": 10.0}}, reps=200)
    get = summary.set_index(["variant", "statistic"])
    assert get.loc[("fast", "return@150"), "iqm"] == pytest.approx(0.05 * 100 + 0.15)  # last eval <= 150 is 100
    assert get.loc[("fast", "zero_shot"), "iqm"] == pytest.approx(0.15)
    assert get.loc[("fast", "steps_to[ten]"), "iqm"] == 200 and get.loc[("fast", "steps_to[ten]"), "reached"] == 4
    # 'slow' never reaches 10: censored at its last evaluated step, and reached says so.
    assert get.loc[("slow", "steps_to[ten]"), "iqm"] == 300 and get.loc[("slow", "steps_to[ten]"), "reached"] == 0


def row(iqm, lo, hi, reached=None, seeds=3):
    return pd.Series({"iqm": iqm, "ci_low": lo, "ci_high": hi, "reached": reached, "seeds": seeds})


def test_compare_needs_disjoint_cis_for_reproduced():
    assert report.compare(row(10, 8, 12), row(5, 3, 7), higher_is_better=True) == "reproduced"
    assert report.compare(row(10, 6, 12), row(5, 3, 7), higher_is_better=True) == "reproduced in direction only"
    assert report.compare(row(4, 2, 6), row(5, 3, 7), higher_is_better=True) == "not reproduced"
    assert report.compare(row(100, 90, 110), row(300, 250, 350), higher_is_better=False) == "reproduced"


def test_steps_claim_is_not_measurable_when_neither_side_reached():
    summary = pd.DataFrame([
        {"task": "wipe", "variant": v, "statistic": report.THRESHOLD, "iqm": 10_000, "ci_low": 10_000,
         "ci_high": 10_000, "seeds": 2, "reached": 0, "values": ""} for v in ("CDVAE", "original")])
    claim = next(c for c in report.CLAIMS if c.name == "Exp1 Wipe")
    assert report.judge(claim, summary, None)[3].startswith("not measurable at this budget")


def test_steps_claim_is_not_measurable_when_the_baseline_meets_the_threshold_at_step_0():
    summary = pd.DataFrame([
        {"task": "wipe", "variant": "CDVAE", "statistic": report.THRESHOLD, "iqm": 5000, "ci_low": 0,
         "ci_high": 10_000, "seeds": 2, "reached": 1, "values": ""},
        {"task": "wipe", "variant": "original", "statistic": report.THRESHOLD, "iqm": 0, "ci_low": 0,
         "ci_high": 0, "seeds": 2, "reached": 2, "values": ""}])
    claim = next(c for c in report.CLAIMS if c.name == "Exp1 Wipe")
    stat, _, _, verdict, reason = report.judge(claim, summary, None)
    assert (stat, verdict) == (report.THRESHOLD, "not measurable at this budget") and "step 0" in reason
    summary.loc[1, ["iqm", "ci_high"]] = [20_000, 30_000]  # the baseline needs training: measurable again
    assert report.judge(claim, summary, None)[3] == "reproduced in direction only"  # 5k vs 20k steps, CIs overlap


def test_a_steps_claim_gives_both_sides_return_at_the_budget_beside_its_verdict():
    """Reaching the threshold first does not say where a run ends: the reason adds both sides' return at
    the largest budget both trained to, and the verdict stays the steps rule's."""
    rows = [("CDVAE", report.THRESHOLD, 0, 0, 0, 3), ("original", report.THRESHOLD, 100_000, 50_000, 150_000, 3),
            ("CDVAE", "return@700000", 51.2, 38.9, 67.2, None), ("original", "return@700000", 63.8, 58.2, 71.0, None),
            ("original", "return@900000", 80.0, 70.0, 90.0, None)]  # longer than LASER's runs: not compared
    summary = pd.DataFrame([{"task": "wipe", "variant": v, "statistic": st, "iqm": i, "ci_low": lo, "ci_high": hi,
                             "seeds": 3, "reached": r, "values": ""} for v, st, i, lo, hi, r in rows])
    claim = next(c for c in report.CLAIMS if c.name == "Exp1 Wipe")
    _, _, _, verdict, reason = report.judge(claim, summary, None)
    assert verdict == "reproduced"  # [0, 0] vs [50k, 150k]: the steps rule alone
    assert "the return at 700,000 env steps: LASER 51.2 [38.9, 67.2] (3 seeds) vs baseline 63.8 [58.2, 71] " \
           "(3 seeds), LASER's IQM lower" in reason
    summary.loc[2, "iqm"] = 65.0
    assert "LASER's IQM higher" in report.judge(claim, summary, None)[4]
    without = summary[~summary["statistic"].str.startswith("return@")]
    assert "the return at" not in report.judge(claim, without, None)[4]  # no such rows: nothing added


def test_zero_shot_below_the_threshold_is_direction_only():
    summary = pd.DataFrame([
        {"task": "door", "variant": "CDVAE", "statistic": "zero_shot", "iqm": 5.0, "ci_low": 4.0, "ci_high": 6.0,
         "seeds": 2, "reached": None, "values": ""},
        {"task": "door", "variant": "original", "statistic": "zero_shot", "iqm": 1.0, "ci_low": 0.5, "ci_high": 1.5,
         "seeds": 2, "reached": None, "values": ""}])
    claim = next(c for c in report.CLAIMS if c.name == "Exp1 Door")
    assert report.judge(claim, summary, paper_threshold=50.0)[3] == "reproduced in direction only"
    assert report.judge(claim, summary, paper_threshold=3.0)[3] == "reproduced"
    # where doing nothing reaches the threshold, the claim is not measurable; the reason keeps the comparison
    _, _, _, verdict, reason = report.judge(claim, summary, paper_threshold=3.0, zero_return=4.0)
    assert verdict == "not measurable on this task" and "zero actions score 4" in reason and "reproduced: " in reason
    assert report.judge(claim, summary, paper_threshold=3.0, zero_return=2.0)[3] == "reproduced"


def test_exp4_verdicts():
    assert report.latent_dims_verdict(2) == "reproduced"
    assert report.latent_dims_verdict(3) == "reproduced in direction only"
    assert report.latent_dims_verdict(4) == "not reproduced"
    assert report.plane_verdict((0.95, 0.93, 0.97), (0.6, 0.5, 0.7)) == "reproduced"
    assert report.plane_verdict((0.8, 0.75, 0.85), (0.6, 0.5, 0.7)) == "reproduced in direction only"
    assert report.plane_verdict((0.5, 0.4, 0.6), (0.6, 0.5, 0.7)) == "not reproduced"


TABLES = ["offline/summary.csv", "transfer/summary.csv", "online/summary.csv", "experts/summary.csv",
          "beta_kl/summary.csv", "offline/curves.parquet", "transfer/curves.parquet", "online/curves.parquet",
          "REPORT.md"]
# the second study's build adds issue 41's tables (laser_lib.head_start, laser_lib.laser_space)
STUDY_TABLES = [*TABLES, "head_start.csv", "laser_space/choice.csv", "laser_space/choice.md", "laser_space/choice.json"]


def copy_committed_run_files(root: str, copy, tables: list[str] = TABLES):
    """HEAD's files under ``root`` written to ``copy`` (paths relative to ``root``), less what the
    aggregation does not read (executed notebooks, policies) and the tables it must rebuild
    (``tables``). The clips are copied: the qualitative run recorded their checksums, and a recorded
    file that is missing damages its record (the policies are not: git keeps most out,
    runrecord.NOT_IN_GIT)."""
    from pathlib import Path

    from conftest import export_committed

    def wanted(name: str) -> bool:
        return not name.endswith((".ipynb", ".zip")) and str(Path(name).relative_to(root)) not in tables

    export_committed([root], copy, root=root, keep=wanted)
    return copy


def committed_tables(root: str, tables: list[str], dest):
    """HEAD's versions of ``tables`` (paths relative to ``root``) written below ``dest``."""
    from conftest import export_committed

    export_committed([f"{root}/{t}" for t in tables], dest, root=root)
    return dest


def assert_same_table(rebuilt, committed) -> None:
    """A rebuilt table equals its committed namesake exactly (csv, parquet, or text)."""
    if rebuilt.suffix == ".csv":
        pd.testing.assert_frame_equal(pd.read_csv(rebuilt), pd.read_csv(committed), check_exact=True)
    elif rebuilt.suffix == ".parquet":
        pd.testing.assert_frame_equal(pd.read_parquet(rebuilt), pd.read_parquet(committed), check_exact=True)
    else:
        assert rebuilt.read_text() == committed.read_text(), f"{rebuilt.name} differs"


def test_make_figures_rebuilds_the_committed_tables_from_the_committed_results(tmp_path):
    """What `make figures FIGURES_FROM=results/literal` does on a fresh clone: from the committed run
    files of the first study alone (no notebook, no model), build_study regenerates tables and report
    equal to the committed ones, by the literal reading's rules (profile `literal`)."""
    from conftest import committed_names

    tracked = committed_names("results/literal")
    if "results/literal/REPORT.md" not in tracked:
        pytest.skip("no committed first study")
    copy = copy_committed_run_files("results/literal", tmp_path / "literal")
    analysis.build_study(copy, profile="literal")  # as make figures FIGURES_FROM=results/literal builds it
    kept = committed_tables("results/literal", TABLES, tmp_path / "committed")
    for table in TABLES:
        committed, rebuilt = kept / table, copy / table
        assert rebuilt.is_file() and f"results/literal/{table}" in tracked, f"{table}: rebuilt or committed only"
        assert_same_table(rebuilt, committed)


def test_make_figures_rebuilds_the_second_studys_committed_tables_from_its_committed_results(tmp_path):
    """Issue 42: what `make figures` (tools/campaign.sh report) does on a fresh clone: from the
    committed run files under results/ alone (the first study's under results/literal/ beside them,
    for the both-readings table), build_study by the second study's rules (profile `study`)
    regenerates tables and report equal to the committed ones. It fails while runs are committed
    and the report not yet rebuilt with them: `tools/campaign.sh commit` rebuilds it."""
    from conftest import committed_names

    tracked = committed_names("results")
    committed = [t for t in STUDY_TABLES if f"results/{t}" in tracked]
    if "REPORT.md" not in committed:
        pytest.skip("no committed second-study report")
    copy = copy_committed_run_files("results", tmp_path / "results", STUDY_TABLES)
    analysis.build_study(copy, profile="study")  # as `make figures` builds results/
    assert [t for t in STUDY_TABLES if (copy / t).is_file()] == committed, "rebuilt or committed only"
    kept = committed_tables("results", committed, tmp_path / "committed")
    for table in committed:
        assert_same_table(copy / table, kept / table)


def test_the_first_study_lives_under_results_literal_alone():
    """Issue 42: the first study is kept whole as the literal reading (results/literal/, with a README
    that records the move); none of its files is left where the second study writes (results/)."""
    import subprocess
    from pathlib import Path

    import yaml

    repo = Path(__file__).resolve().parents[1]
    experiments = {yaml.safe_load(p.read_text())["experiment"] for p in (repo / "params").glob("*.yaml")}
    # HEAD's blob of each committed file (git's, not the work tree's: a running campaign rewrites some)
    listing = subprocess.run(["git", "ls-tree", "-r", "HEAD", "--", "results"], cwd=repo, capture_output=True,
                             text=True, check=True).stdout
    blobs = {}  # path -> blob id (a line: "<mode> <type> <blob>\t<path>")
    for line in listing.splitlines():
        meta, name = line.split("\t", 1)
        blobs[name] = meta.split()[2]
    tracked = sorted(blobs)
    if "results/literal/REPORT.md" not in blobs:
        pytest.skip("no committed first study")
    # a file at results/ that is byte for byte its results/literal/ namesake is a first-study file left
    # behind (the second study's runs have the same paths, but other records and curves). A run's
    # params.json is not evidence: a second-study run planned with the first's arguments writes the
    # same one (transfer/door_damped-original-s0: the same task name and budget; the task's revision
    # and the run's identity differ in its request.json), while its outputs (curve, status) cannot.
    inputs = {"params.json"}
    left = [name for name in tracked if Path(name).parts[1] in experiments | {"figures", "REPORT.md", "05_figures.ipynb"}
            and Path(name).name not in inputs
            and blobs.get("results/literal/" + str(Path(name).relative_to("results"))) == blobs[name]]
    assert left == [], f"first-study files left at results/: {left[:5]}"
    assert len([n for n in tracked if n.startswith("results/literal/") and n.endswith("/status.json")]) == 85
    readme = (repo / "results/literal/README.md").read_text()
    assert "door_literal" in readme and "results/offline/" in readme  # the renaming and the old location


def test_the_literal_report_is_not_planned_and_names_every_dirty_training():
    """The literal reading's report does not plan the params files (their task names now mean the
    calibrated tasks) and lists every run trained on a dirty tree, experts/wipe-s0 included, whose
    provenance.json a re-collection rewrote (results/literal/dirty_training.csv, from git history)."""
    from pathlib import Path

    from laser_lib.report_rules import LITERAL

    literal = Path(__file__).resolve().parents[1] / "results/literal"
    if not (literal / "REPORT.md").is_file():
        pytest.skip("no committed first study")
    dirty = {run: commit for run, commit, _ in report.dirty_runs(literal)}
    assert dirty == {"experts/wipe-s0": "16178b1fb1", "offline/door-CDVAE-s1": "ae95504555",
                     "transfer/door_damped-original-s0": "d0e6854500"}
    lines = report.runs_not_done(literal, "literal", LITERAL)
    assert lines[1] == "## Runs of the literal reading" and "not planned again" in lines[3]
    text = (literal / "REPORT.md").read_text()
    assert "experts/wipe-s0 (commit 16178b1fb1" in text and "not planned again" in text


def _curve(path, task, variant, seed, returns):
    path.mkdir(parents=True)
    pd.DataFrame({"run_id": path.name, "task": task, "action_space": "original" if variant == "original" else "laser",
                  "variant": variant, "seed": seed, "env_steps": [0, 100], "return_mean": returns}).to_csv(
        path / "curve.csv", index=False)


def test_exp1_takes_its_original_space_runs_from_the_experts_where_it_has_none(tmp_path):
    """The study trains its experts as Exp1's original-space runs: offline and online join them as
    variant 'original' for tasks without offline original runs of their own, never twice."""
    _curve(tmp_path / "experts/door-s0", "door", "original", 0, [1.0, 2.0])
    _curve(tmp_path / "experts/wipe-s0", "wipe", "original", 0, [3.0, 4.0])
    _curve(tmp_path / "offline/door-CDVAE-s0", "door", "CDVAE", 0, [5.0, 6.0])
    _curve(tmp_path / "offline/wipe-CDVAE-s0", "wipe", "CDVAE", 0, [5.0, 6.0])
    _curve(tmp_path / "offline/wipe-original-s0", "wipe", "original", 0, [7.0, 8.0])  # its own: kept
    _curve(tmp_path / "online/door-online-s0", "door", "online", 0, [9.0, 9.5])
    offline = analysis.study_curves(tmp_path, "offline")
    originals = offline[offline["variant"] == "original"]
    assert sorted(originals["run_id"].unique()) == ["door-s0", "wipe-original-s0"]
    assert set(offline["experiment"]) == {"offline"}
    online = analysis.study_curves(tmp_path, "online")
    assert sorted(online.loc[online["variant"] == "original", "run_id"].unique()) == ["door-s0"]  # door only


def test_expert_returns_follow_the_recorded_choice_else_seed_zero(tmp_path):
    from laser_lib.analysis import expert_final_returns

    for task, seed, final in (("door", 0, 100.0), ("door", 1, 300.0), ("wipe", 0, 40.0), ("wipe", 1, 60.0)):
        run = tmp_path / "experts" / f"{task}-s{seed}"
        run.mkdir(parents=True)
        pd.DataFrame({"task": task, "seed": seed, "env_steps": [0, 100], "return_mean": [1.0, final]}).to_csv(
            run / "curve.csv", index=False)
    assert expert_final_returns(tmp_path) == {"door": 100.0, "wipe": 40.0}
    pd.DataFrame({"task": ["door", "door"], "seed": [0, 1], "expert": [False, True]}).to_csv(
        tmp_path / "experts" / "choice.csv", index=False)
    assert expert_final_returns(tmp_path) == {"door": 300.0, "wipe": 40.0}  # wipe: no choice yet


def test_curves_of_runs_not_finished_are_left_out(tmp_path):
    import json

    from laser_lib.curves import load_curves

    for name, status in (("door-s0", "done"), ("door-s1", None), ("door-s2", "failed")):
        run = tmp_path / "experts" / name
        _curve(run, "door", "original", int(name[-1]), [1.0, 2.0])
        (run / "request.json").write_text("{}")
        if status:
            (run / "status.json").write_text(json.dumps({"status": status}))
    assert sorted(load_curves(tmp_path, "experts")["run_id"].unique()) == ["door-s0"]


def test_expert_summary_final_best_and_flattened():
    from laser_lib.experts import expert_summary

    curves = pd.DataFrame({"task": "door", "seed": 0, "env_steps": [0, 100, 200, 300, 400],
                           "return_mean": [250.0, 400.0, 300.0, 310.0, 305.0], "success_rate": 0.0})
    row = expert_summary(curves).iloc[0]
    assert (row.final_return, row.best_return, row.best_at, row.env_steps) == (305.0, 400.0, 100, 400)
    assert bool(row.flattened) and row.paper_threshold == 100.0


def test_the_readme_shows_the_committed_reports_tables(monkeypatch):
    """Issue 19: the README's results section shows the report's claim and expert tables as
    committed (tools/readme_results.py copies them), with no number of its own."""
    import sys
    from pathlib import Path

    repo = Path(__file__).resolve().parents[1]
    monkeypatch.setattr(sys, "path", [str(repo / "tools"), *sys.path])
    from readme_results import OPTIONAL, blocks, markers

    readme = (repo / "README.md").read_text()
    for block, text in blocks((repo / "results/literal/REPORT.md").read_text()).items():
        if block in OPTIONAL and markers(block)[0] not in readme:
            continue  # a block the README leaves out
        assert text in readme, f"README's {block} table differs from results/literal/REPORT.md's: run tools/readme_results.py"


def test_yardsticks_say_which_thresholds_a_policy_that_does_nothing_reaches(tmp_path, monkeypatch):
    (tmp_path / "measurements").mkdir()
    pd.DataFrame({"task": ["door", "door", "wipe", "wipe_circles"],
                  "policy": ["zero actions", "uniform random", "zero actions", "zero actions"],
                  "episodes": 20, "return_mean": [250.0, 176.5, 24.3, 21.0]}).to_csv(
        tmp_path / "measurements/yardsticks.csv", index=False)  # a second-study root's (the calibrated tasks')
    lines = report.yardstick_lines(tmp_path, {"door": 100, "wipe": 300, "wipe_circles": 300},
                                   {"door": 300.0, "wipe": 20.0})
    assert lines[0].endswith("door: zero actions 250, uniform random 176.5; wipe: zero actions 24.3; "
                             "wipe_circles: zero actions 21")
    assert lines[1:] == ["  - door: zero actions score 250, at or above the paper's threshold 100: reaching it "
                         "here shows nothing learnt",
                         "  - wipe: zero actions score 24.3, at or above the relative threshold 20: reaching it "
                         "here shows nothing learnt",
                         # a transfer task is held to its base task's relative threshold (wipe's 20)
                         "  - wipe_circles: zero actions score 21, at or above the relative threshold 20: reaching it "
                         "here shows nothing learnt"]
    # a root without measurements of its own (a quick run's) takes the committed study's yardsticks
    quick = tmp_path / "quick"
    assert "`results/measurements/yardsticks.csv`" in report.yardstick_lines(quick, {}, {})[0]
    assert report.zero_action_returns(quick)["door"] == 250.0  # tools/task_scale.py's measurement
    # each reading its own tasks' table: Wipe holding still scores 97.3 at horizon 1000, 24.3 at 250
    assert report.zero_action_returns(quick)["wipe"] == pytest.approx(97.35, abs=0.01)
    literal = report_tables.REPO / "results" / "literal"
    assert report.zero_action_returns(literal)["wipe"] == pytest.approx(24.34, abs=0.01)
    monkeypatch.setattr(report_tables, "REPO", tmp_path / "no-repo")  # where task_scale_path looks
    assert report.yardstick_lines(quick, {}, {}) == []  # no measurements anywhere: no line


def test_a_run_has_no_return_at_a_budget_beyond_its_end_and_claims_compare_where_both_trained():
    """Wipe's CDVAE trains to 700k and OSC to 300k (params/offline.yaml): they compare at 300k, not
    OSC's end against CDVAE's."""
    rows = []
    for variant, end, slope in (("CDVAE", 700, 0.01), ("osc", 300, 0.02)):
        for seed in range(3):
            rows += [{"run_id": f"{variant}-s{seed}", "task": "wipe", "variant": variant, "seed": seed,
                      "env_steps": s, "return_mean": slope * s + seed} for s in range(0, end + 1, 100)]
    curves = pd.DataFrame(rows)
    budgets = analysis.tabulated_budgets(curves)
    assert budgets == [175, 300, 350, 700]  # quarters of the longest run, and where each variant ends
    summary = analysis.summarise(curves, budgets, reps=200)
    get = summary.set_index(["variant", "statistic"])
    assert ("osc", "return@700") not in get.index and ("osc", "return@350") not in get.index
    assert get.loc[("osc", "return@300"), "iqm"] == pytest.approx(0.02 * 300 + 1)
    claim = next(c for c in report.CLAIMS if c.name == "LASER vs OSC, Wipe")
    assert report.claim_budget(claim, summary) == 300
    stat, _, _, verdict, _ = report.judge(claim, summary, None)
    assert (stat, verdict) == ("return@300", "not reproduced")  # CDVAE 3+1 vs OSC 6+1 at 300


def test_a_verdict_needs_two_finished_seeds_a_side():
    summary = pd.DataFrame([
        {"task": "wipe", "variant": v, "statistic": "return@700000", "iqm": r, "ci_low": r, "ci_high": r,
         "seeds": 1, "reached": None, "values": f"{r}"} for v, r in (("online", 82.5), ("original", 71.0))])
    claim = next(c for c in report.CLAIMS if c.name == "Exp3 online Wipe")
    stat, ours, _, verdict, reason = report.judge(claim, summary, 300.0)
    assert (stat, verdict) == ("return@700000", "not measured (too few seeds)")
    assert "(1 seed)" in ours and "1 seed of LASER and 1 seed of the baseline" in reason
    summary["seeds"] = 2
    assert report.judge(claim, summary, 300.0)[3] == "reproduced"  # two a side: the CIs decide
    # where zero actions score more than both sides, the reason says so; the verdict is the CIs' still
    _, _, _, verdict, reason = report.judge(claim, summary, 300.0, zero_return=90.0)
    assert verdict == "reproduced" and "below the return of zero actions (90)" in reason
    assert "zero actions" not in report.judge(claim, summary, 300.0, zero_return=80.0)[4]  # online's 82.5 beats it


def test_the_ablations_table_compares_every_laser_variant_where_all_trained(tmp_path):
    """Door's CDVAE trains to 200k, its ablations to 100k, the original space to 600k
    (params/offline.yaml, experts.yaml): the table sets them all at 100k, the ablations' end."""
    rows = []
    for variant, end in (("CDVAE", 200), ("CDAE", 100), ("AE", 100), ("original", 600)):
        for seed in range(2):
            rows += [{"run_id": f"{variant}-s{seed}", "task": "door", "variant": variant, "seed": seed,
                      "env_steps": s, "return_mean": float(s + seed)} for s in range(0, end + 1, 50)]
    curves = pd.DataFrame(rows)
    (tmp_path / "offline").mkdir()
    analysis.summarise(curves, analysis.tabulated_budgets(curves), reps=200).to_csv(
        tmp_path / "offline/summary.csv", index=False)
    lines = report.ablation_lines(tmp_path)
    assert "door: return at 100 env steps" in lines[5]
    table = [line for line in lines if line.startswith("| ") and not line.startswith("| variant")]
    # in ABLATIONS' order, then the original space; OSC has no runs and no row
    assert [line.split(" | ")[0] for line in table] == ["| CDVAE", "| CDAE", "| AE", "| original"]
    assert all(line.endswith("[100, 101] (2 seeds) |") for line in table)  # seeds 0, 1 at step 100
    assert report.ablation_lines(tmp_path / "none") == []  # no offline runs: no section


def test_curve_captions_give_each_tasks_evaluation_episodes_and_the_seed_count():
    curves = pd.DataFrame({"task": ["door"] * 2 + ["wipe"] * 2, "variant": "CDVAE", "seed": [0, 1, 0, 1],
                           "episodes": [1, 1, 20, 20]})
    caption = analysis.curves_caption(curves, "offline")
    assert "mean return of 1 (door), 20 (wipe) deterministic evaluation episodes; 2 seeds per" in caption
    one_seed = analysis.curves_caption(curves[curves["seed"] == 0], "offline")
    assert "one run per action space" in one_seed
    mixed = analysis.curves_caption(curves.iloc[:3], "offline")  # wipe has one seed, door two
    assert "1-2 seeds per action space" in mixed


@pytest.mark.parametrize("words", [10, 60, 150])
def test_a_caption_of_any_length_sits_under_the_axes_within_the_figure(words):
    import matplotlib

    matplotlib.use("Agg")
    curves = synthetic_curves()
    fig = analysis.plot_curves(curves[curves["task"] == curves["task"].iloc[0]], title="t", reps=50,
                               caption=" ".join(["caption"] * words))
    fig.set_dpi(120)  # the dpi the figures are saved at
    renderer = fig.canvas.get_renderer()
    text = fig.texts[-1].get_window_extent(renderer)
    axes_bottom = min(ax.get_tightbbox(renderer).y0 for ax in fig.axes)  # tick and axis labels included
    assert text.y1 <= axes_bottom, "the caption covers the axes' labels"
    assert text.x0 >= 0 and text.x1 <= fig.get_figwidth() * fig.dpi, "the caption runs off the figure"


def test_an_own_panel_variant_is_drawn_beside_its_task_in_its_own_colour_everywhere():
    import matplotlib

    matplotlib.use("Agg")
    curves = synthetic_curves()
    wipe = curves[curves["variant"] == "slow"].assign(task="wipe")  # a task without the own-panel variant
    fig = analysis.plot_curves(pd.concat([curves, wipe]), title="t", reps=50, own_panel=("fast", "absent"))
    drawn = {ax.get_title(): {line.get_label().split(" (")[0]: line.get_color() for line in ax.get_lines()}
             for ax in fig.axes if ax.axison}
    assert drawn == {"door": {"slow": "C1"}, "door: fast (own scale)": {"fast": "C0"}, "wipe": {"slow": "C1"}}
    assert "fast in a panel of its own" in fig.texts[-1].get_text()
    plain = analysis.plot_curves(curves, title="t", reps=50)  # no own panel: one panel per task, as before
    assert [ax.get_title() for ax in plain.axes] == ["door"] and "own" not in plain.texts[-1].get_text()


def _exp1_curves(ends: dict[str, int], task: str = "door") -> pd.DataFrame:
    """Two seeds of each variant, evaluated every 50 steps up to its end, return = step + seed."""
    return pd.DataFrame([{"task": task, "variant": v, "seed": seed, "env_steps": step, "return_mean": step + seed,
                          "episodes": 1} for v, end in ends.items() for seed in (0, 1) for step in range(0, end + 1, 50)])


def test_exp1s_ablations_get_a_figure_of_their_own_to_the_budget_every_laser_variant_reached():
    door = _exp1_curves({"CDVAE": 200, "CDAE": 100, "AE": 150, "original": 600, "osc": 200})
    wipe = _exp1_curves({"CDVAE": 200, "original": 300}, task="wipe")  # no ablation: the claims' figure alone
    claims, ablations = analysis.split_ablations(pd.concat([door, wipe], ignore_index=True))
    assert claims.groupby("task")["variant"].unique().map(sorted).to_dict() == {
        "door": ["CDVAE", "original", "osc"], "wipe": ["CDVAE", "original"]}
    assert len(claims) == len(door[door["variant"].isin(["CDVAE", "original", "osc"])]) + len(wipe)  # whole curves
    assert set(ablations["task"]) == {"door"}
    # LASER's variants and the original space, each to 100: the last step CDAE (the shortest) reached
    assert ablations.groupby("variant")["env_steps"].max().to_dict() == {"AE": 100, "CDAE": 100, "CDVAE": 100,
                                                                         "original": 100}
    assert analysis.split_ablations(wipe)[1].empty


def test_the_ablation_figure_names_each_variant_in_its_curves_colour_with_its_return_at_the_budget():
    import matplotlib

    matplotlib.use("Agg")
    _, ablations = analysis.split_ablations(_exp1_curves({"CDVAE": 200, "CDAE": 100, "original": 600}))
    fig = analysis.plot_ablations(ablations, None, {"door": 250.0}, reps=50)
    curves_ax, end_ax = fig.axes
    names = [label.get_text() for label in end_ax.get_yticklabels()]
    assert names == ["CDVAE (n=2)", "CDAE (n=2)", "original (n=2)"]  # ABLATIONS' order, then the original space
    colours = [line.get_color() for line in curves_ax.get_lines()][:3]  # the curves, then the zero-actions line
    assert [label.get_color() for label in end_ax.get_yticklabels()] == colours
    # each point: the IQM of seeds 0, 1 at step 100 (returns 100, 101), where every curve ends
    points = [line.get_xydata()[0] for line in end_ax.get_lines() if line.get_marker() == "o"]
    assert [tuple(p) for p in points] == [(100.5, 0), (100.5, 1), (100.5, 2)]
    assert end_ax.get_title() == "door: at 0.1k env steps" and "n beside each name" in fig.texts[-1].get_text()


def test_evaluation_swing_is_the_median_over_runs_of_the_mean_step_to_step_change():
    curves = pd.DataFrame({"task": ["door"] * 9 + ["wipe"] * 3,
                           "run_id": ["a"] * 3 + ["b"] * 3 + ["c"] * 3 + ["w"] * 3,
                           "env_steps": [0, 10, 20] * 4,
                           "return_mean": [0, 10, 0, 5, 5, 5, 100, 0, 100, 1, 2, 4]})
    swing = report.evaluation_swing(curves.sample(frac=1, random_state=0)).set_index("task")  # order-free
    # door: run a moves 10 a step, b 0, c 100: median 10; wipe: (1 + 2) / 2
    assert swing.loc["door", "swing"] == 10 and swing.loc["door", "runs"] == 3
    assert swing.loc["wipe", "swing"] == 1.5 and swing.loc["wipe", "runs"] == 1


def test_online_health_flags_a_run_whose_reconstruction_loss_ends_far_above_its_lowest():
    """Exp3's descriptive table: each online run's LASER at its end; a run is *diverged* when its final
    rec loss is over DIVERGED_REC_RATIO x its lowest, whatever it did in between; other spaces are left out."""
    def run(run_id, recs, space="online"):
        return [{"run_id": run_id, "task": "wipe", "action_space": space, "seed": 0, "env_steps": 1000 * i,
                 "return_mean": 10.0 + i, "laser_rec": rec, "laser_kl_dims": f"{i}.5;{2 * i}",
                 "laser_box_halfwidth": 3.0 + i, "laser_edge_frac": 0.5} for i, rec in enumerate(recs)]
    ratio = report.DIVERGED_REC_RATIO
    curves = pd.DataFrame(run("healthy", [np.nan, 1.0, 50.0, 1.5])  # a spike that recovers: not diverged
                          + run("broken", [np.nan, 1.0, 0.5, 0.5 * ratio * 1.01])
                          + run("sac", [np.nan] * 4, space="original"))
    health = report.online_health(curves).set_index("run_id")
    assert list(health.index) == ["broken", "healthy"]
    assert health.loc["healthy", ["rec_end", "rec_min", "rec_peak", "rec_peak_at"]].tolist() == [1.5, 1.0, 50.0, 2000]
    assert not health.loc["healthy", "diverged"] and health.loc["broken", "diverged"]
    assert health.loc["broken", ["kl_dim_max", "box_end", "final_return", "env_steps"]].tolist() == [6.0, 6.0, 13.0, 3000]


def test_the_online_table_reads_the_smallest_action_std_of_the_saved_laser(tmp_path):
    """The normaliser std that divides Eq. 1's error, read from a saved model; NaN without one."""
    import torch

    from laser_lib.laser import Laser, LaserConfig

    model = Laser(LaserConfig(latent_dim=2, hidden_sizes=(8,)), action_dim=3, robot_state_dim=2)
    model.action_std.copy_(torch.tensor([0.5, 0.03, 0.9], dtype=model.action_std.dtype))
    path = model.save(tmp_path / "laser_final.pt")
    assert report._smallest_action_std(path) == pytest.approx(0.03)
    assert np.isnan(report._smallest_action_std(tmp_path / "absent.pt"))


def _finished_run(run_dir, task="door", variant="original", seed=0, returns=(1.0, 2.0, 3.0, 4.0), record_curve=True):
    """A run folder as the sweep leaves a finished run: curve.csv, request.json, and a done status.json
    with the checksum of its curve (an expert run's records none: ``record_curve=False``)."""
    import json

    from laser_lib import runrecord as rr

    run_dir.mkdir(parents=True)
    pd.DataFrame({"run_id": run_dir.name, "task": task, "action_space": "original", "variant": variant, "seed": seed,
                  "env_steps": [100 * i for i in range(len(returns))], "return_mean": list(returns)}).to_csv(
        run_dir / "curve.csv", index=False)
    (run_dir / "params.json").write_text(json.dumps({"total_steps": 100 * (len(returns) - 1)}))
    (run_dir / "request.json").write_text(json.dumps({"identity": "abc"}))
    artefacts = {"curve.csv": rr.sha256(run_dir / "curve.csv")} if record_curve else {}
    (run_dir / "status.json").write_text(json.dumps({"status": "done", "identity": "abc", "artefacts": artefacts}))


def test_a_damaged_run_is_left_out_of_the_tables_and_listed_in_the_report_as_the_sweep_sees_it(tmp_path):
    """A finished run's curve cut short afterwards (its last row removed): the analysis leaves the
    curve out, the report and `sweep status` say which file no longer matches, the sweep reruns it."""
    from laser_lib import runrecord as rr
    from laser_lib import sweep_status

    results = tmp_path / "results"
    for seed in (0, 1):
        _finished_run(results / "offline" / f"door-original-s{seed}", seed=seed)
    damaged = results / "offline/door-original-s1"
    lines = (damaged / "curve.csv").read_text().splitlines(keepends=True)
    (damaged / "curve.csv").write_text("".join(lines[:-1]))  # `head -n 4`: a whole CSV, one row short
    assert read_curve(damaged / "curve.csv").shape[0] == 3  # a well-formed file: only its checksum tells
    assert not finished_run(damaged) and finished_run(results / "offline/door-original-s0")
    assert sorted(load_curves(results, "offline")["run_id"].unique()) == ["door-original-s0"]
    why = "curve.csv does not match its recorded checksum"
    assert rr.damaged(damaged) == why
    assert "| offline | door-original-s1 | curve.csv does not match its recorded checksum |" in \
        report.runs_not_done(results)
    table = sweep_status.describe_runs(results).set_index("run_id")
    assert table.loc["door-original-s1", "state"] == "damaged" and table.loc["door-original-s1", "error"] == why
    assert rr.record_state(damaged, {}, {}, None, ["curve.csv"]) == ("todo", f"rebuilding: {why}")
    # a missing git-ignored artefact is not damage (a fresh clone lacks it); a missing committed one is
    status = __import__("json").loads((results / "offline/door-original-s0/status.json").read_text())
    status["artefacts"].update({"model_final.zip": "0" * 64, "laser.pt": "0" * 64})
    (results / "offline/door-original-s0/status.json").write_text(__import__("json").dumps(status))
    assert rr.damaged(results / "offline/door-original-s0") == "laser.pt is missing"


def test_a_malformed_curve_is_an_error_naming_its_file(tmp_path):
    """A curve without a recorded checksum (an expert's) cut mid-line (`head -c 300`): the analysis
    stops naming the file and the line, not with pandas' NaN conversion error."""
    run = tmp_path / "experts/door-s0"
    _finished_run(run, record_curve=False)
    (run / "curve.csv").write_bytes((run / "curve.csv").read_bytes()[:-12])
    assert finished_run(run)  # its record holds: it recorded no curve checksum
    with pytest.raises(ValueError, match=rf"{run / 'curve.csv'}: malformed curve: line\(s\) \[5\] lack a value"):
        load_curves(tmp_path, "experts")
    (run / "curve.csv").write_text("not,a\ncurve\n")
    with pytest.raises(ValueError, match=rf"{run / 'curve.csv'}: malformed curve: no column\(s\)"):
        read_curve(run / "curve.csv")


def test_the_analysis_refuses_a_missing_results_folder_and_creates_nothing(tmp_path):
    import subprocess
    import sys
    from pathlib import Path

    missing = tmp_path / "no-such-results"
    out = subprocess.run([sys.executable, "-m", "laser_lib.analysis", "--results", str(missing)],
                         cwd=Path(__file__).resolve().parents[1], capture_output=True, text=True)
    assert out.returncode == 2 and f"error: FileNotFoundError: results folder not found: {missing}" in out.stderr
    assert "Traceback" not in out.stderr and not missing.exists()


def test_the_artefacts_a_finished_run_may_lack_are_the_ones_git_ignores():
    """runrecord.NOT_IN_GIT mirrors .gitignore: a fresh clone lacks exactly those of a run's recorded
    files, so their absence damages no record, and every other recorded file must be there."""
    import subprocess
    from pathlib import Path

    from laser_lib import runrecord as rr

    repo = Path(__file__).resolve().parents[1]

    def ignored_path(path: str) -> bool:  # git check-ignore: 0 ignored, 1 not; anything else is an error
        code = subprocess.run(["git", "check-ignore", "-q", path], cwd=repo).returncode
        assert code in (0, 1), f"git check-ignore {path} failed ({code})"
        return code == 0

    def ignored(name: str, run: str = "door-CDVAE-s7") -> bool:  # in a run folder no .gitignore exception names
        return ignored_path(f"results/offline/{run}/{name}")

    assert all(ignored(name) for name in rr.NOT_IN_GIT)
    assert not any(ignored(name) for name in ("curve.csv", "laser.pt", "laser_final.pt", "status.json",
                                               "encoder_means.csv", "clip_door-CDVAE-s0.gif"))
    # an ablation's LASER is git-ignored, and so it is no recorded artefact of its run (no later run reads it)
    from laser_lib.configs import ABLATION_VARIANTS, OfflineConfig

    for variant in ABLATION_VARIANTS:
        assert ignored("laser.pt", f"wipe-{variant}-s2"), variant
        assert OfflineConfig(variant=variant).artefacts() == ["curve.csv"]
    assert OfflineConfig(variant="CDVAE").artefacts() == ["curve.csv", "laser.pt"]
    # issue 41's latent-box copy (laser_space.pt, rebuilt at each run's start) is git-ignored too, but for
    # the runs whose clips Exp4 renders: render_clip reads their actor and the LASER their run.json names
    import yaml

    assert ignored("laser_space.pt") and ignored("laser_space.pt", "wipe-CDAE-s0")
    clip_runs = yaml.safe_load((repo / "params/qualitative.yaml").read_text())["profiles"]["study"]["clip_runs"]
    assert len(clip_runs) == 4
    for run in clip_runs:
        for name in ("actor.pt", "laser_space.pt"):
            assert not ignored_path(f"{run.replace('{results}', 'results')}/{name}"), (run, name)


def test_save_png_writes_the_same_palette_png_twice_and_refuses_transparency(tmp_path):
    """captions.save_png: a figure with a shaded band (thousands of blended colours in RGBA) becomes a
    palette PNG of at most PNG_COLOURS colours, close to the RGBA rendering and the same bytes on a
    second save; an image with transparent pixels is refused rather than flattened."""
    import io

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from PIL import Image

    from laser_lib.captions import PNG_COLOURS, palette_png, save_png

    fig, ax = plt.subplots(figsize=(3, 2))
    x = np.linspace(0, 1, 50)
    ax.plot(x, x ** 2)
    ax.fill_between(x, x ** 2 - 0.2, x ** 2 + 0.2, alpha=0.3)
    save_png(fig, tmp_path / "a.png", dpi=80)
    save_png(fig, tmp_path / "b.png", dpi=80)
    rgba = io.BytesIO()
    fig.savefig(rgba, format="png", dpi=80)
    plt.close(fig)
    assert (tmp_path / "a.png").read_bytes() == (tmp_path / "b.png").read_bytes()
    paletted, original = Image.open(tmp_path / "a.png"), Image.open(rgba)
    assert paletted.mode == "P" and len(paletted.getcolors(PNG_COLOURS + 1)) <= PNG_COLOURS
    assert paletted.size == original.size
    error = np.abs(np.asarray(paletted.convert("RGB"), float) - np.asarray(original.convert("RGB"), float))
    assert error.mean() < 2.0  # of 255: the same picture, not a blank or shifted one

    clear = io.BytesIO()
    Image.new("RGBA", (4, 4), (255, 0, 0, 0)).save(clear, format="PNG")
    with pytest.raises(ValueError, match="transparent"):
        palette_png(clear.getvalue())
