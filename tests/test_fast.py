"""Contracts of the fast training path: LeanStep equals robosuite's step, WorkerVecEnv equals
DummyVecEnv, and overlapped SAC updates keep SB3's number of updates and its determinism."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from stable_baselines3.common.vec_env import DummyVecEnv

from laser_lib.agents import CheckedSAC
from laser_lib.envs import PAPER_TASKS, make_env
from laser_lib.sensors import sensor_slice
from laser_lib.vecenv import make_vec_env

torch.set_num_threads(1)


MIN_STEPS = 80  # compared steps at least (episodes that end early are followed by more)


def two_episodes(env, seed: int) -> dict[str, np.ndarray]:
    """Observations, rewards, ends and successes of two full episodes (more if they end before
    ``MIN_STEPS`` steps in all) under a fixed action sequence."""
    rng = np.random.default_rng(seed)
    out: dict[str, list] = {"obs": [], "reward": [], "terminated": [], "truncated": [], "success": []}
    episode = 0
    while episode < 2 or len(out["reward"]) < MIN_STEPS:
        obs, _ = env.reset(seed=seed + episode)
        episode += 1
        out["obs"].append(obs)
        done = False
        while not done:
            obs, reward, terminated, truncated, info = env.step(rng.uniform(-1, 1, env.action_space.shape))
            for key, value in zip(out, (obs, reward, terminated, truncated, info["is_success"])):
                out[key].append(value)
            done = terminated or truncated
    return {key: np.array(value) for key, value in out.items()}


# The paper's tasks and the stock ones whose code differs (the stock OSC twins share door_rs's and
# wipe_rs's, with robosuite's controller code as on door_osc / wipe_osc).
FAST_TASKS = sorted(PAPER_TASKS) + ["door_rs", "door_damped_rs", "wipe_rs", "wipe_circles_rs"]


@pytest.mark.parametrize("task", FAST_TASKS)
def test_lean_step_equals_robosuite_step_over_two_episodes(task):
    stock, lean = make_env(task, seed=5, lean=False), make_env(task, seed=5)
    # OSC falls back to robosuite's controller code
    assert lean._lean.lean_control == ("osc" not in task) and lean._lean.lean_observables
    # fastwipe.WipeTerms on every stock Wipe task; the paper's Wipe computes its own terms from cached ids
    assert (lean._lean.terms is not None) == (task.startswith("wipe") and task.endswith("_rs"))
    assert lean._lean.lean_policy == ("osc" not in task)
    a, b = two_episodes(stock, seed=5), two_episodes(lean, seed=5)
    assert len(a["reward"]) == len(b["reward"]) >= MIN_STEPS, "episodes ended at different steps"
    for key in ("obs", "reward"):
        np.testing.assert_allclose(b[key], a[key], rtol=0, atol=1e-6, err_msg=key)
    for key in ("terminated", "truncated", "success"):
        np.testing.assert_array_equal(b[key], a[key], err_msg=key)


@pytest.mark.parametrize("task", ["wipe_rs", "wipe"])
def test_lean_step_equals_robosuite_step_while_pressing_on_the_table(task):
    """Random actions never reach Wipe's table; this constant action (shoulder down, wrist up) does,
    so the contact, force and pressure terms of Wipe's reward, which read the one robot buffer
    LeanStep keeps, are compared too."""
    action = np.array([0, 1, 0, 0, 0, -1, 0], dtype=float)
    runs = []
    for env in (make_env(task, seed=0, lean=False), make_env(task, seed=0)):
        env.reset(seed=0)
        rows, contacts, force = [], 0, 0.0
        for _ in range(250):
            obs, reward, terminated, truncated, _ = env.step(action)
            rows.append(np.concatenate([obs, [reward, terminated, truncated]]))
            contacts += env.sim_env.sim.data.ncon > 0
            sensor = sensor_slice(env.sim_env.sim.model, env.sim_env.robots[0].gripper["right"].important_sensors["force_ee"])
            force = max(force, np.linalg.norm(env.sim_env.sim.data.sensordata[sensor]))  # the raw wrist force
            if terminated or truncated:
                break
        runs.append(np.array(rows))
        assert contacts >= 10 and force > 10, f"the tool touched the table at {contacts} steps, max force {force:.1f} N"
    np.testing.assert_allclose(runs[1], runs[0], rtol=0, atol=1e-6)


def _markers_under_tool(env, markers: range, at: list[tuple[float, float, float]]) -> None:
    """Move Wipe's (visual-only) markers ``markers`` to ``at`` = (a, b, h): fractions a and b of the
    tool's two edges from its corner 2, and h m above its bottom plane. robosuite counts a marker
    as wiped when 0 < h < 0.02 and a, b lie in (0, 1)."""
    sim, robot = env.sim_env.sim, env.sim_env.robots[0]
    corners = [sim.model.geom_name2id(g) for g in robot.gripper["right"].important_geoms["corners"]]
    c1, c2, _, c4 = np.array(sim.data.geom_xpos[corners])
    normal = np.cross(c1 - c2, c4 - c2)
    normal /= np.linalg.norm(normal)
    table = sim.data.body_xpos[sim.model.body_name2id("table")]
    arena_markers = env.sim_env.model.mujoco_arena.markers
    for k, (a, b, h) in zip(markers, at):
        body = sim.model.body_name2id(arena_markers[k].root_body)
        sim.model.body_pos[body] = c2 + a * (c1 - c2) + b * (c4 - c2) + h * normal - table


@pytest.mark.parametrize("task", ["wipe_rs", "wipe"])
def test_lean_step_equals_robosuite_step_while_wiping_markers(task):
    """Markers wiped, made transparent and rewarded, then the table wiped clean (completion reward,
    success, termination). Once the pressing tool touches the table, 7 markers are moved under it
    and 3 next to it (2.5 cm above it, 0.5 cm below its plane, beside it); 10 steps later those 3
    go under it too. The same moves in both envs, decided from the stock env."""
    press, sweep = np.array([0, 1, 0, 0, 0, -1, 0], dtype=float), np.array([0.2, 0.5, 0, 0, 0, -0.5, 0])
    envs = [make_env(task, seed=0, lean=False), make_env(task, seed=0)]
    assert (envs[1]._lean.terms is not None) == (task == "wipe_rs") and envs[1]._lean.lean_policy
    rows: list[list[np.ndarray]] = [[], []]
    for env in envs:
        env.reset(seed=0)
    stock, first_move = envs[0].sim_env, None
    for t in range(250):
        steps = [env.step(press if first_move is None else sweep) for env in envs]
        for row, env, (obs, reward, terminated, truncated, info) in zip(rows, envs, steps):
            s = env.sim_env
            row.append(np.concatenate([obs, [reward, terminated, truncated, info["is_success"], len(s.wiped_markers),
                                             s.collisions, s.f_excess]]))
        _, _, terminated, truncated, info = steps[0]
        if terminated or truncated:
            break
        if first_move is None and stock.sim.data.ncon > 0:  # the tool touches the table
            near = [(0.5, 0.5, 0.025), (0.5, 0.5, -0.005), (1.2, 0.5, 0.01)]
            first_move, moves = t, (range(10), [(0.2 + 0.1 * k, 0.3 + 0.05 * k, 0.01) for k in range(7)] + near)
        elif first_move is not None and t == first_move + 10:
            assert len(stock.wiped_markers) == 7, "markers next to the tool were wiped, or those under it not"
            moves = (range(7, 10), [(0.5, 0.5, 0.01)] * 3)
        else:
            continue
        for env in envs:
            _markers_under_tool(env, *moves)
    assert terminated and info["is_success"] and len(stock.wiped_markers) == 10, "the table was not wiped clean"
    np.testing.assert_allclose(np.array(rows[1]), np.array(rows[0]), rtol=0, atol=1e-6)
    alpha = [[env.sim_env.sim.model.geom_rgba[env.sim_env.sim.model.geom_name2id(m.visual_geoms[0]), 3]
              for m in env.sim_env.model.mujoco_arena.markers] for env in envs]
    assert alpha[0] == alpha[1] == [0] * 10


def test_wipe_terms_helpers_equal_robosuite_on_random_arm_poses():
    """WipeTerms' arm-contact, joint-limit, active-marker and dirt-centroid helpers against
    robosuite's, on arm poses drawn across the joint ranges (many touch the table or reach a
    limit), after ``mj_forward``."""
    import mujoco

    env = make_env("wipe_rs", seed=0)
    env.reset(seed=0)
    s, terms = env.sim_env, env._lean.terms
    robot, rng = s.robots[0], np.random.default_rng(0)
    low, high = terms.joint_range.T
    seen = {"contact": set(), "limits": set()}
    for _ in range(200):
        s.sim.data.qpos[terms.qpos_index] = rng.uniform(low, high)
        mujoco.mj_forward(s.sim.model._model, s.sim.data._data)
        contact, limits = s.check_contact(robot.robot_model), robot.check_q_limits()
        assert terms.arm_contact() == contact and terms.q_limits() == limits
        seen["contact"].add(contact)
        seen["limits"].add(limits)
        active = s._get_active_markers(robot.gripper["right"].important_geoms["corners"])
        assert list(terms.active_markers()) == [m in active for m in terms.markers]
        radius, centroid, to_centroid = s._get_wipe_information()
        mine = terms.wipe_information()
        np.testing.assert_array_equal(np.hstack(mine), np.hstack([radius, centroid, to_centroid]))
    assert seen == {"contact": {True, False}, "limits": {True, False}}, seen


@pytest.mark.parametrize("task", ["door", "wipe", "wipe_rs"])
def test_lean_step_equals_robosuite_step_with_hard_resets(task):
    """A hard reset rebuilds the MuJoCo model (and Wipe's markers): LeanStep must follow it."""
    stock, lean = make_env(task, seed=1, lean=False, hard_reset=True), make_env(task, seed=1, hard_reset=True)
    a, b = two_episodes(stock, seed=1), two_episodes(lean, seed=1)
    np.testing.assert_allclose(b["obs"], a["obs"], rtol=0, atol=1e-6)
    np.testing.assert_allclose(b["reward"], a["reward"], rtol=0, atol=1e-6)


@pytest.mark.parametrize("task, control_calls", [("wipe", 0), ("door", 0), ("wipe_rs", 0), ("wipe_osc", 5)])
def test_lean_step_skips_robosuite_controller_bookkeeping(monkeypatch, task, control_calls):
    """The point of LeanStep: with joint controllers robosuite's controller stack (``robot.control``,
    the end-effector Jacobians of ``update_reference_data``) does not run at all; OSC needs it
    and gets robosuite's code at every substep (5 on Wipe)."""
    env = make_env(task, seed=0)
    env.reset(seed=0)
    robot = env.sim_env.robots[0]
    arm = robot.composite_controller.part_controllers["right"]
    calls = {"control": 0, "reference": 0}

    def counting(name, fn):
        return lambda *a, **k: (calls.__setitem__(name, calls[name] + 1), fn(*a, **k))[1]

    monkeypatch.setattr(robot, "control", counting("control", robot.control))
    monkeypatch.setattr(arm, "update_reference_data", counting("reference", arm.update_reference_data))
    env.step(np.zeros(env.action_space.shape))
    assert calls["control"] == control_calls and (calls["reference"] > 0) == (control_calls > 0), calls
    assert env._lean.lean_policy == (control_calls == 0)


def test_worker_vec_env_equals_dummy_vec_env_across_auto_resets():
    kw = dict(n_envs=4, seed=3, horizon=6)  # episodes of 6 steps: two auto-resets in 14 steps
    workers, dummy = make_vec_env("door", vec_env="workers", n_workers=2, **kw), make_vec_env("door", vec_env="dummy", **kw)
    assert isinstance(dummy, DummyVecEnv) and len(workers.processes) == 2
    np.testing.assert_array_equal(workers.reset(), dummy.reset())
    rng, n_done = np.random.default_rng(0), 0
    for _ in range(14):
        actions = rng.uniform(-1, 1, (4, *workers.action_space.shape)).astype(np.float32)
        (obs_w, rew_w, done_w, info_w), (obs_d, rew_d, done_d, info_d) = workers.step(actions), dummy.step(actions)
        np.testing.assert_array_equal(obs_w, obs_d)
        np.testing.assert_array_equal(rew_w, rew_d)
        np.testing.assert_array_equal(done_w, done_d)
        n_done += int(done_d.sum())
        for iw, idd in zip(info_w, info_d):
            assert iw["TimeLimit.truncated"] == idd["TimeLimit.truncated"]
            if "terminal_observation" in idd:
                np.testing.assert_array_equal(iw["terminal_observation"], idd["terminal_observation"])
    assert n_done == 2 * 4, "each env should have reached its 6-step horizon twice"
    assert workers.get_attr("task", indices=[1, 3]) == ["door", "door"]
    workers.set_attr("marker", 7, indices=[2])
    assert workers.get_attr("marker", indices=[2]) == [7] and not workers.has_attr("no_such_attribute")
    workers.close()
    dummy.close()


def _sac(venv, overlap: bool) -> CheckedSAC:
    return CheckedSAC("MlpPolicy", venv, learning_starts=40, batch_size=16, gradient_steps=2, train_freq=1,
                      policy_kwargs={"net_arch": [16, 16]}, seed=0, device="cpu", overlap_updates=overlap)


def test_overlapped_updates_keep_the_update_count_and_are_deterministic():
    params = []
    for overlap in (True, True, False):
        venv = make_vec_env("door", n_envs=2, seed=0, vec_env="workers", horizon=20)
        model = _sac(venv, overlap).learn(120)
        assert model._n_updates == 2 * ((120 - 40) // 2), "not one update pair per vector step after learning_starts"
        assert "train" not in model.__dict__ and venv.before_wait is None  # hook removed after learn
        params.append(torch.cat([p.detach().flatten() for p in model.policy.parameters()]))
        venv.close()
    assert torch.equal(params[0], params[1]), "same seed, different weights: overlapped updates are not deterministic"
    assert not torch.equal(params[0], params[2]), "overlap made no difference: the hook did not run"
