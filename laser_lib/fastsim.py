"""robosuite's control step with the same semantics and less Python per MuJoCo substep.

robosuite's ``MujocoEnv.step`` runs, for each of its ``control_timestep / model_timestep`` MuJoCo
substeps (20 on Door at 25 Hz), ``mj_step1``, the robot's full controller stack, ``mj_step2`` and
an update of every observable. Profiled on Door with joint torques (REFERENCE.md), 64% of a step
is ``robot.control``: every substep it recomputes site Jacobians, end-effector velocities and the
mass matrix, which torque control never reads, and rebuilds the action limits three times; the
physics is 16%.

``LeanStep`` keeps robosuite as the simulator and its models, controllers, rewards and
observables as the semantics:

- the first substep of a control step (the policy step) sets goals and commands with robosuite's
  own functions (action scaling and clipping, ``set_goal``, ``run_controller``, the gripper's
  ``format_action``) in robosuite's order, but skips the bookkeeping the task never reads: the
  end-effector reference data (site Jacobians and velocities; torque control also skips the mass
  matrix) and the robot's ``recent_*`` buffers, except those the task's reward reads
  (``_buffers_read``: none on Door, ``recent_ee_forcetorques`` on Wipe, whose ``recent_ee_acc``
  term is multiplied by ``ee_accel_penalty = 0``). A task it does not know, or Wipe with a
  non-zero acceleration penalty, gets robosuite's own ``_pre_action`` unchanged;
- every later substep computes exactly the command robosuite's controller would, with the same
  floating-point operations in the same order, from only the quantities that command depends on:
  joint torque = goal + gravity compensation (``qfrc_bias``); joint position = mass matrix times
  the PD torque, plus gravity compensation; the gripper's command does not change within a control
  step, so its actuator value from the policy substep is left in place;
- observables are updated only at the substeps where robosuite's own sampling clock samples or
  rolls over (2 of 20 on Door), by robosuite's own ``_update_observables``; between those, only
  the clock advances, with the same float additions robosuite makes;
- rewards, terminations and the returned observations are robosuite's ``_post_action`` and
  ``_get_observations``, unchanged, except on Wipe: there ``fastwipe.WipeTerms`` computes Wipe's
  reward, episode end and the observables the flat observation reads with the same formulas from
  ids cached at each reset (robosuite's own code looks every marker and geom up by name, walks
  the markers in Python, and samples 15 observables where the flat observation reads 10).

Any controller it does not know (OSC_POSE, interpolators, variable impedance), observables with
delays, or an env without ``lite_physics`` fall back to robosuite's per-substep code for that part,
so the result equals robosuite's in every case; ``tests/test_fast.py`` checks observations, rewards
and ends against the stock step to 1e-6 over two full episodes of every task, over an episode
of Wipe's tool pressing on the table (contact, force and pressure terms) and over one that wipes
the table clean (wiped markers, completion, success). After a lean step the
robot's unread buffers and the controllers' end-effector reference data are stale, and on Wipe
so are robosuite's observables (``env._get_observations()``); nothing in these tasks, their
wrappers or this project reads them.
"""

from __future__ import annotations

from typing import Any

import mujoco
import numpy as np

from laser_lib import fastwipe
from laser_lib.sensors import sensor_slice


def _index(indexes: Any) -> slice | np.ndarray:
    """A slice when ``indexes`` are contiguous (a view: same values, no fancy-indexing copy)."""
    arr = np.asarray(indexes, dtype=int).ravel()
    if len(arr) and np.array_equal(arr, np.arange(arr[0], arr[0] + len(arr))):
        return slice(int(arr[0]), int(arr[0]) + len(arr))
    return arr


class _TorqueCommand:
    """robosuite ``JointTorqueController.run_controller`` without its unused ``update()``."""

    def __init__(self, controller: Any, model: Any, data: Any):  # model: the signature of _PositionCommand
        self.controller, self.data = controller, data
        self.qvel_index = _index(controller.qvel_index)

    def start(self) -> None:
        """At the policy substep: the goal robosuite's run_controller copies as ``current_torque``."""
        self.goal = np.array(self.controller.goal_torque)

    def __call__(self) -> np.ndarray:
        return self.goal + self.data.qfrc_bias[self.qvel_index]


