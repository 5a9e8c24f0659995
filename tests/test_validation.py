"""Issue 38's check of the online LASER (laser_lib.validation): its rules on small curves."""

import numpy as np
import pandas as pd
import pytest

from laser_lib import validation as v


def _online_curve(rec, run_id="wipe-online-s0", task="wipe", step=50_000, returns=None, normalisers=True):
    """An online run's curve: step 0 (no rec loss yet), then one evaluation per entry of ``rec``."""
    n = len(rec) + 1
    curve = pd.DataFrame({"run_id": run_id, "task": task, "action_space": "online", "variant": "online",
                          "seed": 0, "env_steps": np.arange(n) * step,
                          "return_mean": returns if returns is not None else np.arange(n, dtype=float),
                          "laser_rec": [np.nan, *rec]})
    if normalisers:
        for c in v.NORMALISER_COLUMNS:
            curve[c] = [np.nan] + [0.5] * len(rec)
    return curve


def test_a_healthy_run_passes():
    out = v.check_run(_online_curve([5.0, 1.0, 0.8, 1.2]))
    assert out["passes"] and not out["diverged"] and not out["floor_binds"]  # smallest action std 0.5
    assert out["rec_min"] == 0.8 and out["rec_end"] == 1.2 and out["rec_max_after_warmup"] == 5.0
    assert out["end_over_lowest"] == pytest.approx(1.5)


def test_a_final_loss_over_ten_times_the_lowest_is_diverged():
    out = v.check_run(_online_curve([5.0, 0.5, 5.1]))  # 10.2x the lowest, every value under 10
    assert out["diverged"] and not out["passes"]
    assert not v.check_run(_online_curve([5.0, 0.5, 5.0]))["diverged"]  # exactly 10x: not over it


def test_one_evaluation_at_or_over_the_limit_fails_even_when_the_run_recovers():
    out = v.check_run(_online_curve([2.0, 10.0, 1.0]))
    assert not out["diverged"] and not out["passes"]


def test_missing_normaliser_columns_fail():
    assert not v.check_run(_online_curve([2.0, 1.0], normalisers=False))["passes"]
    curve = _online_curve([2.0, 1.0])
    curve.loc[2, "laser_rec_weight_max"] = np.nan  # one evaluation without it
    assert not v.check_run(curve)["passes"]


def test_the_floor_binds_where_the_smallest_action_std_fell_below_it():
    assert v.FLOOR == pytest.approx(0.1)
    curve = _online_curve([2.0, 1.0, 1.0])
    curve.loc[2, "laser_action_std_min"] = 0.099
    out = v.check_run(curve)
    assert out["floor_binds"] and out["passes"]  # descriptive: it does not fail the run
    curve.loc[2, "laser_action_std_min"] = 0.1
    assert not v.check_run(curve)["floor_binds"]


def test_a_curve_without_reconstruction_loss_is_refused():
    with pytest.raises(ValueError, match="no reconstruction loss"):
        v.check_run(_online_curve([]))


def test_check_puts_the_experts_returns_beside_at_the_same_steps(tmp_path):
    run_dir = tmp_path / "validation" / "online" / "wipe-online-s0"
    run_dir.mkdir(parents=True)
    # evaluations every 50k to 200k: returns 0, 10, 20, 30, 40
    _online_curve([3.0, 1.0, 1.0, 1.0], returns=np.arange(5) * 10.0).to_csv(run_dir / "curve.csv", index=False)
    for seed, scale in ((0, 1.0), (1, 3.0)):
        d = tmp_path / "experts" / f"wipe-s{seed}"
        d.mkdir(parents=True)
        pd.DataFrame({"run_id": f"wipe-s{seed}", "task": "wipe", "action_space": "original", "variant": "original",
                      "seed": seed, "env_steps": np.arange(5) * 50_000,
                      "return_mean": scale * np.arange(5)}).to_csv(d / "curve.csv", index=False)
    short = tmp_path / "experts" / "wipe-s2"  # a seed still training, short of 200k: counted at 100k only
    short.mkdir()
    pd.DataFrame({"run_id": "wipe-s2", "task": "wipe", "action_space": "original", "variant": "original", "seed": 2,
                  "env_steps": [0, 50_000, 100_000], "return_mean": [0.0, 5.0, 8.0]}).to_csv(short / "curve.csv",
                                                                                            index=False)
    table = v.check(tmp_path)
    assert table["at_steps"].tolist() == [100_000, 200_000]
    # the mean of the last 3 evaluations up to the step (report_rules.STUDY.window)
    assert table["return_at"].tolist() == [10.0, 30.0]
    at100 = table.iloc[0]
    assert at100["original_seeds"] == 3
    assert at100["original_mean"] == pytest.approx(np.mean([1.0, 3.0, np.mean([0.0, 5.0, 8.0])]))
    assert table.iloc[1]["original_seeds"] == 2 and table.iloc[1]["original_max"] == pytest.approx(9.0)
    text = v.markdown(table)
    assert "1 finished, 1 pass" in text and "| wipe-online-s0 | 200k | 30.0 |" in text


def test_the_check_names_the_expert_curves_it_read_and_which_are_still_training(tmp_path):
    for name, done in (("wipe-s0", True), ("wipe-s1", False)):
        run = tmp_path / "experts" / name
        run.mkdir(parents=True)
        pd.DataFrame({"run_id": name, "task": "wipe", "action_space": "original", "variant": "original", "seed": 0,
                      "env_steps": [0, 25_000, 50_000], "return_mean": 1.0}).to_csv(
            run / "curve.csv", index=False)
        (run / "status.json").write_text('{"status": "done"}' if done else '{"status": "running"}')
    lines = v.expert_sources(tmp_path, ["wipe"])
    assert lines[0] == "`experts/wipe-s0`: finished, last evaluation at 50,000 env steps"
    assert lines[1].startswith("`experts/wipe-s1`: still training, last evaluation at 50,000") and "not committed" in lines[1]
    table = pd.DataFrame([{**v.check_run(_online_curve([2.0, 1.0])), "at_steps": 100_000, "return_at": 1.0,
                           "original_mean": 1.0, "original_min": 1.0, "original_max": 1.0, "original_seeds": 2}])
    assert lines[1] in v.markdown(table, lines)
