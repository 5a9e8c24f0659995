"""The paper's own Door and Wipe, from its authors' simulation suite, on robosuite 1.5.

The paper's returns (Door 100, Wipe 300, Sec. V) are on the reward scale of its authors' public
robosuite fork of 2020 (StanfordVL/Lasersuite: ``environments/door_open.py``,
``environments/surface_wipe.py``, ``models/assets/objects/door_small.xml``,
``controllers/joint_tor.py``; facts in ``../shared/PAPER_SUITE.md``). These classes carry those task
definitions over to robosuite 1.5's models: each fact is cited where it is implemented, and where
robosuite 1.5's model differs (door geometry, the robot's mount, the wiping tool) the docstring says
how the fact was carried over.

- ``PaperDoor``: Door with the gripper on the handle, hinge damping 10 and frictionloss 10 (50 on the
  transfer task), the suite's reward, early terminations and task observation.
- ``PaperWipe``: Wipe with the suite's start pose, table, markers, reward, terminations and task
  observation. ``PaperCirclesWipe``: the same with the dirt on circles (the paper's Wipe transfer).

Both: the suite's reward is its sum of terms times ``reward_scale / 2.25`` with ``reward_scale = 2.25``,
i.e. times 1, so the classes return the sum itself. Episodes end early (``terminated_early``) on any
arm geom in contact (``_check_arm_contact``) or any arm joint within 0.1 rad of a limit
(``_check_q_limits``); Wipe also when every marker is wiped. The horizon is a time limit, which
``laser_lib.envs.TaskEnv`` reports as a truncation.

The robot state is robosuite 1.5's proprioception (the flat observation's leading slice); the task
part of the observation is one observable, ``task_state``, with the suite's contents.
"""

from __future__ import annotations

from collections import OrderedDict
from pathlib import Path

import numpy as np
from robosuite.environments.manipulation.door import Door
from robosuite.environments.manipulation.wipe import DEFAULT_WIPE_CONFIG, Wipe
from robosuite.models.objects import MujocoXMLObject
from robosuite.models.tasks import ManipulationTask
from robosuite.utils.observables import Observable, sensor

from laser_lib.sensors import sensor_slice
from laser_lib.tasks import place_markers_on_circles

# door_open.py / surface_wipe.py ``_check_q_limits``: a joint closer than this to a limit ends the episode.
Q_LIMIT_TOLERANCE = 0.1  # rad

# The suite's door (``door_small.xml``) itself, rewritten in robosuite 1.5's object layout
# (``assets/suite_door.xml``, ``SuiteDoorObject``), stands where the suite's stands relative to the robot:
# its root body at the suite's (0.85, 0.30, 1.45) m with the suite's robot base link at (0, 0, 0.913) m,
# i.e. (0.85, 0.30, 0.537) m from the base; robosuite 1.5's Door has its base at (-0.56, 0, 0.912) m.
# robosuite 1.5's own door differs (its lever 0.32 m from the hinge against the suite's bar at 0.48 m,
# 2.4 kg against 10.4 kg, a horizontal lever against a vertical bar), so the suite's door itself is used.
# Neither can be opened with the suite's +-1 Nm joint torques (``door_literal``); ``door``'s 10 Nm per unit
# action opens this one (``laser_lib.envs.DOOR_TORQUE_LIMIT``, tools/door_calibration.py).
DOOR_BODY_POS = (0.29, 0.30, 1.449)
DOOR_BODY_QUAT = (1.0, 0.0, 0.0, 0.0)
# The Door start pose (``tools/solve_start_poses.py``): the suite's start pose ``[-0.0107, -0.0560,
# 0.2239, -1.8200, -1.5491, 2.7222, 2.2877]`` moved by inverse kinematics until robosuite 1.5's grip site,
# keeping that pose's orientation, is on the handle site (robosuite 1.5's hand puts the grip site 3.5 cm
# further along the approach than the suite's did, into the bar).
DOOR_START_QPOS = (0.00823, -0.14971, 0.24358, -1.92624, -1.55156, 2.69165, 2.32389)
# Finger joint positions (m) at which the pads, closing from open, first touch the bar (same tool). The
# suite starts its fingers at (0.001, -0.001); robosuite 1.5's pads would sit inside the 18 mm bar there,
# and MuJoCo would expel the hand in the first step.
DOOR_START_FINGERS = (0.0105, -0.0105)
# The Wipe start pose, solved by the same tool: the end effector at the suite's (0.6, 0, 0.88) m
# (``surface_wipe.py`` solves it by inverse kinematics at construction), carried over as 0.6 m in front
# of the robot base and 0.88 m above the floor, i.e. 8 cm above the 0.8 m table top, tool face down, the
# redundant joint kept away from the limits (every joint >= 0.77 rad from them).
WIPE_START_QPOS = (0.17816, 0.99386, -0.14858, -1.81557, 0.3613, 2.78296, 0.54249)
# The suite's finger position actuators (``panda_gripper.xml``): kp 1e6 (robosuite 1.5: 1000) with the same
# +-20 N force range, so a closed command presses the bar with the full 20 N (robosuite 1.5's kp gives
# ~10 N at the bar's 10.5 mm a finger). Not carried over: the suite's finger joints have no armature and
# no frictionloss, robosuite 1.5's 1.0 each; without them the bar slips out of the pads under the scripted
# opener's pull at every torque scale (max hinge 0.20-0.36 rad at 10 Nm; with them 1.04 rad, held:
# results/measurements/door_calibration.md), so robosuite 1.5's finger joints stay.
SUITE_FINGER_KP = 1e6


