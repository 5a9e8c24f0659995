"""The paper's Door and Wipe (laser_lib.paper_tasks): reward terms on constructed states, by
hand-computed value; start poses; the door's hinge; conflicting overrides."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from laser_lib.envs import make_env
from laser_lib.paper_tasks import Q_LIMIT_TOLERANCE
from laser_lib.vecenv import make_vec_env


def _forward(sim_env) -> None:
    mujoco.mj_forward(sim_env.sim.model._model, sim_env.sim.data._data)


def _door(task: str = "door", **kw):
    env = make_env(task, seed=0, **kw)
    env.reset(seed=0)
    return env, env.sim_env


def _hinge(s) -> tuple[int, int]:
    j = s.sim.model.joint_name2id(s.door.hinge_joint)
    return j, int(s.sim.model.jnt_dofadr[j])


def test_door_hinge_damping_frictionloss_and_range_read_back_from_mujoco():
    for task, damping in (("door", 10.0), ("door_damped", 50.0)):
        env, s = _door(task)
        for _ in range(2):  # they hold after resets (set on the compiled model, never accumulated)
            env.reset()
        j, dof = _hinge(s)
        assert s.sim.model.dof_damping[dof] == damping
        assert s.sim.model.dof_frictionloss[dof] == 10.0
        assert tuple(s.sim.model.jnt_range[j]) == (0.0, 3.14)


def test_door_is_the_suites_door_at_the_suites_place():
    """door_small.xml's door: its handle bar 0.48 m from the hinge (0.46 m along the panel, 0.15 m off
    it), 10.43 kg, the hinge axis vertical at the suite's (0.775, -0.30) m from the robot base."""
    env, s = _door()
    model, data = s.sim.model, s.sim.data
    j, _ = _hinge(s)
    base = data.body_xpos[model.body_name2id(s.robots[0].robot_model.root_body)]
    anchor, handle = data.xanchor[j], data.site_xpos[s._handle_site]
    assert np.allclose(data.xaxis[j], (0, 0, 1))
    assert np.allclose((anchor - base)[:2], (0.775, -0.30), atol=1e-3)
    assert np.allclose(handle - base, (0.625, 0.16, 0.612), atol=1e-3)
    assert np.linalg.norm((handle - anchor)[:2]) == pytest.approx(np.hypot(0.46, 0.15), abs=1e-3)
    assert model.body_mass[model.body_name2id(s.door.door_body)] == pytest.approx(10.43455)


def test_door_start_pose_is_the_suites_moved_onto_the_handle():
    """The IK start pose stays within 0.11 rad per joint of door_open.py's pose."""
    from laser_lib.paper_tasks import DOOR_START_QPOS

    suite = np.array([-0.0107, -0.0560, 0.2239, -1.8200, -1.5491, 2.7222, 2.2877])
    assert np.max(np.abs(np.array(DOOR_START_QPOS) - suite)) < 0.11


def test_door_starts_with_the_grip_site_on_the_handle_and_the_fingers_on_the_bar():
    env, s = _door()
    handle_geom = s.sim.model.geom_name2id(s.door.naming_prefix + "handle")
    pads = {s.sim.model.geom_name2id(g) for g in s.robots[0].gripper["right"].contact_geoms}
    for seed in range(10):
        env.reset(seed=seed)
        grip, handle = s.sim.data.site_xpos[s._grip_site], s.sim.data.site_xpos[s._handle_site]
        assert np.linalg.norm(grip - handle) < 0.01, (seed, grip - handle)
        data = s.sim.data
        touching = {(data.contact.geom1[i], data.contact.geom2[i]) for i in range(data.ncon)}
        assert any(handle_geom in pair and pads & set(pair) for pair in touching), "fingers not on the bar"
        assert not s._check_arm_contact() and not s._check_q_limits()
        assert s.hinge_state()[0] == 0.0
    # closing the gripper: the pads, pushed off the bar by the start's contact, are back on it within
    # 5 steps and stay on it (the task state's flag), the grip site on the handle
    flags = []
    for _ in range(20):
        obs, _, terminated, _, _ = env.step(np.r_[np.zeros(7), 1.0].astype(np.float32))
        assert not terminated
        flags.append(obs[env.layout.slices["task_state"]][0])
    assert all(f == 1.0 for f in flags[5:]), flags
    assert np.linalg.norm(s.sim.data.site_xpos[s._grip_site] - s.sim.data.site_xpos[s._handle_site]) < 0.01


