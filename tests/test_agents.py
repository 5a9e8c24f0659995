"""Smoke runs of the offline pipeline: SAC in each action space, expert data, LASER, transfer."""

from __future__ import annotations

from functools import partial
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import torch
from stable_baselines3.common.logger import configure

from laser_lib import agents
from laser_lib.agents import CURVE_COLUMNS, SACConfig, TrainConfig, collect, fit_laser, train
from test_policy_stats import check_where_it_acts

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
    check_where_it_acts(curve)
    # the task's progress at every evaluation (Door: hinge angle, rad; Wipe: markers wiped)
    final, peak = curve["progress_final"].to_numpy(), curve["progress_max"].to_numpy()
    assert np.isfinite(final).all() and np.all(peak >= final), (final, peak)
    if curve["task"].str.startswith("wipe").all():
        episodes = curve["episodes"].to_numpy()
        assert np.all(final >= 0) and np.allclose(final * episodes, np.round(final * episodes))  # whole markers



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
    # whole episodes: each at most the horizon (the calibrated Door's flailing expert may end one early)
    lengths = np.bincount(np.asarray(data.episode))
    assert lengths.tolist() and len(lengths) == 3 and (lengths >= 1).all() and (lengths <= SHORT["horizon"]).all()
    assert len(data) == lengths.sum()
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
    check_actor_acts_as_the_zip(Path(cfg.run_dir))


def check_actor_acts_as_the_zip(run_dir: Path) -> None:
    """A finished run's actor.pt (what Exp4's clip runs commit instead of a SAC zip) gives the
    deterministic actions of its model_final.zip, bit for bit, on observations the policy never saw."""
    from stable_baselines3 import SAC

    full, actor = SAC.load(run_dir / "model_final.zip", device="cpu"), agents.load_actor(run_dir / "actor.pt")
    obs = np.random.default_rng(0).normal(size=(64, *full.observation_space.shape)).astype(np.float32)
    expected, got = full.predict(obs, deterministic=True)[0], actor.predict(obs, deterministic=True)[0]
    assert expected.shape == got.shape == (64, *full.action_space.shape)
    np.testing.assert_array_equal(got, expected)
    assert (run_dir / "actor.pt").stat().st_size < (run_dir / "model_final.zip").stat().st_size / 2


def test_an_expert_writes_its_actor_beside_its_zip(experts, tmp_path):
    check_actor_acts_as_the_zip(experts["door"].parent)
    with pytest.raises(FileNotFoundError, match="actor file not found"):
        agents.load_actor(tmp_path / "actor.pt")


class Interrupt(Exception):
    pass


def killed_after_first_checkpoint(cfg: TrainConfig) -> None:
    """Train ``cfg`` until its first checkpoint is written, then stop as a killed process would.
    Also used by tools/resume_check.py."""
    real_save = agents._save_checkpoint

    def save_then_crash(*args, **kwargs):
        real_save(*args, **kwargs)
        raise Interrupt  # the process dies right after its first checkpoint

    agents._save_checkpoint = save_then_crash
    try:
        with pytest.raises(Interrupt):
            train(cfg)
    finally:
        agents._save_checkpoint = real_save


def test_resume_after_first_checkpoint_gives_a_complete_curve(tmp_path):
    cfg = tiny_config(tmp_path, "door", "resume", total_steps=1200, eval_every=200, checkpoint_every=400)
    killed_after_first_checkpoint(cfg)
    partial = pd.read_csv(tmp_path / "resume" / "curve.csv")
    assert partial["env_steps"].max() <= 400
    written = (tmp_path / "resume" / "curve.csv").read_text().splitlines()
    curve = train(cfg, resume=True)
    check_curve(curve, cfg.total_steps)
    assert curve["env_steps"].tolist() == [0, 200, 400, 600, 800, 1000, 1200]
    # the rows of the first sitting come back as written, to the last digit (floats read round-trip)
    assert (tmp_path / "resume" / "curve.csv").read_text().splitlines()[:len(written)] == written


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


