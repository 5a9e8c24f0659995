"""Acting in a learned latent action space (paper Sec. IV-A: a = D(s_r, a_bar)).

``LatentActionWrapper(env, laser)`` turns any task env into one whose action space is LASER's
latent box: each step it decodes the agent's latent action with the *current* robot state,
clips the result to the original action bounds, and steps the wrapped env. Any agent (SAC from
stable-baselines3 here) then explores in the latent space without knowing about LASER.

A LASER trained on one task drives every task of the same action space: a ``door`` LASER drives
``door_damped`` (the paper's transfer, Exp2), a ``wipe`` LASER drives ``wipe_circles``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from laser_lib.envs import TASKS, robot_state, robot_state_dim


def action_family(task: str) -> tuple[str, str, str]:
    """(robosuite env, controller, suite) of ``task``: tasks sharing it share an action space (the
    paper's Door takes torques in Nm, the stock Door in fractions of the actuator limits)."""
    if task not in TASKS:
        raise ValueError(f"unknown task {task!r}; valid tasks: {sorted(TASKS)}")
    return TASKS[task]["env"], TASKS[task]["controller"], TASKS[task]["suite"]


def check_laser_fits_task(laser: Any, task: str) -> None:
    """Raise ValueError if ``laser`` was not trained for ``task``'s action space and robot state."""
    if laser.task is not None and action_family(laser.task) != action_family(task):
        raise ValueError(f"LASER trained on {laser.task!r} {action_family(laser.task)} cannot drive "
                         f"{task!r} {action_family(task)}: a different action space")
    if laser.robot_state_dim != robot_state_dim(task):
        raise ValueError(f"LASER robot_state_dim {laser.robot_state_dim} != {robot_state_dim(task)} of task {task!r}")


def _check_box(laser: Any, space: gym.spaces.Box) -> None:
    """ValueError if a bounded decoder's action box is not the env's (it could never reach, or
    would overshoot, the env's bounds)."""
    if getattr(laser.config, "decoder_output", "linear") != "tanh":
        return
    low, high = (b.cpu().numpy() for b in (laser.action_low, laser.action_high))
    if not (np.allclose(low, space.low) and np.allclose(high, space.high)):
        raise ValueError(f"LASER action box [{low}, {high}] is not the env's [{space.low}, {space.high}]")


class LatentActionWrapper(gym.ActionWrapper):
    """Expose LASER's latent box as the action space of a task env.

    Args:
        env: a task env from ``laser_lib.envs.make_env`` (possibly wrapped).
        laser: a fitted ``laser_lib.laser.Laser``. Its latent box (``laser.latent_box()``, fitted on
            the encoded training data) becomes the action space, shape ``(latent_dim,)``.

    Each step: ``a = clip(D(s_r, a_bar), low, high)`` with ``s_r`` the robot state of the last
    observation, then ``env.step(a)``. ``info["decoded_action"]`` holds ``a`` (original units).
    A bounded LASER (decoder_output="tanh", laser_lib/laser.py) already decodes inside its action
    box, which the constructor checks is the env's; the clip is a no-op for it and acts only for
    format-1 checkpoints with their unbounded decoder.
    """

    def __init__(self, env: gym.Env, laser: Any):
        super().__init__(env)
        self.task = env.unwrapped.task
        check_laser_fits_task(laser, self.task)
        if laser.action_dim != env.action_space.shape[0]:
            raise ValueError(f"LASER action_dim {laser.action_dim} != env action dim {env.action_space.shape[0]}")
        self.laser = laser
        _check_box(laser, env.action_space)
        low, high = laser.latent_box()
        self.action_space = gym.spaces.Box(np.asarray(low, np.float32), np.asarray(high, np.float32), dtype=np.float32)
        self._obs: np.ndarray | None = None

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        self._obs = obs
        return obs, info

    def action(self, latent: np.ndarray) -> np.ndarray:
        """Decode a latent action ``(latent_dim,)`` into a clipped original action ``(action_dim,)``."""
        if self._obs is None:
            raise RuntimeError("call reset() before step()")
        latent = np.asarray(latent, dtype=np.float32)
        if latent.shape != self.action_space.shape:
            raise ValueError(f"latent action must have shape {self.action_space.shape}, got {latent.shape}")
        decoded = self.laser.decode(robot_state(self._obs, self.task), latent)
        low, high = self.env.action_space.low, self.env.action_space.high
        return np.clip(decoded, low, high).astype(np.float32)

    def step(self, latent: np.ndarray):
        action = self.action(latent)
        obs, reward, terminated, truncated, info = self.env.step(action)
        self._obs = obs
        return obs, reward, terminated, truncated, dict(info, decoded_action=action)


def wrap_with_laser(env: gym.Env, laser_path: str | Path) -> LatentActionWrapper:
    """Load the LASER checkpoint at ``laser_path`` and wrap ``env`` with it (one torch thread:
    under ``make_vec_env`` each worker process decodes its own env's actions)."""
    import torch

    from laser_lib.laser import Laser

    torch.set_num_threads(1)
    return LatentActionWrapper(env, Laser.load(laser_path))