class _PositionCommand:
    """robosuite ``JointPositionController.run_controller`` (fixed impedance) without Jacobians."""

    def __init__(self, controller: Any, model: Any, data: Any):
        self.controller, self.model, self.data = controller, model, data
        self.qpos_index, self.qvel_index = _index(controller.qpos_index), _index(controller.qvel_index)
        rows = np.asarray(controller.qvel_index)
        self.block, self.full = np.ix_(rows, rows), np.zeros((model.nv, model.nv))  # reused every substep
        self.kp, self.kd = np.array(controller.kp), controller.kd  # fixed impedance: set at each reset

    def start(self) -> None:
        """At the policy substep: the goal ``set_goal`` has just set."""
        self.goal = np.array(self.controller.goal_qpos)

    def __call__(self) -> np.ndarray:
        data = self.data
        joint_pos = np.array(data.qpos[self.qpos_index])
        joint_vel = np.array(data.qvel[self.qvel_index])
        mass_matrix = _mass_matrix(self.model, data, self.block, self.full)
        desired_torque = np.multiply(np.array(self.goal - joint_pos), self.kp) + np.multiply(-joint_vel, self.kd)
        return np.dot(mass_matrix, desired_torque) + data.qfrc_bias[self.qvel_index]


def _mass_matrix(model: Any, data: Any, block: tuple, full: np.ndarray | None = None) -> np.ndarray:
    """The joints' mass matrix as robosuite's ``Controller.update`` builds it: ``mj_fullM``, then a
    contiguous copy of the joints' rows and columns (``block = np.ix_(qvel_index, qvel_index)``);
    ``np.dot`` on a strided view could sum in another order. ``full``: an (nv, nv) buffer to reuse
    (``mj_fullM`` overwrites all of it)."""
    if full is None:
        full = np.ndarray(shape=(model.nv, model.nv), dtype=np.float64, order="C")
    mujoco.mj_fullM(model, full, data.qM)
    return full[block]


def _is_plain(controller: Any) -> bool:
    return getattr(controller, "interpolator", None) is None


