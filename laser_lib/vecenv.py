"""Vectorised task envs: ``make_vec_env`` (n copies of a task, optionally in a learned latent
space) and ``WorkerVecEnv``, its default: one worker process per core, each stepping its share of
the envs in turn.

stable-baselines3's ``SubprocVecEnv`` runs one process per env: 16 robosuite processes on a 2-core
machine, each round trip a pipe message per env, and the OS switching between 16 busy processes
(REFERENCE.md measures ~130 env steps/s for SAC on 16 Door envs). ``WorkerVecEnv`` starts
``n_workers`` processes (default: one per core, never more than the envs); each holds a
stable-baselines3 ``DummyVecEnv`` of its contiguous block of envs and steps them one after
another, so a vector step is one message per worker and no core runs more than one busy process.
Auto-reset, ``terminal_observation``, ``TimeLimit.truncated``, seeding (env ``i`` gets
``seed + i``) and ``reset_infos`` are ``DummyVecEnv``'s own, hence the same as SB3's other VecEnvs;
``tests/test_fast.py`` checks the observations against ``DummyVecEnv`` step by step.

Each forked worker also holds one robosuite model per env instead of one process per env
(~0.7 GB each), so 16 Door envs need a fraction of the memory.
"""

from __future__ import annotations

import multiprocessing as mp
import os
from collections.abc import Callable, Sequence
from functools import partial
from typing import Any

import gymnasium as gym
import numpy as np
from stable_baselines3.common.vec_env.base_vec_env import CloudpickleWrapper, VecEnv, VecEnvIndices

from laser_lib.envs import make_env, resolve_params


def _worker(remote, parent_remote, fns_wrapper: CloudpickleWrapper) -> None:
    """Serve commands for a DummyVecEnv of this worker's envs until "close" or EOF."""
    import torch
    from stable_baselines3.common.vec_env import DummyVecEnv

    torch.set_num_threads(1)  # a worker is one core's worth of simulation; decoders run on it too
    parent_remote.close()
    venv = DummyVecEnv(fns_wrapper.var)
    while True:
        try:
            cmd, data = remote.recv()
        except (EOFError, KeyboardInterrupt):
            break
        if cmd == "step":
            venv.step_async(data)
            remote.send((*venv.step_wait(), list(venv.reset_infos)))
        elif cmd == "reset":
            venv._seeds, venv._options = data
            remote.send((venv.reset(), list(venv.reset_infos)))
        elif cmd == "spaces":
            remote.send((venv.observation_space, venv.action_space))
        elif cmd == "call":  # get_attr, set_attr, env_method, env_is_wrapped, has_attr, get_images
            name, args, kwargs = data
            try:
                remote.send(("ok", getattr(venv, name)(*args, **kwargs)))
            except Exception as error:  # sent back and re-raised in the main process
                remote.send(("error", error))
        elif cmd == "close":
            venv.close()
            remote.close()
            break


def default_workers() -> int:
    """Worker processes when none are asked for: ``$LASER_N_WORKERS`` (set by the sweep's Ray
    executor to the CPUs a run declared), else one per core."""
    return int(os.environ.get("LASER_N_WORKERS") or os.cpu_count() or 1)


