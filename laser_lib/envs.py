"""The paper's robosuite task family as gymnasium environments.

The study's tasks are the paper's own (Panda robot): its authors' Door and Wipe definitions
(``laser_lib.paper_tasks``, from ``../shared/PAPER_SUITE.md``) on robosuite 1.5. robosuite 1.5's stock
Door and Wipe stay available with the suffix ``_rs`` (earlier results and the stock-path benchmark).

================  ======================  ================================================
task              original action space   what it is
================  ======================  ================================================
door              JOINT_TORQUE + gripper  the suite's Door, calibrated: base task of Exp1 (paper Sec. V-A)
door_damped       JOINT_TORQUE + gripper  hinge damping 50 (x5): the paper's Door transfer (Exp2)
door_osc          OSC_POSE + gripper      the suite's Door with robosuite's OSC_POSE (prior work, not in the paper)
wipe              JOINT_POSITION          the suite's Wipe, calibrated: base task of Exp1
wipe_circles      JOINT_POSITION          dirt on random circles: the paper's Wipe transfer (Exp2)
wipe_osc          OSC_POSE                the suite's Wipe with robosuite's OSC_POSE
door_literal, ... as above                the suite read literally (the first study): door_literal,
                                          door_damped_literal, door_osc_literal, wipe_literal,
                                          wipe_circles_literal, wipe_osc_literal
door_rs, ...      as above                robosuite 1.5's stock tasks: door_rs, door_damped_rs, door_osc_rs,
                                          wipe_rs, wipe_circles_rs, wipe_osc_rs
================  ======================  ================================================

Paper tasks (``laser_lib.paper_tasks`` documents every fact and how it was carried over): Door starts
with the gripper on the handle, hinge damping 10 and frictionloss 10, joint-torque actions on top of
gravity compensation, 25 Hz, horizon 250; Wipe starts with the tool 8 cm above the table,
joint-position actions of +-0.05 rad per step with kp 50, 100 Hz, 10 markers. Both use the suite's
reward (scale 1: the paper's 100 and 300 are on it) and end early on arm contact or a joint within
0.1 rad of its limit (Wipe also when every marker is wiped).

Two readings of the suite. The literal one (``*_literal``, the first study's tasks, unchanged) takes
the suite's +-1 Nm torques, robosuite 1.5's gripper and the suite's Wipe horizon of 250; on it the
door cannot be opened and Wipe cannot score the paper's 300. The calibrated one (the plain names)
changes three things, each by a rule stated before any learning run on it (PAPER_SUITE.md, "What the
suite leaves open"): Door's torque scale ``torque_limit`` = ``DOOR_TORQUE_LIMIT`` (10 Nm per unit
action: the smallest of ``DOOR_TORQUE_CANDIDATES`` at which the scripted opener opens the door and
holds it, tools/door_calibration.py); the suite's gripper on Door (``suite_gripper``: the finger
command applied directly and kp 1e6, ``paper_tasks.suite_gripper_action``); Wipe's horizon
``WIPE_HORIZON`` = 1000 (robosuite's own Wipe, the suite's descendant; the reward ceiling is then
above 300).

Observation: one flat float32 vector ``[s_r, s_nr]``. The robot state ``s_r`` (the paper's SR(s),
Sec. IV-A) is its leading slice, robosuite's named proprioceptive observables in this order:

    robot0_joint_pos_sin (7), robot0_joint_pos_cos (7), robot0_joint_vel (7, rad/s),
    robot0_eef_pos (3, m, world frame), robot0_eef_quat (4, xyzw),
    robot0_gripper_qpos (2, m)                                    [Door tasks only]
    robot0_gripper_qvel (2, m/s)                                  [stock Door tasks only]

so ``robot_state_dim`` is 30 on the paper's Door tasks (the suite's robot state has no gripper
velocity), 28 on Wipe tasks and 32 on stock Door tasks. The rest ``s_nr`` is the suite's task state on
paper tasks (``task_state``: Door, gripper-contact flag, hinge qpos and qvel, eef position; Wipe, each
marker's position and wiped flag, then the eef position) and on stock tasks ``robot0_contact`` (Wipe
only) followed by robosuite's ``object-state`` vector. ``robot_state(obs, task)`` returns the slice for
one observation ``(d,)`` or a batch ``(..., d)``; ``observation_layout(task)`` names every slice.

Episode ends: reaching the horizon is reported as ``truncated`` (a time limit, so SAC keeps
bootstrapping; robosuite's GymWrapper reports it as termination). Early terminations (arm contact,
joint limit, all dirt wiped) are ``terminated``.

Training-speed choices (REFERENCE.md, measured): each step runs ``laser_lib.fastsim.LeanStep``
(robosuite's step with its per-substep Python cut to what the result depends on; ``lean=False``
for robosuite's own); no offscreen renderer unless ``render=True``;
``hard_reset=False`` so a reset does not rebuild the MuJoCo model (~3 ms instead of ~207 ms).
No task needs a rebuild: Wipe re-places its markers in place in ``reset_arena`` and the door's
damping, frictionloss and hinge range are re-applied at every reset.

Every default below is an overridable keyword of ``make_env``; unknown keywords raise.
"""