class LeanStep:
    """``step(action)`` equal to robosuite's ``env.step(action)`` for one single-robot env.

    Call ``bind()`` after every ``env.reset()``: robosuite rebuilds its controllers at every reset
    and its MuJoCo model and data at a hard reset.
    """

    def __init__(self, env: Any):
        if len(env.robots) != 1:
            raise ValueError("LeanStep supports single-robot envs")
        self.env = env
        self.n_substeps = int(env.control_timestep / env.model_timestep)
        self.bind()

    # ------------------------------------------------------------------ setup after each reset

    def bind(self) -> None:
        """Read the robot's (new) controllers and observables; decide what can be lean."""
        env, robot = self.env, self.env.robots[0]
        self.model, self.data = env.sim.model._model, env.sim.data._data  # new after a hard reset
        self.observables = [o for o in env._observables.values() if o._enabled]
        clocks = {(o._sampling_timestep, o._delayer is _no_delay()) for o in self.observables}
        self.lean_observables = env.lite_physics and len(clocks) == 1 and next(iter(clocks))[1]
        self.parts = []  # (actuator indexes, ctrl low, ctrl high, controller, kind, part name)
        self.lean_control = env.lite_physics
        ctrlrange = env.sim.model.actuator_ctrlrange
        composite = robot.composite_controller
        for name, controller in composite.part_controllers.items():
            if not robot._enabled_parts.get(name, False):
                continue
            idx = _index(robot._ref_actuators_indexes_dict[name])
            kind = self._kind(controller)
            if kind is None:
                self.lean_control = False
            self.parts.append((idx, ctrlrange[idx, 0], ctrlrange[idx, 1], controller, kind, name))
        # The policy substep without robosuite's bookkeeping (end-effector Jacobians and velocities,
        # the robot's recent_* buffers): only with joint controllers, every part enabled, and a task
        # whose reward and observables read at most the buffers _buffers_read(env) names.
        self.buffers_read = _buffers_read(env)
        self.lean_policy = (self.lean_control and type(composite).__name__ == "CompositeController"
                            and len(self.parts) == len(composite.part_controllers)
                            and self.buffers_read is not None)
        self.splits = [composite._action_split_indexes[p[5]] for p in self.parts]
        # Later substeps: (actuator indexes, ctrl low, high, command) for each part whose command
        # changes between substeps; a gripper's ("constant") keeps the value set at the policy substep.
        kinds = {"torque": _TorqueCommand, "position": _PositionCommand}
        self.commands = [(idx, low, high, kinds[kind](controller, self.model, self.data))
                         for idx, low, high, controller, kind, _ in self.parts if kind in kinds]
        # The wrist force-torque sensors robosuite's robot.ee_force / ee_torque read, per arm; empty
        # unless the task reads recent_ee_forcetorques, so the policy substep pushes it only then.
        self.wrist = {}
        if self.lean_policy and "recent_ee_forcetorques" in self.buffers_read:
            for arm in robot.arms:
                names = robot.gripper[arm].important_sensors
                self.wrist[arm] = (sensor_slice(env.sim.model, names["force_ee"]),
                                   sensor_slice(env.sim.model, names["torque_ee"]))
        # Wipe's reward, episode end and the observables the flat observation reads, from cached
        # ids (laser_lib.fastwipe); sampled at robosuite's sampling substeps, so only with the clock.
        self.terms = fastwipe.WipeTerms(env) if self.lean_observables and fastwipe.supports(env) else None

    def _kind(self, controller: Any) -> str | None:
        """How LeanStep computes this controller's later substeps; None = robosuite's own code."""
        from robosuite.controllers.parts.generic.joint_pos import JointPositionController
        from robosuite.controllers.parts.generic.joint_tor import JointTorqueController
        from robosuite.controllers.parts.gripper.simple_grip import SimpleGripController

        if not _is_plain(controller):
            return None
        if type(controller) is JointTorqueController and controller.use_torque_compensation:
            return "torque"
        if (type(controller) is JointPositionController and controller.impedance_mode == "fixed"
                and controller.use_torque_compensation):
            return "position"
        if type(controller) is SimpleGripController:
            return "constant"
        return None

    # ------------------------------------------------------------------ the step

    def step(self, action: np.ndarray):
        """robosuite's ``MujocoEnv.step``: returns ``(obs_dict, reward, done, info)``. On Wipe
        ``obs_dict`` holds the keys the flat observation reads (``fastwipe.WipeTerms.sample``)."""
        env = self.env
        if not (self.lean_control or self.lean_observables):
            return env.step(action)
        if env.done:
            raise ValueError("executing action in terminated episode")
        env.timestep += 1
        clock = _Clock(self.observables, env.model_timestep) if self.lean_observables else None
        for i in range(self.n_substeps):
            mujoco.mj_step1(self.model, self.data)
            if i == 0 and self.lean_policy:
                self._policy_substep(action)
                self._start_commands()
            elif i == 0 or not self.lean_control:
                env._pre_action(action, policy_step=i == 0)
                if i == 0 and self.lean_control:
                    self._start_commands()
            else:
                self._apply()
            mujoco.mj_step2(self.model, self.data)
            if clock is None:
                env._update_observables()
            elif clock.tick():  # a sample is due
                if self.terms is not None:
                    self.terms.sample()
                    clock.sampled_now()
                else:  # robosuite's own update (sensors, corrupters, filters)
                    env._update_observables()
                    clock.read()
        if clock is not None:
            clock.write()
        env.cur_time += env.control_timestep  # robosuite adds the control timestep once per step
        if self.terms is not None:
            reward, done, info = self.terms.post_action()
            return self.terms.observations(), reward, done, info
        reward, done, info = env._post_action(action)
        return env._get_observations(), reward, done, info

    def _policy_substep(self, action: np.ndarray) -> None:
        """robosuite's ``_pre_action(action, policy_step=True)`` for joint controllers and a simple
        gripper, minus the bookkeeping this task never reads: the end-effector reference data
        (site Jacobians and velocities; torque control also skips the mass matrix) and the robot's
        ``recent_*`` buffers other than those in ``self.buffers_read``.

        Goals, torques and actuator values come from robosuite's own functions in its order: every
        part's goal is set, then every part runs, then the commands are clipped into ``ctrl``.
        """
        env, robot = self.env, self.env.robots[0]
        if len(action) != env.action_dim:  # robosuite's own check, with its message
            raise AssertionError(f"environment got invalid action dimension -- expected {env.action_dim}, "
                                 f"got {len(action)}")
        grippers = robot.composite_controller.grippers
        for (start, end), (_, _, _, controller, kind, name) in zip(self.splits, self.parts):
            part_action = action[start:end]
            if kind == "torque":  # JointTorqueController.set_goal without its update()
                if len(part_action) != controller.control_dim:
                    raise AssertionError("Delta torque must be equal to the robot's joint dimension space!")
                controller.goal_torque = np.clip(controller.scale_action(part_action),
                                                 controller.torque_limits[0], controller.torque_limits[1])
            elif kind == "position":  # robosuite's set_goal after the joint part of its update()
                _joint_state_update(controller, self.model, self.data)
                controller.set_goal(part_action)
            else:  # as CompositeController.set_goal: a gripper model formats its part of the action
                controller.set_goal(grippers[name].format_action(part_action) if name in grippers else part_action)
        ctrl = self.data.ctrl
        for idx, low, high, controller, kind, _ in self.parts:
            if kind == "torque":  # JointTorqueController.run_controller without its update()
                controller.current_torque = np.array(controller.goal_torque)
                controller.torques = controller.current_torque + controller.torque_compensation
                controller.new_update = True
                applied = controller.torques
            else:  # robosuite's run_controller; a position controller's update() is a no-op now
                applied = controller.run_controller()
            ctrl[idx] = np.clip(applied, low, high)
        sensordata = self.data.sensordata
        for arm, (force, torque) in self.wrist.items():  # as FixedBaseRobot.control pushes them
            robot.recent_ee_forcetorques[arm].push(np.concatenate((sensordata[force], sensordata[torque])))

    def _start_commands(self) -> None:
        for *_, command in self.commands:
            command.start()

    def _apply(self) -> None:
        ctrl = self.data.ctrl
        for idx, low, high, command in self.commands:
            # robosuite's FixedBaseRobot.control clips with np.clip; max-then-min is the same values
            ctrl[idx] = np.minimum(np.maximum(command(), low), high)


