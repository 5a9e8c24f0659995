"""Solve the paper tasks' start poses on robosuite 1.5 (run once; prints the constants).

``laser_lib.paper_tasks.DOOR_START_QPOS``: door_open.py's start pose moved by inverse kinematics until
robosuite 1.5's grip site, keeping that pose's orientation, is on the handle site of the suite's door
(which stands at ``DOOR_BODY_POS``); ``DOOR_START_FINGERS``: where the closing pads first touch the
handle bar. ``WIPE_START_QPOS``: the grip site of the wiping tool 0.6 m in front of the robot base and
0.88 m above the floor (the suite's IK target, ``surface_wipe.py``), tool face down, the redundant
joint kept away from the limits. Both by damped least squares on MuJoCo's site Jacobian.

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


def follow_handle(s, angles):
    """Kinematically turn the door of the reset env ``s`` (a PaperDoor) through ``angles`` (rad) with
    the arm keeping its start grasp, rotated with the door; yields each angle with the arm's joint
    positions set on the simulator (its state then forwarded)."""
    model, data = s.sim.model._model, s.sim.data._data
    start_rot, q = data.site_xmat[s._grip_site].reshape(3, 3).copy(), np.array(data.qpos[s._q_index])
    for angle in angles:
        data.qpos[s.hinge_qpos_addr] = angle
        mujoco.mj_kinematics(model, data)
        yaw = np.array([[np.cos(angle), -np.sin(angle), 0], [np.sin(angle), np.cos(angle), 0], [0, 0, 1]])
        q = solve_site(model, data, s._grip_site, np.array(data.site_xpos[s._handle_site]), yaw @ start_rot,
                       s._q_index, q, q_range=np.array(s._q_range))
        data.qpos[s._q_index] = q
        mujoco.mj_forward(model, data)
        yield float(angle)


# door_open.py's start pose, rad.
SUITE_DOOR_QPOS = [-0.0107, -0.0560, 0.2239, -1.8200, -1.5491, 2.7222, 2.2877]


def main() -> None:
    from robosuite.models.robots import Panda

    for task in ("door", "wipe"):
        env = make_env(task, seed=0, initialization_noise=None)
        sim = env.sim_env
        model, data = sim.sim.model._model, sim.sim.data._data
        qidx = np.asarray(sim.robots[0]._ref_joint_pos_indexes)
        site = model.site(sim.robots[0].gripper["right"].important_sites["grip_site"]).id
        q_range = limits = np.array(sim._q_range)
        if task == "door":
            # The suite's door stands where the suite's stands (DOOR_BODY_POS); the grasp keeps the
            # orientation of the suite's start pose and moves the grip site onto the handle site.
            data.qpos[qidx] = SUITE_DOOR_QPOS
            mujoco.mj_forward(model, data)
            rot = data.site_xmat[site].reshape(3, 3).copy()
            target = np.array(data.site_xpos[model.site(sim.door.important_sites["handle"]).id])
            q0, q_range = SUITE_DOOR_QPOS, None  # stay at the suite's pose, no null-space pull
        else:
            down = np.array([0.0, 0.0, -1.0])
            y = np.array([1.0, 0.0, 0.0])
            base = data.xpos[model.body(sim.robots[0].robot_model.root_body).id]
            target, rot = np.array([base[0] + 0.6, base[1], 0.88]), np.column_stack([np.cross(y, down), y, down])
            q0 = Panda().init_qpos
        q = solve_site(model, data, site, target, rot, qidx, q0, q_range=q_range)
        print(f"{task.upper()}_START_QPOS = {tuple(round(float(v), 5) for v in q)}")
        print(f"  smallest distance to a joint limit: {np.min(np.minimum(q - limits[:, 0], limits[:, 1] - q)):.3f} rad")
        if task == "door":
            print(f"DOOR_START_FINGERS = {finger_contact_width(sim, model, data, qidx, q)}")


def finger_contact_width(sim, model, data, qidx, q) -> float:
    """The finger joint position (m) at which the finger pads, closing from fully open, first touch
    the door's handle bar: the fingers closed on the bar."""
    fingers = sim.robots[0]._ref_gripper_joint_pos_indexes["right"]
    handle = model.geom(sim.door.naming_prefix + "handle").id
    pads = {model.geom(g).id for g in sim.robots[0].gripper["right"].contact_geoms if "pad" in g}
    data.qpos[qidx] = q
    for w in np.arange(0.040, 0.0, -0.0005):
        data.qpos[fingers] = (w, -w)
        mujoco.mj_forward(model, data)
        pairs = [{data.contact.geom1[i], data.contact.geom2[i]} for i in range(data.ncon)]
        if any(handle in pair and pads & pair for pair in pairs):
            return round(float(w), 4)
    raise RuntimeError("the fingers close without touching the handle")


if __name__ == "__main__":
    main()