class WorkerVecEnv(VecEnv):
    """``len(env_fns)`` envs in ``n_workers`` processes (default ``min(len(env_fns), default_workers())``).

    Args:
        env_fns: picklable thunks that build one env each (robosuite objects do not pickle).
        n_workers: worker processes; envs are split into contiguous, near-equal blocks.
        start_method: multiprocessing start method ("fork" starts 16 Door envs fastest).
    """

    def __init__(self, env_fns: list[Callable[[], gym.Env]], n_workers: int | None = None,
                 start_method: str = "fork"):
        n_envs = len(env_fns)
        n_workers = min(n_envs, n_workers or default_workers())
        if n_workers < 1:
            raise ValueError("WorkerVecEnv needs at least one env")
        self.blocks = [b for b in np.array_split(np.arange(n_envs), n_workers) if len(b)]
        ctx = mp.get_context(start_method)
        self.remotes, self.processes = [], []
        for block in self.blocks:
            remote, work_remote = ctx.Pipe()
            fns = CloudpickleWrapper([env_fns[i] for i in block])
            process = ctx.Process(target=_worker, args=(work_remote, remote, fns), daemon=True)
            process.start()
            work_remote.close()
            self.remotes.append(remote)
            self.processes.append(process)
        self.waiting, self.closed = False, False
        # Called in step_wait while the workers simulate: SAC's gradient updates run here
        # (agents.OverlappedUpdates), so the learner's core is not idle during simulation.
        self.before_wait: Callable[[], None] | None = None
        self.remotes[0].send(("spaces", None))
        observation_space, action_space = self.remotes[0].recv()
        super().__init__(n_envs, observation_space, action_space)  # asks the workers for render_mode

    # ------------------------------------------------------------------ stepping

    def step_async(self, actions: np.ndarray) -> None:
        for remote, block in zip(self.remotes, self.blocks):
            remote.send(("step", actions[block]))
        self.waiting = True

    def step_wait(self):
        if self.before_wait is not None:
            self.before_wait()
        results = [remote.recv() for remote in self.remotes]
        self.waiting = False
        obs = np.concatenate([r[0] for r in results])
        rews = np.concatenate([r[1] for r in results])
        dones = np.concatenate([r[2] for r in results])
        infos = [info for r in results for info in r[3]]
        self.reset_infos = [info for r in results for info in r[4]]
        return obs, rews, dones, infos

    def reset(self):
        for remote, block in zip(self.remotes, self.blocks):
            remote.send(("reset", ([self._seeds[i] for i in block], [self._options[i] for i in block])))
        results = [remote.recv() for remote in self.remotes]
        self._reset_seeds()
        self._reset_options()
        self.reset_infos = [info for r in results for info in r[1]]
        return np.concatenate([r[0] for r in results])

    def close(self) -> None:
        if self.closed:
            return
        if self.waiting:
            for remote in self.remotes:
                remote.recv()
        for remote in self.remotes:
            remote.send(("close", None))
        for process in self.processes:
            process.join()
        self.closed = True

    # ------------------------------------------------------------------ attribute access

    def _call(self, indices: VecEnvIndices, name: str, *args, **kwargs) -> list[Any]:
        """Call DummyVecEnv method ``name`` with local ``indices`` on each worker that holds some."""
        targets = set(self._get_indices(indices))
        calls = []
        for remote, block in zip(self.remotes, self.blocks):
            local = [j for j, i in enumerate(block) if i in targets]
            if local:
                remote.send(("call", (name, args, {**kwargs, "indices": local})))
                calls.append(remote)
        out: list[Any] = []
        for remote in calls:
            status, value = remote.recv()
            if status == "error":
                raise value
            out.extend(value or [])
        return out

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        return self._call(indices, "get_attr", attr_name)

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        self._call(indices, "set_attr", attr_name, value)

    def env_method(self, method_name: str, *method_args, indices: VecEnvIndices = None, **method_kwargs) -> list[Any]:
        return self._call(indices, "env_method", method_name, *method_args, **method_kwargs)

    def env_is_wrapped(self, wrapper_class: type[gym.Wrapper], indices: VecEnvIndices = None) -> list[bool]:
        return self._call(indices, "env_is_wrapped", wrapper_class)

    def get_images(self) -> Sequence[np.ndarray | None]:
        return self.env_method("render")