def _joint_state_update(controller: Any, model: Any, data: Any) -> None:
    """robosuite ``Controller.update()`` (lite physics) minus ``update_reference_data()``: joint
    positions, velocities and the mass matrix, the same operations; marks the state as fresh."""
    controller.joint_pos = np.array(data.qpos[controller.qpos_index])
    controller.joint_vel = np.array(data.qvel[controller.qvel_index])
    rows = np.asarray(controller.qvel_index)
    controller.mass_matrix = _mass_matrix(model, data, np.ix_(rows, rows))
    controller.new_update = False


def _buffers_read(env: Any) -> tuple[str, ...] | None:
    """The robot's ``recent_*`` buffers that this task's reward, success and observables read, or
    None when unknown (then LeanStep keeps robosuite's whole policy substep).

    robosuite's Door reads none: its reward and success come from handle, hinge and gripper
    positions, its observables from ``sim.data``. Wipe's reward reads ``recent_ee_forcetorques``
    (the force penalty and pressure terms) and ``recent_ee_acc``, the latter only multiplied by
    ``ee_accel_penalty``, which is 0 in robosuite's default Wipe config and in ours. The paper's
    tasks (``laser_lib.paper_tasks``) declare theirs in ``LEAN_BUFFERS_READ``: none, since their
    rewards read the wrist sensors from ``sim.data`` directly.
    """
    declared = getattr(type(env), "LEAN_BUFFERS_READ", None)
    if declared is not None:
        return tuple(declared)
    from robosuite.environments.manipulation.door import Door
    from robosuite.environments.manipulation.wipe import Wipe

    if isinstance(env, Door):
        return ()
    if isinstance(env, Wipe) and env.ee_accel_penalty == 0:
        return ("recent_ee_forcetorques",)
    return None


def _no_delay():
    from robosuite.utils.observables import NO_DELAY

    return NO_DELAY


class _Clock:
    """robosuite's ``Observable.update`` timer, shared by observables with one sampling rate and no delay.

    robosuite advances every observable's ``_time_since_last_sample`` by the model timestep at each
    substep, samples when it has not sampled in this period, and rolls the timer over once it
    reaches the sampling period. ``tick()`` makes the same float addition on one copy and says
    whether this substep does either; before robosuite's own update runs, every observable's timer
    is set to the value robosuite would have had.
    """

    def __init__(self, observables: list, dt: float):
        self.observables, self.dt = observables, dt
        self.read()
        self.period = observables[0]._sampling_timestep

    def read(self) -> None:
        first = self.observables[0]
        self.time, self.sampled = first._time_since_last_sample, first._sampled

    def tick(self) -> bool:
        """Advance one substep; True when robosuite's update must run now to sample."""
        before, self.time = self.time, self.time + self.dt
        if not self.sampled and self.period - 0.0 >= self.time:
            for o in self.observables:
                o._time_since_last_sample = before  # robosuite's update adds dt itself
            return True
        if self.time >= self.period:  # the roll-over of a period already sampled: no sensor runs
            self.time %= self.period
            self.sampled = False
            for o in self.observables:
                o._sampled = False
        return False

    def sampled_now(self) -> None:
        """The rest of robosuite's update after a sample taken elsewhere: every observable is
        marked sampled, and the timer rolls over if this substep ends the period."""
        self.sampled = True
        if self.time >= self.period:
            self.time %= self.period
            self.sampled = False
        for o in self.observables:
            o._sampled = self.sampled

    def write(self) -> None:
        for o in self.observables:
            o._time_since_last_sample = self.time