def _state(model) -> torch.Tensor:
    """Every number an update changes: policy (actor, critics, targets), log_ent_coef, Adam moments."""
    tensors = [p.detach().flatten() for p in model.policy.parameters()]
    tensors += [t.flatten() for t in model.policy.critic_target.state_dict().values()]
    if model.log_ent_coef is not None:
        tensors.append(model.log_ent_coef.detach().flatten())
    for opt in (model.actor.optimizer, model.critic.optimizer, model.ent_coef_optimizer):
        for state in (opt.state.values() if opt is not None else []):
            tensors += [t.flatten().float() for t in state.values()]
    return torch.cat(tensors)


@pytest.mark.parametrize("fused,ent_coef", [(False, "auto"), (True, "auto"), (True, 0.05)])
def test_sac_updates_equal_sb3_updates_bitwise(fused, ent_coef):
    """CheckedSAC's three update paths (SB3's train with the actor loss's critic weight gradients
    skipped, sac.LeanUpdate and sac.PairedUpdate) give SB3's weights, optimizer states and logged losses, bitwise,
    through learn(): rollouts, replay sampling and updates draw from the same random streams."""
    import gymnasium as gym
    from stable_baselines3 import SAC

    from laser_lib.sac import LeanUpdate, PairedUpdate

    kwargs = dict(learning_starts=50, batch_size=32, gradient_steps=3, target_update_interval=2, seed=0,
                  device="cpu", ent_coef=ent_coef,
                  policy_kwargs={"net_arch": [32, 32], "optimizer_kwargs": {"fused": fused}})
    builds = [partial(SAC, **kwargs), partial(agents.CheckedSAC, lean_update=False, **kwargs),
              partial(agents.CheckedSAC, paired_critics=False, **kwargs), partial(agents.CheckedSAC, **kwargs)]
    # one after the other: construction seeds the global random streams that learn() draws from
    models = [build("MlpPolicy", gym.make("Pendulum-v1")).learn(200) for build in builds]
    assert LeanUpdate.supports(models[2])  # else CheckedSAC would have fallen back to SB3's train
    _skip_unless_stacked_gemm_is_bitwise(models[3])
    assert PairedUpdate.supports(models[3]) and models[3].critic._stacked_layers  # the default ran PairedUpdate
    assert len({m._n_updates for m in models}) == 1 and models[0]._n_updates > 0
    sb3 = _state(models[0])
    for m in models[1:]:
        assert torch.equal(sb3, _state(m))
        assert m.logger.name_to_value == models[0].logger.name_to_value  # same losses, same keys
        assert all(p.requires_grad for p in m.critic.parameters()), "critics left frozen after train"


def test_lean_update_equals_sb3_train_on_a_fixed_buffer_at_the_study_settings():
    """50 updates in train calls of 8 (target update every 5th within a call, as SB3 counts),
    batch 128, on one filled buffer of 16 envs: SB3's SAC.train and sac.LeanUpdate agree bitwise."""
    from stable_baselines3 import SAC

    models = [cls("MlpPolicy", _BoxEnv(), buffer_size=64 * 16, batch_size=128, gradient_steps=8,
                  target_update_interval=5, seed=1, device="cpu",
                  policy_kwargs={"net_arch": [64, 64], "optimizer_kwargs": {"fused": True}})
              for cls in (SAC, agents.CheckedSAC)]
    rng = np.random.default_rng(0)
    fill = {name: rng.standard_normal(getattr(models[0].replay_buffer, name).shape)
            for name in ("observations", "next_observations", "actions", "rewards")}
    fill["dones"] = rng.random(models[0].replay_buffer.dones.shape) < 0.1
    for m in models:
        m.set_logger(configure(None, [""]))
        for name, value in fill.items():
            getattr(m.replay_buffer, name)[:] = value
        m.replay_buffer.pos = 50  # partly filled: rows are drawn from the first 50 steps only
        torch.manual_seed(2), np.random.seed(3)
        for n in (8, 8, 8, 8, 8, 8, 2):
            m.train(n, 128)
    assert models[0]._n_updates == models[1]._n_updates == 50
    assert torch.equal(_state(models[0]), _state(models[1]))