def suite_gripper_action(action: np.ndarray) -> np.ndarray:
    """The suite's ``PandaGripper.format_action``: (1,) action in [-1, 1] -> (2,) finger commands in
    [-1, 1] (-1 open, 1 closed), applied directly at every step. robosuite 1.5's moves a remembered
    command by 0.2 a step toward the action's sign from half open at construction, so a closed grasp
    at reset opens in the first steps whatever the policy does."""
    return np.array([-1.0, 1.0]) * action[0]


class SuiteDoorObject(MujocoXMLObject):
    """The suite's door (``door_small.xml``: 0.5 m panel of 10.4 kg, vertical handle bar 0.48 m from the
    hinge) as a robosuite 1.5 object with the names robosuite's ``Door`` env looks up."""

    def __init__(self, name: str = "Door"):
        xml = Path(__file__).with_name("assets") / "suite_door.xml"
        super().__init__(str(xml), name=name, joints=None, obj_type="all", duplicate_collision_geoms=True)
        self.door_body = self.naming_prefix + "door"
        self.frame_body = self.naming_prefix + "frame"
        self.latch_body = self.naming_prefix + "latch"
        self.hinge_joint = self.naming_prefix + "hinge"

    @property
    def important_sites(self) -> dict[str, str]:
        return {**super().important_sites, "handle": self.naming_prefix + "handle"}


