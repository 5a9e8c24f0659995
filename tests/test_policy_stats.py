"""Where a policy acts (laser_lib/policy_stats.py): the statistics on small arrays, the encoder-mean
stats a LASER keeps with its box, and one evaluation's columns in each kind of action space."""

from __future__ import annotations

import json
import types
from pathlib import Path

import gymnasium as gym
import numpy as np
import pandas as pd
import pytest
import torch

from laser_lib import policy_stats as ps
from laser_lib.laser import Laser, LaserConfig


def check_where_it_acts(curve: pd.DataFrame) -> None:
    """The where-the-policy-acts columns (laser_lib/policy_stats.py) on every row: all four in a
    LASER space, the action edge and ent_coef (latent ones NaN) in the original and OSC spaces."""
    latent = curve["action_space"].isin(["laser", "online"])
    for col in ("eval_action_edge_frac", "ent_coef"):
        assert np.isfinite(curve[col]).all(), col
    for col in ("eval_latent_edge_frac", "eval_latent_absz"):
        assert np.isfinite(curve.loc[latent, col]).all() and curve.loc[~latent, col].isna().all(), col
    for col in ("eval_latent_edge_frac", "eval_action_edge_frac"):
        assert curve[col].dropna().between(0, 1).all(), col
    assert (curve["ent_coef"] > 0).all() and (curve.loc[latent, "eval_latent_absz"] >= 0).all()


REPO = Path(__file__).resolve().parents[1]
# a latent box of centre (1, -2) and half-widths (2, 0.5)
LOW, HIGH = np.array([-1.0, -2.5]), np.array([3.0, -1.5])


def test_latent_edge_frac_counts_entries_beyond_nine_tenths_of_the_half_width():
    # relative offsets |z - c| / h per entry: (0, 0), (0.95, 0.8), (1, 0.9): 0.95 and 1 are beyond 0.9,
    # 0.9 itself is not (strictly beyond)
    z = np.array([[1.0, -2.0], [1.0 + 0.95 * 2, -2.0 - 0.8 * 0.5], [-1.0, -2.0 + 0.9 * 0.5]])
    assert ps.latent_edge_frac(z, LOW, HIGH) == pytest.approx(2 / 6)
    assert ps.latent_edge_frac(z, LOW, HIGH, edge=0.5) == pytest.approx(4 / 6)


def test_action_edge_frac_counts_entries_within_one_percent_of_the_edge():
    low, high = np.array([-1.0, -1.0, 0.0]), np.array([1.0, 1.0, 4.0])  # the last dim: centre 2, half-width 2
    a = np.array([[1.0, -0.995, 3.99],   # at the edge, within 0.5%, within 0.5% (2 * 0.005 = 0.01 < 0.02)
                  [0.98, 0.0, 0.0]])     # 2% inside, the centre, the low edge
    assert ps.action_edge_frac(a, low, high) == pytest.approx(4 / 6)
    assert ps.action_edge_frac(a, low, high, tol=0.03) == pytest.approx(5 / 6)


def test_latent_absz_is_the_mean_distance_from_the_data_mean_in_its_stds():
    z = np.array([[1.0, 0.0], [-3.0, 1.0]])
    mean, std = np.array([1.0, 0.5]), np.array([2.0, 0.25])
    # |z - m| / s: (0, 2), (2, 2) -> mean 1.5
    assert ps.latent_absz(z, mean, std) == pytest.approx(1.5)
    assert np.isnan(ps.latent_absz(z, mean, np.array([np.nan, np.nan])))  # a LASER without stored stats
    with pytest.raises(ValueError, match="std must be > 0"):
        ps.latent_absz(z, mean, np.array([0.0, 1.0]))
    with pytest.raises(ValueError, match=r"expected rows \(N, k\)"):
        ps.latent_absz(z[0], mean, std)


def test_bad_boxes_are_refused():
    with pytest.raises(ValueError, match="low < high"):
        ps.action_edge_frac(np.zeros((1, 2)), np.array([0.0, 0.0]), np.array([1.0, 0.0]))
    with pytest.raises(ValueError, match=r"expected rows \(N, d\)"):
        ps.latent_edge_frac(np.zeros((3, 3)), LOW, HIGH)


def test_ent_coef_reads_the_tuned_or_the_fixed_coefficient():
    tuned = types.SimpleNamespace(ent_coef_optimizer=object(), log_ent_coef=torch.tensor([np.log(0.25)]))
    fixed = types.SimpleNamespace(ent_coef_optimizer=None, log_ent_coef=None, ent_coef_tensor=torch.tensor(0.1))
    assert ps.ent_coef(tuned) == pytest.approx(0.25) and ps.ent_coef(fixed) == pytest.approx(0.1)


