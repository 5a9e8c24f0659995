"""Which expert (laser_lib.experts): the flattened rule on small arrays, and the choice over two
untrained policies on the real Door."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from laser_lib import expert_choice, experts


def test_flattened_is_the_last_three_within_ten_percent_of_their_mean():
    assert experts.flattened(np.array([5.0, 300.0, 100.0, 105.0, 95.0])) == (True, pytest.approx(0.05))
    flat, deviation = experts.flattened(np.array([100.0, 100.0, 130.0]))  # mean 110: 20 / 110 off
    assert not flat and deviation == pytest.approx(20 / 110)
    assert experts.flattened(np.array([1.0, 2.0]))[0] is False  # too few evaluations
    assert experts.flattened(np.array([0.0, 0.0, 0.0])) == (False, float("inf"))


def test_flattened_refuses_nan_and_wrong_shapes():
    with pytest.raises(ValueError, match="NaN"):
        experts.flattened(np.array([1.0, np.nan, 1.0]))
    with pytest.raises(ValueError, match="1-D"):
        experts.flattened(np.ones((3, 2)))


def _fake_expert_run(root, seed: int, returns: list[float]) -> None:
    """An expert run folder with an untrained SB3 SAC policy (tiny nets) and a curve."""
    from stable_baselines3 import SAC

    from laser_lib.envs import make_env

    run_dir = root / "experts" / f"door-s{seed}"
    run_dir.mkdir(parents=True)
    env = make_env("door", seed=seed)
    SAC("MlpPolicy", env, policy_kwargs={"net_arch": [8]}, seed=seed, device="cpu").save(run_dir / "model_final.zip")
    (run_dir / "params.json").write_text(json.dumps({"task": "door", "seed": seed}))
    pd.DataFrame({"run_id": f"door-s{seed}", "task": "door", "action_space": "original", "variant": "original",
                  "seed": seed, "env_steps": np.arange(len(returns)) * 100,
                  "return_mean": returns, "success_rate": 0.0}).to_csv(run_dir / "curve.csv", index=False)


def test_choice_marks_the_seed_with_the_best_fresh_return(tmp_path):
    _fake_expert_run(tmp_path, 0, [10.0, 50.0, 52.0, 51.0])
    _fake_expert_run(tmp_path, 1, [10.0, 20.0, 80.0])
    table = experts.choose(tmp_path, episodes=1)
    assert list(table["seed"]) == [0, 1] and list(table["flattened"]) == [True, False]
    assert table["expert"].sum() == 1
    assert table.loc[table["expert"], "fresh_return_mean"].item() == table["fresh_return_mean"].max()
    # and how far each opened the door in those episodes (issue 42: the experts against the paper's scale)
    assert set(table["progress_unit"]) == {"hinge angle (rad)"}
    assert ((table["fresh_progress_final"] >= -0.01) & (table["fresh_progress_final"] <= table["fresh_progress_max"])).all()
    # the fresh return is the policy's own deterministic episode from reset seed FRESH_SEED
    again = experts.fresh_evaluation(tmp_path / "experts" / "door-s1", episodes=1)
    assert again["return_mean"] == table.loc[table["seed"] == 1, "fresh_return_mean"].item()
    path = experts.write_choice(table, tmp_path)
    assert pd.read_csv(tmp_path / "experts" / "choice.csv")["expert"].sum() == 1 and "door" in path.read_text()
    # the report's experts table gives the fresh episodes' success and hinge angle
    from laser_lib import report
    from laser_lib.curves import load_curves

    experts.expert_summary(load_curves(tmp_path, "experts")).to_csv(tmp_path / "experts" / "summary.csv", index=False)
    lines = report.expert_lines(tmp_path)
    assert "| fresh success | progress: end / largest |" in lines[5]
    assert all(" hinge angle (rad) |" in line for line in lines[7:9]), lines


def test_fresh_evaluation_of_a_run_without_a_policy_says_so(tmp_path):
    (tmp_path / "door-s0").mkdir()
    with pytest.raises(FileNotFoundError, match="model_final.zip"):
        experts.fresh_evaluation(tmp_path / "door-s0")


def test_a_tie_goes_to_the_lowest_seed(tmp_path, monkeypatch):
    for seed in (0, 1):
        _fake_expert_run(tmp_path, seed, [1.0, 2.0, 3.0])
    monkeypatch.setattr(experts, "fresh_evaluation", lambda run_dir, episodes: {
        "return_mean": 5.0, "return_std": 0.0, "success_rate": 0.0, "episodes": episodes})
    table = experts.choose(tmp_path, episodes=1)
    assert table["expert"].tolist() == [True, False]


def test_a_finished_expert_whose_episodes_are_missing_is_rolled_out_again_not_retrained(tmp_path, monkeypatch):
    """A fresh clone has a committed expert's policy and curve but not its episodes (expert.npz is
    git-ignored): the rebuild collects the same episodes again instead of training for an hour."""
    from laser_lib import configs
    from laser_lib import experiments as ex

    cfg = configs.ExpertConfig(task="door", seed=0, run_dir=str(tmp_path / "door-s0"), total_steps=200, n_envs=2,
                               vec_env="dummy", horizon=20, eval_every=100, eval_episodes=1, checkpoint_every=100,
                               sac_hidden=32, sac_batch_size=16, sac_gradient_steps=1, sac_learning_starts=50,
                               sac_buffer_size=5000, expert_episodes=3)  # params/experts.yaml's smoke profile
    assert not ex.training_finished(cfg.run_dir, cfg.total_steps)
    first = ex.run_expert(cfg)
    model, data = ex.expert_files(cfg.run_dir)
    assert ex.training_finished(cfg.run_dir, cfg.total_steps)
    assert not ex.training_finished(cfg.run_dir, cfg.total_steps + 100)  # a longer run is not finished
    policy = model.read_bytes()
    data.unlink()

    def no_training(*args, **kwargs):
        raise AssertionError("a finished expert was trained again")

    monkeypatch.setattr(ex, "train", no_training)
    again = ex.run_expert(cfg)
    assert model.read_bytes() == policy and data.is_file()
    np.testing.assert_array_equal(again["data"].action, first["data"].action)  # same seed, same episodes
    assert again["curve"]["env_steps"].iloc[-1] == 200


def test_a_task_with_seeds_still_training_gets_no_expert_yet(tmp_path, monkeypatch):
    """Issue 19: the expert is the best of a task's seeds, so none is chosen before all have finished."""
    from laser_lib import report

    for seed in (0, 1):
        _fake_expert_run(tmp_path, seed, [1.0, 2.0, 3.0 + seed])
    monkeypatch.setattr(experts, "fresh_evaluation", lambda run_dir, episodes: {
        "return_mean": float(run_dir.name[-1]), "return_std": 0.0, "success_rate": 0.0, "episodes": episodes})
    waiting = experts.choose(tmp_path, episodes=1, pending={"door": [2]})
    assert not waiting["expert"].any() and set(waiting["seeds_pending"]) == {"2"}
    experts.write_choice(waiting, tmp_path)
    assert expert_choice.chosen_seed(tmp_path / "experts", "door") is None
    done = experts.choose(tmp_path, episodes=1, pending={})
    assert done["expert"].tolist() == [False, True] and set(done["seeds_pending"]) == {""}
    experts.write_choice(done, tmp_path)
    assert expert_choice.chosen_seed(tmp_path / "experts", "door") == 1
    # the report's experts table says why there is no expert yet
    analysis_summary = pd.DataFrame({"task": "door", "seed": [0, 1], "env_steps": 300, "final_return": [3.0, 4.0],
                                     "best_return": [3.0, 4.0], "best_at": 300, "flattened": False,
                                     "last3_deviation": 0.5, "final_success_rate": 0.0, "paper_threshold": 100.0})
    analysis_summary.to_csv(tmp_path / "experts" / "summary.csv", index=False)
    experts.write_choice(waiting, tmp_path)
    assert "not chosen yet (seeds 2 not finished)" in "\n".join(report.expert_lines(tmp_path))


