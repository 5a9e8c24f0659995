"""Solve the paper tasks' start poses on robosuite 1.5 (run once; prints the constants).

``laser_lib.paper_tasks.DOOR_START_QPOS``: the gripper's grip site on the door's handle site, the gripper
pointing down (grip-site z = world -z) with its fingers closing across the lever's thickness (grip-site y
along the horizontal normal of the lever). ``WIPE_START_QPOS``: the grip site of the wiping tool 0.6 m in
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


def solve_site(model, data, site: int, target_pos, target_rot, qidx, q0, iters: int = 500) -> np.ndarray:
    """Joint positions (rad) putting ``site`` at ``target_pos`` (m) with orientation ``target_rot`` (3x3)."""
    q = np.array(q0, dtype=float)
    for _ in range(iters):
        data.qpos[qidx] = q
        mujoco.mj_kinematics(model, data)
        mujoco.mj_comPos(model, data)
        err_pos = target_pos - data.site_xpos[site]
        quat = np.zeros(4)
        mujoco.mju_mat2Quat(quat, (target_rot @ data.site_xmat[site].reshape(3, 3).T).ravel())
        err_rot = np.zeros(3)
        mujoco.mju_quat2Vel(err_rot, quat, 1.0)
        if np.linalg.norm(err_pos) < 1e-7 and np.linalg.norm(err_rot) < 1e-6:
            return q
        jp, jr = np.zeros((3, model.nv)), np.zeros((3, model.nv))
        mujoco.mj_jacSite(model, data, jp, jr, site)
        jac, err = np.vstack([jp, jr])[:, qidx], np.concatenate([err_pos, err_rot])
        q = q + jac.T @ np.linalg.solve(jac @ jac.T + 1e-4 * np.eye(6), err)
    raise RuntimeError(f"IK did not converge: position error {np.linalg.norm(err_pos):.2e} m")


def main() -> None:
    from robosuite.models.robots import Panda

    default = np.array(Panda().init_qpos)
    for task in ("door", "wipe"):
        env = make_env(task, seed=0, initialization_noise=None)
        sim = env.sim_env
        model, data = sim.sim.model._model, sim.sim.data._data
        qidx = np.asarray(sim.robots[0]._ref_joint_pos_indexes)
        site = sim.robots[0].gripper["right"].important_sites["grip_site"]
        site = model.site(site).id
        down = np.array([0.0, 0.0, -1.0])
        if task == "door":
            lever = data.geom_xmat[model.geom(sim.door.naming_prefix + "handle").id].reshape(3, 3)[:, 0]
            # Panda's fingers slide along the grip site's x axis: y along the lever puts them across
            # its thickness. Of the two signs, -lever (towards the hinge side) leaves the arm clear of
            # the door and table; +lever puts link geoms in contact (checked by hand).
            y = -lever * np.sign(lever[0] or 1.0)
            target = np.array(data.site_xpos[model.site(sim.door.important_sites["handle"]).id])
        else:
            y = np.array([1.0, 0.0, 0.0])
            base = data.xpos[model.body(sim.robots[0].robot_model.root_body).id]
            target = np.array([base[0] + 0.6, base[1], 0.88])
        q = solve_site(model, data, site, target, np.column_stack([np.cross(y, down), y, down]), qidx, default)
        print(f"{task.upper()}_START_QPOS = {tuple(round(float(v), 5) for v in q)}")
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