def test_the_latent_columns_are_nan_without_a_latent():
    out = ps.eval_action_stats(np.array([[1.0, 0.0]]), (-np.ones(2), np.ones(2)))
    assert out["eval_action_edge_frac"] == 0.5
    assert np.isnan(out["eval_latent_edge_frac"]) and np.isnan(out["eval_latent_absz"])
    assert set(out) | {"ent_coef"} == set(ps.EVAL_ACTION_COLUMNS)


def _tiny_laser() -> Laser:
    return Laser(LaserConfig(latent_dim=2, hidden_sizes=(8,), progress=False), action_dim=3, robot_state_dim=2)


def test_fit_latent_box_keeps_the_encoder_means_mean_and_std(tmp_path):
    rng = np.random.default_rng(0)
    rows = {"robot_state": rng.normal(size=(200, 2)).astype(np.float32),
            "action": rng.uniform(-1, 1, size=(200, 3)).astype(np.float32),
            "next_robot_state": rng.normal(size=(200, 2)).astype(np.float32)}
    laser = _tiny_laser()
    mean, std = laser.latent_mu_stats()
    assert mean.tolist() == [0.0, 0.0] and std.tolist() == [1.0, 1.0]  # the prior's, before any fit
    laser.fit_normalisers(rows)
    laser.fit_latent_box(rows)
    mu = laser.encode(rows["action"], rows["robot_state"])[0].astype(np.float64)
    mean, std = laser.latent_mu_stats()
    np.testing.assert_allclose(mean, mu.mean(0), rtol=1e-6)
    np.testing.assert_allclose(std, mu.std(0), rtol=1e-6)
    back = Laser.load(laser.save(tmp_path / "laser.pt"))
    np.testing.assert_array_equal(back.latent_mu_stats()[1], laser.latent_mu_stats()[1])
    # the box's centre is the quantile range's, the stats the data's: the centre's z is a finite |z|
    z = np.array([(laser.latent_box()[0] + laser.latent_box()[1]) / 2])
    assert np.isfinite(ps.latent_absz(z, mean, std))


def test_a_laser_saved_before_the_stats_existed_loads_them_as_nan(tmp_path):
    laser = _tiny_laser()
    ckpt = {"format": "laser-model/2", "config": laser.config.to_dict(), "action_dim": 3, "robot_state_dim": 2,
            "task": None, "state_dict": {k: v for k, v in laser.state_dict().items() if not k.startswith("latent_mu_")}}
    torch.save(ckpt, tmp_path / "old.pt")
    mean, std = Laser.load(tmp_path / "old.pt").latent_mu_stats()
    assert np.isnan(mean).all() and np.isnan(std).all()


# ---------------------------------------------------------------- issue 41's knobs of the LASER space


def test_latent_box_in_encoder_mean_stds_and_its_refusals(tmp_path):
    laser = _tiny_laser()
    laser.latent_mu_mean.copy_(torch.tensor([0.5, -1.0]))
    laser.latent_mu_std.copy_(torch.tensor([2.0, 1e-3]))
    laser.set_latent_box_sds(1.5)
    low, high = laser.latent_box()
    # mean +- 1.5 std; the collapsed dim's half-width floored at BOX_MIN_HALF_WIDTH (0.01)
    np.testing.assert_allclose(low, [0.5 - 3.0, -1.01], rtol=1e-6)
    np.testing.assert_allclose(high, [0.5 + 3.0, -0.99], rtol=1e-6)
    with pytest.raises(ValueError, match="sds must be finite and > 0"):
        laser.set_latent_box_sds(0.0)
    laser.latent_mu_std.fill_(float("nan"))  # as loaded from a LASER saved before the stats
    with pytest.raises(ValueError, match="stores no encoder-mean stats"):
        laser.set_latent_box_sds(2.0)


class BoxEnv(gym.Env):
    """The smallest env SB3 takes: obs (2,), a latent-like action box [-1.5, 1.5] x [-3, 0.5]."""

    observation_space = gym.spaces.Box(-1.0, 1.0, (2,), np.float32)
    action_space = gym.spaces.Box(np.array([-1.5, -3.0], np.float32), np.array([1.5, 0.5], np.float32))

    def reset(self, *, seed=None, options=None):
        return np.zeros(2, np.float32), {}

    def step(self, action):
        return np.zeros(2, np.float32), 0.0, False, True, {}


def _warmup_draws(cls, seed: int, **kw) -> tuple[np.ndarray, np.ndarray]:
    model = cls("MlpPolicy", BoxEnv(), learning_starts=100, seed=seed, device="cpu",
                policy_kwargs={"net_arch": [8]}, **kw)
    return model._sample_action(100, None, n_envs=20_000)