def test_door_start_with_robosuite_noise_moves_the_grip_by_centimetres():
    """Why the default has no noise (door_open.py overwrites the noisy pose): robosuite's 0.02 rad
    noise moves the grip site off the handle by up to a few cm over these seeds."""
    env, s = _door(initialization_noise="default")
    offsets = []
    for seed in range(10):
        env.reset(seed=seed)
        offsets.append(np.linalg.norm(s.sim.data.site_xpos[s._grip_site] - s.sim.data.site_xpos[s._handle_site]))
    assert max(offsets) > 0.01 and min(offsets) > 0


def _place_grip_on_handle(s) -> None:
    """The start pose's state: grip on handle, door closed and still (as reset leaves it)."""
    s.sim.data.qvel[:] = 0
    _forward(s)


def test_door_reward_gripper_on_handle_with_the_door_closed():
    env, s = _door()
    _place_grip_on_handle(s)
    terms = s._reward_terms()
    # on the handle: +1; hinge at 0 and still: 15 * (1.04 - 1.04) - 0 = 0; the wrist torque term
    # reads the sensor (the pads press on the lever at the start)
    tau = np.linalg.norm(s.sim.data.sensordata[s._torque_slice])
    assert terms["handle"] == 1.0 and terms["hinge"] == pytest.approx(0.0, abs=1e-12)
    assert terms["torque"] == (-0.5 * tau if tau > 10 else 0.0)
    assert s.reward() == pytest.approx(sum(terms.values()), abs=1e-12)


def test_door_reward_handle_shaping_away_from_the_handle():
    env, s = _door()
    j, _ = _hinge(s)
    s.sim.data.qpos[s.robots[0]._ref_joint_pos_indexes[0]] += 0.3  # swing the shoulder: the hand leaves
    _forward(s)
    assert not (s._check_arm_contact() or s._check_q_limits())
    d = np.linalg.norm(s.sim.data.site_xpos[s._grip_site][:2] - s.sim.data.site_xpos[s._handle_site][:2])
    assert d > 0.05
    assert s._reward_terms()["handle"] == pytest.approx(0.5 * (1 - np.tanh(3 * d)), abs=1e-12)


def test_door_reward_hinge_at_the_goal_and_still_is_ten():
    env, s = _door()
    _, dof = _hinge(s)
    # the arm turned aside, clear of the swung panel (at the start pose it holds the handle)
    s.sim.data.qpos[s._q_index] = (0.5, -0.3, 0.0, -2.6, 0.0, 2.3, 0.78)
    s.sim.data.qpos[s.hinge_qpos_addr] = 1.04
    s.sim.data.qvel[dof] = 0.0
    _forward(s)
    assert s._reward_terms()["hinge"] == 10.0
    assert s._check_success()
    # near the goal but moving: the shaped term, 15 * (1.04 - |1.04 - q|) - qvel
    s.sim.data.qpos[s.hinge_qpos_addr], s.sim.data.qvel[dof] = 1.0, 0.5
    _forward(s)
    assert s._reward_terms()["hinge"] == pytest.approx(15 * (1.04 - 0.04) - 0.5, abs=1e-9)
    assert not s._check_success()


def _step_until_done(env, action: np.ndarray, steps: int = 250):
    """Step ``action`` until the episode ends; returns the last (reward, terminated)."""
    env.reset(seed=0)
    for _ in range(steps):
        _, reward, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            return reward, terminated
    return reward, terminated


def test_door_arm_contact_by_driving_the_arm_ends_the_episode_with_minus_one():
    env = make_env("door", seed=0)
    # the wrist's pitch joint driven at -1 Nm folds link 7 into link 5: an arm contact, no joint limit
    reward, terminated = _step_until_done(env, np.r_[0, 0, 0, 0, 0, -1, 0, 0].astype(np.float32))
    assert terminated and reward == -1.0
    assert env.sim_env._check_arm_contact() and not env.sim_env._check_q_limits()


