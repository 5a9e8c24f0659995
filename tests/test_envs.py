"""Env and wrapper contracts of the task family (laser_lib.envs, laser_lib.tasks)."""

from __future__ import annotations

import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from laser_lib.envs import (
    PAPER_TASKS,
    make_env,
    robot_state,
    robot_state_dim,
    robot_state_keys,
    task_defaults,
)
from laser_lib.seeding import seed_everything
from laser_lib.tasks import circle_assignment
from laser_lib.vecenv import make_vec_env


# The paper's tasks, and the two stock base tasks (their transfer and OSC twins share their code).
ENV_TASKS = sorted(PAPER_TASKS) + ["door_rs", "wipe_rs"]


def rollout(env, seed: int, n_steps: int = 50, action_seed: int = 0):
    """Observations (n+1, d) and rewards (n,) under a fixed uniform random action sequence."""
    rng = np.random.default_rng(action_seed)
    obs, _ = env.reset(seed=seed)
    observations, rewards = [obs], []
    for _ in range(n_steps):
        action = rng.uniform(env.action_space.low, env.action_space.high).astype(np.float32)
        obs, reward, terminated, truncated, _ = env.step(action)
        observations.append(obs)
        rewards.append(reward)
        if terminated or truncated:
            obs, _ = env.reset()
    return np.array(observations), np.array(rewards)


@pytest.mark.filterwarnings("ignore:.*Box observation space (minimum|maximum) value is")  # unbounded by design
@pytest.mark.parametrize("task", ENV_TASKS)
def test_env_checker(task):
    env = make_env(task, seed=0)
    check_env(env, skip_render_check=True)
    obs, _ = env.reset(seed=0)
    assert obs.dtype == np.float32 and obs.shape == env.observation_space.shape
    env.close()


@pytest.mark.parametrize("task", ENV_TASKS)
def test_same_seed_same_rollout_different_seed_differs(task):
    # The paper's Door starts without noise at one door placement (door_open.py), so only the
    # robosuite noise override makes its seeds matter.
    kw = {"initialization_noise": "default"} if task.startswith("door") and task in PAPER_TASKS else {}
    env_a, env_b = make_env(task, seed=7, **kw), make_env(task, seed=7, **kw)
    obs_a, rew_a = rollout(env_a, seed=7)
    obs_b, rew_b = rollout(env_b, seed=7)
    np.testing.assert_array_equal(obs_a, obs_b)
    np.testing.assert_array_equal(rew_a, rew_b)
    obs_c, _ = rollout(env_a, seed=8)
    assert not np.array_equal(obs_a, obs_c), "a different seed gave the same observations"


def test_reset_seed_controls_robosuite_rng():
    """Same env object: reset(seed=s) twice replays the same episode start; the seeds are not ignored."""
    env = make_env("wipe")
    first = env.reset(seed=3)[0]
    env.reset(seed=4)
    np.testing.assert_array_equal(env.reset(seed=3)[0], first)
    assert not np.array_equal(env.reset(seed=4)[0], first)


def _hinge_damping(env) -> float:
    sim_env = env.sim_env
    return float(sim_env.sim.model.dof_damping[sim_env.hinge_dof])


@pytest.mark.parametrize("hard_reset", [False, True])
def test_door_damped_rs_has_five_times_the_hinge_damping(hard_reset):
    door, damped = make_env("door_rs", hard_reset=hard_reset), make_env("door_damped_rs", hard_reset=hard_reset)
    for _ in range(2):  # holds after resets too (no accumulation, survives a model rebuild)
        door.reset()
        damped.reset()
    assert _hinge_damping(door) > 0
    assert _hinge_damping(damped) == pytest.approx(5 * _hinge_damping(door), rel=1e-12)


def _marker_xy(env) -> np.ndarray:
    sim, arena = env.sim_env.sim, env.sim_env.model.mujoco_arena
    return np.array([sim.data.body_xpos[sim.model.body_name2id(m.root_body)][:2] for m in arena.markers])