def _study_model(paired: bool, seed: int = 0, fill_seed: int = 0) -> agents.CheckedSAC:
    """A CheckedSAC at the study's SAC settings ([256, 256], batch 128, fused Adam) on Door-sized
    spaces, its 16-env buffer filled with random transitions (the same for the same fill_seed)."""
    s = SACConfig()
    model = agents.CheckedSAC("MlpPolicy", _BoxEnv(), buffer_size=64 * 16, batch_size=s.batch_size,
                              gradient_steps=s.gradient_steps, target_update_interval=s.target_update_interval,
                              learning_rate=s.learning_rate, tau=s.tau, gamma=s.gamma, seed=seed, device="cpu",
                              paired_critics=paired, policy_kwargs={"net_arch": list(s.net_arch),
                                                                    **agents._optimizer_kwargs(s)})
    model.set_logger(configure(None, [""]))
    rng = np.random.default_rng(fill_seed)
    buf = model.replay_buffer
    for name in ("observations", "next_observations", "actions", "rewards"):
        getattr(buf, name)[:] = rng.uniform(-1, 1, getattr(buf, name).shape)
    buf.dones[:] = rng.random(buf.dones.shape) < 0.01
    buf.full = True
    return model


def _train_calls(model, calls: int, seed: int) -> None:
    torch.manual_seed(seed), np.random.seed(seed)
    for _ in range(calls):
        model.train(model.gradient_steps, model.batch_size)


def _skip_unless_stacked_gemm_is_bitwise(model) -> None:
    """PairedUpdate runs only where its batched calls are bitwise the per-critic ones (sac.stacked_gemm_is_bitwise)."""
    from laser_lib.sac import stacked_gemm_is_bitwise

    if not stacked_gemm_is_bitwise(model.critic, model.batch_size):
        pytest.skip("this CPU's batched gemm differs from its per-matrix gemm at these shapes: PairedUpdate "
                    "falls back to LeanUpdate here")


def test_paired_update_equals_lean_update_bitwise_after_hundreds_of_updates():
    """PairedUpdate (both critics as one batched network) and LeanUpdate (hence SB3's SAC.train,
    tested above) at the study's sizes: after 320 updates on one fixed buffer the weights, target
    weights, entropy coefficient and Adam moments are bitwise the same, and so are the losses."""
    models = [_study_model(paired) for paired in (False, True)]
    _skip_unless_stacked_gemm_is_bitwise(models[1])
    for m in models:
        _train_calls(m, 40, seed=3)
    assert models[0]._n_updates == models[1]._n_updates == 320
    assert not hasattr(models[0].critic, "_stacked_layers") and models[1].critic._stacked_layers
    assert torch.equal(_state(models[0]), _state(models[1]))
    assert models[0].logger.name_to_value == models[1].logger.name_to_value
    # the SB3 parameters are views of the stacks: what the optimizer moved is what the bmm reads
    (w1, _), *_ = models[1].critic._stacked_layers
    assert models[1].critic.qf1[0].weight.data_ptr() == w1[1].data_ptr()


def test_paired_update_falls_back_where_the_batched_gemm_is_not_bitwise(monkeypatch):
    """On a BLAS whose batched product differs from its per-matrix one (here: bmm nudged by one ulp),
    the probe says so and CheckedSAC takes LeanUpdate, so the numbers stay LeanUpdate's."""
    from laser_lib import sac

    model = _study_model(paired=True)
    real = torch.bmm
    monkeypatch.setattr(torch, "bmm", lambda a, b: torch.nextafter(real(a, b), torch.tensor(float("inf"))))
    sac._stacked_gemm_probe.cache_clear()
    try:
        assert not sac.stacked_gemm_is_bitwise(model.critic, model.batch_size)
        assert sac.LeanUpdate.supports(model) and not sac.PairedUpdate.supports(model)
    finally:
        sac._stacked_gemm_probe.cache_clear()