from __future__ import annotations

import contextlib
import io
import logging
import os
import sys
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np

# task -> robosuite env family, controller of the original action space, and which definition:
# "paper" (laser_lib.paper_tasks, the authors' suite) or "robosuite" (robosuite 1.5's stock task).
TASKS: dict[str, dict[str, str]] = {
    "door": {"env": "Door", "controller": "JOINT_TORQUE", "suite": "paper"},
    "door_damped": {"env": "Door", "controller": "JOINT_TORQUE", "suite": "paper"},
    "door_osc": {"env": "Door", "controller": "OSC_POSE", "suite": "paper"},
    "wipe": {"env": "Wipe", "controller": "JOINT_POSITION", "suite": "paper"},
    "wipe_circles": {"env": "Wipe", "controller": "JOINT_POSITION", "suite": "paper"},
    "wipe_osc": {"env": "Wipe", "controller": "OSC_POSE", "suite": "paper"},
    "door_literal": {"env": "Door", "controller": "JOINT_TORQUE", "suite": "paper"},
    "door_damped_literal": {"env": "Door", "controller": "JOINT_TORQUE", "suite": "paper"},
    "door_osc_literal": {"env": "Door", "controller": "OSC_POSE", "suite": "paper"},
    "wipe_literal": {"env": "Wipe", "controller": "JOINT_POSITION", "suite": "paper"},
    "wipe_circles_literal": {"env": "Wipe", "controller": "JOINT_POSITION", "suite": "paper"},
    "wipe_osc_literal": {"env": "Wipe", "controller": "OSC_POSE", "suite": "paper"},
    "door_rs": {"env": "Door", "controller": "JOINT_TORQUE", "suite": "robosuite"},
    "door_damped_rs": {"env": "Door", "controller": "JOINT_TORQUE", "suite": "robosuite"},
    "door_osc_rs": {"env": "Door", "controller": "OSC_POSE", "suite": "robosuite"},
    "wipe_rs": {"env": "Wipe", "controller": "JOINT_POSITION", "suite": "robosuite"},
    "wipe_circles_rs": {"env": "Wipe", "controller": "JOINT_POSITION", "suite": "robosuite"},
    "wipe_osc_rs": {"env": "Wipe", "controller": "OSC_POSE", "suite": "robosuite"},
}
PAPER_TASKS = tuple(t for t, spec in TASKS.items() if spec["suite"] == "paper")
# The suite read literally (the first study, 2026-12-13 to 12-18): each calibrated paper task's twin with
# the suite's own +-1 Nm torques, robosuite 1.5's gripper and Wipe's horizon 250 (LITERAL_OVERRIDES).
LITERAL_TASKS: dict[str, str] = {t + "_literal": t for t in ("door", "door_damped", "door_osc", "wipe",
                                                              "wipe_circles", "wipe_osc")}