class _SuiteChecks:
    """The suite's contact and joint-limit checks, from MuJoCo ids cached at each reset."""

    def _cache_suite_ids(self) -> None:
        model, robot = self.sim.model, self.robots[0]
        self._arm_geoms = np.zeros(model.ngeom, dtype=bool)
        self._arm_geoms[[model.geom_name2id(g) for g in robot.robot_model.contact_geoms]] = True
        self._gripper_geoms = np.zeros(model.ngeom, dtype=bool)
        gripper = robot.gripper["right"]
        self._gripper_geoms[[model.geom_name2id(g) for g in gripper.contact_geoms]] = True
        self._q_index = np.asarray(robot._ref_joint_pos_indexes)
        joint_ids = [model.joint_name2id(j) for j in robot.robot_model.joints]
        self._q_range = np.array(model.jnt_range[joint_ids])
        sensors = gripper.important_sensors
        self._force_slice = sensor_slice(model, sensors["force_ee"])
        self._torque_slice = sensor_slice(model, sensors["torque_ee"])
        self._grip_site = model.site_name2id(gripper.important_sites["grip_site"])

    def _contacts_with(self, mask: np.ndarray) -> bool:
        contacts = self.sim.data.contact[: self.sim.data.ncon]
        return bool(np.any(mask[contacts.geom1]) or np.any(mask[contacts.geom2]))

    def _check_arm_contact(self) -> bool:
        """True if any arm geom (robosuite's robot-model contact geoms, not the gripper) touches anything."""
        return self._contacts_with(self._arm_geoms)

    def _check_gripper_contact(self) -> bool:
        """True if any of the gripper's contact geoms touches anything (door_open.py)."""
        return self._contacts_with(self._gripper_geoms)

    def _check_q_limits(self) -> bool:
        """True if any arm joint is within ``Q_LIMIT_TOLERANCE`` of its range (suite's strict test)."""
        q = self.sim.data.qpos[self._q_index]
        lo, hi = self._q_range[:, 0], self._q_range[:, 1]
        return not bool(np.all((q > lo + Q_LIMIT_TOLERANCE) & (q < hi - Q_LIMIT_TOLERANCE)))

    def _sensor(self, where: slice) -> np.ndarray:
        return np.array(self.sim.data.sensordata[where])

    def _post_action(self, action):
        """robosuite's post-action with the suite's early terminations: ``terminated_early`` is set
        here for ``TaskEnv`` (a termination), the horizon stays a time limit."""
        reward = self.reward(action)
        # Wipe's early_terminations (task config) can turn them off, for latent traversals only.
        self.terminated_early = self._check_terminated() if getattr(self, "early_terminations", True) else False
        self.done = self.terminated_early or ((self.timestep >= self.horizon) and not self.ignore_done)
        return reward, self.done, {}

    def _setup_observables(self):
        """The robot's proprioceptive observables (minus Wipe's contact flag) and ``task_state``
        (the task's ``_task_state()``), sampled at the control frequency as robosuite's are."""
        @sensor(modality="object")
        def task_state(obs_cache):
            return self._task_state()

        pf = self.robots[0].robot_model.naming_prefix
        observables = super()._setup_observables()
        out = OrderedDict((k, o) for k, o in observables.items() if k.startswith(pf) and k != pf + "contact")
        out["task_state"] = Observable(name="task_state", sensor=task_state, sampling_rate=self.control_freq)
        return out

    def reward(self, action=None) -> float:
        """The suite's reward: the sum of ``_reward_terms()`` (times reward_scale / 2.25 = 1)."""
        return float(sum(self._reward_terms().values()))


