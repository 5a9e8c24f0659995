"""Solve the paper tasks' door placement and start poses on robosuite 1.5 (run once; prints the constants).

``laser_lib.paper_tasks.DOOR_BODY_POS`` / ``DOOR_BODY_QUAT``: robosuite 1.5's door placed as the suite's
door stands relative to the robot (``door_placement``). ``DOOR_START_QPOS``: the grip site on the handle
site in a front grasp like the suite's start pose (approach horizontal into the door, the fingers
closing vertically across the lever), the redundant joint kept away from the limits;
``DOOR_START_FINGERS``: where the closing pads first touch the lever. ``WIPE_START_QPOS``: the grip site of the wiping tool 0.6 m in
front of the robot base and 0.88 m above the floor (the suite's IK target, ``surface_wipe.py``), tool
face down. Both by damped least squares on MuJoCo's site Jacobian, from robosuite's default Panda pose.

    .venv/bin/python tools/solve_start_poses.py
"""

from __future__ import annotations

import sys
from pathlib import Path

import mujoco
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from laser_lib.envs import make_env  # noqa: E402


def solve_site(model, data, site: int, target_pos, target_rot, qidx, q0, iters: int = 2000,
               q_range: np.ndarray | None = None) -> np.ndarray:
    """Joint positions (rad) putting ``site`` at ``target_pos`` (m) with orientation ``target_rot`` (3x3).

    With ``q_range`` (7, 2) the arm's one redundant degree of freedom pulls the joints towards the
    middle of their ranges (null-space step), away from the suite's 0.1 rad joint-limit termination.
    """
    q = np.array(q0, dtype=float)
    for it in range(iters):
        data.qpos[qidx] = q
        mujoco.mj_kinematics(model, data)
        mujoco.mj_comPos(model, data)
        err_pos = target_pos - data.site_xpos[site]
        quat = np.zeros(4)
        mujoco.mju_mat2Quat(quat, (target_rot @ data.site_xmat[site].reshape(3, 3).T).ravel())
        err_rot = np.zeros(3)
        mujoco.mju_quat2Vel(err_rot, quat, 1.0)
        if np.linalg.norm(err_pos) < 1e-7 and np.linalg.norm(err_rot) < 1e-6 and (q_range is None or it >= iters - 300):
            return q
        jp, jr = np.zeros((3, model.nv)), np.zeros((3, model.nv))
        mujoco.mj_jacSite(model, data, jp, jr, site)
        jac, err = np.vstack([jp, jr])[:, qidx], np.concatenate([err_pos, err_rot])
        pinv = jac.T @ np.linalg.inv(jac @ jac.T + 1e-4 * np.eye(6))
        step = pinv @ err
        if q_range is not None and it < iters - 300:  # the last iterations converge on the target alone
            mid, half = q_range.mean(1), np.diff(q_range, axis=1)[:, 0] / 2
            step += (np.eye(len(q)) - pinv @ jac) @ (0.05 * (mid - q) / half**2)
        q = q + step
    if np.linalg.norm(err_pos) < 1e-6 and np.linalg.norm(err_rot) < 1e-5:
        return q
    raise RuntimeError(f"IK did not converge: position error {np.linalg.norm(err_pos):.2e} m")


# The suite's door (door_small.xml placed at (0.85, 0.30, 1.45) m, robot base link at (0, 0, 0.913) m):
# hinge axis and handle site relative to the robot base, m. Hinge: body + frame offset (-0.075, 0, 0) +
# the frame's -90 deg yaw applied to the door (0.29, 0, 0) and hinge (0.31, 0, 0) offsets; handle: latch
# (-0.15, 0, -0.025) + site (0, -0.15, 0.1) in the door's frame. The suite's start pose puts its grip
# site 0.617 m above the base (forward kinematics), which agrees with this handle height (0.612 m).
SUITE_HINGE_XY = np.array([0.775, -0.30])
SUITE_HANDLE = np.array([0.625, 0.16, 0.612])


def door_placement(model, data, sim) -> tuple[np.ndarray, np.ndarray]:
    """(body position (3,), quaternion wxyz (4,)) of robosuite 1.5's door such that its hinge axis is
    where the suite's is relative to the robot base, its handle lies in the suite's direction from the
    hinge, and the handle is at the suite's height above the base (robosuite 1.5's door is smaller:
    its handle is 0.32 m from the hinge, the suite's 0.48 m)."""
    body = model.body(sim.door.root_body).id
    hinge = model.joint(sim.door.hinge_joint).id
    base = data.xpos[model.body(sim.robots[0].robot_model.root_body).id]
    rot0 = np.zeros(9)
    mujoco.mju_quat2Mat(rot0, model.body_quat[body])
    rot0 = rot0.reshape(3, 3)
    hinge_local = rot0.T @ (data.xanchor[hinge] - data.xpos[body])
    handle_local = rot0.T @ (data.site_xpos[model.site(sim.door.important_sites["handle"]).id] - data.xpos[body])
    want = SUITE_HANDLE[:2] - SUITE_HINGE_XY
    have = (handle_local - hinge_local)[:2]
    yaw = np.arctan2(want[1], want[0]) - np.arctan2(have[1], have[0])
    rot = np.array([[np.cos(yaw), -np.sin(yaw), 0.0], [np.sin(yaw), np.cos(yaw), 0.0], [0.0, 0.0, 1.0]])
    pos = np.r_[base[:2] + SUITE_HINGE_XY, 0.0] - rot @ hinge_local
    pos[2] = base[2] + SUITE_HANDLE[2] - handle_local[2]
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, rot.ravel())
    return pos, quat