# A task's definition revision: bumped whenever a change to its model, reward, start or limits changes
# what runs on it measure, so that a run's identity (laser_lib.sweep) no longer matches the runs made
# before. Revision 1 (every task not listed) is not hashed, so the records made before revisions
# existed keep their identity. Door 2: the suite's own door replaced robosuite 1.5's (2026-12-13).
# Door 3, Wipe 2: the calibrated reading (2026-12-18): Door's torque scale and the suite's gripper,
# Wipe's horizon 1000; what revision 2 / 1 were is now door_literal / wipe_literal (and their twins).
TASK_REVISIONS: dict[str, int] = {"door": 3, "door_damped": 3, "door_osc": 3,
                                  "wipe": 2, "wipe_circles": 2, "wipe_osc": 2}


def task_revision(task: str) -> int:
    """The definition revision of ``task`` (``TASK_REVISIONS``; 1 if unlisted)."""
    if task not in TASKS:
        raise ValueError(f"unknown task {task!r}; choose from {sorted(TASKS)}")
    return TASK_REVISIONS.get(task, 1)

# The Panda's joint actuator limits (Nm) in robosuite 1.5's model (``actuator_ctrlrange``): the robot
# clips every commanded torque, gravity compensation included, to these (tests/test_task_readings.py
# reads them off the model).
PANDA_ACTUATOR_LIMITS = np.array([80.0, 80.0, 80.0, 80.0, 80.0, 12.0, 12.0])
# What the stock tasks' ``torque_scale`` multiplies: the Panda datasheet's 87 Nm on joints 1-4 and 12 Nm
# on 5-7, which the study took for the model's limits until 2026-12-18 (the model has 80 on joints 1-5).
# Kept as it was so that the stock tasks' definition (door_rs and its twins) does not change.
STOCK_TORQUE_BASIS = np.array([87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0])
# Door's torque scale, calibrated by the rule fixed before any learning run on it (PAPER_SUITE.md, "What
# the suite leaves open"): the smallest of DOOR_TORQUE_CANDIDATES Nm per unit action at which the
# scripted opener (tools/scripted.py, ``door_opener``) reaches and holds the goal band on ``door``
# (results/measurements/door_calibration.md; tools/door_calibration.py applies the rule).
DOOR_TORQUE_CANDIDATES = (1.0, 2.0, 5.0, 10.0, 20.0, 40.0)
DOOR_TORQUE_LIMIT = 10.0
# Wipe's horizon: robosuite's own Wipe (the suite's descendant) runs 1000 steps; at the suite's 250 the
# reward sums to at most 253.3, below the paper's 300 (docs/tasks.md).
WIPE_HORIZON = 1000

