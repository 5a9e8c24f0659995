"""The two readings of the paper's suite (laser_lib.envs): the calibrated tasks' torque scale, gripper
and horizon reach the simulator; the literal tasks are the first study's tasks unchanged; the scripted
opener opens the calibrated door and the calibration rule picks DOOR_TORQUE_LIMIT."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest

from laser_lib.envs import (DOOR_TORQUE_CANDIDATES, DOOR_TORQUE_LIMIT, LITERAL_TASKS, PANDA_ACTUATOR_LIMITS,
                            WIPE_HORIZON, make_env, task_defaults)
from laser_lib.paper_tasks import DOOR_START_FINGERS

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "tools"))
# 40 steps of seeded uniform actions on each paper task as defined at commit 018f674 (the first study's
# tasks, recorded before the recalibration with the loop below: make_env(task, seed=3),
# reset(seed=3), actions rng(7).uniform(-1, 1)).
REFERENCE = json.loads((REPO / "tests/data/literal_tasks_018f674.json").read_text())


@pytest.mark.parametrize("task", sorted(REFERENCE))
def test_each_literal_task_is_the_first_studys_task_unchanged(task):
    ref = REFERENCE[task]
    env = make_env(task + "_literal", seed=3)
    obs, _ = env.reset(seed=3)
    np.testing.assert_allclose(obs, ref["obs0"], rtol=0, atol=1e-6)
    rng, rewards = np.random.default_rng(7), []
    for _ in ref["rewards"]:
        obs, reward, terminated, truncated, _ = env.step(rng.uniform(-1, 1, env.action_space.shape).astype(np.float32))
        rewards.append(reward)
    np.testing.assert_allclose(rewards, ref["rewards"], rtol=0, atol=1e-6)
    np.testing.assert_allclose(obs, ref["obs_last"], rtol=0, atol=1e-6)
    assert env.sim_env.horizon == ref["horizon"] == 250 and [bool(terminated), bool(truncated)] == ref["ends"][-1]


def test_the_literal_readings_differ_from_the_calibrated_only_in_scale_gripper_and_horizon():
    for literal, task in LITERAL_TASKS.items():
        a, b = task_defaults(literal), task_defaults(task)
        differ = {k for k in a if a[k] != b[k]}
        expected = {"torque_limit", "suite_gripper"} & set(a) if task.startswith("door") else {"horizon"}
        assert set(a) == set(b) and differ == expected, literal  # door_osc has no torque_limit
    assert task_defaults("door")["torque_limit"] == DOOR_TORQUE_LIMIT and task_defaults("door_literal")["torque_limit"] == 1
    assert task_defaults("wipe")["horizon"] == WIPE_HORIZON == 1000 and task_defaults("wipe_literal")["horizon"] == 250


@pytest.mark.parametrize("torque_limit", [1.0, 2.5, 10.0, 40.0])
def test_action_one_is_k_nm_before_gravity_compensation_clipped_per_joint_to_the_actuators(torque_limit):
    env = make_env("door", torque_limit=torque_limit)
    env.reset(seed=0)
    robot = env.sim_env.robots[0]
    low, high = robot.torque_limits
    np.testing.assert_array_equal(high, PANDA_ACTUATOR_LIMITS)  # the model's actuators, as the constant says
    np.testing.assert_array_equal(low, -PANDA_ACTUATOR_LIMITS)
    action = np.r_[np.linspace(-1.0, 1.0, 7), 1.0].astype(np.float32)
    env.step(action)
    goal = robot.part_controllers["right"].goal_torque  # the commanded torque before gravity compensation
    np.testing.assert_allclose(goal, np.clip(torque_limit * action[:7], low, high), rtol=0, atol=1e-6)
    arm = robot._ref_arm_joint_actuator_indexes
    applied = env.sim_env.sim.data.ctrl[arm]  # what the actuators got: goal + compensation, clipped
    assert np.all(applied <= high + 1e-9) and np.all(applied >= low - 1e-9)
    if torque_limit == 40.0:  # the wrist joints' 40 Nm clipped to their 12 Nm, the others not
        np.testing.assert_allclose(goal[[0, 6]], [-40.0, 12.0])


def test_the_wipe_horizon_reaches_the_env_as_a_truncation():
    for task, horizon in (("wipe", 1000), ("wipe_literal", 250)):
        env = make_env(task, seed=0)
        env.reset(seed=0)
        steps, done = 0, False
        while not done:
            _, _, terminated, truncated, _ = env.step(np.zeros(env.action_space.shape, np.float32))
            steps, done = steps + 1, terminated or truncated
        assert (steps, truncated, terminated) == (horizon, True, False), task


def _fingers(env) -> np.ndarray:
    s = env.sim_env
    return np.array(s.sim.data.qpos[s.robots[0]._ref_gripper_joint_pos_indexes["right"]])


def test_the_suite_gripper_keeps_the_bar_from_the_first_step_and_robosuites_lets_go():
    closed = np.r_[np.zeros(7), 1.0].astype(np.float32)  # arm still, gripper closed
    start, widest = float(np.abs(DOOR_START_FINGERS).sum()), {}
    for task in ("door", "door_literal"):
        env = make_env(task)
        env.reset(seed=0)
        np.testing.assert_allclose(_fingers(env), DOOR_START_FINGERS)
        widest[task] = max(float(_fingers(env) @ [1.0, -1.0]) for _ in range(3) if env.step(closed))  # opening, m
    # the suite's command is the action itself: closed from the first step, the pads stay on the 18 mm bar
    assert widest["door"] <= start + 5e-4
    # robosuite 1.5's moves 0.2 a step from half open (4 cm): the fingers first open off the bar
    assert widest["door_literal"] > start + 2e-3


def test_the_scripted_opener_opens_the_calibrated_door_and_holds_the_goal():
    from door_calibration import opener_episode

    row = opener_episode("door", DOOR_TORQUE_LIMIT)
    assert row["holds_goal"] and row["final_hinge"] == pytest.approx(1.04, abs=0.05) and not row["ended_early"]


@pytest.mark.slow
def test_the_calibration_rule_picks_the_smallest_scale_that_opens_the_door():
    from door_calibration import opener_episode

    opens = {k: opener_episode("door", k)["holds_goal"] for k in DOOR_TORQUE_CANDIDATES if k <= DOOR_TORQUE_LIMIT}
    assert opens[DOOR_TORQUE_LIMIT] and not any(v for k, v in opens.items() if k < DOOR_TORQUE_LIMIT)


@pytest.mark.parametrize("profile", ["paper", "study"])
@pytest.mark.parametrize("params_file", sorted((REPO / "params").glob("*.yaml")), ids=lambda p: p.stem)
def test_evaluation_stays_under_its_share_of_training_in_the_paper_and_study_profiles(params_file, profile):
    from laser_lib.configs import EVAL_SHARE_LIMIT, eval_share
    from laser_lib.sweep_plan import load_sweep

    for run in load_sweep(params_file, profile, REPO / "results" / profile).runs:
        p = run.config
        # a run that ends at its warm-up (params/laser_fits.yaml: a LASER fit) trains nothing to share with
        if "eval_every" in p and p["total_steps"] > p.get("sac_learning_starts", 2000):
            share = eval_share(p["task"], p["total_steps"], p["eval_every"], p["eval_episodes"], p.get("horizon", 0))
            assert share <= EVAL_SHARE_LIMIT, f"{run.run_id}: evaluation is {share:.0%} of training"
