"""Online LASER (laser_lib.online): gradient flow, the bounded decoder under the actor loss, the
fitted and refitted space, latent entropy, save/load, smoke runs."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pandas as pd
import pytest
import torch
from stable_baselines3.common.logger import configure

from laser_lib import agents
from laser_lib.agents import SACConfig, TrainConfig, train
from laser_lib.laser import PRIOR_BOX, Laser
from laser_lib.online import NORMALISER_LOG, OnlineConfig, OnlineLaserSAC
from test_policy_stats import check_where_it_acts

torch.set_num_threads(1)

OBS_DIM, ACT_DIM, SR_DIM, K = 10, 6, 5, 3  # toy env: k = 3 differs from d_a = 6 on purpose
TINY_SAC = SACConfig(net_arch=(32, 32), learning_starts=200, batch_size=32, gradient_steps=1, buffer_size=10_000)
TINY_ONLINE = {"hidden_sizes": [32, 32], "batch_size": 64, "laser_starts": 200, "laser_every": 1,
               "laser_steps": 2, "learning_rate": 3e-3}
SHORT = {"horizon": 40}


class ToyEnv(gym.Env):
    """Fast stand-in: obs (10,), the first 5 dims move with the first 5 action dims."""

    observation_space = gym.spaces.Box(-np.inf, np.inf, (OBS_DIM,), np.float32)
    action_space = gym.spaces.Box(-1.0, 1.0, (ACT_DIM,), np.float32)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.s, self.t = self.np_random.normal(size=OBS_DIM).astype(np.float32), 0
        return self.s.copy(), {}

    def step(self, action):
        self.s[:SR_DIM] += 0.1 * np.asarray(action[:SR_DIM], np.float32)
        self.t += 1
        return self.s.copy(), float(-np.square(action).sum()), False, self.t >= 20, {}


def toy_model(seed: int = 0, **online) -> OnlineLaserSAC:
    """A toy OnlineLaserSAC with 64 uniform transitions; no LASER warm-up unless asked for."""
    cfg = OnlineConfig(latent_dim=K, hidden_sizes=(16, 16), batch_size=16,
                       **{"laser_warmup_steps": 0, **online})
    model = OnlineLaserSAC("MlpPolicy", ToyEnv(), online=cfg, task=None, robot_state_dim=SR_DIM,
                           learning_starts=0, batch_size=16, policy_kwargs={"net_arch": [16, 16]},
                           seed=seed, device="cpu")
    model.set_logger(configure(None, [""]))
    rng = np.random.default_rng(seed)
    for _ in range(64):  # random transitions, as SAC's uniform warm-up would give
        obs = rng.normal(size=(1, OBS_DIM)).astype(np.float32)
        model.replay_buffer.add(obs, obs + 0.1, rng.uniform(-1, 1, (1, ACT_DIM)).astype(np.float32),
                                rng.normal(size=1), np.zeros(1), [{}])
    return model


def params_of(module: torch.nn.Module) -> dict[str, torch.Tensor]:
    return {k: v.detach().clone() for k, v in module.state_dict().items()}


def same(a: dict[str, torch.Tensor], b: dict[str, torch.Tensor]) -> bool:
    return all(torch.equal(a[k], b[k]) for k in a)


@pytest.mark.parametrize("decoder_grad", [True, False])
def test_actor_update_moves_decoder_only_with_decoder_grad(decoder_grad):
    model = toy_model(decoder_grad=decoder_grad, laser_starts=10**9)  # LASER updates off
    laser = model.laser
    assert model.actor.laser is laser  # one module: the policy's decoder IS LASER's decoder
    before = {name: params_of(getattr(laser, name)) for name in ("encoder", "decoder", "transition")}
    head_before = params_of(model.actor.mu)
    model.train(gradient_steps=1, batch_size=16)
    assert model._n_laser_updates == 0
    assert not same(head_before, params_of(model.actor.mu))  # the head learns in both cases
    assert same(before["encoder"], params_of(laser.encoder))
    assert same(before["transition"], params_of(laser.transition))
    assert same(before["decoder"], params_of(laser.decoder)) != decoder_grad
    if not decoder_grad:
        assert all(p.grad is None for p in laser.decoder.parameters())  # nothing accumulated


def test_laser_phase_trains_all_three_networks_and_is_logged():
    model = toy_model(decoder_grad=False, laser_starts=0, laser_every=1, laser_steps=3)
    before = {name: params_of(getattr(model.laser, name)) for name in ("encoder", "decoder", "transition")}
    model.train(gradient_steps=2, batch_size=16)
    assert model._n_laser_updates == 6 and bool(model.laser.normalisers_fitted)
    assert all(not same(before[n], params_of(getattr(model.laser, n))) for n in before)
    log = model.pop_laser_log()
    terms = ("laser_rec", "laser_dyn", "laser_kl", "laser_edge_frac", "laser_box_halfwidth")
    assert set(log) == {*terms, "laser_kl_dims", "laser_refit_shift", *NORMALISER_LOG}
    assert set(log) <= set(agents.CURVE_COLUMNS)
    assert all(np.isfinite(log[k]) for k in terms)
    kl_dims = [float(v) for v in log["laser_kl_dims"].split(";")]
    assert len(kl_dims) == K and np.isclose(sum(kl_dims), log["laser_kl"], rtol=1e-3)
    again = model.pop_laser_log()  # reset: no update since, the box is still there
    assert all(np.isnan(again[k]) for k in terms if k != "laser_box_halfwidth")
    assert np.isnan(again["laser_kl_dims"]) and again["laser_box_halfwidth"] > 0


def test_entropy_is_on_the_latent_gaussian():
    model = toy_model()
    assert model.target_entropy == -K
    obs = torch.randn(7, OBS_DIM)
    torch.manual_seed(1)
    u, log_prob = model.actor.latent_action_log_prob(obs)
    torch.manual_seed(1)
    action, log_prob_a = model.actor.action_log_prob(obs)
    assert u.shape == (7, K) and log_prob.shape == (7,) and action.shape == (7, ACT_DIM)
    torch.testing.assert_close(log_prob, log_prob_a)
    assert action.abs().max() <= 1.0
    mean, log_std, _ = model.actor.get_action_dist_params(obs)  # tanh-Gaussian density over k dims
    g = torch.atanh(u.clamp(-1 + 1e-6, 1 - 1e-6))
    expected = torch.distributions.Normal(mean, log_std.exp()).log_prob(g).sum(-1) \
        - torch.log(1 - u.pow(2) + 1e-6).sum(-1)
    torch.testing.assert_close(log_prob, expected, atol=1e-3, rtol=1e-3)


def test_nan_loss_raises_naming_the_loss():
    model = toy_model(laser_starts=10**9)
    model.replay_buffer.rewards[:] = np.nan
    with pytest.raises(FloatingPointError, match="critic"):
        model.train(gradient_steps=1, batch_size=16)
    model = toy_model(laser_starts=0)
    with torch.no_grad():
        model.laser.decoder[0].weight.fill_(np.nan)
    with pytest.raises(FloatingPointError, match="LASER"):
        model.train(gradient_steps=1, batch_size=16)


def test_save_load_keeps_laser_its_optimiser_and_schedule(tmp_path):
    model = toy_model(laser_starts=0, laser_every=2)
    model.train(gradient_steps=5, batch_size=16)
    model.save(tmp_path / "m.zip")
    loaded = OnlineLaserSAC.load(tmp_path / "m.zip", env=ToyEnv(), device="cpu")
    assert same(params_of(model.laser), params_of(loaded.laser))  # E, D, T and normalisers
    assert bool(loaded.laser.normalisers_fitted)
    for a, b in zip(model.laser_optimizer.state.values(), loaded.laser_optimizer.state.values()):
        assert torch.equal(a["exp_avg"], b["exp_avg"]) and torch.equal(a["step"], b["step"])
    assert len(loaded.laser_optimizer.state) == len(model.laser_optimizer.state) > 0
    assert (loaded._since_laser, loaded._n_laser_updates, loaded._next_refit, loaded._n_refits) == \
        (model._since_laser, model._n_laser_updates, model._next_refit, model._n_refits)
    np.testing.assert_equal(loaded._laser_sums, model._laser_sums)
    np.testing.assert_equal(loaded._warmup_rows, model._warmup_rows)  # the box's rows (box_data)
    assert model._warmup_rows is not None
    assert loaded.online == model.online and loaded.target_entropy == -K
    assert {id(p) for p in loaded.laser_optimizer.param_groups[0]["params"]} == \
        {id(p) for p in loaded.laser.parameters()}  # the optimiser steps the loaded LASER
    obs = np.random.default_rng(0).normal(size=(3, OBS_DIM)).astype(np.float32)
    np.testing.assert_array_equal(model.predict(obs, deterministic=True)[0],
                                  loaded.predict(obs, deterministic=True)[0])


def test_seed_changes_the_laser_log():
    logs = []
    for seed in (0, 0, 1):
        model = toy_model(seed=seed, laser_starts=0)
        model.train(gradient_steps=3, batch_size=16)
        logs.append(model.pop_laser_log())
    np.testing.assert_equal(logs[0], logs[1])  # NaN (no refit yet) counts as equal here
    assert logs[0]["laser_rec"] != logs[2]["laser_rec"]


def _drive(actor, obs: torch.Tensor, target: float, steps: int) -> list[torch.Tensor]:
    """``steps`` actor-optimiser steps on the loss ||a - target||^2 (a stand-in critic whose best
    action is ``target`` in every dim); returns the decoded actions seen at each step."""
    seen = []
    for _ in range(steps):
        a = actor(obs, deterministic=True)  # what the env is sent: no clipping after this
        loss = (a - target).pow(2).sum(-1).mean()
        actor.optimizer.zero_grad()
        loss.backward()
        actor.optimizer.step()
        seen.append(a.detach())
    return seen


def _sgd_probe(actor, obs: torch.Tensor, target: float) -> tuple[float, float, float]:
    """(gradient norm, loss, loss after a step of norm 0.1 along -gradient) for ||a - target||^2."""
    loss = (actor(obs, deterministic=True) - target).pow(2).sum(-1).mean()
    every = actor.policy_parameters()
    grads_all = torch.autograd.grad(loss, every, allow_unused=True)  # log_std: unused if deterministic
    params, grads = zip(*[(p, g) for p, g in zip(every, grads_all) if g is not None])
    norm = torch.sqrt(sum(g.pow(2).sum() for g in grads))
    with torch.no_grad():
        for p, g in zip(params, grads):
            p.sub_(0.1 * g / norm)
        after = (actor(obs, deterministic=True) - target).pow(2).sum(-1).mean()
    return norm.item(), loss.item(), after.item()


@pytest.mark.parametrize("output", ["tanh", "linear"])
def test_actor_loss_toward_outside_the_box(output):
    """400 actor steps toward a = 2 (outside [-1, 1]): the tanh decoder's output stays inside and
    its gradient still moves it back when the target moves inside. The "linear" decoder behind the
    straight-through clamp (the earlier design) is the contrast: its clamped output sticks at the
    edge, the gradient moves only the unclamped value beyond it."""
    model = toy_model(laser_starts=10**9, decoder_output=output)
    model.laser.fit_normalisers(model._replay_rows())
    obs = torch.as_tensor(np.random.default_rng(0).normal(size=(64, OBS_DIM)), dtype=torch.float32)
    seen = _drive(model.actor, obs, target=2.0, steps=400)
    assert max(a.abs().max().item() for a in seen) <= 1.0  # never outside the box, before any clip
    assert seen[-1].mean() > seen[0].mean()  # it went toward the target
    at_edge = seen[-1].mean().item()
    norm, loss, after = _sgd_probe(model.actor, obs, target=0.0)  # now the best action is inside
    assert norm > 0  # straight-through gives a gradient in both designs ...
    back = _drive(model.actor, obs, target=0.0, steps=100)[-1].mean().item()
    if output == "tanh":  # ... but only here does following it move the action inside
        assert after < loss and back < at_edge
    else:
        raw = model.laser._decode_raw(model.laser._norm_s(obs[:, :SR_DIM]), torch.zeros(64, K))
        assert raw.max() > 1.0 and after == loss and back == at_edge


def test_first_fit_warms_up_then_the_policy_acts_in_the_fitted_box(tmp_path):
    model = toy_model(laser_starts=0, laser_every=1, laser_steps=1, laser_warmup_steps=20, refit_every=0)
    model.train(gradient_steps=1, batch_size=16)
    assert model._n_laser_updates == 21 and model._next_refit is None
    low, high = model.laser.latent_box()
    assert not (np.allclose(low, -PRIOR_BOX) and np.allclose(high, PRIOR_BOX))  # fitted on mu
    obs = torch.randn(5, OBS_DIM)
    with torch.no_grad():  # u = +-1 -> the corners of LASER's own box
        for u, z in ((1.0, high), (-1.0, low)):
            a = model.actor.decode_latent(obs, torch.full((5, K), u))
            want = model.laser.decode_torch(obs[:, :SR_DIM], torch.as_tensor(z).expand(5, K))
            torch.testing.assert_close(a, want)
    saved = Laser.load(model.save_laser(tmp_path / "laser.pt"))
    np.testing.assert_array_equal(saved.latent_box()[0], low)  # the box the policy used,
    np.testing.assert_array_equal(saved.latent_box()[1], high)  # not a refit at save time
    # the curves' latent columns read the z that the deterministic policy decodes
    obs_np = obs.numpy()
    z = model.latent_actions(obs_np)
    assert z.shape == (5, K) and ((z >= low) & (z <= high)).all()
    np.testing.assert_allclose(model.laser.decode(obs_np[:, :SR_DIM], z.astype(np.float32)),
                               model.predict(obs_np, deterministic=True)[0], atol=1e-6)
    assert not np.allclose(saved.latent_mu_stats()[1], 1.0)  # the encoder means' std, fitted with the box


@pytest.mark.parametrize("fit_box,box_data", [(True, "warmup"), (True, "replay"), (False, "warmup")])
def test_space_is_refitted_on_schedule(fit_box, box_data, monkeypatch):
    model = toy_model(laser_starts=0, laser_every=1, refit_every=100, fit_latent_box=fit_box,
                      box_data=box_data)
    model.train(gradient_steps=1, batch_size=16)  # first fit at num_timesteps = 0
    assert model._next_refit == 100 and model._n_refits == 0
    box_rows = []  # the rows each box fit encodes
    real_fit = model.laser.fit_latent_box
    monkeypatch.setattr(model.laser, "fit_latent_box", lambda rows: (box_rows.append(rows), real_fit(rows)))
    rng = np.random.default_rng(1)
    for _ in range(64):  # the policy's later data: narrower actions than the warm-up's
        obs = rng.normal(size=(1, OBS_DIM)).astype(np.float32)
        model.replay_buffer.add(obs, obs + 0.1, 0.2 * rng.uniform(-1, 1, (1, ACT_DIM)).astype(np.float32),
                                rng.normal(size=1), np.zeros(1), [{}])
    std, box = model.laser.action_std.clone(), model.laser.latent_box()
    model.pop_laser_log()
    model.num_timesteps = 99
    model.train(gradient_steps=1, batch_size=16)
    assert model._n_refits == 0 and torch.equal(std, model.laser.action_std)  # not due yet
    model.num_timesteps = 100
    model.train(gradient_steps=1, batch_size=16)
    assert model._n_refits == 1 and model._next_refit == 200
    assert not torch.allclose(std, model.laser.action_std)  # normalisers follow the data
    log = model.pop_laser_log()
    if fit_box:
        assert not np.allclose(box[1], model.laser.latent_box()[1]) and np.isfinite(log["laser_refit_shift"])
        (rows,) = box_rows
        if box_data == "warmup":  # the first fit's 64 uniform rows, kept
            assert len(rows["action"]) == 64 and rows["action"] is model._warmup_rows["action"]
        else:  # the newest replay rows: the 64 narrow ones first, then the warm-up's
            assert len(rows["action"]) == 128 and np.abs(rows["action"][:64]).max() <= 0.2
    else:
        np.testing.assert_array_equal(model.laser.latent_box()[1], np.full(K, PRIOR_BOX, np.float32))
        assert np.isnan(log["laser_refit_shift"])


def test_latent_box_sds_sets_every_fitted_box_to_that_many_encoder_mean_stds():
    """Issue 41's box knob in the online LASER: at the first fit and at each refit the box is the
    encoder means' mean +- latent_box_sds of their stds (Laser.set_latent_box_sds), narrower than
    the quantile box of the same fit; 0 keeps the quantile box."""
    quantile = toy_model(laser_starts=0, laser_every=1, refit_every=100)
    narrow = toy_model(laser_starts=0, laser_every=1, refit_every=100, latent_box_sds=1.5)
    for model in (quantile, narrow):
        model.train(gradient_steps=1, batch_size=16)  # first fit
    for refit in (False, True):
        if refit:
            for model in (quantile, narrow):
                model.num_timesteps = 100
                model.train(gradient_steps=1, batch_size=16)
                assert model._n_refits == 1
        mean, std = narrow.laser.latent_mu_stats()
        low, high = narrow.laser.latent_box()
        np.testing.assert_allclose(low, mean - 1.5 * std, rtol=1e-5, atol=1e-6)
        np.testing.assert_allclose(high, mean + 1.5 * std, rtol=1e-5, atol=1e-6)
        q_low, q_high = quantile.laser.latent_box()
        assert ((q_high - q_low) > (high - low)).all()  # the quantile box spans ~+-3.3 stds
    with pytest.raises(ValueError, match="fit_latent_box"):
        OnlineConfig(latent_box_sds=2.0, fit_latent_box=False)
    # the notebook's config passes it on, keeps the identity of runs made before it at 0, and
    # refuses it on the original space (no latent box there)
    from laser_lib import configs

    assert configs.OnlineConfig(latent_box_sds=2.0).online_settings()["latent_box_sds"] == 2.0
    assert "latent_box_sds" not in configs.OnlineConfig().request_config()
    with pytest.raises(ValueError, match="original space has none"):
        configs.OnlineConfig(variant="original", latent_box_sds=2.0)


def test_normaliser_log_reads_the_normalisers_and_eq1_weight():
    """The curve's normaliser columns are the fitted std's extremes and b_rec / min(action std)^2,
    the weight Eq. 1 (Laser.loss_terms) gives the narrowest action entry; NaN before any fit."""
    model = toy_model(laser_starts=0)
    assert all(np.isnan(v) for v in model.normaliser_log().values())
    rows = model._replay_rows()
    rows["action"][:, 2] = 0.5 + 0.02 * rows["action"][:, 2]  # entry 2: std ~0.012 instead of ~0.58
    model.laser.fit_normalisers(rows)
    log = model.normaliser_log()
    a_std, s_std = rows["action"].std(0), rows["robot_state"].std(0)
    np.testing.assert_allclose([log["laser_action_std_min"], log["laser_action_std_max"]],
                               [a_std[2], a_std.max()], rtol=1e-5)
    np.testing.assert_allclose([log["laser_state_std_min"], log["laser_state_std_max"]],
                               [s_std.min(), s_std.max()], rtol=1e-5)
    np.testing.assert_allclose(log["laser_rec_weight_max"], 1 / a_std[2] ** 2, rtol=1e-4)


def refit_after_pinned_rows(model: OnlineLaserSAC, rng: np.random.Generator, jitter: float) -> None:
    """Add 64 policy rows whose action entry 2 sits at the box's edge (-1 + jitter x U(0, 1)), then
    train once at env step 100, where the refit (refit_every=100) is due; exactly one refit ran."""
    for _ in range(64):
        obs = rng.normal(size=(1, OBS_DIM)).astype(np.float32)
        action = rng.uniform(-1, 1, (1, ACT_DIM)).astype(np.float32)
        action[0, 2] = -1.0 + jitter * rng.uniform()
        model.replay_buffer.add(obs, obs + 0.1, action, rng.normal(size=1), np.zeros(1), [{}])
    model.num_timesteps = 100
    model.train(gradient_steps=1, batch_size=16)
    assert model._n_refits == 1


@pytest.mark.parametrize("refit_rows", ["buffer", "newest"])
def test_a_refit_after_the_policy_saturates_an_action_entry(refit_rows):
    """The first study's Wipe divergence (issue 38): the policy holds an action entry at the box's
    edge, so the newest rows hold it near-constant. Refitted on them ("newest"), the normaliser's
    std of that entry collapses and Eq. 1 weighs it by 1/std^2 on batches drawn from the whole
    buffer, where the entry still spreads: predicting the buffer's mean action then scores far
    above d_a. Refitted on the whole buffer (the default), the weight is that of the rows LASER
    trains on, and the mean action scores d_a exactly."""
    model = toy_model(laser_starts=0, laser_every=1, refit_every=100, refit_rows=refit_rows, box_window=64,
                      action_std_floor=0.0)  # no floor: the mechanism alone
    model.train(gradient_steps=1, batch_size=16)  # first fit: the 64 uniform warm-up rows
    weight_before = model.normaliser_log()["laser_rec_weight_max"]
    refit_after_pinned_rows(model, np.random.default_rng(1), jitter=1e-3)
    a = model._replay_rows()["action"].astype(np.float64)  # the 128 rows LASER's batches come from
    std = model.laser.action_std.double().numpy()
    mean_score = (((a - a.mean(0)) / std) ** 2).mean(0).sum()  # Eq. 1 of the buffer's mean action
    weight = model.normaliser_log()["laser_rec_weight_max"]
    if refit_rows == "buffer":
        np.testing.assert_allclose(std, a.std(0), rtol=1e-5)
        np.testing.assert_allclose(mean_score, ACT_DIM, rtol=1e-4)
        assert weight < 2 * weight_before  # entry 2: half its rows at -1, half uniform: spread stays
    else:  # the first study's rule: entry 2's std is the floor, its weight ~10^6
        assert std[2] < 1e-3 * 1.01 and weight > 1e4 * weight_before
        assert mean_score > 1e4 * ACT_DIM


def test_the_std_floor_caps_eq1s_weight_once_the_buffer_holds_only_a_pinned_entry():
    """After the replay buffer is full, the whole-buffer refit reads only the policy's rows (issue 38:
    Exp3's Wipe runs pass 1M): an entry it holds at the box's edge there is near-constant. Without the
    floor that entry's std falls to laser.STD_FLOOR and Eq. 1 weighs it ~10^6; with the default floor
    (0.1 of the half-width 1) its std is 0.1 and its weight 100. The other entries keep the data's std."""
    rng = np.random.default_rng(2)
    weights, stds = {}, {}
    for floor in (0.0, OnlineConfig().action_std_floor):
        model = toy_model(laser_starts=0, laser_every=1, refit_every=100, action_std_floor=floor)
        model.train(gradient_steps=1, batch_size=16)  # first fit: the 64 uniform warm-up rows
        model.replay_buffer.reset()  # the buffer has turned over: only the policy's rows are left
        refit_after_pinned_rows(model, rng, jitter=1e-4)
        stds[floor] = model.laser.action_std.double().numpy()
        weights[floor] = model.normaliser_log()["laser_rec_weight_max"]
        a = model._replay_rows()["action"].astype(np.float64)
        others = [j for j in range(ACT_DIM) if j != 2]
        np.testing.assert_allclose(stds[floor][others], a.std(0)[others], rtol=1e-5)
    assert stds[0.0][2] == pytest.approx(1e-3) and weights[0.0] > 1e5
    assert stds[0.1][2] == pytest.approx(0.1) and weights[0.1] == pytest.approx(100.0, rel=1e-5)


