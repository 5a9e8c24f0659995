"""Hand-written policies for the paper's tasks: reference points on each task's reward scale.

They read the simulator (not only the observation), so they are yardsticks, not baselines a
learner could match from the same inputs. Each takes the ``TaskEnv`` and returns ``policy(obs) ->
action`` (action in the env's [-1, 1] box).

- ``door_opener``: a Jacobian-transpose force controller that pulls the handle along its circle to
  the hinge goal and holds it there, gripper closed (the Door yardstick and the torque calibration's
  opener, ``laser_lib.envs.DOOR_TORQUE_LIMIT``).
- ``wipe_nearest_marker``: the tool face kept level at the markers' height minus ``press`` (m), moved
  to the nearest unwiped marker by joint-position steps ``J^+ e / 0.05 rad`` clipped to [-1, 1].

(Until 2026-12-18 the Door yardstick was a full-torque push, ``sign(J_grip^T t)`` on every joint; at
5 Nm and above it drives a joint into its limit within the episode, so it measured nothing; removed.)
"""

from __future__ import annotations

from typing import Callable

import mujoco
import numpy as np

Policy = Callable[[np.ndarray], np.ndarray]


def arm_jacobian(s, site: int) -> tuple[np.ndarray, np.ndarray]:
    """(position (3, 7), rotation (3, 7)) Jacobian of ``site`` over the arm's joints."""
    model, data = s.sim.model._model, s.sim.data._data
    jp, jr = np.zeros((3, model.nv)), np.zeros((3, model.nv))
    mujoco.mj_jacSite(model, data, jp, jr, site)
    dofs = np.asarray(s.robots[0]._ref_joint_vel_indexes)
    return jp[:, dofs], jr[:, dofs]


def wipe_nearest_marker(env, press: float = 0.01) -> Policy:
    s = env.sim_env
    data = s.sim.data._data
    corners = [s.sim.model.geom_name2id(g) for g in s.robots[0].gripper["right"].important_geoms["corners"]]
    state = {}

    def policy(obs: np.ndarray) -> np.ndarray:
        if s.timestep <= 1 or "rot" not in state:  # a new episode: keep the start's tool orientation
            state["rot"] = data.site_xmat[s._grip_site].reshape(3, 3).copy()
        grip = data.site_xpos[s._grip_site]
        left = np.flatnonzero(~s._wiped)
        target = grip.copy()
        if len(left):
            markers = data.xpos[s._marker_bodies[left]]
            target = markers[np.argmin(np.linalg.norm(markers[:, :2] - grip[:2], axis=1))].copy()
        tool_below_grip = grip[2] - np.mean(data.geom_xpos[corners, 2])
        target[2] = data.xpos[s._marker_bodies[0]][2] + tool_below_grip - press
        quat = np.zeros(4)
        mujoco.mju_mat2Quat(quat, (state["rot"] @ data.site_xmat[s._grip_site].reshape(3, 3).T).ravel())
        err_rot = np.zeros(3)
        mujoco.mju_quat2Vel(err_rot, quat, 1.0)
        jp, jr = arm_jacobian(s, s._grip_site)
        dq = np.linalg.lstsq(np.vstack([jp, jr]), np.r_[target - grip, err_rot], rcond=None)[0]
        return np.clip(dq / 0.05, -1.0, 1.0).astype(np.float32)  # action 1.0 = 0.05 rad (PAPER_SUITE.md)

    return policy


def door_opener(env, force: float = 40.0, hold_band: float = 0.03, stiffness: float = 300.0,
                damping: float = 2.0) -> Policy:
    """Open the door to the goal and hold it there: a Jacobian-transpose force controller on the grip site.

    Each step the force (N) wanted at the grip site is ``force`` along the handle's circle (the hinge's
    Jacobian column at the handle site), in the opening direction while the hinge is short of
    ``HINGE_GOAL - hold_band``, then a proportional pull toward the goal (the hinge's frictionloss
    holds the door where the pull stops), plus a spring of ``stiffness`` N/m from the grip site to the
    handle site that keeps the hand on the bar. The joint torques ``J_p^T f - damping * qdot`` (Nm) are
    sent as ``tau / k`` clipped to [-1, 1] with ``k = torque_limit`` (Nm per unit action), the gripper
    closed. The controller adds gravity compensation, so these torques are what the action space must
    carry: at too small a ``k`` they saturate and the door stays shut (the calibration rule,
    ``laser_lib.envs.DOOR_TORQUE_LIMIT``). Its settings were tuned on one episode of ``door`` at 10 Nm
    (tools/door_calibration.py tries others).
    """
    s = env.sim_env
    model, data = s.sim.model._model, s.sim.data._data
    hinge_dof = int(model.jnt_dofadr[model.joint(s.door.hinge_joint).id])
    arm_dofs = np.asarray(s.robots[0]._ref_joint_vel_indexes)
    k = float(env.params["torque_limit"])

    def policy(obs: np.ndarray) -> np.ndarray:
        jh = np.zeros((3, model.nv))
        mujoco.mj_jacSite(model, data, jh, None, s._handle_site)
        circle = jh[:, hinge_dof] / np.linalg.norm(jh[:, hinge_dof])  # opening direction at the handle
        error = s.HINGE_GOAL - s.hinge_state()[0]
        pull = force if error > hold_band else np.clip(force * error / hold_band, -force, force)
        wanted = pull * circle + stiffness * (data.site_xpos[s._handle_site] - data.site_xpos[s._grip_site])
        tau = arm_jacobian(s, s._grip_site)[0].T @ wanted - damping * data.qvel[arm_dofs]
        action = np.zeros(env.action_space.shape, np.float32)
        action[:7] = np.clip(tau / k, -1.0, 1.0)
        action[7] = 1.0  # closed
        return action

    return policy