def test_pending_seeds_are_the_profiles_seeds_without_a_finished_run(tmp_path):
    pending = experts.pending_seeds(tmp_path, "study")  # nothing run under tmp_path
    assert pending == {"door": [0, 1, 2, 3, 4], "wipe": [0, 1, 2, 3, 4]}  # params/experts.yaml's study seeds (the second study)


def test_the_campaigns_choice_evaluates_nothing_while_seeds_are_missing(tmp_path, capsys):
    """`--when-complete` (tools/campaign.sh's passes): with the study's seeds not finished, no fresh
    evaluation runs and no choice is written; the missing seeds are named."""
    experts.main(["--results", str(tmp_path), "--when-complete"])
    out = capsys.readouterr().out
    assert "nothing to choose now: door: seeds 0, 1, 2, 3, 4 not finished; wipe: seeds 0, 1, 2, 3, 4 not finished" in out
    assert not (tmp_path / "experts" / "choice.csv").exists()


def test_the_campaigns_choice_chooses_a_complete_task_and_keeps_the_chosen_ones(tmp_path, monkeypatch, capsys):
    """`--when-complete` chooses each task once all its seeds have finished (Door's LASER runs need
    not wait for Wipe's experts), evaluates only that task's runs, and keeps the rows of a task chosen
    before (its LASERs read that choice); with nothing new to choose it evaluates nothing."""
    for seed in (0, 1):
        _fake_expert_run(tmp_path, seed, [1.0, 2.0, 3.0])
    evaluated = []

    def fake_fresh(run_dir, episodes):
        evaluated.append(run_dir.name)
        return {"return_mean": float(run_dir.name[-1]), "return_std": 0.0, "success_rate": 0.0, "episodes": episodes}

    monkeypatch.setattr(experts, "fresh_evaluation", fake_fresh)
    pending = {"door": [], "wipe": [0, 1]}
    monkeypatch.setattr(experts, "pending_seeds", lambda results, profile: pending)
    experts.main(["--results", str(tmp_path), "--when-complete", "--episodes", "1"])
    assert evaluated == ["door-s0", "door-s1"] and expert_choice.chosen_seed(tmp_path / "experts", "door") == 1
    evaluated.clear()
    experts.main(["--results", str(tmp_path), "--when-complete"])  # door chosen, wipe still training
    assert evaluated == [] and "door: chosen; wipe: seeds 0, 1 not finished" in capsys.readouterr().out
    wipe = tmp_path / "experts" / "wipe-s0"  # wipe's one seed finishes, door's rows stay as chosen
    (tmp_path / "experts" / "door-s1").rename(wipe)
    curve = pd.read_csv(wipe / "curve.csv").assign(run_id="wipe-s0", task="wipe", seed=0)
    curve.to_csv(wipe / "curve.csv", index=False)
    (wipe / "params.json").write_text(json.dumps({"task": "wipe", "seed": 0}))
    pending["wipe"] = []
    experts.main(["--results", str(tmp_path), "--when-complete", "--episodes", "1"])
    assert evaluated == ["wipe-s0"]
    table = expert_choice.read_choice(tmp_path / "experts")
    assert table[["task", "seed", "expert"]].values.tolist() == [["door", 0, False], ["door", 1, True], ["wipe", 0, True]]