@pytest.mark.parametrize("name,then,now", [("action_std_floor", 0.0, 0.2), ("latent_box_sds", 0.0, 2.0)])
def test_a_checkpoint_pickled_before_a_field_resumes_with_the_value_it_had(name, then, now):
    """OnlineConfig pickled before a field existed (action_std_floor: issue 38's validation runs,
    the first study's; latent_box_sds: every run before issue 41's choice) unpickles with the value
    those runs had, not today's default."""
    import pickle

    cfg = OnlineConfig()
    del cfg.__dict__[name]  # what such a pickle holds
    assert getattr(pickle.loads(pickle.dumps(cfg)), name) == then
    assert getattr(pickle.loads(pickle.dumps(OnlineConfig(**{name: now}))), name) == now


def test_online_config_refuses_bad_schedules():
    for bad in ({"refit_every": -1}, {"laser_warmup_steps": -5}, {"latent_half_width": 0.0},
                {"decoder_output": "clip"}, {"box_data": "expert"}, {"refit_rows": "window"},
                {"action_std_floor": 1.0}, {"action_std_floor": -0.1}, {"latent_box_sds": -1.0},
                {"latent_box_sds": float("nan")}):
        with pytest.raises(ValueError, match=next(iter(bad))):
            OnlineConfig(**bad)