# Overridable parameters per environment, with their defaults. Comments say where each comes from.
COMMON_DEFAULTS: dict[str, Any] = {
    "horizon": 250,  # env steps per episode; the paper's suite used 250 on both tasks (PAPER_SUITE.md)
    "hard_reset": False,  # rebuild the MuJoCo model at every reset (slow; no task here needs it)
    "initialization_noise": "default",  # robosuite's joint-position noise at reset ("default" = N(0, 0.02) rad; None = none)
    "render": False,  # create the offscreen renderer (needed only for rollout clips)
}
# The paper's tasks (laser_lib.paper_tasks): the suite fixes their reward (scale 1) and terminations.
PAPER_DOOR_DEFAULTS: dict[str, Any] = {
    "control_freq": 25,  # Hz; door_open.py
    "initialization_noise": None,  # door_open.py overwrites the noisy start pose with the exact one
    # Nm at action 1.0 on every joint, plus gravity compensation, clipped to the actuators: calibrated
    # (DOOR_TORQUE_LIMIT; the suite's joint_tor.py applies the action unscaled, 1 Nm: *_literal)
    "torque_limit": DOOR_TORQUE_LIMIT,
    # the suite's Panda gripper (panda_gripper.xml / panda_gripper.py): fingers commanded directly by the
    # action (1 closed, -1 open) with kp 1e6; robosuite 1.5's finger joints kept (paper_tasks.SUITE_FINGER_KP).
    # False = robosuite 1.5's gripper (kp 1000, the command moving 0.2 a step from half open: *_literal)
    "suite_gripper": True,
    "hinge_damping": 10.0,  # N m s/rad; door_small.xml (robosuite 1.5: 0.1)
    "hinge_frictionloss": 10.0,  # N m; door_small.xml (robosuite 1.5: 0)
}
PAPER_WIPE_DEFAULTS: dict[str, Any] = {
    "horizon": WIPE_HORIZON,  # env steps per episode (10 s at 100 Hz); the suite's 250 on *_literal
    "control_freq": 100,  # Hz; surface_wipe.py
    "num_markers": 10,  # dirt markers; surface_wipe.py
    "joint_delta": 0.05,  # rad per step at action 1.0 (joint_imp.json output range)
    "kp": 50.0,  # joint-position stiffness, damping ratio 1 (joint_imp.json)
    "early_terminations": True,  # the suite's: arm contact, joint limit, all wiped (off only for traversals)
}
# robosuite 1.5's stock tasks (suffix _rs), as the study ran them before the paper's tasks.
STOCK_DEFAULTS: dict[str, Any] = {
    "reward_shaping": True,  # dense shaped reward
    "reward_scale": 1.0,  # robosuite's reward normalisation factor (1.0 = robosuite default)
}
DOOR_DEFAULTS: dict[str, Any] = {
    "control_freq": 25,  # Hz, as the paper's suite
    # Joint-torque range as a fraction of the Panda datasheet limits: action 1.0 on joint j commands
    # torque_scale * STOCK_TORQUE_BASIS[j] on top of gravity compensation. robosuite's default of
    # +-0.1 Nm does not move the arm at all (0 mm in an episode); 0.05 (4.35 Nm on the shoulder,
    # 0.6 Nm on the wrist) lets uniform random actions move the end effector by 30-40 cm within one
    # 250-step episode, about the 27 cm from robosuite's start pose to the handle (measured).
    "torque_scale": 0.05,
    "hinge_damping_scale": 1.0,  # multiplier on robosuite's door hinge damping (0.1); door_damped_rs uses 5
    "use_latch": False,  # robosuite's latch (the handle must be turned first); off as in robosuite's default
}
WIPE_DEFAULTS: dict[str, Any] = {
    "control_freq": 100,  # Hz, as the paper's suite
    "num_markers": 10,  # dirt markers, as the paper's suite (robosuite's default is 100)
    "joint_delta": 0.05,  # rad per step at action 1.0 (JOINT_POSITION output range; paper's suite)
    "kp": 50.0,  # joint-position controller stiffness (paper's suite), damping ratio 1
    "early_terminations": True,  # robosuite's Wipe default: stop on collision / joint limit / success
}
CIRCLE_DEFAULTS: dict[str, Any] = {
    "n_circles": 1,  # number of dirt circles; markers are split evenly among them
    "radius_range": (0.04, 0.08),  # m; each circle's radius is drawn uniformly from this range
}
# Parameters that only apply with one controller: a task with another controller refuses them.
_CONTROLLER_KEYS = {"JOINT_TORQUE": {"torque_scale", "torque_limit"}, "JOINT_POSITION": {"joint_delta", "kp"},
                    "OSC_POSE": set()}
# The literal reading of the suite (LITERAL_TASKS): what differs from the calibrated task's defaults.
LITERAL_OVERRIDES: dict[str, dict[str, Any]] = {
    "Door": {"torque_limit": 1.0, "suite_gripper": False},  # the suite's +-1 Nm, robosuite 1.5's gripper
    "Wipe": {"horizon": 250},  # the suite's horizon
}

_PROPRIO = [("robot0_joint_pos_sin", 7), ("robot0_joint_pos_cos", 7), ("robot0_joint_vel", 7),
            ("robot0_eef_pos", 3), ("robot0_eef_quat", 4)]
# Robot-state observables per family (env, suite).
ROBOT_STATE_KEYS: dict[tuple[str, str], list[tuple[str, int]]] = {
    ("Door", "paper"): [*_PROPRIO, ("robot0_gripper_qpos", 2)],  # the suite's: no gripper velocity
    ("Wipe", "paper"): list(_PROPRIO),
    ("Door", "robosuite"): [*_PROPRIO, ("robot0_gripper_qpos", 2), ("robot0_gripper_qvel", 2)],
    ("Wipe", "robosuite"): list(_PROPRIO),
}
# The keys after the robot state in the flat observation, per family.
TASK_KEYS: dict[tuple[str, str], list[str]] = {
    ("Door", "paper"): ["task_state"], ("Wipe", "paper"): ["task_state"],
    ("Door", "robosuite"): ["object-state"], ("Wipe", "robosuite"): ["robot0_contact", "object-state"],
}