def test_door_joint_within_tolerance_of_its_limit_is_minus_one_and_terminates():
    env, s = _door()
    q_index, q_range = s._q_index, s._q_range
    s.sim.data.qpos[q_index[6]] = q_range[6, 1] - Q_LIMIT_TOLERANCE / 2  # the wrist 0.05 rad from its limit
    _forward(s)
    assert s._check_q_limits()
    assert s._reward_terms() == {"collision": -1.0} and s.reward() == -1.0
    assert s._check_terminated()
    s.sim.data.qpos[q_index[6]] = q_range[6, 1] - 2 * Q_LIMIT_TOLERANCE
    _forward(s)
    assert not s._check_q_limits()


def test_door_torque_penalty_above_ten_newton_metres():
    env, s = _door()
    s.sim.data.sensordata[s._torque_slice] = (6.0, 8.0, 0.0)  # |tau| = 10: not above the threshold
    assert s._reward_terms()["torque"] == 0.0
    s.sim.data.sensordata[s._torque_slice] = (0.0, 12.0, 5.0)  # |tau| = 13
    assert s._reward_terms()["torque"] == pytest.approx(-0.5 * 13.0)


# ------------------------------------------------------------------------------------------- Wipe


def _wipe(**kw):
    env = make_env("wipe", seed=0, **kw)
    env.reset(seed=0)
    return env, env.sim_env


def _markers_under_tool(s, which, height: float = 0.01) -> None:
    """Move markers ``which`` to just above the tool's corner plane, inside its rectangle."""
    corners = np.array([s.sim.data.geom_xpos[s.sim.model.geom_name2id(g)]
                        for g in s.robots[0].gripper["right"].important_geoms["corners"]])
    centre = corners.mean(0)
    for i in which:
        body = s._marker_bodies[i]
        parent = s.sim.data.xpos[s.sim.model.body_parentid[body]]
        s.sim.model.body_pos[body] = centre + np.array([0, 0, height]) - parent
    _forward(s)


def test_wipe_start_pose_puts_the_tool_eight_centimetres_above_the_table():
    env, s = _wipe(initialization_noise=None)
    grip = s.sim.data.site_xpos[s._grip_site]
    base = s.sim.data.body_xpos[s.sim.model.body_name2id(s.robots[0].robot_model.root_body)]
    np.testing.assert_allclose(grip, [base[0] + 0.6, base[1], 0.88], atol=1e-4)
    assert not s._check_arm_contact() and not s._check_q_limits()


def test_wipe_newly_wiped_marker_is_plus_ten_and_stays_wiped():
    env, s = _wipe()
    _markers_under_tool(s, [0])
    assert s.sim.data.ncon == 0 and s._reward_terms()["wiped"] == 0.0  # checked only with any contact
    # the tool on the table (MuJoCo has contacts), the marker under it
    env2, s2 = _wipe()
    terms = None
    for _ in range(250):
        env2.step(np.array([0, 1, 0, 0, 0, -1, 0], dtype=np.float32))  # shoulder down, wrist up: presses
        if s2.sim.data.ncon > 0:
            _markers_under_tool(s2, [0])
            terms = s2._reward_terms()
            break
    assert terms is not None, "the tool never touched the table"
    assert terms["wiped"] == 10.0
    assert s2._wiped[0] and s2._task_state()[3] == 1.0  # the observation's wiped flag
    assert s2._reward_terms()["wiped"] == 0.0  # wiped once only


def test_wipe_all_markers_wiped_is_plus_twenty_five_and_a_half_and_terminates():
    env, s = _wipe()
    s._wiped[:] = True
    terms = s._reward_terms()
    assert terms["complete"] == pytest.approx(50 * (0.01 + 0.5)) == pytest.approx(25.5)
    assert terms["distance"] == pytest.approx(0.1)  # no marker left: m = 0, 0.1 * (1 - tanh 0)
    assert s._check_terminated() and s._check_success()


def test_wipe_distance_term_is_the_mean_hand_to_marker_distance():
    env, s = _wipe()
    s._wiped[:3] = True
    hand = s.sim.data.body_xpos[s._hand_body]
    m = np.mean([np.linalg.norm(s.sim.data.body_xpos[b] - hand) for b in s._marker_bodies[3:]])
    assert s._reward_terms()["distance"] == pytest.approx(0.1 * (1 - np.tanh(0.1 * m)), abs=1e-12)


