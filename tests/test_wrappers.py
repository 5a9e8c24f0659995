"""Contracts of the latent-action wrapper (laser_lib.wrappers)."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from gymnasium.utils.env_checker import check_env

from laser_lib.envs import make_env, robot_state, robot_state_dim
from laser_lib.laser import Laser, LaserConfig
from laser_lib.vecenv import make_vec_env
from laser_lib.wrappers import LatentActionWrapper

torch.set_num_threads(1)


def fresh_laser(task: str, variant: str = "CDVAE") -> Laser:
    env = make_env(task)
    return Laser(LaserConfig(variant=variant, latent_dim=4, hidden_sizes=(32, 32), progress=False),
                 action_dim=env.action_space.shape[0], robot_state_dim=robot_state_dim(task), task=task)


@pytest.mark.filterwarnings("ignore:.*Box observation space (minimum|maximum) value is")
@pytest.mark.filterwarnings("ignore:.*symmetric and normalized space")  # the latent box is the data's
@pytest.mark.parametrize("task", ["door", "wipe"])
def test_wrapper_passes_env_checker_with_fresh_laser(task):
    env = LatentActionWrapper(make_env(task, seed=0), fresh_laser(task))
    assert env.action_space.shape == (4,)
    check_env(env, skip_render_check=True)


@pytest.mark.parametrize("task", ["door", "wipe"])
def test_step_decodes_with_current_robot_state_and_clips(task):
    laser = fresh_laser(task)
    env = LatentActionWrapper(make_env(task, seed=0), laser)
    obs, _ = env.reset(seed=0)
    inner = env.env.action_space
    for _ in range(5):
        z = env.action_space.sample()
        expected = np.clip(laser.decode(robot_state(obs, task), z), inner.low, inner.high)
        obs, _, _, _, info = env.step(z)
        np.testing.assert_array_equal(info["decoded_action"], expected.astype(np.float32))
        assert np.all(info["decoded_action"] >= inner.low) and np.all(info["decoded_action"] <= inner.high)
    # A huge latent action still yields an action inside the original bounds, before the clip too
    # (the bounded decoder, laser_lib/laser.py).
    huge = env.action_space.high * 1e3
    assert np.all((laser.decode(robot_state(obs, task), huge) >= inner.low)
                  & (laser.decode(robot_state(obs, task), huge) <= inner.high))
    _, _, _, _, info = env.step(env.action_space.high * 1.0)
    assert np.all(np.abs(info["decoded_action"]) <= inner.high)


def test_bounded_laser_with_another_action_box_is_refused():
    env = make_env("door")
    laser = Laser(LaserConfig(latent_dim=4, hidden_sizes=(8,), progress=False), env.action_space.shape[0],
                  robot_state_dim("door"), task="door", action_low=-0.5, action_high=0.5)
    with pytest.raises(ValueError, match="action box .* is not the env's"):
        LatentActionWrapper(env, laser)


def test_laser_from_another_action_space_is_refused():
    with pytest.raises(ValueError, match="cannot drive"):
        LatentActionWrapper(make_env("wipe"), fresh_laser("door"))
    with pytest.raises(ValueError, match="cannot drive"):
        LatentActionWrapper(make_env("door_osc"), fresh_laser("door"))
    LatentActionWrapper(make_env("door_damped"), fresh_laser("door"))  # transfer: same action space


def test_wrapper_works_under_make_vec_env(tmp_path):
    path = fresh_laser("door").save(tmp_path / "laser.pt")
    venv = make_vec_env("door", n_envs=2, seed=0, laser_path=str(path), start_method="fork")
    assert venv.action_space.shape == (4,)
    venv.reset()
    obs, reward, done, infos = venv.step(np.zeros((2, 4), np.float32))
    assert obs.shape[0] == 2 and infos[0]["decoded_action"].shape == (8,)
    venv.close()
    with pytest.raises(ValueError, match="cannot drive"):
        make_vec_env("wipe", n_envs=2, laser_path=str(path))


def test_fitted_latent_box_follows_the_encoded_data():
    rng = np.random.default_rng(0)
    n, d_r = 2000, robot_state_dim("wipe")
    data = {"robot_state": rng.normal(size=(n, d_r)).astype(np.float32),
            "action": rng.uniform(-1, 1, size=(n, 7)).astype(np.float32),
            "next_robot_state": rng.normal(size=(n, d_r)).astype(np.float32)}
    laser = fresh_laser("wipe")
    np.testing.assert_array_equal(laser.latent_box()[1], np.full(4, 3.0, np.float32))
    laser.config.epochs = 2
    laser.fit(data)
    low, high = laser.latent_box()
    mu, _ = laser.encode(data["action"], data["robot_state"])
    inside = np.mean(np.all((mu >= low) & (mu <= high), axis=1))
    assert np.all(high > low) and inside > 0.95