# ------------------------------------------------------------------ robosuite smoke runs
def online_config(tmp_path, task, name, **kw) -> TrainConfig:
    base = dict(task=task, run_dir=str(tmp_path / name), action_space="online", variant="online-CDVAE",
                total_steps=1600, n_envs=4, eval_every=400, eval_episodes=1, checkpoint_every=800,
                vec_env="dummy", env_overrides=SHORT, sac=TINY_SAC, online=TINY_ONLINE)
    return TrainConfig(**{**base, **kw})


class Interrupt(Exception):
    pass


@pytest.mark.parametrize("base,transfer", [("door", "door_damped"), ("wipe", "wipe_circles")])
def test_online_run_resume_and_transfer(tmp_path, monkeypatch, base, transfer):
    cfg = online_config(tmp_path, base, "online")
    real_save = agents._save_checkpoint

    def save_then_crash(*args, **kwargs):
        real_save(*args, **kwargs)
        raise Interrupt

    monkeypatch.setattr(agents, "_save_checkpoint", save_then_crash)
    with pytest.raises(Interrupt):
        train(cfg)
    monkeypatch.setattr(agents, "_save_checkpoint", real_save)
    curve = train(cfg, resume=True)
    assert curve["env_steps"].tolist() == [0, 400, 800, 1200, 1600]
    assert np.isfinite(curve["return_mean"]).all()
    rec = curve["laser_rec"].to_numpy()
    assert np.isnan(rec[0]) and np.isfinite(rec[1:]).all()  # no LASER update before step 0
    check_where_it_acts(curve)
    norms = curve[list(NORMALISER_LOG)].to_numpy()  # the normalisers from the first LASER phase on
    assert np.isnan(norms[0]).all() and np.isfinite(norms[1:]).all() and (norms[1:] > 0).all()
    np.testing.assert_allclose(curve["laser_rec_weight_max"][1:], 1 / curve["laser_action_std_min"][1:] ** 2)
    print(f"{base}: laser_rec per evaluation {np.round(rec, 3).tolist()}")
    laser = Laser.load(tmp_path / "online" / "laser_final.pt", expected_task=base)
    assert not (tmp_path / "online" / "actor.pt").exists()  # its actor holds its LASER: SB3's Actor.load cannot rebuild it
    # Eq. 1 in standardised units: predicting the mean action scores d_a (an untrained tanh decoder
    # about that); the warm-up (laser_warmup_steps) has LASER below it before the policy acts.
    assert (rec[1:] < laser.action_dim).all(), f"LASER reconstruction not better than the mean: {rec}"
    low, high = laser.latent_box()
    assert not (np.allclose(low, -PRIOR_BOX) and np.allclose(high, PRIOR_BOX))  # fitted on replay
    a = laser.decode(np.zeros((2, laser.robot_state_dim), np.float32), np.stack([low, high]))
    assert a.shape == (2, laser.action_dim) and np.isfinite(a).all()
    tcfg = online_config(tmp_path, transfer, "transfer", action_space="laser", variant="online-laser",
                         laser_path=str(tmp_path / "online" / "laser_final.pt"), total_steps=300,
                         eval_every=300, checkpoint_every=300, online={})
    t_curve = train(tcfg)
    assert t_curve["env_steps"].tolist() == [0, 300] and np.isfinite(t_curve["return_mean"]).all()
    check_where_it_acts(t_curve)