def test_wipe_force_terms():
    env, s = _wipe()
    s.sim.data.sensordata[s._force_slice] = (0.0, 30.0, 40.0)  # |f| = 50 > 30: penalty
    assert s._reward_terms()["force"] == pytest.approx(-0.01 * 50.0)
    s.sim.data.sensordata[s._force_slice] = (0.0, 0.0, 20.0)  # 5 < |f| <= 30 but no contacts: nothing
    assert s.sim.data.ncon <= 1 and s._reward_terms()["force"] == 0.0


def test_wipe_arm_contact_is_minus_ten_and_terminates():
    """Arm poses drawn across the joint ranges until one puts an arm link on the table (within its
    limits): -10 and nothing else, counted, and the episode ends."""
    env, s = _wipe()
    rng = np.random.default_rng(0)
    lo, hi = s._q_range[:, 0] + 2 * Q_LIMIT_TOLERANCE, s._q_range[:, 1] - 2 * Q_LIMIT_TOLERANCE
    for _ in range(500):
        s.sim.data.qpos[s._q_index] = rng.uniform(lo, hi)
        _forward(s)
        if s._check_arm_contact():
            break
    assert s._check_arm_contact() and not s._check_q_limits()
    collisions = s.collisions
    assert s._reward_terms() == {"collision": -10.0} and s.collisions == collisions + 1
    assert s._check_terminated()


def test_wipe_joint_within_tolerance_of_its_limit_is_minus_ten():
    env, s = _wipe()
    s.sim.data.qpos[s._q_index[0]] = s._q_range[0, 0] + Q_LIMIT_TOLERANCE / 2
    _forward(s)
    collisions = s.collisions
    assert s._reward_terms() == {"collision": -10.0} and s.collisions == collisions + 1
    assert s._check_terminated()


# ------------------------------------------------------------------------------------------- input


def test_an_override_that_conflicts_with_the_task_definition_names_it():
    with pytest.raises(ValueError, match=r"'torque_limit' does not apply to task 'door_osc'.*OSC_POSE"):
        make_env("door_osc", torque_limit=2.0)
    with pytest.raises(ValueError, match=r"'torque_scale' does not apply to task 'door'.*door_rs"):
        make_env("door", torque_scale=0.1)  # the stock tasks' torque range, not the suite's
    with pytest.raises(ValueError, match=r"'reward_scale' does not apply to task 'wipe'"):
        make_env("wipe", reward_scale=2.0)  # the suite fixes the reward scale
    with pytest.raises(ValueError, match="torque_limit must be positive"):
        make_vec_env("door", n_envs=2, torque_limit=0.0)  # before any worker starts


def test_door_goal_is_reachable_holding_the_handle():
    """Kinematic check of the door placement: keeping the start grasp (rotated with the door), the
    arm follows the handle from 0 to past the hinge goal (1.04 rad) without an arm contact and with
    every joint further than the termination tolerance from its limit."""
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tools"))
    from solve_start_poses import follow_handle

    env, s = _door()
    for angle in follow_handle(s, np.linspace(0.0, 1.1, 12)):
        assert not s._check_arm_contact() and not s._check_q_limits(), angle


@pytest.mark.parametrize("task", ["door", "door_damped"])
def test_door_episodes_of_a_deterministic_policy_are_identical_whatever_the_reset_seed(task):
    """Why the study evaluates Door on one episode: no init noise and a fixed door, so a
    deterministic policy (here a fixed linear map of the observation) repeats the same episode."""
    env = make_env(task, seed=0)
    weights = np.random.default_rng(0).normal(0, 0.05, (env.action_space.shape[0], env.observation_space.shape[0]))
    episodes = []
    for seed in (0, 17):
        obs, _ = env.reset(seed=seed)
        rewards = []
        for _ in range(60):
            obs, reward, terminated, truncated, _ = env.step(np.clip(weights @ obs, -1, 1).astype(np.float32))
            rewards.append(reward)
            if terminated or truncated:
                break
        episodes.append(rewards)
    assert episodes[0] == episodes[1]