def _circle_fit_rms(xy: np.ndarray) -> float:
    """RMS radial residual (m) of the least-squares (Kasa) circle through the points (N, 2)."""
    a = np.c_[2 * xy, np.ones(len(xy))]
    sol = np.linalg.lstsq(a, (xy**2).sum(1), rcond=None)[0]
    centre, radius = sol[:2], np.sqrt(sol[2] + sol[:2] @ sol[:2])
    return float(np.sqrt(np.mean((np.linalg.norm(xy - centre, axis=1) - radius) ** 2)))


def _fit_ratio(env, n_circles: int) -> float:
    """Worst circle-fit residual over the marker groups, as a fraction of the median marker spacing."""
    xy = _marker_xy(env)
    groups = circle_assignment(len(xy), n_circles)
    worst = 0.0
    for c in range(n_circles):
        pts = xy[groups == c]
        spacing = np.median(np.linalg.norm(np.diff(pts, axis=0), axis=1))
        worst = max(worst, _circle_fit_rms(pts) / spacing)
    return worst


@pytest.mark.parametrize("n_circles", [1, 2])
def test_wipe_circles_markers_lie_on_circles_and_wipe_markers_do_not(n_circles):
    # 30 markers per task: robosuite's line of 10 markers spans only 4.5 cm, and so short a random
    # walk is often close to an arc; with 30 (15 cm) the line is clearly not a circle.
    circles = make_env("wipe_circles", num_markers=30, n_circles=n_circles)
    line = make_env("wipe", num_markers=30)
    for seed in range(5):
        circles.reset(seed=seed)
        line.reset(seed=seed)
        assert _fit_ratio(circles, n_circles) < 1e-3
        assert _fit_ratio(line, n_circles) > 0.2
    lo, hi = task_defaults("wipe_circles")["radius_range"]
    assert np.all((circles.sim_env.circle_params[:, 2] >= lo) & (circles.sim_env.circle_params[:, 2] <= hi))


def test_wipe_circles_default_markers_fit_and_move_between_episodes():
    env = make_env("wipe_circles", seed=0)
    env.reset(seed=0)
    first = _marker_xy(env)
    assert _fit_ratio(env, 1) < 1e-3
    env.reset()
    assert not np.allclose(first, _marker_xy(env)), "markers did not move at reset"


@pytest.mark.parametrize("task", ENV_TASKS)
def test_robot_state_slice_equals_robosuite_proprio(task):
    env = make_env(task, seed=0, lean=False)  # a lean Wipe step leaves robosuite's observables unsampled
    obs, _ = env.reset(seed=0)
    obs, *_ = env.step(env.action_space.sample())
    raw = env.sim_env._get_observations()  # robosuite's named observables at this step
    keys = robot_state_keys(task)
    expected = np.concatenate([np.asarray(raw[k], dtype=np.float32).ravel() for k, _ in keys])
    np.testing.assert_array_equal(robot_state(obs, task), expected)
    assert robot_state(obs, task).shape == (robot_state_dim(task),)
    batch = np.stack([obs, obs, obs])
    assert robot_state(batch, task).shape == (3, robot_state_dim(task))
    with pytest.raises(ValueError, match="last dim"):
        robot_state(obs[:-1], task)


def test_random_torques_move_the_arm():
    """Uniform random joint torques on `door_rs` move the end effector within one episode."""
    env = make_env("door_rs", seed=0)
    eef = env.layout.slices["robot0_eef_pos"]
    displacements = []
    for seed in range(2):
        obs, _ = env.reset(seed=seed)
        start, furthest = obs[eef].copy(), 0.0
        truncated = False
        while not truncated:
            obs, _, _, truncated, _ = env.step(env.action_space.sample())
            furthest = max(furthest, float(np.linalg.norm(obs[eef] - start)))
        displacements.append(furthest)
    # 5 cm: the arm visibly moves (robosuite's default +-0.1 Nm range moves it 0 mm).
    assert min(displacements) > 0.05, displacements


def test_horizon_is_a_truncation_not_a_termination():
    env = make_env("door", seed=0, horizon=5)
    env.reset(seed=0)
    flags = [env.step(np.zeros(env.action_space.shape, np.float32))[2:4] for _ in range(5)]
    assert flags[:-1] == [(False, False)] * 4
    assert flags[-1] == (False, True)