def test_same_seed_same_online_curve(tmp_path):
    cfg = dict(total_steps=400, eval_every=200, checkpoint_every=10_000, seed=3)
    a = train(online_config(tmp_path, "door", "a", **cfg))
    b = train(online_config(tmp_path, "door", "b", **cfg))
    cols = ["env_steps", "return_mean", "return_std", "success_rate", "laser_rec", "laser_dyn", "laser_kl",
            "laser_kl_dims", "laser_edge_frac", "laser_box_halfwidth"]
    pd.testing.assert_frame_equal(a[cols], b[cols])
    assert np.isnan(a["laser_rec"].iloc[1]) and np.isfinite(a["laser_rec"].iloc[2:]).all()  # after warm-up


def test_kl_per_dim_reads_the_curve_column():
    from laser_lib.online_plots import kl_per_dim

    curve = pd.DataFrame({"env_steps": [0, 2000, 4000], "laser_kl_dims": [np.nan, "1.5;0.25", "2;0.5"]})
    out = kl_per_dim(curve)
    assert list(out.columns) == ["env_steps", "kl_0", "kl_1"]
    np.testing.assert_array_equal(out.to_numpy(), [[2000, 1.5, 0.25], [4000, 2.0, 0.5]])
    assert kl_per_dim(pd.DataFrame({"env_steps": [0]})).columns.tolist() == ["env_steps"]  # no LASER