def family(task: str) -> tuple[str, str]:
    """(robosuite env family, suite) of ``task``, e.g. ("Door", "paper")."""
    spec = _task_spec(task)
    return spec["env"], spec["suite"]


def robot_state_keys(task: str) -> list[tuple[str, int]]:
    """The robot-state observables of ``task`` with their lengths, in the observation's order."""
    return ROBOT_STATE_KEYS[family(task)]


def calibrated_task(task: str) -> str:
    """The task of which ``task`` is the literal reading (``door_literal`` -> ``door``), else ``task``."""
    _task_spec(task)
    return LITERAL_TASKS.get(task, task)


def task_defaults(task: str) -> dict[str, Any]:
    """All overridable parameters of ``task`` with their defaults (a fresh dict)."""
    spec = _task_spec(task)
    name = calibrated_task(task)
    if spec["suite"] == "paper":
        out = {**COMMON_DEFAULTS, **(PAPER_DOOR_DEFAULTS if spec["env"] == "Door" else PAPER_WIPE_DEFAULTS)}
    else:
        out = {**COMMON_DEFAULTS, **STOCK_DEFAULTS, **(DOOR_DEFAULTS if spec["env"] == "Door" else WIPE_DEFAULTS)}
    if task in LITERAL_TASKS:
        out.update(LITERAL_OVERRIDES[spec["env"]])
    for key in set().union(*_CONTROLLER_KEYS.values()) - _CONTROLLER_KEYS[spec["controller"]]:
        out.pop(key, None)
    if name == "door_damped":
        out["hinge_damping"] = 50.0  # the paper's Door transfer: damping x5 (the suite's door_damping 50)
    if name == "door_damped_rs":
        out["hinge_damping_scale"] = 5.0  # x5 on robosuite's 0.1
    if name in ("wipe_circles", "wipe_circles_rs"):
        out.update(CIRCLE_DEFAULTS)
    return out


def _parameter_owners(key: str) -> list[str]:
    """The tasks that take ``key`` as a parameter (for error messages)."""
    return [t for t in TASKS if key in task_defaults(t)]


def _task_spec(task: str) -> dict[str, str]:
    if task not in TASKS:
        raise ValueError(f"unknown task {task!r}; valid tasks: {sorted(TASKS)}")
    return TASKS[task]


def resolve_params(task: str, overrides: dict[str, Any]) -> dict[str, Any]:
    """Defaults of ``task`` updated with ``overrides``; unknown keys raise ValueError naming the valid ones."""
    params = task_defaults(task)
    unknown = sorted(set(overrides) - set(params))
    for key in unknown:  # a parameter of other tasks conflicts with this task's definition: say so
        owners = _parameter_owners(key)
        if owners:
            raise ValueError(f"parameter {key!r} does not apply to task {task!r} ({TASKS[task]['controller']}, "
                             f"{TASKS[task]['suite']} definition); it is a parameter of {owners}. "
                             f"Valid for {task!r}: {sorted(params)}")
    if unknown:
        raise ValueError(f"unknown parameter(s) {unknown} for task {task!r}; valid: {sorted(params)}")
    params.update(overrides)
    if "torque_limit" in params and not params["torque_limit"] > 0:
        raise ValueError(f"torque_limit must be positive (Nm), got {params['torque_limit']}")
    if "radius_range" in params:
        lo, hi = params["radius_range"]
        if not 0 < lo <= hi:
            raise ValueError(f"radius_range must satisfy 0 < low <= high, got {params['radius_range']}")
        if params["n_circles"] < 1 or params["num_markers"] < 3 * params["n_circles"]:
            raise ValueError("wipe_circles needs n_circles >= 1 and at least 3 markers per circle")
    if not isinstance(params["horizon"], (int, np.integer)) or isinstance(params["horizon"], bool):
        raise TypeError(f"horizon must be an int (env steps), got {type(params['horizon']).__name__} {params['horizon']!r}")
    if params["horizon"] < 1 or params["control_freq"] <= 0:
        raise ValueError(f"horizon and control_freq must be positive, got {params['horizon']}, {params['control_freq']}")
    return params