def test_prior_warmup_draws_n01_clipped_to_the_box_and_uniform_stays_sb3s():
    from stable_baselines3 import SAC

    from laser_lib.agents import CheckedSAC

    action, buffer = _warmup_draws(CheckedSAC, 0, warmup="prior")
    low, high = np.array([-1.5, -3.0]), np.array([1.5, 0.5])
    assert ((action >= low) & (action <= high)).all() and (np.abs(buffer) <= 1).all()
    # N(0, 1) clipped: P(|x| >= 1.5) = 0.1336 at dim 0's bounds; P(x >= 0.5) = 0.3085 at dim 1's top,
    # P(x <= -3) = 0.0013 at its bottom (sd of each share over 20k draws <= 0.0033)
    assert np.mean(np.abs(action[:, 0]) >= 1.5) == pytest.approx(0.1336, abs=0.015)
    assert np.mean(action[:, 1] >= 0.5) == pytest.approx(0.3085, abs=0.015)
    inner = action[:, 0][np.abs(action[:, 0]) < 1.5]
    # N(0, 1) truncated to (-1.5, 1.5): mean 0, sd 0.7426 (sd of the estimates ~0.006 and ~0.004)
    assert abs(inner.mean()) < 0.02 and inner.std() == pytest.approx(0.7426, abs=0.012)
    np.testing.assert_array_equal(_warmup_draws(CheckedSAC, 0, warmup="prior")[0], action)  # seeded
    # the default is SB3's own uniform warm-up, draw for draw
    np.testing.assert_array_equal(_warmup_draws(CheckedSAC, 0)[0], _warmup_draws(SAC, 0)[0])


def test_prior_warmup_is_refused_outside_a_laser_space(tmp_path):
    from laser_lib.agents import SACConfig, TrainConfig

    with pytest.raises(ValueError, match="warmup must be one of"):
        SACConfig(warmup="gaussian")
    with pytest.raises(ValueError, match="offline LASER space"):
        TrainConfig(task="door", run_dir=str(tmp_path), sac=SACConfig(warmup="prior"))


def test_the_knobs_keep_the_recorded_runs_identity_at_their_defaults():
    """Every committed request of an offline or transfer run (OfflineConfig) asks the same config
    now: the knobs at their defaults stay out of it; set, they enter it."""
    from laser_lib.configs import OfflineConfig

    # the first study's (results/literal/) and, once it has runs, the second's (results/)
    requests = [json.loads(p.read_text()) for pattern in ("results/*/*/request.json", "results/literal/*/*/request.json")
                for p in sorted(REPO.glob(pattern))]
    offline = [r["config"] for r in requests if r["notebook"] in ("notebooks/01_offline.ipynb",
                                                                    "notebooks/02_transfer.ipynb")]
    assert offline, "no committed offline request"
    for config in offline:
        assert OfflineConfig(**config).request_config() == config
    cfg = OfflineConfig(**{**offline[0], "variant": "CDVAE", "latent_box_sds": 2.0, "sac_warmup": "prior"})
    assert {cfg.request_config()[k] for k in ("latent_box_sds", "sac_warmup")} == {2.0, "prior"}
    with pytest.raises(ValueError, match="the original space has neither"):
        OfflineConfig(variant="original", latent_box_sds=1.5)
    with pytest.raises(ValueError, match="sac_warmup must be one of"):
        OfflineConfig(sac_warmup="normal")
    with pytest.raises(ValueError, match="latent_box_sds must be finite and >= 0"):
        OfflineConfig(latent_box_sds=-1.0)


def test_the_six_candidates_expand_from_a_params_file(tmp_path):
    """issue 41, item 2's grid as a params file would sweep it: six distinct requests, of which
    the first study's setting (quantile box, uniform warm-up) is a plain CDVAE run's."""
    import yaml

    from laser_lib import sweep_plan

    spec = {"notebook": "notebooks/01_offline.ipynb", "experiment": "laser_space",
            "sweep": ["task", "latent_box_sds", "sac_warmup"],
            "defaults": {"task": ["door"], "variant": "CDVAE", "latent_box_sds": [0.0, 2.0, 1.5],
                         "sac_warmup": ["uniform", "prior"]},
            "profiles": {"smoke": {"seeds": [0]}}}
    (tmp_path / "grid.yaml").write_text(yaml.safe_dump(spec))
    runs = sweep_plan.load_sweep(tmp_path / "grid.yaml", "smoke", tmp_path / "results").runs
    assert [r.run_id for r in runs] == ["door-0.0-uniform-s0", "door-0.0-prior-s0", "door-2.0-uniform-s0",
                                        "door-2.0-prior-s0", "door-1.5-uniform-s0", "door-1.5-prior-s0"]
    configs = [{k: v for k, v in r.config.items() if k != "run_dir"} for r in runs]
    assert len({json.dumps(c, sort_keys=True) for c in configs}) == 6
    plain = sweep_plan.load_sweep(REPO / "params/offline.yaml", "smoke", tmp_path / "results").runs
    plain_cdvae = next(r for r in plain if r.run_id == "door-CDVAE-s0")
    assert "latent_box_sds" not in runs[0].config and "latent_box_sds" not in plain_cdvae.config