class PaperDoor(_SuiteChecks, Door):
    """The suite's ``DoorOpen`` (``door_open.py``) with the suite's door, on robosuite 1.5.

    Carried over:
    - the suite's door (``door_small.xml``, as ``SuiteDoorObject``) in place of robosuite 1.5's, where
      the suite's stands relative to the robot, the same at every reset (``DOOR_BODY_POS``,
      ``DOOR_BODY_QUAT``; robosuite 1.5 samples its placement at each reset);
    - hinge ``damping`` and ``frictionloss`` 10 (``door_small.xml``; robosuite 1.5: 0.1 and 0) and range
      0-3.14 rad (robosuite 1.5: 0-0.4, which the hinge goal of 1.04 rad would lie outside); the latch
      is off (the suite's door has no latch joint);
    - the start: the arm at ``DOOR_START_QPOS`` (the suite's pose with the grip site moved onto the
      handle site), fingers closed on the bar (``DOOR_START_FINGERS``; the suite's (0.001, -0.001)
      would put them inside it), hinge 0. The suite's ``_reset_internal`` overwrites the robot's noisy
      initial pose with this exact pose, so its Door starts without noise although its constructor takes
      ``initialization_noise=0.02``; ``laser_lib.envs`` defaults to no noise for this reason and takes
      noise as an override;
    - the reward (``reward()``) and observation (``_task_state``) below; robosuite's own Door reward,
      success and observables are not used. Success is the hinge within 0.05 rad of the goal and still.

    - the suite's gripper with ``suite_gripper`` (the calibrated tasks): the finger command is the action
      itself (``suite_gripper_action``) and the fingers' kp is the suite's 1e6 (``SUITE_FINGER_KP``);
      robosuite 1.5's finger joints (armature and frictionloss 1) are kept, see ``SUITE_FINGER_KP``.

    With the suite's +-1 Nm joint torques (``door_literal``) the door cannot be opened: the scripted
    opener moves the hinge 0.03 rad in an episode against its 10 Nm frictionloss; at 10 Nm per unit
    action it opens the door to the goal and holds it (results/measurements/door_calibration.md).
    """

    HINGE_GOAL = 1.04  # rad; door_open.py ``hinge_goal``
    # LeanStep: this task's reward and observables read no robot ``recent_*`` buffer (sensordata only).
    LEAN_BUFFERS_READ: tuple[str, ...] = ()

    def __init__(self, *args, hinge_damping: float = 10.0, hinge_frictionloss: float = 10.0,
                 suite_gripper: bool = True, **kwargs):
        if hinge_damping < 0 or hinge_frictionloss < 0:
            raise ValueError(f"hinge damping and frictionloss must be >= 0, got {hinge_damping}, {hinge_frictionloss}")
        self.hinge_damping, self.hinge_frictionloss = float(hinge_damping), float(hinge_frictionloss)
        self.suite_gripper = bool(suite_gripper)
        self.terminated_early = False
        super().__init__(*args, use_latch=False, **kwargs)

    def _load_model(self):
        """robosuite 1.5's Door scene with the suite's door (``SuiteDoorObject``) in place of its own."""
        super()._load_model()
        self.door = SuiteDoorObject(name="Door")
        self.placement_initializer.reset()  # its pose is replaced in _reset_internal in any case
        self.placement_initializer.add_objects(self.door)
        self.model = ManipulationTask(mujoco_arena=self.model.mujoco_arena,
                                      mujoco_robots=[robot.robot_model for robot in self.robots],
                                      mujoco_objects=self.door)

    def _load_robots(self):
        super()._load_robots()
        self.robots[0].init_qpos = np.array(DOOR_START_QPOS)  # robosuite adds its init noise to this
        if self.suite_gripper:  # an instance attribute: robosuite's and LeanStep's set_goal both call it
            self.robots[0].gripper["right"].format_action = suite_gripper_action

    def _apply_suite_gripper(self) -> None:
        """The suite's finger actuator gain on the compiled model (``SUITE_FINGER_KP``; MuJoCo's position
        actuator: force = kp * ctrl - kp * q, clipped to the force range)."""
        model = self.sim.model
        for name in self.robots[0].gripper["right"].actuators:
            act = model.actuator_name2id(name)
            model.actuator_gainprm[act, 0], model.actuator_biasprm[act, 1] = SUITE_FINGER_KP, -SUITE_FINGER_KP

    def _reset_internal(self):
        super()._reset_internal()  # robosuite samples a door placement: replaced by the suite's below
        if self.suite_gripper:
            self._apply_suite_gripper()
        model, data = self.sim.model, self.sim.data
        door_body = model.body_name2id(self.door.root_body)
        model.body_pos[door_body], model.body_quat[door_body] = DOOR_BODY_POS, DOOR_BODY_QUAT
        hinge = model.joint_name2id(self.door.hinge_joint)
        dof = int(model.jnt_dofadr[hinge])
        # Set on the compiled model at every reset, so they hold after hard and soft resets alike.
        model.dof_damping[dof], model.dof_frictionloss[dof] = self.hinge_damping, self.hinge_frictionloss
        model.jnt_range[hinge] = (0.0, 3.14)
        data.qpos[self.robots[0]._ref_gripper_joint_pos_indexes["right"]] = DOOR_START_FINGERS
        data.qpos[self.hinge_qpos_addr] = 0.0
        self._cache_suite_ids()
        self._hinge_qvel_addr = int(model.jnt_dofadr[hinge])
        self._handle_site = model.site_name2id(self.door.important_sites["handle"])
        self.terminated_early = False

    def _task_state(self) -> np.ndarray:
        """(6,): gripper-contact flag (0/1), hinge qpos (rad), hinge qvel (rad/s), grip-site position (m).

        door_open.py's ``task_state``, whose end-effector position is robosuite's eef position: the grip site.
        """
        data = self.sim.data
        return np.concatenate([[float(self._check_gripper_contact()), data.qpos[self.hinge_qpos_addr],
                                data.qvel[self._hinge_qvel_addr]], data.site_xpos[self._grip_site]])

    def hinge_state(self) -> tuple[float, float]:
        """(hinge qpos in rad, hinge qvel in rad/s)."""
        return float(self.sim.data.qpos[self.hinge_qpos_addr]), float(self.sim.data.qvel[self._hinge_qvel_addr])

    def _reward_terms(self) -> dict[str, float]:
        """The suite's Door reward terms at the current state.

        - arm contact or a joint limit: -1 and nothing else;
        - handle: +1 when the grip site is within 1 cm of the handle site horizontally and 2 cm
          vertically, else ``0.5 * (1 - tanh(3 d))`` with ``d`` the horizontal distance (m);
        - torque: ``-0.5 * |tau|`` when the end-effector torque sensor reads above 10 Nm. The suite's
          force term (``-0.05 * |f|`` above 100 N) reads ``self.ee_force``, which its Door zeroes at
          reset and never updates, so it never fires: it is left out;
        - hinge: +10 when within 0.05 rad of the goal (1.04 rad) and ``|qvel| < 0.1`` rad/s, else
          ``15 * (1.04 - |1.04 - qpos|) - qvel`` (signed qvel, as the suite writes it);
        - the suite's energy and acceleration penalties have weight 0.
        """
        if self._check_arm_contact() or self._check_q_limits():
            return {"collision": -1.0}
        data = self.sim.data
        grip, handle = data.site_xpos[self._grip_site], data.site_xpos[self._handle_site]
        d = float(np.linalg.norm(grip[:2] - handle[:2]))
        on_handle = d < 0.01 and abs(grip[2] - handle[2]) < 0.02
        torque = float(np.linalg.norm(self._sensor(self._torque_slice)))
        qpos, qvel = self.hinge_state()
        hinge_diff = abs(self.HINGE_GOAL - qpos)
        opened = hinge_diff < 0.05 and abs(qvel) < 0.1
        return {
            "handle": 1.0 if on_handle else 0.5 * (1.0 - np.tanh(3.0 * d)),
            "torque": -0.5 * torque if torque > 10.0 else 0.0,
            "hinge": 10.0 if opened else 15.0 * (self.HINGE_GOAL - hinge_diff) - qvel,
        }

    def _check_terminated(self) -> bool:
        """door_open.py ``done``: a joint limit or arm contact."""
        return self._check_q_limits() or self._check_arm_contact()

    def _check_success(self) -> bool:
        qpos, qvel = self.hinge_state()
        return abs(self.HINGE_GOAL - qpos) < 0.05 and abs(qvel) < 0.1