def test_plot_laser_space_draws_the_normalisers_when_the_curve_has_them(tmp_path):
    import matplotlib

    matplotlib.use("Agg")
    from laser_lib.online_plots import plot_laser_space

    curve = pd.DataFrame({"env_steps": [0, 2000, 4000], "laser_kl_dims": [np.nan, "1.5;0.25", "2;0.5"],
                          "laser_edge_frac": [np.nan, 0.5, 0.9], "laser_box_halfwidth": [3.0, 2.0, 2.5],
                          "laser_refit_shift": [np.nan, np.nan, 0.1]})
    old = plot_laser_space(curve)  # a curve written before the normaliser columns existed
    new = plot_laser_space(curve.assign(laser_action_std_min=[np.nan, 0.5, 0.02],
                                        laser_state_std_min=[np.nan, 1e-3, 5e-3]))
    assert len(old.axes) == len(new.axes) == 4 and not old.axes[3].lines
    np.testing.assert_array_equal(new.axes[3].lines[0].get_ydata()[1:], [0.5, 0.02])
    assert len(new.axes[3].lines) == 2
    from PIL import Image

    plot_laser_space(curve, tmp_path / "laser_space.png")  # saved as the study's figures are (captions.save_png)
    assert Image.open(tmp_path / "laser_space.png").mode == "P"