# --------------------------------------------------------------------------------------------
# Observation layout and robot state
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class ObsLayout:
    """Named slices of a task's flat observation vector."""

    slices: dict[str, slice]  # observable name -> slice of the flat vector
    robot_state: slice  # the robot state s_r (leading slice)
    dim: int  # total observation length


_LAYOUTS: dict[str, ObsLayout] = {}


def observation_layout(task: str) -> ObsLayout:
    """The named slices of ``task``'s observation (computed once per process from a real env)."""
    if task not in _LAYOUTS:
        env = make_env(task)
        env.close()
    return _LAYOUTS[task]


def robot_state_dim(task: str) -> int:
    """Length of the robot state s_r of ``task`` (30 on paper Door tasks, 28 on Wipe, 32 on stock Door)."""
    return sum(n for _, n in robot_state_keys(task))


def robot_state(obs: np.ndarray, task: str) -> np.ndarray:
    """The robot state s_r of one observation ``(d,)`` or a batch ``(..., d)``: the leading slice.

    Raises ValueError when the last axis is not ``task``'s observation length.
    """
    obs = np.asarray(obs)
    layout = observation_layout(task)
    if obs.shape[-1:] != (layout.dim,):
        raise ValueError(f"observation for task {task!r} must have last dim {layout.dim}, got shape {obs.shape}")
    return obs[..., layout.robot_state]


# --------------------------------------------------------------------------------------------
# robosuite construction
# --------------------------------------------------------------------------------------------


def _import_robosuite() -> None:
    """Import robosuite quietly: it warns at import about optional robots and IK we never use,
    and logs at INFO at every env creation. Errors still show."""
    os.environ.setdefault("MUJOCO_GL", "egl")  # headless offscreen rendering (REFERENCE.md)
    log = logging.getLogger("robosuite_logs")
    if "robosuite" not in sys.modules:
        log.disabled = True
        import robosuite  # noqa: F401

        log.disabled = False
    log.setLevel(logging.ERROR)


def _controller_config(controller: str, params: dict[str, Any]) -> dict[str, Any]:
    """robosuite composite controller config: BASIC with the right arm's part controller replaced."""
    from robosuite.controllers import load_composite_controller_config, load_part_controller_config

    cfg = load_composite_controller_config(controller="BASIC")
    part = load_part_controller_config(default_controller=controller)
    if controller == "JOINT_TORQUE" and "torque_limit" in params:
        # The suite's joint_tor.py takes the action as the goal torque in Nm, unscaled: action 1.0 is
        # torque_limit (1 Nm) on every joint; gravity compensation is added and the sum clipped to
        # the actuator limits, as robosuite's controller and robot do.
        limit = float(params["torque_limit"])
        part.update(input_max=1, input_min=-1, output_max=limit, output_min=-limit)
    elif controller == "JOINT_TORQUE":
        limit = params["torque_scale"] * STOCK_TORQUE_BASIS
        part.update(output_max=limit.tolist(), output_min=(-limit).tolist())
    elif controller == "JOINT_POSITION":
        delta = params["joint_delta"]
        part.update(output_max=delta, output_min=-delta, kp=params["kp"], damping_ratio=1)
    part["gripper"] = {"type": "GRIP"}  # robosuite asserts without a gripper entry
    # Only the Panda's right arm exists; robosuite warns about every other body part it skips.
    cfg["body_parts"] = {"right": part}
    return cfg


def _robosuite_class(task: str) -> type:
    """The robosuite env class that defines ``task``."""
    from laser_lib import paper_tasks, tasks

    env, suite = family(task)
    if suite == "paper":
        if env == "Door":
            return paper_tasks.PaperDoor
        return paper_tasks.PaperCirclesWipe if calibrated_task(task) == "wipe_circles" else paper_tasks.PaperWipe
    if env == "Door":
        return tasks.DampedDoor
    return tasks.CirclesWipe if task == "wipe_circles_rs" else tasks.Wipe


