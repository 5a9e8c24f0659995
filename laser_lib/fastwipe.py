"""robosuite Wipe's per-step reward, end of episode and observation, from cached MuJoCo ids.

After its physics, a lean Wipe step (``fastsim.LeanStep``) spent about half of its Python in
robosuite's ``Wipe._post_action`` and observables: every step they look up each marker, tool
corner and contact geom by name, walk the markers one by one in Python, compute the joint-limit
and arm-contact checks twice (reward, then termination) and the dirt centroid twice (reward, then
observation), and sample 15 observables of which the flat observation reads 10.

``WipeTerms`` computes the same quantities with the same formulas from ids cached once per reset,
over all markers at once: the reward of robosuite's ``Wipe.reward`` term by term (collision and
joint-limit penalty, newly wiped markers, distance to the dirt centroid, table contact, force
penalty and pressure, task completion, reward scaling), the episode end of ``Wipe._post_action``
and ``_check_terminated``, the markers' wiped state (robosuite's ``wiped_markers`` list and the
wiped markers' transparency) and the counters ``collisions`` and ``f_excess``. Its observation
holds the observables the flat observation reads (``envs.ROBOT_STATE_KEYS[("Wipe", "robosuite")]``, the contact
flag and ``object-state``), sampled at the substep where robosuite samples them. ``supports``
lists what it covers; any other Wipe configuration keeps robosuite's code. ``tests/test_fast.py``
compares observations, rewards and ends with robosuite's over full episodes (random actions, the
tool pressing on the table, the table wiped clean) and its helpers with robosuite's on random
arm poses.

Values can differ from robosuite's in the last bits only: a marker's distance to the tool's plane
is one matrix-vector product over all markers instead of a 3-element ``np.dot`` per marker. The
reward and observation do not feed back into the physics.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from laser_lib.sensors import sensor_slice

# Every observable robosuite's Wipe enables with a Panda and its wiping gripper (robot prefix
# removed), in robosuite's order; the last four make up "object-state".
WIPE_OBSERVABLES = ("joint_pos", "joint_pos_cos", "joint_pos_sin", "joint_vel", "joint_acc", "eef_pos",
                    "eef_quat", "eef_quat_site", "gripper_qpos", "gripper_qvel", "contact",
                    "proportion_wiped", "wipe_radius", "wipe_centroid", "gripper_to_wipe_centroid")


def _norm(x: np.ndarray) -> float:
    """``np.linalg.norm`` of a 1-D float vector, which is ``sqrt(x.dot(x))``, without its dispatch."""
    return math.sqrt(x.dot(x))


def supports(env: Any) -> bool:
    """True for a single-arm robosuite Wipe (or subclass) with robosuite's default observables,
    condensed object observations, no observation noise or filters, no acceleration penalty and
    no printing: the configuration whose terms ``WipeTerms`` reproduces."""
    from robosuite.environments.manipulation.wipe import Wipe
    from robosuite.utils.observables import NO_CORRUPTION, NO_FILTER

    if not isinstance(env, Wipe) or len(env.robots) != 1 or len(env.robots[0].arms) != 1:
        return False
    if not (env.use_object_obs and env.use_condensed_obj_obs and env.use_robot_obs and env.use_contact_obs):
        return False
    if env.ee_accel_penalty != 0 or env.print_results:
        return False
    pf = env.robots[0].robot_model.naming_prefix
    enabled = [o for o in env._observables.values() if o._enabled]
    names = [o.name[len(pf):] if o.name.startswith(pf) else o.name for o in enabled]
    plain = all(o._corrupter is NO_CORRUPTION and o._filter is NO_FILTER and o._active for o in enabled)
    return names == list(WIPE_OBSERVABLES) and plain


class WipeTerms:
    """Wipe's reward, episode end and observation for one robosuite Wipe env; build after each reset.

    Args:
        env: a robosuite Wipe env for which ``supports(env)`` holds.
    """

    def __init__(self, env: Any):
        self.env, self.robot = env, env.robots[0]
        self.arm = self.robot.arms[0]
        model, self.data = env.sim.model, env.sim.data._data
        self.prefix = self.robot.robot_model.naming_prefix
        markers = env.model.mujoco_arena.markers
        self.markers = list(markers)
        self.marker_bodies = np.array([model.body_name2id(m.root_body) for m in markers], dtype=int)
        self.marker_geoms = np.array([model.geom_name2id(m.visual_geoms[0]) for m in markers], dtype=int)
        gripper = self.robot.gripper[self.arm]
        self.corners = np.array([model.geom_name2id(g) for g in gripper.important_geoms["corners"]], dtype=int)
        self.arm_geoms = np.array([model.geom_name2id(g) for g in self.robot.robot_model.contact_geoms], dtype=int)
        self.qpos_index = np.array(self.robot._ref_joint_pos_indexes, dtype=int)
        self.qvel_index = np.array(self.robot._ref_joint_vel_indexes, dtype=int)
        self.joint_range = np.array(model.jnt_range[self.robot._ref_joint_indexes])
        self.limited = self.joint_range[:, 0] != self.joint_range[:, 1]  # robosuite skips unlimited joints
        self.eef_site = self.robot.eef_site_id[self.arm]
        self.eef_body = model.body_name2id(self.robot.robot_model.eef_name[self.arm])
        self.force_adr = sensor_slice(model, gripper.important_sensors["force_ee"])
        self.torque_adr = sensor_slice(model, gripper.important_sensors["torque_ee"])
        self.geom_rgba = model.geom_rgba
        self.obs: dict[str, Any] = {}
        self._wiped = np.array([any(m is w for w in env.wiped_markers) for m in markers], dtype=bool)

    # ------------------------------------------------------------------ robosuite's helpers

    def ee_force(self) -> np.ndarray:
        """(3,) N: the wrist force sensor, as ``robot.ee_force[arm]``."""
        return np.array(self.data.sensordata[self.force_adr])

    def gripper_contact(self) -> bool:
        """``Wipe._has_gripper_contact``: wrist force minus its bias above ``contact_threshold``."""
        env = self.env
        return bool(_norm(self.ee_force() - env.ee_force_bias[self.arm]) > env.contact_threshold)

    def arm_contact(self) -> bool:
        """``check_contact(robot_model)``: any contact with one of the arm's contact geoms."""
        ncon = self.data.ncon
        if ncon == 0:
            return False
        geoms = self.data.contact.geom[:ncon]
        return bool(np.isin(geoms, self.arm_geoms).any())

    def q_limits(self) -> bool:
        """``robot.check_q_limits()``: a limited joint within 0.1 rad of its range's ends."""
        q = self.data.qpos[self.qpos_index]
        low, high = self.joint_range[:, 0], self.joint_range[:, 1]
        inside = (low + 0.1 < q) & (q < high - 0.1)
        return bool((self.limited & ~inside).any())

    def wipe_information(self) -> tuple[float, np.ndarray, np.ndarray]:
        """``Wipe._get_wipe_information``: (radius of the remaining dirt around its centroid (m),
        centroid (3,) m, centroid minus end-effector position (3,) m); zeros when all are wiped."""
        remaining = self.data.xpos[self.marker_bodies[~self._wiped]]
        if len(remaining) == 0:
            return 0, np.zeros(3), np.zeros(3)
        centroid = np.add.reduce(remaining, axis=0)  # along axis 0: robosuite's running sum, in marker order
        centroid /= len(remaining)
        to_centroid = centroid - self.data.site_xpos[self.eef_site]
        radius = np.max(np.linalg.norm(remaining - centroid, axis=1))
        return radius, centroid, to_centroid

    def active_markers(self) -> np.ndarray:
        """``Wipe._get_active_markers``: (n_markers,) bool, markers whose centre lies less than 2 cm
        above the tool's bottom plane and inside its four corners; none without contacts."""
        if self.data.ncon == 0:
            return np.zeros(len(self.markers), dtype=bool)
        c1, c2, c3, c4 = (np.array(p) for p in self.data.geom_xpos[self.corners])
        v1 = c1 - c2
        v1 /= _norm(v1)
        v2 = c4 - c2
        v2 /= _norm(v2)
        corners = [np.array([np.dot(c - c2, v1), np.dot(c - c2, v2)]) for c in (c1, c2, c4, c3)]
        n = np.cross(v1, v2)
        n /= _norm(n)
        marker_pos = self.data.xpos[self.marker_bodies]
        dist = (marker_pos - c2) @ n  # signed distance of each marker's centre above the tool's plane
        projected = marker_pos - dist[:, None] * n - c2  # its projection onto the plane, from corner 2
        p = np.stack([projected @ v1, projected @ v2], axis=1)
        inside = np.ones(len(p), dtype=bool)
        for a, b in zip(corners, corners[1:] + corners[:1]):  # robosuite's isLeft(a, b, p) < 0 on each edge
            inside &= (b[0] - a[0]) * (p[:, 1] - a[1]) - (p[:, 0] - a[0]) * (b[1] - a[1]) < 0
        return (dist > 0.0) & (dist < 0.02) & inside

    # ------------------------------------------------------------------ the step's terms

    def sample(self) -> None:
        """Sample the observables the flat observation reads, as robosuite's sensors do."""
        data, pf = self.data, self.prefix
        joint_pos = data.qpos[self.qpos_index]
        eef_pos = np.array(data.site_xpos[self.eef_site])
        radius, centroid, _ = self.wipe_information()
        quat = data.xquat[self.eef_body]
        self.obs = {
            f"{pf}joint_pos_cos": np.cos(joint_pos), f"{pf}joint_pos_sin": np.sin(joint_pos),
            f"{pf}joint_vel": data.qvel[self.qvel_index], f"{pf}eef_pos": eef_pos,
            f"{pf}eef_quat": quat[[1, 2, 3, 0]],  # robosuite's convert_quat(wxyz -> xyzw)
            f"{pf}contact": np.array(self.gripper_contact()),
            "object-state": np.concatenate([[len(self.env.wiped_markers) / self.env.num_markers, radius],
                                            centroid, centroid - eef_pos]),
        }

    def observations(self) -> dict[str, np.ndarray]:
        """The last sample: the robot's joint sin/cos and velocities, end-effector position and
        quaternion, the contact flag, and ``object-state`` (proportion wiped, dirt radius (m),
        centroid (3,) m, centroid minus end-effector position (3,) m)."""
        return dict(self.obs)

    def post_action(self) -> tuple[float, bool, dict]:
        """robosuite's ``Wipe._post_action``: (reward, done, info), with its side effects."""
        env, arm = self.env, self.arm
        contact, limits = self.arm_contact(), self.q_limits()
        reward = self._reward(contact, limits)
        env.done = (env.timestep >= env.horizon) and not env.ignore_done
        done, info = env.done, {}
        if _norm(env.ee_force_bias[arm]) == 0:  # bias: the wrist wrench at an episode's first step
            env.ee_force_bias = {arm: self.ee_force()}
            env.ee_torque_bias = {arm: np.array(self.data.sensordata[self.torque_adr])}
        if env.get_info:
            n = len(env.wiped_markers)
            info = {"add_vals": ["nwipedmarkers", "colls", "percent_viapoints_", "f_excess"], "nwipedmarkers": n,
                    "colls": env.collisions, "percent_viapoints_": n / env.num_markers, "f_excess": env.f_excess}
        if env.early_terminations:  # Wipe._check_terminated: arm contact, success or a joint limit
            done = done or contact or env._check_success() or limits
        return reward, done, info

    def _reward(self, contact: bool, limits: bool) -> float:
        """``Wipe.reward`` with this step's arm-contact and joint-limit checks."""
        env, shaping = self.env, self.env.reward_shaping
        reward = 0
        total_force_ee = _norm(np.array(self.robot.recent_ee_forcetorques[self.arm].current[:3]))
        if contact or limits:  # robosuite: no other term while the arm collides or is at a limit
            if shaping:
                reward = env.arm_limit_collision_penalty
            env.collisions += 1
        else:
            for i in np.flatnonzero(self.active_markers() & ~self._wiped):  # newly wiped, in marker order
                self.geom_rgba[self.marker_geoms[i], 3] = 0  # robosuite makes a wiped marker transparent
                env.wiped_markers.append(self.markers[i])
                self._wiped[i] = True
                if shaping:
                    reward += env.unit_wiped_reward
            if shaping:
                reward = self._shaping_terms(reward, total_force_ee)
            if len(env.wiped_markers) == env.num_markers:
                reward += env.task_complete_reward
        if env.reward_scale:
            reward *= env.reward_scale * env.reward_normalization_factor
        return reward

    def _shaping_terms(self, reward: float, total_force_ee: float) -> float:
        """Wipe's dense terms: distance to the dirt, table contact, force penalty or pressure."""
        env, ncon = self.env, self.data.ncon
        if len(env.wiped_markers) < env.num_markers:
            _, _, to_centroid = self.wipe_information()
            reward += env.distance_multiplier * (1 - np.tanh(env.distance_th_multiplier * _norm(to_centroid)))
        if ncon != 0 and self.gripper_contact():
            reward += env.wipe_contact_reward
        if total_force_ee > env.pressure_threshold_max:
            reward -= env.excess_force_penalty_mul * total_force_ee
            env.f_excess += 1
        elif total_force_ee > env.pressure_threshold and ncon > 1:
            reward += env.wipe_contact_reward + 0.01 * total_force_ee
            if ncon > 50:
                reward += 10.0 * env.wipe_contact_reward
        return reward
