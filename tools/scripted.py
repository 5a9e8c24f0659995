"""Hand-written policies for the paper's tasks: reference points on each task's reward scale.

They read the simulator (not only the observation), so they are yardsticks, not baselines a
learner could match from the same inputs. Each takes the ``TaskEnv`` and returns ``policy(obs) ->
action`` (action in the env's [-1, 1] box).

- ``door_push``: full joint torque along the handle's opening direction (sign of ``J_grip^T t``),
  gripper closed: the most the arm can push the door at each instant, joint by joint.
- ``wipe_nearest_marker``: the tool face kept level at the markers' height minus ``press`` (m), moved
  to the nearest unwiped marker by joint-position steps ``J^+ e / 0.05 rad`` clipped to [-1, 1].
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


def door_push(env) -> Policy:
    s = env.sim_env
    model = s.sim.model._model
    hinge_dof = int(model.jnt_dofadr[model.joint(s.door.hinge_joint).id])

    def policy(obs: np.ndarray) -> np.ndarray:
        jh = np.zeros((3, model.nv))
        mujoco.mj_jacSite(model, s.sim.data._data, jh, None, s._handle_site)
        opening = jh[:, hinge_dof] / np.linalg.norm(jh[:, hinge_dof])  # handle velocity per hinge rad
        action = np.zeros(env.action_space.shape, np.float32)
        action[:7] = np.sign(arm_jacobian(s, s._grip_site)[0].T @ opening)
        action[7] = 1.0  # close the gripper
        return action

    return policy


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