def _task_kwargs(task: str, params: dict[str, Any]) -> dict[str, Any]:
    """Constructor keywords of ``task``'s class beyond those every robosuite env takes."""
    env, suite = family(task)
    kwargs: dict[str, Any] = {}
    if suite == "robosuite":
        kwargs.update(reward_shaping=params["reward_shaping"], reward_scale=params["reward_scale"])
    if env == "Door" and suite == "paper":
        kwargs.update(hinge_damping=params["hinge_damping"], hinge_frictionloss=params["hinge_frictionloss"],
                      suite_gripper=params["suite_gripper"])
    elif env == "Door":
        kwargs.update(use_latch=params["use_latch"], hinge_damping_scale=params["hinge_damping_scale"])
    else:
        from robosuite.environments.manipulation.wipe import DEFAULT_WIPE_CONFIG

        base = {} if suite == "paper" else DEFAULT_WIPE_CONFIG  # PaperWipe starts from PAPER_WIPE_CONFIG
        kwargs["task_config"] = dict(base, num_markers=params["num_markers"],
                                     early_terminations=params["early_terminations"])
    if "n_circles" in params:
        kwargs.update(n_circles=params["n_circles"], radius_range=tuple(params["radius_range"]))
    return kwargs


def _make_robosuite(task: str, params: dict[str, Any], seed: int | None):
    _import_robosuite()
    spec = _task_spec(task)
    kwargs: dict[str, Any] = dict(
        robots="Panda",
        controller_configs=_controller_config(spec["controller"], params),
        has_renderer=False,
        has_offscreen_renderer=params["render"],
        use_camera_obs=False,
        control_freq=params["control_freq"],
        horizon=params["horizon"],
        hard_reset=params["hard_reset"],
        initialization_noise=params["initialization_noise"],
        seed=seed,
        **_task_kwargs(task, params),
    )
    with contextlib.redirect_stdout(io.StringIO()):
        return _robosuite_class(task)(**kwargs)


# What ``TaskEnv.task_progress`` reads, per family: the unit a person checks an expert by.
PROGRESS_UNITS = {"Door": "hinge angle (rad)", "Wipe": "markers wiped"}