class OverlappedUpdates:
    """Mixin for SB3's SAC: a vector step's gradient updates run while the workers simulate it.

    stable-baselines3 steps the envs, adds the ``n_envs`` new transitions, then runs its
    ``gradient_steps`` updates, so on a 2-core machine the learner idles while the workers simulate
    and the workers idle while it learns. With a ``vecenv.WorkerVecEnv`` (its ``before_wait`` hook)
    the updates of a vector step run between sending the actions and receiving the results.
    The number of updates, every hyperparameter and the acting policy's freshness are SB3's; the one
    difference is that an update samples the replay buffer before that vector step's ``n_envs``
    transitions are added (a lag of one vector step: 16 of the >= 2,000 transitions it samples
    from). ``overlap_updates = False`` (SACConfig) keeps SB3's order; other VecEnvs always do.
    """

    def __init__(self, *args: Any, overlap_updates: bool = False, **kwargs: Any):
        self.overlap_updates = overlap_updates
        super().__init__(*args, **kwargs)

    def learn(self, *args: Any, **kwargs: Any):
        if not (self.overlap_updates and hasattr(self.env, "before_wait")):
            return super().learn(*args, **kwargs)
        import torch

        self.env.before_wait = self._overlapped_train
        self.train = _no_train  # SB3's loop trains after each vector step; these updates already ran
        threads = torch.get_num_threads()
        # The workers fill the other cores while the updates run: a second torch thread would only
        # contend with them (measured on 2 cores: 1 thread 503 env steps/s, 2 threads 351).
        torch.set_num_threads(1)
        try:
            return super().learn(*args, **kwargs)
        finally:
            torch.set_num_threads(threads)
            self.env.before_wait = None
            del self.train

    def _overlapped_train(self) -> None:
        # SB3 trains after a vector step once num_timesteps > learning_starts; num_timesteps grows
        # by n_envs only after env.step returns, so the same condition here counts this step.
        if self.num_timesteps + self.n_envs > self.learning_starts and self.gradient_steps > 0:
            type(self).train(self, gradient_steps=self.gradient_steps, batch_size=self.batch_size)

    def _excluded_save_params(self) -> list[str]:
        return [*super()._excluded_save_params(), "train"]


def _no_train(*args: Any, **kwargs: Any) -> None:
    return None


def _build_env(task: str, seed: int | None, overrides: dict[str, Any], laser_path: str | None,
               lean: bool = True) -> gym.Env:
    env = make_env(task, seed, lean=lean, **overrides)
    if laser_path is None:
        return env
    from laser_lib.wrappers import wrap_with_laser

    return wrap_with_laser(env, laser_path)


def _env_thunk(task: str, seed: int | None, overrides: dict[str, Any],
               laser_path: str | None = None, lean: bool = True) -> Callable[[], gym.Env]:
    # Robosuite objects do not pickle: each worker builds its env from this picklable thunk.
    return partial(_build_env, task, seed, overrides, laser_path, lean)


VEC_ENVS = ("workers", "subproc", "dummy")


def make_vec_env(task: str, n_envs: int = 16, seed: int | None = 0, vec_env: str = "workers",
                 start_method: str | None = "fork", laser_path: str | None = None, lean: bool = True,
                 n_workers: int | None = None, **overrides: Any):
    """``n_envs`` copies of ``task`` in a stable-baselines3 VecEnv (the paper ran 16 in parallel).

    Env ``i`` is seeded with ``seed + i``. ``vec_env`` is one of

    - ``"workers"`` (default): ``WorkerVecEnv``, one process per core (or
      ``n_workers``), each stepping its block of envs in turn;
    - ``"subproc"``: stable-baselines3's ``SubprocVecEnv``, one process per env;
    - ``"dummy"``: all envs in this process (fast start; smoke runs and tests).

    ``start_method`` is the subprocess start method: "fork" by default (16 Door processes start
    in ~23 s instead of ~40 s with SB3's forkserver default, measured on 2 cores, since forked
    workers need not re-import torch and robosuite; each still builds its envs from thunks);
    ``None`` = stable-baselines3's default. ``lean=False`` steps with robosuite's own ``env.step``
    instead of ``laser_lib.fastsim.LeanStep`` (same results, slower). With ``laser_path`` (a LASER
    checkpoint) every env is wrapped in ``LatentActionWrapper`` inside its worker. Overrides and
    the checkpoint are validated here, before any worker starts.
    """
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    resolve_params(task, overrides)
    if n_envs < 1:
        raise ValueError(f"n_envs must be >= 1, got {n_envs}")
    if vec_env not in VEC_ENVS:
        raise ValueError(f"vec_env must be one of {VEC_ENVS}, got {vec_env!r}")
    if laser_path is not None:
        from laser_lib.laser import Laser
        from laser_lib.wrappers import check_laser_fits_task

        check_laser_fits_task(Laser.load(laser_path), task)
    thunks = [_env_thunk(task, None if seed is None else seed + i, overrides, laser_path, lean)
              for i in range(n_envs)]
    if vec_env == "workers":
        venv = WorkerVecEnv(thunks, n_workers=n_workers, start_method=start_method or "fork")
    elif vec_env == "subproc":
        venv = SubprocVecEnv(thunks, start_method=start_method)
    else:
        venv = DummyVecEnv(thunks)
    if seed is not None:
        venv.seed(seed)
    return venv