# The suite's Wipe geometry and constants (surface_wipe.py, wipe_force_table_arena.py), as robosuite 1.5
# Wipe's task config. The table is the suite's 0.8 x 0.8 m, its top 0.8 m above the floor and its centre
# 0.36 + 0.4 = 0.76 m in front of the robot base (robosuite 1.5 puts the Panda base at x = -0.16 - 0.8 / 2
# for this table, so the centre is at x = 0.20); markers have the suite's 0.01 m radius (robosuite's
# ``line_width`` is their diameter) and robosuite 1.5's random walk over 0.6 of the table.
PAPER_WIPE_CONFIG = dict(
    DEFAULT_WIPE_CONFIG,
    table_full_size=(0.8, 0.8, 0.05), table_offset=(0.20, 0.0, 0.8), line_width=0.02, num_markers=10,
    arm_limit_collision_penalty=-10.0, unit_wiped_reward=10.0, wipe_contact_reward=0.01, ee_accel_penalty=0,
    excess_force_penalty_mul=0.01, distance_multiplier=0.1, distance_th_multiplier=0.1,
    pressure_threshold=5.0, pressure_threshold_max=30.0, early_terminations=True,
)


class PaperWipe(_SuiteChecks, Wipe):
    """The suite's ``SurfaceWipe`` (``surface_wipe.py``) on robosuite 1.5's Wipe and wiping tool.

    Carried over: the table (``PAPER_WIPE_CONFIG``), the start pose ``WIPE_START_QPOS`` plus robosuite's
    N(0, 0.02) rad noise per joint (the suite adds the same noise), 10 markers on robosuite 1.5's random
    walk (which draws them as the suite does), the reward (``reward()``), the early terminations and the
    task observation. The wiping tool is robosuite 1.5's: its four corner geoms define the plane and
    rectangle of the wiped test exactly as the suite's tool corners do.
    """

    LEAN_BUFFERS_READ: tuple[str, ...] = ()  # the reward reads the force sensor itself, no robot buffer

    def __init__(self, *args, task_config: dict | None = None, **kwargs):
        config = dict(PAPER_WIPE_CONFIG, **(task_config or {}))
        self.terminated_early = False
        super().__init__(*args, task_config=config, **kwargs)

    def _load_robots(self):
        super()._load_robots()
        self.robots[0].init_qpos = np.array(WIPE_START_QPOS)  # robosuite adds its init noise to this

    def _reset_internal(self):
        super()._reset_internal()
        model = self.sim.model
        self._cache_suite_ids()
        self._hand_body = model.body_name2id(self.robots[0].robot_model.naming_prefix + "right_hand")
        self._marker_bodies = np.array([model.body_name2id(m.root_body) for m in self.model.mujoco_arena.markers])
        self._wiped = np.zeros(len(self._marker_bodies), dtype=bool)
        self.terminated_early = False

    def _task_state(self) -> np.ndarray:
        """(4 * num_markers + 3,): each marker's position (m) and wiped flag, then the eef (grip-site)
        position (m); surface_wipe.py's ``task_state``."""
        data = self.sim.data
        markers = np.column_stack([data.body_xpos[self._marker_bodies], self._wiped.astype(float)])
        return np.concatenate([markers.ravel(), data.site_xpos[self._grip_site]])

    def _reward_terms(self) -> dict[str, float]:
        """The suite's Wipe reward terms at the current state (wiping markers as a side effect).

        - arm contact or a joint limit: -10 and nothing else (robosuite's ``collisions`` counts it);
        - +10 per marker newly wiped (checked only while MuJoCo has any contact): its centre above the
          tool's corner plane by less than 2 cm and its projection inside the corners' rectangle
          (robosuite 1.5's ``_get_active_markers`` is the same test);
        - ``0.1 * (1 - tanh(0.1 * m))``, ``m`` the mean distance (m) from the hand body to the markers not
          yet wiped (0 when all are wiped, as in the suite);
        - +0.001 with any contact;
        - ``f`` the norm of the raw end-effector force sensor (N): ``-0.01 f`` above 30 N (counted in
          ``f_excess``); else above 5 N with more than one contact ``0.01 + 0.01 f``, and +0.1 more with
          more than 50 contacts;
        - all markers wiped: ``50 * (0.01 + 0.5) = 25.5``.
        """
        if self._check_arm_contact() or self._check_q_limits():
            self.collisions += 1
            return {"collision": self.arm_limit_collision_penalty}
        data = self.sim.data
        ncon = data.ncon
        terms = {"wiped": 0.0}
        if ncon != 0:
            for marker in self._get_active_markers(self.robots[0].gripper["right"].important_geoms["corners"]):
                i = self.model.mujoco_arena.markers.index(marker)
                if not self._wiped[i]:
                    self._wiped[i] = True
                    self.wiped_markers.append(marker)
                    self.sim.model.geom_rgba[self.sim.model.geom_name2id(marker.visual_geoms[0])][3] = 0
                    terms["wiped"] += self.unit_wiped_reward
        remaining = self._marker_bodies[~self._wiped]
        hand = data.body_xpos[self._hand_body]
        m = float(np.mean(np.linalg.norm(data.body_xpos[remaining] - hand, axis=1))) if len(remaining) else 0.0
        terms["distance"] = self.distance_multiplier * (1.0 - np.tanh(self.distance_th_multiplier * m))
        terms["contact"] = 0.001 if ncon != 0 else 0.0
        force = float(np.linalg.norm(self._sensor(self._force_slice)))
        terms["force"] = 0.0
        if force > self.pressure_threshold_max:
            terms["force"] = -self.excess_force_penalty_mul * force
            self.f_excess += 1
        elif force > self.pressure_threshold and ncon > 1:
            terms["force"] = self.wipe_contact_reward + 0.01 * force + (10 * self.wipe_contact_reward if ncon > 50 else 0.0)
        terms["complete"] = 50 * (self.wipe_contact_reward + 0.5) if self._wiped.all() else 0.0
        return terms

    def _check_terminated(self) -> bool:
        """surface_wipe.py ``done``: arm contact, every marker wiped, or a joint limit."""
        return self._check_arm_contact() or bool(self._wiped.all()) or self._check_q_limits()

    def _check_success(self) -> bool:
        return bool(self._wiped.all())


class PaperCirclesWipe(PaperWipe):
    """``PaperWipe`` with the markers evenly spaced on ``n_circles`` random circles of radius drawn from
    ``radius_range`` (m): the paper's Wipe transfer (Sec. V-B), which the suite does not define."""

    def __init__(self, *args, n_circles: int = 1, radius_range: tuple[float, float] = (0.04, 0.08), **kwargs):
        self.n_circles = int(n_circles)
        self.radius_range = (float(radius_range[0]), float(radius_range[1]))
        super().__init__(*args, **kwargs)

    def _reset_internal(self):
        super()._reset_internal()  # places robosuite's random walk; replaced below
        if not self.deterministic_reset:
            self.circle_params = place_markers_on_circles(self, self.n_circles, self.radius_range)