def main() -> None:
    from robosuite.models.robots import Panda

    for task in ("door", "wipe"):
        env = make_env(task, seed=0, initialization_noise=None)
        sim = env.sim_env
        model, data = sim.sim.model._model, sim.sim.data._data
        qidx = np.asarray(sim.robots[0]._ref_joint_pos_indexes)
        site = model.site(sim.robots[0].gripper["right"].important_sites["grip_site"]).id
        q_range = np.array(sim._q_range)
        if task == "door":
            pos, quat = door_placement(model, data, sim)
            body = model.body(sim.door.root_body).id
            model.body_pos[body], model.body_quat[body] = pos, quat
            mujoco.mj_forward(model, data)
            print(f"DOOR_BODY_POS = {tuple(round(float(v), 5) for v in pos)}")
            print(f"DOOR_BODY_QUAT = {tuple(round(float(v), 6) for v in quat)}")
            # A front grasp as the suite's start pose (approach horizontal, into the door); Panda's
            # fingers slide along the grip site's x axis, here vertical: across the lever's height.
            normal = data.geom_xmat[model.geom(sim.door.naming_prefix + "handle").id].reshape(3, 3)[:, 1]
            target = np.array(data.site_xpos[model.site(sim.door.important_sites["handle"]).id])
            approach = normal * np.sign(np.dot(normal, target - data.xpos[model.body(sim.robots[0].robot_model.root_body).id]))
            approach[2] = 0.0
            approach /= np.linalg.norm(approach)
            # Of the two finger directions (x up or down), the one whose solution keeps the joints
            # furthest from their limits.
            q0 = [-0.01068642, -0.05599809, 0.22389938, -1.81999415, -1.54907898, 2.72220116, 2.28768505]
            best = None
            side = np.cross(approach, [0.0, 0.0, 1.0])
            for tilt in np.radians([0, 10, 20, 30, 40]):  # the approach pitched down, as the suite's (10 deg)
                a = np.cos(tilt) * approach - np.sin(tilt) * np.array([0.0, 0.0, 1.0])
                for up in (np.cross(side, a), -np.cross(side, a)):
                  for start in (q0, Panda().init_qpos):
                    rot = np.column_stack([up, np.cross(a, up), a])
                    q = solve_site(model, data, site, target, rot, qidx, start, q_range=q_range)
                    margin = np.min(np.minimum(q - q_range[:, 0], q_range[:, 1] - q))
                    if best is None or margin > best[0]:
                        best = (margin, rot, q, tilt)
            print(f"  door approach pitched down by {np.degrees(best[3]):.0f} deg")
            rot, q0 = best[1], best[2]
        else:
            down = np.array([0.0, 0.0, -1.0])
            y = np.array([1.0, 0.0, 0.0])
            base = data.xpos[model.body(sim.robots[0].robot_model.root_body).id]
            target, rot = np.array([base[0] + 0.6, base[1], 0.88]), np.column_stack([np.cross(y, down), y, down])
            q0 = Panda().init_qpos
        q = solve_site(model, data, site, target, rot, qidx, q0, q_range=q_range)
        print(f"{task.upper()}_START_QPOS = {tuple(round(float(v), 5) for v in q)}")
        print(f"  smallest distance to a joint limit: {np.min(np.minimum(q - q_range[:, 0], q_range[:, 1] - q)):.3f} rad")
        if task == "door":
            print(f"DOOR_START_FINGERS = {finger_contact_width(sim, model, data, qidx, q)}")


def finger_contact_width(sim, model, data, qidx, q) -> float:
    """The finger joint position (m) at which the finger pads, closing from fully open, first touch
    the door's handle: the fingers closed on the lever."""
    fingers = sim.robots[0]._ref_gripper_joint_pos_indexes["right"]
    handle = model.geom(sim.door.naming_prefix + "handle").id
    data.qpos[qidx] = q
    for w in np.arange(0.040, 0.0, -0.0005):
        data.qpos[fingers] = (w, -w)
        mujoco.mj_forward(model, data)
        if any(handle in (data.contact.geom1[i], data.contact.geom2[i]) for i in range(data.ncon)):
            return round(float(w), 4)
    raise RuntimeError("the fingers close without touching the handle")


if __name__ == "__main__":
    main()