class TaskEnv(gym.Env):
    """A robosuite task as a gymnasium env with a flat float32 observation ``[s_r, s_nr]``.

    Attributes:
        task: task name (a key of ``TASKS``).
        params: the resolved parameters (defaults plus overrides).
        sim_env: the wrapped robosuite environment.
        layout: named slices of the observation.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 25}

    def __init__(self, task: str, seed: int | None = None, render_mode: str | None = None, lean: bool = True,
                 **overrides: Any):
        self.task = task
        self.params = resolve_params(task, overrides)
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        if render_mode == "rgb_array":
            self.params["render"] = True
        self.render_mode = render_mode
        self.sim_env = _make_robosuite(task, self.params, seed)
        self._env_name, self._suite = family(task)
        # the flat observation's keys (robot state, then task part), looked up once, not every step
        self._obs_keys = [*robot_state_keys(task), *[(k, None) for k in TASK_KEYS[family(task)]]]
        self.metadata = {**self.metadata, "render_fps": self.params["control_freq"]}
        obs_dict = self.sim_env.reset()
        # robosuite's step with less per-substep Python and equal results (laser_lib.fastsim);
        # lean=False runs robosuite's own step (the stock path the equivalence test compares to).
        from laser_lib.fastsim import LeanStep  # imports mujoco: after _import_robosuite set MUJOCO_GL

        self._lean = LeanStep(self.sim_env) if lean else None
        self.layout = self._build_layout(obs_dict)
        _LAYOUTS.setdefault(task, self.layout)
        low, high = self.sim_env.action_spec
        self.action_space = gym.spaces.Box(low.astype(np.float32), high.astype(np.float32), dtype=np.float32)
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, shape=(self.layout.dim,), dtype=np.float32)
        if seed is not None:
            self.action_space.seed(seed)
        self._needs_reset = False  # the constructor's reset above starts a valid episode

    def _build_layout(self, obs_dict: dict[str, np.ndarray]) -> ObsLayout:
        slices, start = {}, 0
        for key, expected in self._obs_keys:
            n = int(np.size(obs_dict[key]))
            if expected is not None and n != expected:
                raise RuntimeError(f"robosuite observable {key} has length {n}, expected {expected}")
            slices[key] = slice(start, start + n)
            start += n
        return ObsLayout(slices=slices, robot_state=slice(0, robot_state_dim(self.task)), dim=start)

    def _flatten(self, obs_dict: dict[str, np.ndarray]) -> np.ndarray:
        parts = [np.atleast_1d(np.asarray(obs_dict[key], dtype=np.float64)).ravel() for key, _ in self._obs_keys]
        return np.concatenate(parts).astype(np.float32)

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        """Start an episode. ``seed`` re-seeds robosuite's own RNG (placement, init noise, markers)."""
        super().reset(seed=seed)
        if seed is not None:
            # robosuite hands the same Generator object to its placement samplers, arena and robots,
            # so re-seed it in place rather than replacing it.
            self.sim_env.rng.bit_generator.state = np.random.default_rng(seed).bit_generator.state
            self.action_space.seed(seed)
        obs_dict = self.sim_env.reset()
        if self._lean is not None:
            self._lean.bind()  # robosuite rebuilt its controllers
        return self._flatten(obs_dict), {}

    def step(self, action: np.ndarray):
        """One control step. Returns ``(obs, reward, terminated, truncated, info)``.

        ``info["is_success"]`` is robosuite's task success at this step.
        """
        action = np.asarray(action, dtype=np.float64)
        if action.shape != self.action_space.shape:
            raise ValueError(f"action must have shape {self.action_space.shape}, got {action.shape}")
        if not np.isfinite(action).all():  # MuJoCo would zero the control, warn once and step on
            raise ValueError(f"action must be finite, got {action} (NaN/inf at {np.flatnonzero(~np.isfinite(action)).tolist()})")
        step = self.sim_env.step if self._lean is None else self._lean.step
        obs_dict, reward, done, info = step(action)
        time_up = self.sim_env.timestep >= self.sim_env.horizon
        # robosuite's `done` mixes the time limit with Wipe's early terminations; split them.
        terminated = bool(done and (not time_up or self._early_termination()))
        truncated = bool(done and not terminated)
        info = dict(info, is_success=bool(self.sim_env._check_success()))
        return self._flatten(obs_dict), float(reward), terminated, truncated, info

    def task_progress(self) -> float:
        """How far the task is done now, in its own unit (``PROGRESS_UNITS``): Door the hinge angle
        (rad; the goal is 1.04), Wipe the number of markers wiped. Reads the simulator, draws no
        random number and changes nothing (issue 42: the experts against the paper's scale)."""
        env = self.sim_env
        if self._env_name == "Door":
            return float(env.sim.data.qpos[env.hinge_qpos_addr])
        if self._suite == "paper":
            return float(env._wiped.sum())
        return float(len(env.wiped_markers))

    def _early_termination(self) -> bool:
        if self._suite == "paper":  # set by the task's _post_action (laser_lib.paper_tasks)
            return bool(self.sim_env.terminated_early)
        return self._env_name == "Wipe" and self.params["early_terminations"] and bool(self.sim_env._check_terminated())

    def render(self):
        """An RGB frame (H, W, 3) uint8 from robosuite's frontview camera; needs render_mode='rgb_array'."""
        if self.render_mode != "rgb_array":
            raise RuntimeError("create the env with render_mode='rgb_array' to render")
        frame = self.sim_env.sim.render(camera_name="frontview", width=256, height=256)
        return frame[::-1].copy()  # MuJoCo's image origin is bottom-left

    def close(self):
        self.sim_env.close()


def make_env(task: str, seed: int | None = None, lean: bool = True, **overrides: Any) -> TaskEnv:
    """Create ``task`` (a key of ``TASKS``) as a gymnasium env.

    Args:
        task: one of ``sorted(TASKS)``.
        seed: seeds robosuite's RNG and the action space; ``None`` leaves them unseeded.
        lean: step with ``laser_lib.fastsim.LeanStep`` (equal results; single-env steps/s 4.7x
            robosuite's on Door, 3.8x on Wipe in ``results/benchmarks``); ``False`` runs robosuite's
            own ``env.step``.
        **overrides: any key of ``task_defaults(task)``; also ``render_mode="rgb_array"``.

    Raises:
        ValueError: unknown task or override key (the message lists the valid ones).
    """
    return TaskEnv(task, seed=seed, lean=lean, **overrides)