def test_unknown_task_and_override_raise_naming_the_valid_ones():
    with pytest.raises(ValueError, match=r"unknown task 'dor'.*door_damped"):
        make_env("dor")
    with pytest.raises(ValueError, match=r"unknown parameter\(s\) \['horizn'\].*horizon"):
        make_env("door", horizn=10)
    with pytest.raises(ValueError, match="n_circles"):
        make_env("wipe", n_circles=2)  # circles exist only on wipe_circles
    with pytest.raises(ValueError, match="torque_scale"):
        make_vec_env("wipe", n_envs=2, torque_scale=0.1)  # fails before any worker starts


def test_action_shape_is_checked():
    env = make_env("wipe", seed=0)
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action must have shape"):
        env.step(np.zeros(3, np.float32))


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_a_nan_or_inf_action_is_refused_and_mujoco_writes_no_log(tmp_path, monkeypatch, bad):
    """MuJoCo would zero a NaN control, step on with a normal reward and observation, and drop a
    MUJOCO_LOG.TXT into the working directory: the env refuses the action first."""
    monkeypatch.chdir(tmp_path)
    env = make_env("door", seed=0)
    env.reset(seed=0)
    action = np.zeros(env.action_space.shape, np.float32)
    action[2] = bad
    with pytest.raises(ValueError, match=r"action must be finite, .*at \[2\]"):
        env.step(action)
    env.step(np.zeros(env.action_space.shape, np.float32))  # the env is still usable
    assert not (tmp_path / "MUJOCO_LOG.TXT").exists()


@pytest.mark.parametrize("horizon, error", [(2.5, TypeError), (True, TypeError), ("250", TypeError), (0, ValueError)])
def test_a_horizon_that_is_not_a_positive_int_is_refused(horizon, error):
    with pytest.raises(error, match="horizon"):
        make_env("door", horizon=horizon)


def test_vec_env_seeds_each_env_differently_and_reproducibly():
    def first_obs():
        # wipe: the paper's Door starts every episode in the same state (door_open.py)
        venv = make_vec_env("wipe", n_envs=2, seed=11, vec_env="subproc", start_method="fork")
        obs = venv.reset()
        venv.close()
        return obs

    a, b = first_obs(), first_obs()
    assert a.shape == (2, make_env("wipe").observation_space.shape[0])
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a[0], a[1])


def test_seed_everything_seeds_python_numpy_torch_and_envs():
    import random

    import torch

    def draw():
        env = make_env("wipe")
        seed_everything(5, env)
        return random.random(), np.random.rand(), torch.rand(1).item(), env.action_space.sample(), rollout(env, None, 5)[0]

    a, b = draw(), draw()
    for x, y in zip(a, b):
        np.testing.assert_array_equal(x, y)
    with pytest.raises(ValueError, match="non-negative"):
        seed_everything(-1)


@pytest.mark.parametrize("task", ["door", "door_literal", "wipe", "wipe_literal"])
def test_task_progress_reads_the_hinge_angle_or_the_markers_wiped(task):
    """Issue 42's yardstick of an expert in the task's own unit (envs.PROGRESS_UNITS), read from the
    simulator: Door's hinge qpos (rad), Wipe's count of wiped markers; reading it changes nothing."""
    from laser_lib.agents import evaluate

    env = make_env(task, seed=0)
    env.reset(seed=0)
    sim = env.unwrapped.sim_env
    assert env.task_progress() == 0.0  # a closed door, no marker wiped
    if task.startswith("door"):
        sim.sim.data.qpos[sim.hinge_qpos_addr] = 0.5
        assert env.task_progress() == 0.5
    else:
        sim._wiped[[0, 3]] = True
        assert env.task_progress() == 2.0

    class Still:  # a deterministic policy that holds still
        def predict(self, obs, deterministic=True):
            return np.zeros(env.action_space.shape), None

    plain = evaluate(Still(), env, episodes=1, seed=3)
    read = evaluate(Still(), env, episodes=1, seed=3, progress=True)
    assert read["return_mean"] == plain["return_mean"]  # the reading draws and moves nothing
    assert 0.0 <= read["progress_final"] <= read["progress_max"]
    env.close()