def test_paired_update_models_save_load_and_resume_as_sb3_models(tmp_path):
    """A model trained on PairedUpdate saves an ordinary SB3 file: stable-baselines3's own SAC
    loads the same weights from it, and a CheckedSAC loaded from it continues bitwise as the
    model that saved it (and as a LeanUpdate model would)."""
    from stable_baselines3 import SAC

    model = _study_model(paired=True)
    _train_calls(model, 3, seed=1)
    model.save(tmp_path / "m.zip")
    plain = SAC.load(tmp_path / "m.zip", device="cpu")
    for a, b in zip(model.policy.state_dict().values(), plain.policy.state_dict().values()):
        assert torch.equal(a, b)
    resumed = {paired: agents.CheckedSAC.load(tmp_path / "m.zip", device="cpu", paired_critics=paired)
               for paired in (False, True)}
    fresh = _study_model(paired=True)  # only for the buffer, which the zip does not hold
    for m in (model, *resumed.values()):
        m.replay_buffer = fresh.replay_buffer
        m.set_logger(configure(None, [""]))
        _train_calls(m, 2, seed=2)
    assert torch.equal(_state(model), _state(resumed[True]))
    assert torch.equal(_state(model), _state(resumed[False]))


def test_lean_update_is_used_only_where_it_reproduces_sb3():
    import gymnasium as gym

    from laser_lib.sac import LeanUpdate

    small = dict(device="cpu", buffer_size=1024)
    assert LeanUpdate.supports(agents.CheckedSAC("MlpPolicy", _BoxEnv(), **small))
    assert not LeanUpdate.supports(agents.CheckedSAC("MlpPolicy", _BoxEnv(), use_sde=True, **small))
    assert not LeanUpdate.supports(agents.CheckedSAC("MlpPolicy", _BoxEnv(), optimize_memory_usage=True,
                                                     replay_buffer_kwargs={"handle_timeout_termination": False},
                                                     **small))
    with pytest.raises(ValueError, match="LeanUpdate covers"):
        LeanUpdate(agents.CheckedSAC("MlpPolicy", gym.make("Pendulum-v1"), use_sde=True, **small))


def test_nan_loss_in_the_lean_update_stops_training():
    model = agents.CheckedSAC("MlpPolicy", _BoxEnv(), buffer_size=64, batch_size=16, device="cpu", seed=0,
                              policy_kwargs={"net_arch": [16]})
    model.set_logger(configure(None, [""]))
    model.replay_buffer.rewards[:] = np.nan
    model.replay_buffer.full = True
    with pytest.raises(FloatingPointError, match=r"non-finite SAC (actor|critic)_loss \(nan\) at 0 env steps"):
        model.train(2, 16)
    assert all(p.requires_grad for p in model.critic.parameters())


class _BoxEnv:
    """Spaces only (46-dim observation, 8-dim action, as the study's Door): the fixed-buffer tests
    never step it. Built through DummyVecEnv so SB3 sizes its buffer for 16 envs."""

    def __new__(cls, n_envs: int = 16):
        import gymnasium as gym
        from stable_baselines3.common.vec_env import DummyVecEnv

        class Spaces(gym.Env):
            observation_space = gym.spaces.Box(-np.inf, np.inf, (46,), np.float32)
            action_space = gym.spaces.Box(-1.0, 1.0, (8,), np.float32)

            def reset(self, *, seed=None, options=None):
                return np.zeros(46, np.float32), {}

            def step(self, action):
                return np.zeros(46, np.float32), 0.0, False, False, {}

        return DummyVecEnv([Spaces] * n_envs)


