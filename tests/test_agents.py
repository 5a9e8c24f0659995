"""Smoke runs of the offline pipeline: SAC in each action space, expert data, LASER, transfer."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
import torch

from laser_lib import agents
from laser_lib.agents import CURVE_COLUMNS, SACConfig, TrainConfig, collect, fit_laser, train

torch.set_num_threads(1)

# Seconds-long settings: few envs in one process, short episodes, tiny networks.
TINY_SAC = SACConfig(net_arch=(32, 32), learning_starts=200, batch_size=32, gradient_steps=1, buffer_size=10_000)
SHORT = {"horizon": 40}


def tiny_config(tmp_path, task, name, **kw) -> TrainConfig:
    base = dict(task=task, run_dir=str(tmp_path / name), total_steps=800, n_envs=4, eval_every=400,
                eval_episodes=1, checkpoint_every=400, vec_env="dummy", env_overrides=SHORT, sac=TINY_SAC)
    return TrainConfig(**{**base, **kw})


def check_curve(curve: pd.DataFrame, budget: int) -> None:
    assert list(curve.columns) == CURVE_COLUMNS
    steps = curve["env_steps"].to_numpy()
    assert steps[0] == 0, "no zero-shot evaluation at step 0"
    assert np.all(np.diff(steps) > 0), f"env steps not strictly increasing: {steps}"
    assert steps[-1] == budget
    assert np.isfinite(curve["return_mean"]).all()


@pytest.fixture(scope="module")
def experts(tmp_path_factory):
    """A (tiny) SAC 'expert' per base task, trained in the original action space."""
    root = tmp_path_factory.mktemp("experts")
    out = {}
    for task in ("door", "wipe"):
        cfg = tiny_config(root, task, f"{task}_expert")
        check_curve(train(cfg), cfg.total_steps)
        out[task] = root / f"{task}_expert" / "model_final.zip"
    return out


@pytest.mark.parametrize("task", ["door", "wipe"])
def test_sac_in_osc_space(tmp_path, task):
    cfg = tiny_config(tmp_path, task, "osc", action_space="osc")
    assert cfg.env_task == f"{task}_osc"
    curve = train(cfg)
    check_curve(curve, cfg.total_steps)
    assert (curve["action_space"] == "osc").all()


@pytest.mark.parametrize("base,transfer", [("door", "door_damped"), ("wipe", "wipe_circles")])
def test_expert_data_laser_and_transfer(tmp_path, experts, base, transfer):
    data = collect(experts[base], base, episodes=3, n_envs=2, progress=False, **SHORT)
    assert len(data) == 3 * SHORT["horizon"]
    assert sorted(set(data.episode.tolist())) == [0, 1, 2]
    assert data.metadata["task"] == base and np.isfinite(data.metadata["expert_return_mean"])
    data_path = tmp_path / "expert.npz"
    data.save(data_path)
    laser_path = tmp_path / "laser.pt"
    history = fit_laser(data_path, laser_path, epochs=3, batch_size=32, hidden_sizes=(32, 32), progress=False)
    assert {"train", "val"} <= set(history["split"])
    cfg = tiny_config(tmp_path, transfer, "laser_run", action_space="laser", laser_path=str(laser_path),
                      variant="CDVAE")
    curve = train(cfg)
    check_curve(curve, cfg.total_steps)
    assert (curve["variant"] == "CDVAE").all() and (curve["task"] == transfer).all()


class Interrupt(Exception):
    pass


def test_resume_after_first_checkpoint_gives_a_complete_curve(tmp_path, monkeypatch):
    cfg = tiny_config(tmp_path, "door", "resume", total_steps=1200, eval_every=200, checkpoint_every=400)
    real_save = agents._save_checkpoint

    def save_then_crash(*args, **kwargs):
        real_save(*args, **kwargs)
        raise Interrupt  # the process dies right after its first checkpoint

    monkeypatch.setattr(agents, "_save_checkpoint", save_then_crash)
    with pytest.raises(Interrupt):
        train(cfg)
    partial = pd.read_csv(tmp_path / "resume" / "curve.csv")
    assert partial["env_steps"].max() <= 400
    monkeypatch.setattr(agents, "_save_checkpoint", real_save)
    curve = train(cfg, resume=True)
    check_curve(curve, cfg.total_steps)
    assert curve["env_steps"].tolist() == [0, 200, 400, 600, 800, 1000, 1200]


def test_same_seed_same_curve(tmp_path):
    """On the default training path: worker processes, LeanStep, overlapped updates."""
    a = train(tiny_config(tmp_path, "door", "a", seed=3, vec_env="workers"))
    b = train(tiny_config(tmp_path, "door", "b", seed=3, vec_env="workers"))
    cols = ["env_steps", "return_mean", "return_std", "success_rate"]
    pd.testing.assert_frame_equal(a[cols], b[cols])
    c = train(tiny_config(tmp_path, "door", "c", seed=4, vec_env="workers"))
    assert not np.array_equal(a["return_mean"].to_numpy(), c["return_mean"].to_numpy())


def test_bad_config_fails_before_any_work(tmp_path):
    with pytest.raises(ValueError, match="action_space must be one of"):
        TrainConfig(task="door", run_dir=str(tmp_path), action_space="latent")
    with pytest.raises(ValueError, match="needs laser_path"):
        TrainConfig(task="door", run_dir=str(tmp_path), action_space="laser")
    with pytest.raises(FileNotFoundError, match="LASER checkpoint not found"):
        TrainConfig(task="door", run_dir=str(tmp_path), action_space="laser", laser_path=str(tmp_path / "x.pt"))
    with pytest.raises(ValueError, match="no OSC twin"):
        TrainConfig(task="door_damped", run_dir=str(tmp_path), action_space="osc")
    with pytest.raises(ValueError, match="unknown task"):
        TrainConfig(task="drawer", run_dir=str(tmp_path))
    with pytest.raises(FileNotFoundError, match="expert checkpoint not found"):
        collect(tmp_path / "missing.zip", "door", episodes=1)


def test_corrupt_latest_checkpoint_is_reported_and_the_previous_one_used(tmp_path):
    cfg = tiny_config(tmp_path, "door", "corrupt", total_steps=800, checkpoint_every=400)
    train(cfg)
    ckpts = sorted((tmp_path / "corrupt" / "checkpoints").glob("step_*"))
    assert [c.name for c in ckpts] == ["step_0000000400", "step_0000000800"]
    model_zip = ckpts[-1] / "model.zip"
    model_zip.write_bytes(model_zip.read_bytes()[:100])  # truncated, as by a crash mid-write
    with pytest.warns(RuntimeWarning, match="checksum mismatch in model.zip"):
        assert agents.latest_checkpoint(tmp_path / "corrupt") == ckpts[0]
    longer = tiny_config(tmp_path, "door", "corrupt", total_steps=1200, checkpoint_every=400)
    with pytest.warns(RuntimeWarning, match="skipping checkpoint"):
        curve = train(longer, resume=True)
    check_curve(curve, 1200)


def test_nan_loss_stops_the_run_without_a_poisoned_curve(tmp_path, monkeypatch):
    from laser_lib.envs import TaskEnv

    real_step = TaskEnv.step

    def nan_reward_step(self, action):
        obs, reward, terminated, truncated, info = real_step(self, action)
        return obs, float("nan"), terminated, truncated, info

    monkeypatch.setattr(TaskEnv, "step", nan_reward_step)
    cfg = tiny_config(tmp_path, "door", "nan", eval_every=10_000)
    with pytest.raises(FloatingPointError, match=r"non-finite SAC (actor|critic)_loss \(nan\) at 204 env steps"):
        train(cfg)
    curve = pd.read_csv(tmp_path / "nan" / "curve.csv")
    assert curve["env_steps"].tolist() == [0]  # only the step-0 evaluation was written


@pytest.mark.parametrize("fused", [False, True])
def test_checked_sac_update_equals_sb3_update_bitwise(fused):
    """CheckedSAC skips the critics' weight gradients of the actor loss: the same update as SB3's."""
    import gymnasium as gym
    from stable_baselines3 import SAC

    kwargs = dict(learning_starts=50, batch_size=32, gradient_steps=3, target_update_interval=2, seed=0,
                  device="cpu", policy_kwargs={"net_arch": [32, 32], "optimizer_kwargs": {"fused": fused}})
    models = [cls("MlpPolicy", gym.make("Pendulum-v1"), **kwargs).learn(200) for cls in (SAC, agents.CheckedSAC)]
    sb3, checked = (torch.cat([p.detach().flatten() for p in m.policy.parameters()]) for m in models)
    assert models[1]._n_updates == models[0]._n_updates > 0
    assert torch.equal(sb3, checked)
    assert all(p.requires_grad for p in models[1].critic.parameters()), "critics left frozen after train"