def test_bf16_linear_matches_fp32_within_bf16_rounding_and_skips_frozen_weight_grads():
    from laser_lib.sac import _Bf16Linear

    torch.manual_seed(0)
    x = torch.randn(64, 32, requires_grad=True)
    layer = torch.nn.Linear(32, 16)
    y = _Bf16Linear.apply(x, layer.weight.detach().bfloat16(), layer.weight, layer.bias)
    ref = layer(x)
    assert y.dtype == torch.float32
    # bf16 keeps 8 significant bits: products of 32 terms agree to ~1% of their scale, not bitwise
    scale = ref.abs().max()
    assert 0 < (y - ref).abs().max() < 0.02 * scale
    g = torch.randn_like(y)
    (gx, gw, gb) = torch.autograd.grad(y, (x, layer.weight, layer.bias), g)
    (rx, rw, rb) = torch.autograd.grad(ref, (x, layer.weight, layer.bias), g)
    assert (gx - rx).abs().max() < 0.02 * rx.abs().max() and (gw - rw).abs().max() < 0.02 * rw.abs().max()
    assert torch.equal(gb, rb)  # the bias gradient is a plain fp32 sum
    layer.weight.requires_grad_(False)
    y = _Bf16Linear.apply(x, layer.weight.bfloat16(), layer.weight, layer.bias)
    y.backward(g)
    assert layer.weight.grad is None and x.grad is not None


def test_bf16_update_runs_and_moves_the_weights():
    from laser_lib.sac import Bf16LeanUpdate

    model = agents.CheckedSAC("MlpPolicy", _BoxEnv(), buffer_size=64 * 16, batch_size=32, device="cpu", seed=0,
                              policy_kwargs={"net_arch": [32, 32]})
    model.set_logger(configure(None, [""]))
    rng = np.random.default_rng(0)
    model.replay_buffer.observations[:] = rng.standard_normal(model.replay_buffer.observations.shape)
    model.replay_buffer.full = True
    before = torch.cat([p.detach().flatten().clone() for p in model.policy.parameters()])
    means = Bf16LeanUpdate(model).train(4, 32)
    after = torch.cat([p.detach().flatten() for p in model.policy.parameters()])
    assert set(means) == {"actor_loss", "critic_loss", "ent_coef_loss", "ent_coef"}
    assert all(np.isfinite(v) for v in means.values()) and not torch.equal(before, after)


def test_a_resumed_laser_run_reuses_its_fitted_laser_and_refuses_one_of_another_config(tmp_path, experts,
                                                                                        monkeypatch):
    import dataclasses

    from laser_lib import configs, experiments
    from laser_lib.laser import Laser

    expert_dir = tmp_path / "experts" / "door-s0"
    collect(experts["door"], "door", episodes=3, n_envs=2, progress=False, **SHORT).save(expert_dir / "expert.npz")
    cfg = configs.OfflineConfig(task="door", run_dir=str(tmp_path / "run"), experts_root=str(tmp_path / "experts"),
                                laser_epochs=2, laser_hidden=16, laser_batch_size=32)
    first, history = experiments.fit_offline_laser(cfg)
    weights = {k: v.clone() for k, v in first.state_dict().items()}

    def no_fit(self, data):
        raise AssertionError("fitted again")

    with monkeypatch.context() as m:  # a resume: the run's laser.pt is read, not fitted again
        m.setattr(Laser, "fit", no_fit)
        again, history_again = experiments.fit_offline_laser(cfg)
    assert all(torch.equal(weights[k], v) for k, v in again.state_dict().items())
    pd.testing.assert_frame_equal(history, history_again)
    cfg.laser_path.unlink()  # the reuse rests on this: a refit of the same config gives the same bits
    refit, _ = experiments.fit_offline_laser(cfg)
    assert all(torch.equal(weights[k], v) for k, v in refit.state_dict().items())

    other = dataclasses.replace(cfg, laser_epochs=3)
    with monkeypatch.context() as m:  # SAC checkpoints trained in the old space: refuse
        m.setattr(experiments, "latest_checkpoint", lambda run_dir: run_dir / "checkpoints" / "step_1")
        with pytest.raises(ValueError, match="another LASER config"):
            experiments.fit_offline_laser(other)
    refitted, _ = experiments.fit_offline_laser(other)  # no checkpoint yet: fitted anew
    assert refitted.config.epochs == 3 and Laser.load(cfg.laser_path).config.epochs == 3


def test_rollout_clips_of_runs_without_their_final_policy_are_refused_before_any_work(tmp_path):
    from laser_lib import configs, experiments

    cfg = configs.QualitativeConfig(run_dir=str(tmp_path / "qual"), laser_path=str(tmp_path / "none.pt"),
                                    clip_runs=[str(tmp_path / "offline/door-CDVAE-s0")])
    with pytest.raises(FileNotFoundError, match="door-CDVAE-s0/actor.pt"):
        experiments.run_qualitative(cfg)
    assert not (tmp_path / "qual").exists()  # refused before anything was computed or written


def test_a_laser_run_in_a_box_of_encoder_mean_stds_with_the_prior_warmup(tmp_path, experts):
    """issue 41's knobs through the notebook's config: SAC acts in laser_space.pt, laser.pt's
    weights with the box mean +- 1.5 stds, and its warm-up samples the prior (run.json)."""
    import json

    from laser_lib import configs, experiments
    from laser_lib.laser import Laser

    expert_dir = tmp_path / "experts" / "door-s0"
    collect(experts["door"], "door", episodes=3, n_envs=2, progress=False, **SHORT).save(expert_dir / "expert.npz")
    cfg = configs.OfflineConfig(task="door", run_dir=str(tmp_path / "run"), experts_root=str(tmp_path / "experts"),
                                laser_epochs=2, laser_hidden=16, laser_batch_size=32, total_steps=200, n_envs=2,
                                vec_env="dummy", horizon=20, eval_every=100, eval_episodes=1, checkpoint_every=100,
                                sac_hidden=32, sac_batch_size=16, sac_gradient_steps=1, sac_learning_starts=50,
                                sac_buffer_size=5000, latent_box_sds=1.5, sac_warmup="prior")
    curve = experiments.run_offline(cfg)["curve"]
    check_curve(curve, 200)
    fitted, space = Laser.load(cfg.laser_path), Laser.load(tmp_path / "run" / "laser_space.pt")
    mean, std = fitted.latent_mu_stats()
    np.testing.assert_allclose(space.latent_box()[0], mean - 1.5 * std, rtol=1e-5)
    np.testing.assert_allclose(space.latent_box()[1], mean + 1.5 * std, rtol=1e-5)
    assert not np.allclose(fitted.latent_box()[1], space.latent_box()[1])  # laser.pt keeps the quantile box
    assert all(torch.equal(v, space.state_dict()[k]) for k, v in fitted.state_dict().items() if k.startswith("decoder"))
    run = json.loads((tmp_path / "run" / "run.json").read_text())
    assert run["sac"]["warmup"] == "prior" and run["laser_path"].endswith("laser_space.pt")


def test_save_policy_keeps_the_weights_and_drops_only_the_optimizers_moments(tmp_path):
    """The final model as committed (agents.save_policy): SB3 loads it, its policy's weights and
    deterministic actions equal the model's, it is smaller than SB3's own save, and the model in
    memory keeps its optimizers' moments."""
    import torch
    from stable_baselines3 import SAC

    from laser_lib.agents import save_policy
    from laser_lib.envs import make_env

    env = make_env("door", seed=0, horizon=20)
    model = SAC("MlpPolicy", env, policy_kwargs={"net_arch": [32]}, learning_starts=10, batch_size=8, seed=0,
                device="cpu")
    model.learn(40)
    moments = len(model.critic.optimizer.state)
    assert moments > 0
    model.save(tmp_path / "full.zip")
    slim = SAC.load(save_policy(model, tmp_path / "slim.zip"), device="cpu")
    assert (tmp_path / "slim.zip").stat().st_size < (tmp_path / "full.zip").stat().st_size
    ours, theirs = model.policy.state_dict(), slim.policy.state_dict()
    assert ours.keys() == theirs.keys() and all(torch.equal(ours[k], theirs[k]) for k in ours)
    obs = np.stack([env.reset(seed=s)[0] for s in range(3)])
    np.testing.assert_array_equal(model.predict(obs, deterministic=True)[0], slim.predict(obs, deterministic=True)[0])
    assert len(model.critic.optimizer.state) == moments and len(slim.critic.optimizer.state) == 0
    env.close()
