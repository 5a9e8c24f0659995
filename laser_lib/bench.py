"""Training-throughput benchmark: ``python -m laser_lib.bench`` (or ``make throughput``).

For each task it measures, in one process and one run, env steps per second of

(a) ``raw``: ``mujoco.mj_step`` on the task's own MuJoCo model, no Python control, converted to
    env-step equivalents (substeps per control step: 20 on Door, 5 on Wipe) and multiplied by
    the core count: what the physics alone allows on this machine;
(b) ``stock``: stable-baselines3's ``SubprocVecEnv`` (one process per env) of robosuite envs
    as robosuite makes them for training (no renderer, no camera observations, its default
    ``hard_reset=True``), stepped by robosuite's own ``env.step`` (``lean=False``), and
    stable-baselines3's SAC; ``stock_soft`` is the same with the project's soft resets
    (``hard_reset=False``), to show how much of the ratio the resets make;
(a') ``physics_only``: the same ``WorkerVecEnv`` and SAC as (c), but each env is the task's MuJoCo
    model under bare ``mj_step`` behind the task's spaces (``PhysicsOnlyEnv``): what training
    would reach if robosuite's per-step Python (controllers, reward, observables) cost nothing;
``single_stock`` / ``single_project``: one env stepped by robosuite's ``env.step`` and by
    ``fastsim.LeanStep``, alternating blocks of random actions (the step alone, no vec env);
(c) ``project``: the project's default path, ``WorkerVecEnv`` (one process per core) of envs
    stepped by ``fastsim.LeanStep``, and for SAC the project's ``agents.CheckedSAC`` whose updates
    run while the workers simulate (``vecenv.OverlappedUpdates``); ``project_sequential`` is the
    same with SB3's update order, to show what the overlap adds;

each under uniform random actions and under SAC training (the project's SAC settings with one
gradient update per vector step, timed only after ``learning_starts``). All paths build the task's
envs without a renderer (soft resets except (b)'s) and run from this process with the same torch
settings and SAC hyperparameters. (b) and (c) are measured in alternating rounds with both vec
envs alive (``run``), so a drift of the machine's speed falls on both. Results go to
``results/benchmarks/throughput.csv`` and ``throughput.md`` with the machine's core count.

``--parts study``: the study's own workload, 16 envs and 8 updates per vector step
(update-to-data 1/2), where SAC's updates, not the simulation, set the pace (``study_workload``):
stock (b), the project's path with SB3's ``SAC.train`` (before ``sac.LeanUpdate``) and the
project's path now, in alternating rounds, with the hours the study profile costs at each rate;
and ``update_timing``, milliseconds per update of the same three SACs alone on a fixed buffer, in
alternating blocks. Results: ``study_throughput.csv``/``.md`` and ``sac_updates.csv``.
``--parts study2``: the same workload for the second study's two update paths, ``sac.LeanUpdate``
(the first study's) and ``sac.PairedUpdate`` (bitwise the same update), in alternating rounds,
with the hours of its 38M env steps on each, and ms/update (wall and thread CPU time) of each
alone and of ``GemmOnly`` (the updates' matrix products alone, the floor of this arithmetic) in
alternating blocks. Results: ``study2_throughput.csv``/``.md`` and ``study2_updates.csv``.
``--parts bf16``: ``bf16_comparison``, the bf16 experiment against the fp32 update.
"""

from __future__ import annotations

import argparse
import math
import os
import platform
import sys
import time
from functools import partial
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pandas as pd

from laser_lib.envs import TASKS, make_env
from laser_lib.vecenv import make_vec_env

PATHS = {  # name -> make_vec_env keywords
    "stock": {"vec_env": "subproc", "lean": False, "hard_reset": True},
    "stock_soft": {"vec_env": "subproc", "lean": False},
    "project": {"vec_env": "workers", "lean": True},
}
SAC_RUNS = {  # path -> [(row name, project SAC with overlapped updates?)]; None = SB3's own SAC
    "stock": [("stock", None)],
    "stock_soft": [("stock_soft", None)],
    "project": [("project_sequential", False), ("project", True)],
}


def raw_physics(task: str, substeps: int = 4000) -> dict[str, Any]:
    """(a): env-step equivalents/s of bare ``mj_step`` on ``task``'s model, all cores."""
    import mujoco

    env = make_env(task, seed=0)
    model, data = env.sim_env.sim.model._model, env.sim_env.sim.data._data
    per_env_step = int(env.sim_env.control_timestep / env.sim_env.model_timestep)
    t0 = time.perf_counter()
    for _ in range(substeps):
        mujoco.mj_step(model, data)
    wall = time.perf_counter() - t0
    env.close()
    cores = os.cpu_count() or 1
    steps = substeps / per_env_step
    return _row(task, "raw", "physics", 1, steps, wall, scale=cores,
                note=f"{per_env_step} substeps per env step; one core x {cores}")


class PhysicsOnlyEnv(gym.Env):
    """``task``'s MuJoCo model stepped by bare ``mj_step`` (its substeps per control step), with the
    task's observation and action spaces, zero reward and the task's horizon; the observation is
    zeros but for the arm's joint positions. Only a cost model for (a'): SAC learns nothing here."""

    def __init__(self, task: str, seed: int):
        import mujoco

        self._mj_step, self._mj_forward = mujoco.mj_step, mujoco.mj_forward
        self._task_env = make_env(task, seed=seed)  # owns the model and data
        sim_env = self._task_env.sim_env
        self.observation_space, self.action_space = self._task_env.observation_space, self._task_env.action_space
        self.model, self.data = sim_env.sim.model._model, sim_env.sim.data._data
        self.substeps = int(sim_env.control_timestep / sim_env.model_timestep)
        self.horizon, self.t = sim_env.horizon, 0
        self.start = (self.data.qpos.copy(), self.data.qvel.copy())

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        self.data.qpos[:], self.data.qvel[:] = self.start
        self._mj_forward(self.model, self.data)
        self.t = 0
        return self._obs(), {}

    def step(self, action):
        for _ in range(self.substeps):
            self._mj_step(self.model, self.data)
        self.t += 1
        return self._obs(), 0.0, False, self.t >= self.horizon, {"is_success": False}

    def _obs(self) -> np.ndarray:
        obs = np.zeros(self.observation_space.shape, np.float32)
        obs[:7] = self.data.qpos[:7]
        return obs


def physics_only_vec_env(task: str, n_envs: int):
    """(a'): ``n_envs`` ``PhysicsOnlyEnv`` in the project's ``WorkerVecEnv``."""
    from laser_lib.vecenv import WorkerVecEnv

    return WorkerVecEnv([partial(PhysicsOnlyEnv, task, i) for i in range(n_envs)])


def random_actions(venv, vector_steps: int) -> tuple[int, float]:
    """Env steps and seconds of ``vector_steps`` vector steps of uniform random actions."""
    rng = np.random.default_rng(0)
    low, high = venv.action_space.low, venv.action_space.high
    venv.reset()
    actions = rng.uniform(low, high, size=(vector_steps, venv.num_envs, *low.shape)).astype(np.float32)
    venv.step(actions[0])  # first step after reset: not timed
    t0 = time.perf_counter()
    for a in actions[1:]:
        venv.step(a)
    return (vector_steps - 1) * venv.num_envs, time.perf_counter() - t0


def sac_training(venv, task: str, measured_steps: int, overlap: bool | None, seed: int = 0,
                 gradient_steps: int = 1, lean_update: bool = True, paired_critics: bool = True) -> tuple[int, float]:
    """Env steps and seconds of SAC training after ``learning_starts``, ``gradient_steps`` updates
    per vector step.

    ``overlap=None`` is stable-baselines3's own SAC with the project's hyperparameters; True/False
    the project's model exactly as training builds it (``agents._build_model``: CheckedSAC, fused
    Adam) with or without overlapped updates, its updates in ``sac.LeanUpdate`` (``lean_update``;
    with ``paired_critics`` in its batched-critics subclass ``sac.PairedUpdate``) or in SB3's
    ``SAC.train`` (the project's path before it).
    """
    from stable_baselines3 import SAC
    from stable_baselines3.common.callbacks import BaseCallback

    from laser_lib.agents import SACConfig, TrainConfig, _build_model

    warmup = 10 * venv.num_envs
    s = SACConfig(gradient_steps=gradient_steps, learning_starts=warmup,
                  buffer_size=warmup + measured_steps + 1024, overlap_updates=bool(overlap), lean_update=lean_update,
                  paired_critics=paired_critics)
    marks: dict[str, float] = {}

    class Timer(BaseCallback):
        def _on_step(self) -> bool:
            if "start" not in marks and self.model.num_timesteps >= warmup:
                marks["start"], marks["start_steps"] = time.perf_counter(), self.model.num_timesteps
            return True

    if overlap is None:
        model = SAC("MlpPolicy", venv, learning_rate=s.learning_rate, buffer_size=s.buffer_size,
                    learning_starts=s.learning_starts, batch_size=s.batch_size, tau=s.tau, gamma=s.gamma,
                    train_freq=1, gradient_steps=s.gradient_steps, ent_coef=s.ent_coef,
                    target_entropy=s.target_entropy, target_update_interval=s.target_update_interval,
                    policy_kwargs={"net_arch": list(s.net_arch)}, seed=seed, device="cpu", verbose=0)
    else:
        model = _build_model(TrainConfig(task=task, run_dir="bench", seed=seed, sac=s), venv)
    model.learn(total_timesteps=warmup + measured_steps, callback=Timer())
    return model.num_timesteps - int(marks["start_steps"]), time.perf_counter() - marks["start"]


def single_env(task: str, steps: int = 1000, block: int = 200) -> list[dict[str, Any]]:
    """One env, robosuite's step (``lean=False``) and LeanStep, in alternating blocks of random actions."""
    envs = {"single_stock": make_env(task, seed=0, lean=False), "single_project": make_env(task, seed=0)}
    actions = np.random.default_rng(0).uniform(-1, 1, (steps, *envs["single_project"].action_space.shape))
    walls = dict.fromkeys(envs, 0.0)
    for env in envs.values():
        env.reset(seed=0)
    for start in range(0, steps, block):
        for name, env in envs.items():
            t0 = time.perf_counter()
            for action in actions[start:start + block]:
                _, _, terminated, truncated, _ = env.step(action)
                if terminated or truncated:
                    env.reset()
            walls[name] += time.perf_counter() - t0
    return [_row(task, name, "random", 1, steps, wall, note="one env, no vec env")
            for name, wall in walls.items()]


def _row(task: str, path: str, workload: str, n_envs: int, steps: float, wall: float,
         scale: float = 1.0, note: str = "", round_: int = 0) -> dict[str, Any]:
    return {"task": task, "path": path, "workload": workload, "round": round_, "n_envs": n_envs,
            "env_steps": int(steps), "wall_s": round(wall, 3), "env_steps_per_s": round(scale * steps / wall, 1),
            "cpu_count": os.cpu_count(), "note": note}


def _measure(task: str, path: str, venv, sac_runs: list, n_envs: int, random_steps: int, sac_steps: int,
             round_: int = 0) -> list[dict[str, Any]]:
    """Rows of random actions then each SAC run of ``sac_runs`` [(row name, overlap)] on ``venv``."""
    steps, wall = random_actions(venv, max(2, random_steps // n_envs))
    rows = [_row(task, path, "random", n_envs, steps, wall, round_=round_)]
    for name, overlap in sac_runs:
        steps, wall = sac_training(venv, task, sac_steps, overlap)
        note = "1 update per vector step" + ("" if overlap is None else ", fused Adam")
        note += ", overlapped" if overlap else ""
        rows.append(_row(task, name, "sac", n_envs, steps, wall, note=note, round_=round_))
    return rows


def run(tasks: list[str], n_envs: int, random_steps: int, sac_steps: int, rounds: int = 2,
        bar=None) -> pd.DataFrame:
    """All measurements for ``tasks``: one row per (task, path, workload, round).

    (a), (a') and ``stock_soft`` are measured once; (b) and (c) ``rounds`` times, alternating
    stock and project with both vec envs alive, so that a drift in this shared machine's speed
    (runs differ by up to ~20%) falls on both paths alike.
    """
    rows = []
    for task in tasks:
        rows.append(raw_physics(task))
        rows += single_env(task)
        venv = physics_only_vec_env(task, n_envs)
        rows += _measure(task, "physics_only", venv, [("physics_only", True)], n_envs, random_steps, sac_steps)
        venv.close()
        venv = make_vec_env(task, n_envs=n_envs, seed=0, **PATHS["stock_soft"])
        rows += _measure(task, "stock_soft", venv, SAC_RUNS["stock_soft"], n_envs, random_steps, sac_steps)
        venv.close()
        venvs = {path: make_vec_env(task, n_envs=n_envs, seed=0, **PATHS[path]) for path in ("stock", "project")}
        for r in range(rounds):
            for path, venv in venvs.items():
                rows += _measure(task, path, venv, SAC_RUNS[path], n_envs, random_steps, sac_steps, round_=r)
        for venv in venvs.values():
            venv.close()
        if bar is not None:
            bar.update()
    return pd.DataFrame(rows)


def ratios(table: pd.DataFrame) -> pd.DataFrame:
    """Per (task, workload): env steps/s of each path pooled over its rounds (all steps / all
    seconds), project/stock, project/raw, project/physics-only, and project/stock per round."""
    grouped = table.groupby(["task", "path", "workload"])
    rate = (grouped["env_steps"].sum() / grouped["wall_s"].sum()).round(1)
    per_round = table.set_index(["task", "path", "workload", "round"])["env_steps_per_s"].sort_index()
    out = []
    for task in table["task"].unique():
        raw = table.loc[(table["task"] == task) & (table["path"] == "raw"), "env_steps_per_s"].iloc[0]
        for workload, path in (("random", "project"), ("sac", "project_sequential"), ("sac", "project")):
            stock, soft = rate[(task, "stock", workload)], rate[(task, "stock_soft", workload)]
            project, ceiling = rate[(task, path, workload)], rate[(task, "physics_only", workload)]
            rounds = sorted(table.loc[(table["task"] == task) & (table["path"] == path), "round"].unique())
            each = [per_round[(task, path, workload, r)] / per_round[(task, "stock", workload, r)] for r in rounds]
            out.append({"task": task, "workload": workload, "project path": path, "stock (b)": stock,
                        "project (c)": project, "raw physics (a)": raw, "(c)/(b)": round(project / stock, 2),
                        "(c)/(b) per round": " ".join(f"{x:.2f}" for x in each),
                        "(c)/(a)": round(project / raw, 2), "physics only (a')": ceiling,
                        "(a')/(b)": round(ceiling / stock, 2), "(c)/(a')": round(project / ceiling, 2),
                        "stock_soft": soft, "(c)/stock_soft": round(project / soft, 2)})
    return pd.DataFrame(out)


# --------------------------------------------------------------------------------------------
# The study's workload: 16 envs, 8 updates per vector step (update-to-data 1/2)
# --------------------------------------------------------------------------------------------

STUDY_RUNS = {  # row name -> (vec env of PATHS, overlapped updates (None = SB3's own SAC), lean_update,
    #                        paired_critics)
    "stock": ("stock", None, False, False),  # (b): SubprocVecEnv of robosuite envs, SB3's SAC
    "project_sb3_train": ("project", True, False, False),  # the project's path before sac.LeanUpdate
    "project_lean": ("project", True, True, False),  # the path of the first study (sac.LeanUpdate)
}
STUDY_ENV_STEPS = 20_000_000  # the study profile's env steps (issue 19's estimate)


def study_workload(tasks: list[str], n_envs: int, gradient_steps: int, sac_steps: int, rounds: int,
                   bar=None, runs: dict | None = None) -> pd.DataFrame:
    """Env steps/s of SAC training at the study's workload for each of ``runs`` (``STUDY_RUNS``).

    ``gradient_steps`` updates per vector step of ``n_envs`` envs (the study: 8 on 16, i.e.
    update-to-data 1/2), ``sac_steps`` env steps timed per run after the warm-up. The runs
    alternate within each of ``rounds`` rounds (order reversed every other round) on vec envs
    that stay alive, so a drift of the shared machine's speed falls on all of them.
    """
    runs = STUDY_RUNS if runs is None else runs
    rows = []
    for task in tasks:
        venvs = {path: make_vec_env(task, n_envs=n_envs, seed=0, **PATHS[path])
                 for path in sorted({spec[0] for spec in runs.values()})}
        for r in range(rounds):
            for name in list(runs)[:: 1 if r % 2 == 0 else -1]:
                path, overlap, lean, paired = runs[name]
                steps, wall = sac_training(venvs[path], task, sac_steps, overlap, gradient_steps=gradient_steps,
                                           lean_update=lean, paired_critics=paired)
                rows.append(_row(task, name, "sac_study", n_envs, steps, wall, round_=r,
                                 note=f"{gradient_steps} updates per vector step"))
        for venv in venvs.values():
            venv.close()
        if bar is not None:
            bar.update()
    return pd.DataFrame(rows)


def update_timing(task: str, blocks: int, calls_per_block: int, gradient_steps: int = 8,
                  builds: dict | None = None, gemm_floor: bool = False, lockstep: tuple[int, ...] = ()) -> pd.DataFrame:
    """Milliseconds per SAC update on a fixed buffer, the SAC alone (no envs stepping).

    Three models on ``task``'s spaces with the project's SAC settings (batch 128, [256, 256]) and
    the same random buffer: stable-baselines3's SAC (its train, plain Adam), the project's
    CheckedSAC with SB3's train (fused Adam; the path before ``sac.LeanUpdate``) and with
    ``LeanUpdate``. Each block runs ``calls_per_block`` train calls of ``gradient_steps`` updates
    per model, the models in turn; one row per (model, block). Block 0 is a warm-up, not timed.
    ``builds`` (name -> (SAC class, constructor keywords)) replaces the three models. Each row has
    the block's wall time and this thread's CPU time (``time.thread_time``: what the update itself
    cost, less what other processes on the machine took from it). ``gemm_floor`` adds the row
    ``gemm_only``: the matrix products of the same updates alone (``GemmOnly``), in turn with them;
    each K of ``lockstep`` the row ``lockstep_K`` (``LockstepProbe``), whose ``updates`` count
    seed-updates (K per lockstep update).
    """
    import torch
    from stable_baselines3 import SAC
    from stable_baselines3.common.logger import configure
    from stable_baselines3.common.vec_env import DummyVecEnv

    from laser_lib.agents import CheckedSAC, SACConfig, _optimizer_kwargs

    env = make_env(task, seed=0)
    spaces = (env.observation_space, env.action_space)
    env.close()
    s = SACConfig()
    builds = builds or {"stock": (SAC, {}), "project_sb3_train": (CheckedSAC, {"lean_update": False}),
                        "project_lean": (CheckedSAC, {"lean_update": True, "paired_critics": False})}
    models = {}
    for name, (cls, extra) in builds.items():
        policy_kwargs = {"net_arch": list(s.net_arch), **({} if cls is SAC else _optimizer_kwargs(s))}
        model = cls("MlpPolicy", DummyVecEnv([partial(_SpacesEnv, *spaces)] * 16), buffer_size=16 * 1024,
                    learning_rate=s.learning_rate, batch_size=s.batch_size, tau=s.tau, gamma=s.gamma,
                    target_update_interval=s.target_update_interval, policy_kwargs=policy_kwargs, seed=0,
                    device="cpu", **extra)
        model.set_logger(configure(None, [""]))
        _fill_buffer(model.replay_buffer, np.random.default_rng(1))
        models[name] = model
    if gemm_floor:
        models["gemm_only"] = GemmOnly(spaces[0].shape[0], spaces[1].shape[0], s.net_arch, s.batch_size)
    for k in lockstep:
        models[f"lockstep_{k}"] = LockstepProbe(k, spaces[0].shape[0], spaces[1].shape[0], s.net_arch, s.batch_size)
    rows, threads = [], torch.get_num_threads()
    torch.set_num_threads(1)  # as in training, where the learner's updates run on one thread
    for block in range(blocks + 1):
        for name, model in models.items():
            t0, c0 = time.perf_counter(), time.thread_time()
            for _ in range(calls_per_block):
                model.train(gradient_steps, s.batch_size)
            wall, cpu = time.perf_counter() - t0, time.thread_time() - c0
            if block:
                updates = calls_per_block * gradient_steps * getattr(model, "seeds", 1)
                rows.append({"task": task, "path": name, "block": block, "updates": updates,
                             "wall_s": round(wall, 4), "ms_per_update": round(1e3 * wall / updates, 3),
                             "cpu_s": round(cpu, 4), "cpu_ms_per_update": round(1e3 * cpu / updates, 3),
                             "cpu_count": os.cpu_count()})
    torch.set_num_threads(threads)
    return pd.DataFrame(rows)


class GemmOnly:
    """The matrix products of ``sac.PairedUpdate``'s SAC updates and nothing else: the same shapes
    (batch B, observation O, action A, hidden sizes, two critics batched), on fixed random
    operands. ``train(n, _)`` runs those of n updates: what an update costs if everything but its
    matrix products were free (the floor no update path of this arithmetic goes below)."""

    def __init__(self, obs_dim: int, action_dim: int, hidden: tuple[int, ...], batch: int, critics: int = 2):
        import torch

        r = torch.randn
        a_sizes, c_sizes = [obs_dim, *hidden], [obs_dim + action_dim, *hidden]
        self.actor = [r(n, k) for k, n in zip(a_sizes, a_sizes[1:])]  # trunk weights (out, in)
        self.heads = [r(action_dim, hidden[-1]) for _ in range(2)]  # mean, log-std
        self.critic = [r(critics, n, k) for k, n in zip(c_sizes, [*c_sizes[1:], 1])]  # (C, out, in)
        self.a_in = [r(batch, k) for k in a_sizes]  # layer inputs / gradients at each width
        self.c_in = [r(critics, batch, k) for k in [*c_sizes, 1]]
        self.g_head = r(batch, action_dim)

    def _one_update(self) -> None:
        import torch

        for _ in range(2):  # the actor on obs and on next_obs
            for w, x in zip(self.actor, self.a_in):
                torch.mm(x, w.t())
            for w in self.heads:
                torch.mm(self.a_in[-1], w.t())
        for _ in range(3):  # target critics, critics on (obs, action), critics on (obs, actor's action)
            for w, x in zip(self.critic, self.c_in):
                torch.bmm(x, w.transpose(1, 2))
        for j in range(len(self.critic) - 1, -1, -1):  # critic loss: weight gradients, hidden gradients
            torch.bmm(self.c_in[j + 1].transpose(1, 2), self.c_in[j])
            if j:
                torch.bmm(self.c_in[j + 1], self.critic[j])
        for j in range(len(self.critic) - 1, -1, -1):  # actor loss through the critics: input gradients
            torch.bmm(self.c_in[j + 1], self.critic[j])
        for w in self.heads:  # actor loss: head and trunk weight and input gradients
            torch.mm(self.g_head.t(), self.a_in[-1])
            torch.mm(self.g_head, w)
        for j in range(len(self.actor) - 1, -1, -1):
            torch.mm(self.a_in[j + 1].t(), self.a_in[j])
            if j:
                torch.mm(self.a_in[j + 1], self.actor[j])

    def train(self, gradient_steps: int, batch_size: int) -> None:
        for _ in range(gradient_steps):
            self._one_update()


class LockstepProbe:
    """A cost model of K seeds' SAC updates in lockstep, for measuring, not for training.

    One process holds K seeds' actors and 2K critics (and targets) as stacked weights (K, out, in) /
    (2K, out, in); one update of all K is each layer one ``baddbmm`` over seeds (and critics),
    losses summed over seeds (so each seed's gradients are its own), one fused Adam step per
    network group over all seeds, Polyak with ``_foreach`` kernels, and the replay sample one
    gather from K random buffers. The same maths per seed as SB3's SAC (batch, sizes, losses,
    target entropy -A, tanh-Gaussian, clipped double Q) but not the same numbers (its own random
    streams and initial weights), and no envs, no checks: it times what the dispatch costs when K
    seeds share it. ``seeds`` = K seed-updates per update.
    """

    def __init__(self, seeds: int, obs_dim: int, action_dim: int, hidden: tuple[int, ...], batch: int,
                 buffer_rows: int = 16 * 1024):
        import torch

        def param(*shape):
            return torch.nn.Parameter(torch.randn(*shape) * 0.05)

        def mlp(groups: int, sizes: list[int]) -> list:
            return [p for k, n in zip(sizes, sizes[1:]) for p in (param(groups, n, k), param(groups, 1, n))]

        self.seeds, self.batch, self.action_dim = seeds, batch, action_dim
        self.actor = mlp(seeds, [obs_dim, *hidden, 2 * action_dim])  # mean and log-std from one last layer
        self.critic = mlp(2 * seeds, [obs_dim + action_dim, *hidden, 1])
        self.target = [p.detach().clone() for p in self.critic]
        self.log_ent_coef = torch.nn.Parameter(torch.zeros(seeds, 1, 1))
        self.optimizers = [torch.optim.Adam(ps, lr=5e-4, fused=True) for ps in (self.actor, self.critic)]
        self.ent_optimizer = torch.optim.Adam([self.log_ent_coef], lr=5e-4)
        rng = np.random.default_rng(0)
        dims = {"obs": obs_dim, "next_obs": obs_dim, "actions": action_dim, "rewards": 1, "dones": 1}
        self.buffer = {k: rng.standard_normal((seeds, buffer_rows, d)).astype(np.float32) for k, d in dims.items()}

    @staticmethod
    def _mlp(params: list, x):
        import torch

        for j in range(0, len(params), 2):
            x = torch.baddbmm(params[j + 1], x, params[j].transpose(1, 2))
            x = x.relu() if j + 2 < len(params) else x
        return x

    def _actor(self, obs):
        import torch

        out = self._mlp(self.actor, obs)
        mean, log_std = out[..., :self.action_dim], out[..., self.action_dim:].clamp(-20, 2)
        std = log_std.exp()
        gaussian = mean + torch.randn_like(mean) * std
        log_prob = (-((gaussian - mean) ** 2) / (2 * std**2) - std.log() - 0.5 * math.log(2 * math.pi)).sum(-1, keepdim=True)
        action = torch.tanh(gaussian)
        return action, log_prob - torch.log(1 - action**2 + 1e-6).sum(-1, keepdim=True)

    def _q(self, params: list, obs, actions):
        import torch

        x = torch.cat([obs, actions], -1).repeat_interleave(2, 0)  # (2K, B, in): each seed's two critics
        return self._mlp(params, x).view(self.seeds, 2, self.batch, 1)

    def _update(self, gradient_step: int) -> None:
        import torch

        rows = np.random.randint(0, next(iter(self.buffer.values())).shape[1], size=(self.seeds, self.batch))
        t = {k: torch.from_numpy(np.take_along_axis(v, rows[..., None], 1)) for k, v in self.buffer.items()}
        actions_pi, log_prob = self._actor(t["obs"])
        ent_coef = self.log_ent_coef.detach().exp()
        ent_loss = -(self.log_ent_coef * (log_prob - self.action_dim).detach()).mean((1, 2)).sum()
        self.ent_optimizer.zero_grad()
        ent_loss.backward()
        self.ent_optimizer.step()
        with torch.no_grad():
            next_actions, next_log_prob = self._actor(t["next_obs"])
            next_q = self._q(self.target, t["next_obs"], next_actions).min(1).values - ent_coef * next_log_prob
            target_q = t["rewards"] + (1 - t["dones"]) * 0.99 * next_q
        q = self._q(self.critic, t["obs"], t["actions"])
        critic_loss = 0.5 * ((q - target_q.unsqueeze(1)) ** 2).mean((2, 3)).sum()  # summed over seeds
        self.optimizers[1].zero_grad()
        critic_loss.backward()
        self.optimizers[1].step()
        for p in self.critic:
            p.requires_grad_(False)
        actor_loss = (ent_coef * log_prob - self._q(self.critic, t["obs"], actions_pi).min(1).values).mean((1, 2)).sum()
        self.optimizers[0].zero_grad()
        actor_loss.backward()
        self.optimizers[0].step()
        for p in self.critic:
            p.requires_grad_(True)
        if gradient_step % 5 == 0:
            with torch.no_grad():
                torch._foreach_mul_(self.target, 0.995)
                torch._foreach_add_(self.target, self.critic, alpha=0.005)

    def train(self, gradient_steps: int, batch_size: int) -> None:
        for g in range(gradient_steps):
            self._update(g)


class _SpacesEnv(gym.Env):
    """An env with the given spaces whose steps are never timed (update_timing fills the buffer)."""

    def __init__(self, observation_space: gym.Space, action_space: gym.Space):
        self.observation_space, self.action_space = observation_space, action_space

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        return np.zeros(self.observation_space.shape, np.float32), {}

    def step(self, action):
        return np.zeros(self.observation_space.shape, np.float32), 0.0, False, False, {}


def _fill_buffer(buffer, rng: np.random.Generator) -> None:
    """A full replay buffer of standard-normal observations/rewards and uniform actions."""
    for name in ("observations", "next_observations", "rewards"):
        getattr(buffer, name)[:] = rng.standard_normal(getattr(buffer, name).shape)
    buffer.actions[:] = rng.uniform(-1, 1, buffer.actions.shape)
    buffer.dones[:] = rng.random(buffer.dones.shape) < 0.004  # ~1 episode end per 250 steps
    buffer.full = True


def study_ratios(table: pd.DataFrame, updates: pd.DataFrame, study_env_steps: int = STUDY_ENV_STEPS) -> pd.DataFrame:
    """Per task: env steps/s of each study run pooled over rounds (all steps / all seconds),
    lean/before, lean/stock and before/stock pooled and per round, the study profile's hours at
    each pooled rate, and the mean milliseconds per update of ``update_timing`` with its ratios."""
    grouped = table.groupby(["task", "path"])
    rate = grouped["env_steps"].sum() / grouped["wall_s"].sum()
    per_round = table.set_index(["task", "path", "round"])["env_steps_per_s"].sort_index()
    out = []
    for task in table["task"].unique():
        rounds = sorted(table.loc[table["task"] == task, "round"].unique())
        row = {"task": task}
        for name in STUDY_RUNS:
            row[f"{name} env steps/s"] = round(rate[(task, name)], 1)
        for num, den in (("project_lean", "project_sb3_train"), ("project_lean", "stock"),
                         ("project_sb3_train", "stock")):
            row[f"{num}/{den}"] = round(rate[(task, num)] / rate[(task, den)], 2)
            row[f"{num}/{den} per round"] = " ".join(
                f"{per_round[(task, num, r)] / per_round[(task, den, r)]:.2f}" for r in rounds)
        for name in STUDY_RUNS:
            row[f"{name} h per {study_env_steps / 1e6:g}M"] = round(study_env_steps / rate[(task, name)] / 3600, 1)
        if len(updates) and task in set(updates["task"]):
            u = updates[updates["task"] == task].groupby("path")
            ms = u["wall_s"].sum() / u["updates"].sum() * 1e3
            for name in STUDY_RUNS:
                row[f"{name} ms/update"] = round(ms[name], 2)
            row["update sb3_train/lean"] = round(ms["project_sb3_train"] / ms["project_lean"], 2)
            row["update stock/lean"] = round(ms["stock"] / ms["project_lean"], 2)
        out.append(row)
    return pd.DataFrame(out)


def write_study(table: pd.DataFrame, updates: pd.DataFrame, out: Path, n_envs: int, gradient_steps: int,
                rounds: int) -> pd.DataFrame:
    """Write ``study_throughput.csv``, ``sac_updates.csv`` and ``study_throughput.md``; return the ratios."""
    summary = study_ratios(table, updates)
    table.to_csv(out / "study_throughput.csv", index=False)
    updates.to_csv(out / "sac_updates.csv", index=False)
    header = (f"# SAC throughput at the study's workload ({os.cpu_count()} cores, "
              f"{platform.processor() or platform.machine()}, {n_envs} envs, {gradient_steps} updates per "
              f"vector step)\n\nGenerated by `python -m laser_lib.bench --parts study`; env steps per second "
              f"of SAC training after the warm-up, {rounds} rounds alternating the three runs (order reversed "
              f"every other round). Rates pool each run's rounds (all env steps / all seconds); hours are "
              f"{STUDY_ENV_STEPS:,} env steps at that rate. ms/update: the SAC alone on a fixed buffer, the "
              f"three models in alternating blocks (`sac_updates.csv`). Load average of the machine when the "
              f"run ended (1, 5, 15 min): {' / '.join(f'{x:.1f}' for x in os.getloadavg())}.\n\n")
    _write_tables(out / "study_throughput.md", header, summary, table, updates)
    return summary


# --------------------------------------------------------------------------------------------
# The second study: the first study's update (sac.LeanUpdate) against sac.PairedUpdate
# --------------------------------------------------------------------------------------------

STUDY2_RUNS = {  # row name -> STUDY_RUNS' fields; both the project's path, overlapped
    "lean": ("project", True, True, False),  # sac.LeanUpdate: the first study's update
    "paired": ("project", True, True, True),  # sac.PairedUpdate (SACConfig defaults): the same numbers
}
STUDY2_ENV_STEPS = 38_000_000  # the second study's budget (issue 37)


def study2_update_timing(task: str, blocks: int, calls_per_block: int, gradient_steps: int = 8) -> pd.DataFrame:
    """``update_timing`` of LeanUpdate, PairedUpdate and their matrix products alone (``GemmOnly``)."""
    from laser_lib.agents import CheckedSAC

    builds = {name: (CheckedSAC, {"lean_update": lean, "paired_critics": paired})
              for name, (_, _, lean, paired) in STUDY2_RUNS.items()}
    return update_timing(task, blocks, calls_per_block, gradient_steps, builds=builds, gemm_floor=True)


def study2_ratios(table: pd.DataFrame, updates: pd.DataFrame, new: str = "paired", base: str = "lean",
                  study_env_steps: int = STUDY2_ENV_STEPS) -> pd.DataFrame:
    """Per task: env steps/s of ``base`` and ``new`` pooled over rounds, new/base pooled and per
    round, hours of ``study_env_steps`` on each, and ms/update (wall and thread CPU) of each and
    of ``gemm_only``, with new/base per block: the ratios of alternating rounds and blocks, so a
    change of the shared machine's load falls on both paths."""
    out = []
    for task in table["task"].unique():
        t = table[table["task"] == task]
        sums = t.groupby("path")[["env_steps", "wall_s"]].sum()
        rate = sums["env_steps"] / sums["wall_s"]
        per_round = t.set_index(["path", "round"])["env_steps_per_s"]
        rounds = sorted(t["round"].unique())
        row = {"task": task, f"{base} env steps/s": round(rate[base], 1), f"{new} env steps/s": round(rate[new], 1),
               f"{new}/{base}": round(rate[new] / rate[base], 3),
               f"{new}/{base} per round": " ".join(f"{per_round[(new, r)] / per_round[(base, r)]:.2f}" for r in rounds)}
        for name in (base, new):
            row[f"{name} h per {study_env_steps / 1e6:g}M"] = round(study_env_steps / rate[name] / 3600, 1)
        u = updates[updates["task"] == task]
        if len(u):
            sums = u.groupby("path")[["wall_s", "cpu_s", "updates"]].sum()
            for name in (base, new, "gemm_only"):
                row[f"{name} ms/update"] = round(1e3 * sums.loc[name, "wall_s"] / sums.loc[name, "updates"], 2)
                row[f"{name} CPU ms/update"] = round(1e3 * sums.loc[name, "cpu_s"] / sums.loc[name, "updates"], 2)
            row[f"update {base}/{new}"] = round(sums.loc[base, "wall_s"] / sums.loc[new, "wall_s"], 3)
            row[f"update {base}/{new} CPU"] = round(sums.loc[base, "cpu_s"] / sums.loc[new, "cpu_s"], 3)
            per_block = u.set_index(["path", "block"])["wall_s"]
            row[f"update {base}/{new} per block"] = " ".join(
                f"{per_block[(base, b)] / per_block[(new, b)]:.2f}" for b in sorted(u["block"].unique()))
            row[f"update {base}/gemm_only CPU"] = round(sums.loc[base, "cpu_s"] / sums.loc["gemm_only", "cpu_s"], 3)
        out.append(row)
    return pd.DataFrame(out)


def write_study2(table: pd.DataFrame, updates: pd.DataFrame, out: Path, n_envs: int, gradient_steps: int,
                 rounds: int, command: str) -> pd.DataFrame:
    """Write ``study2_throughput.csv``, ``study2_updates.csv`` and ``study2_throughput.md``."""
    summary = study2_ratios(table, updates)
    table.to_csv(out / "study2_throughput.csv", index=False)
    updates.to_csv(out / "study2_updates.csv", index=False)
    header = (f"# The second study's SAC update: LeanUpdate vs PairedUpdate ({os.cpu_count()} cores, "
              f"{platform.processor() or platform.machine()}, {n_envs} envs, {gradient_steps} updates per "
              f"vector step)\n\nGenerated by `{command}`. Env steps per second of SAC training (one run, "
              f"its two worker processes, updates overlapped, no evaluation) after the warm-up, {rounds} rounds "
              f"alternating the two paths (order reversed every other round); rates pool each path's rounds; "
              f"hours are {STUDY2_ENV_STEPS:,} env steps at that rate. ms/update: each update path alone on a "
              f"fixed buffer, and `gemm_only` (the same updates' matrix products alone), in alternating blocks "
              f"(`study2_updates.csv`); CPU ms is this thread's CPU time. Both paths give bitwise the same "
              f"weights (tests/test_agents.py). Load average of the machine when the run ended (1, 5, 15 "
              f"min): {' / '.join(f'{x:.1f}' for x in os.getloadavg())}.\n\n")
    _write_tables(out / "study2_throughput.md", header, summary, table, updates)
    return summary


def write_lockstep(updates: pd.DataFrame, out: Path, command: str) -> pd.DataFrame:
    """``lockstep_probe.csv``/``.md``: CPU and wall ms per (seed-)update of each row of ``updates``
    pooled over blocks, and LeanUpdate's over each (per block too); returns that summary."""
    rows = []
    for task, u in updates.groupby("task", sort=False):
        sums = u.groupby("path", sort=False)[["wall_s", "cpu_s", "updates"]].sum()
        per_block = u.set_index(["path", "block"])
        for name in sums.index:
            rows.append({"task": task, "path": name,
                         "ms per seed-update": round(1e3 * sums.loc[name, "wall_s"] / sums.loc[name, "updates"], 2),
                         "CPU ms per seed-update": round(1e3 * sums.loc[name, "cpu_s"] / sums.loc[name, "updates"], 2),
                         "lean/this CPU": round((sums.loc["lean", "cpu_s"] / sums.loc["lean", "updates"])
                                                / (sums.loc[name, "cpu_s"] / sums.loc[name, "updates"]), 3),
                         "lean/this CPU per block": " ".join(
                             f"{(per_block.loc[('lean', b), 'cpu_s'] / per_block.loc[('lean', b), 'updates']) / (per_block.loc[(name, b), 'cpu_s'] / per_block.loc[(name, b), 'updates']):.2f}"
                             for b in sorted(u["block"].unique()))})
    summary = pd.DataFrame(rows)
    updates.to_csv(out / "lockstep_probe.csv", index=False)
    header = (f"# K seeds' SAC updates in lockstep: a cost probe ({os.cpu_count()} cores, "
              f"{platform.processor() or platform.machine()})\n\nGenerated by `{command}`. ms per seed-update "
              f"of LeanUpdate, PairedUpdate and `bench.LockstepProbe` (K seeds' updates as one stacked update: "
              f"not SB3's numbers, no envs) on fixed buffers, in alternating blocks; CPU ms is this thread's "
              f"CPU time. Load average of the machine when the run ended (1, 5, 15 min): "
              f"{' / '.join(f'{x:.1f}' for x in os.getloadavg())}.\n\n")
    (out / "lockstep_probe.md").write_text(header + _markdown(summary) + "\n\n" + _markdown(updates) + "\n")
    return summary


# --------------------------------------------------------------------------------------------
# bf16 matmuls (sac.Bf16LeanUpdate): how far from the fp32 update, on a fixed buffer
# --------------------------------------------------------------------------------------------


def _fixed_buffer_model(task_spaces: tuple, seed: int = 0):
    """The project's CheckedSAC (SACConfig defaults) on ``task_spaces`` with a full random buffer;
    the same weights for the same ``seed`` (SB3 seeds torch in the constructor)."""
    from stable_baselines3.common.logger import configure
    from stable_baselines3.common.vec_env import DummyVecEnv

    from laser_lib.agents import CheckedSAC, SACConfig, _optimizer_kwargs

    s = SACConfig()
    model = CheckedSAC("MlpPolicy", DummyVecEnv([partial(_SpacesEnv, *task_spaces)] * 16), buffer_size=16 * 1024,
                       learning_rate=s.learning_rate, batch_size=s.batch_size, tau=s.tau, gamma=s.gamma,
                       target_update_interval=s.target_update_interval, seed=seed, device="cpu",
                       policy_kwargs={"net_arch": list(s.net_arch), **_optimizer_kwargs(s)})
    model.set_logger(configure(None, [""]))
    _fill_buffer(model.replay_buffer, np.random.default_rng(1))
    return model


def _run_updates(model, update_cls, updates: int, torch_seed: int, numpy_seed: int,
                 gradient_steps: int = 8) -> np.ndarray:
    """``updates`` updates of ``update_cls`` (in train calls of ``gradient_steps``, as training
    makes them); returns the losses (updates, 3): actor, critic, entropy coefficient."""
    import torch

    torch.manual_seed(torch_seed)
    np.random.seed(numpy_seed)
    losses = []
    update = update_cls(model)
    for g in range(updates):
        actor, critic, ent, _ = update.step(g % gradient_steps, model.batch_size)
        losses.append([float(actor), float(critic), float(ent)])
    return np.asarray(losses)


def bf16_comparison(task: str, updates: int = 1000, timing_blocks: int = 4, block_updates: int = 80) -> pd.DataFrame:
    """fp32 ``LeanUpdate`` vs ``Bf16LeanUpdate``: ``updates`` updates on one fixed buffer from the
    same weights and random streams; one row per quantity.

    Rows: relative error of each loss (mean over the updates of |l - l_fp32|, over the mean of
    |l_fp32|) and of the weights after the last update (||w - w_fp32|| over ||w_fp32 - w_0||, the
    distance the fp32 update moved them) for (i) bf16 and, as the scale of the update's own
    randomness, (ii) fp32 with another torch seed (other actor noise, same replay rows) and
    (iii) fp32 with other torch and NumPy seeds (other rows too). Then ms per update of fp32 and
    bf16 in ``timing_blocks`` alternating blocks of ``block_updates`` (one torch thread).
    """
    import torch

    from laser_lib.sac import Bf16LeanUpdate, LeanUpdate

    env = make_env(task, seed=0)
    spaces = (env.observation_space, env.action_space)
    env.close()
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    runs = {"fp32": (LeanUpdate, 0, 0), "bf16": (Bf16LeanUpdate, 0, 0),
            "fp32, other torch seed": (LeanUpdate, 1, 0), "fp32, other seeds": (LeanUpdate, 1, 1)}
    initial = _weights(_fixed_buffer_model(spaces))
    losses, weights = {}, {}
    for name, (cls, torch_seed, numpy_seed) in runs.items():
        model = _fixed_buffer_model(spaces)
        losses[name] = _run_updates(model, cls, updates, torch_seed, numpy_seed)
        weights[name] = _weights(model)
    rows = []
    for name in list(runs)[1:]:
        for i, loss in enumerate(("actor_loss", "critic_loss", "ent_coef_loss")):
            ref = losses["fp32"][:, i]
            err = np.abs(losses[name][:, i] - ref).mean() / np.abs(ref).mean()
            rows.append({"task": task, "run": name, "quantity": f"{loss} rel. error", "value": float(err)})
        for part, w in weights[name].items():
            moved = torch.linalg.vector_norm(weights["fp32"][part] - initial[part])
            err = torch.linalg.vector_norm(w - weights["fp32"][part]) / moved
            rows.append({"task": task, "run": name, "quantity": f"{part} weights rel. error", "value": float(err)})
    models = {"fp32": (_fixed_buffer_model(spaces), LeanUpdate), "bf16": (_fixed_buffer_model(spaces), Bf16LeanUpdate)}
    walls = dict.fromkeys(models, 0.0)
    for block in range(timing_blocks + 1):
        for name, (model, cls) in models.items():
            t0 = time.perf_counter()
            _run_updates(model, cls, block_updates, block, block)
            if block:  # block 0: warm-up
                walls[name] += time.perf_counter() - t0
    for name, wall in walls.items():
        rows.append({"task": task, "run": name, "quantity": "ms per update",
                     "value": 1e3 * wall / (timing_blocks * block_updates)})
    torch.set_num_threads(threads)
    return pd.DataFrame(rows)


def _weights(model) -> dict:
    """Flat fp32 copies of the actor's, critics', target critics' weights and log_ent_coef."""
    import torch

    flat = {part: torch.cat([p.detach().flatten() for p in getattr(model, part).parameters()]).clone()
            for part in ("actor", "critic", "critic_target")}
    flat["log_ent_coef"] = model.log_ent_coef.detach().flatten().clone()
    return flat


def _write_tables(path: Path, header: str, summary: pd.DataFrame, table: pd.DataFrame, updates: pd.DataFrame) -> None:
    """A study benchmark's markdown: header, the summary transposed (a column per task), the rows."""
    summary_t = summary.set_index("task").T.reset_index().rename(columns={"index": "quantity"})
    text = header + _markdown(summary_t) + "\n\n" + _markdown(table)
    if len(updates):
        text += "\n\n" + _markdown(updates)
    path.write_text(text + "\n")


def _markdown(frame: pd.DataFrame) -> str:
    lines = ["| " + " | ".join(map(str, frame.columns)) + " |", "|" + "---|" * len(frame.columns)]
    lines += ["| " + " | ".join(map(str, row)) + " |" for row in frame.itertuples(index=False)]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> None:
    from tqdm import tqdm

    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--tasks", nargs="+", default=["door", "wipe"], choices=sorted(TASKS))
    parser.add_argument("--parts", nargs="+", default=["paths", "study"],
                        choices=["paths", "study", "study2", "lockstep", "bf16"],
                        help="paths: (a)-(c), 1 update per vector step (throughput.*); study: the study's "
                             "workload and the per-update timing (study_throughput.*, sac_updates.csv); "
                             "study2: the same for LeanUpdate vs PairedUpdate (study2_throughput.*, study2_updates.csv); "
                             "lockstep: ms per seed-update of LockstepProbe at --lockstep-seeds against both "
                             "(lockstep_probe.*); "
                             "bf16: sac.Bf16LeanUpdate against the fp32 update on a fixed buffer (bf16_comparison.*)")
    parser.add_argument("--lockstep-seeds", type=int, nargs="+", default=[2, 4],
                        help="seeds per process of the lockstep part's LockstepProbe rows")
    parser.add_argument("--bf16-updates", type=int, default=1000, help="updates of the bf16 comparison")
    parser.add_argument("--n-envs", type=int, default=16)
    # Defaults time two full 250-step episodes per env, so each path pays its resets.
    parser.add_argument("--random-steps", type=int, default=8000, help="env steps of random actions per path")
    parser.add_argument("--sac-steps", type=int, default=8000, help="env steps of SAC training timed per path")
    parser.add_argument("--rounds", type=int, default=2, help="alternating stock/project rounds per task")
    # The study part at its defaults: ~3 min per task on 2 cores (stock SB3 ~45 s a run at 3,200 steps).
    parser.add_argument("--study-steps", type=int, default=3200, help="env steps timed per study-workload run")
    parser.add_argument("--study-rounds", type=int, default=2, help="alternating rounds of the study workload")
    parser.add_argument("--study-gradient-steps", type=int, default=8,
                        help="updates per vector step in the study workload (8 on 16 envs = update-to-data 1/2)")
    parser.add_argument("--update-blocks", type=int, default=6, help="timed blocks per model in update_timing")
    parser.add_argument("--update-calls", type=int, default=10, help="train calls per block in update_timing")
    parser.add_argument("--out", default="results/benchmarks")
    args = parser.parse_args(argv)
    sizes = (args.n_envs, args.random_steps, args.sac_steps, args.rounds, args.study_steps, args.study_rounds,
             args.study_gradient_steps, args.update_blocks, args.update_calls, args.bf16_updates)
    if min(sizes) < 1:
        parser.error("every size and count (--n-envs, --*-steps, --*rounds, --update-*) must be positive")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    if "paths" in args.parts:
        with tqdm(total=len(args.tasks), desc="benchmark (tasks)") as bar:
            table = run(args.tasks, args.n_envs, args.random_steps, args.sac_steps, args.rounds, bar)
        print(write(table, out, args.n_envs, args.rounds).to_string(index=False))
    if "study" in args.parts:
        updates = pd.concat([update_timing(task, args.update_blocks, args.update_calls, args.study_gradient_steps)
                             for task in args.tasks], ignore_index=True)
        with tqdm(total=len(args.tasks), desc="study workload (tasks)") as bar:
            table = study_workload(args.tasks, args.n_envs, args.study_gradient_steps, args.study_steps,
                                   args.study_rounds, bar)
        summary = write_study(table, updates, out, args.n_envs, args.study_gradient_steps, args.study_rounds)
        print(summary.set_index("task").T.to_string())
    if "study2" in args.parts:
        updates = pd.concat([study2_update_timing(task, args.update_blocks, args.update_calls, args.study_gradient_steps)
                             for task in args.tasks], ignore_index=True)
        with tqdm(total=len(args.tasks), desc="second-study workload (tasks)") as bar:
            table = study_workload(args.tasks, args.n_envs, args.study_gradient_steps, args.study_steps,
                                   args.study_rounds, bar, runs=STUDY2_RUNS)
        command = "python -m laser_lib.bench " + " ".join(argv if argv is not None else sys.argv[1:])
        summary = write_study2(table, updates, out, args.n_envs, args.study_gradient_steps, args.study_rounds, command)
        print(summary.set_index("task").T.to_string())
    if "lockstep" in args.parts:
        from laser_lib.agents import CheckedSAC

        if min(args.lockstep_seeds) < 1:
            parser.error("--lockstep-seeds must be positive")
        builds = {name: (CheckedSAC, {"lean_update": lean, "paired_critics": paired})
                  for name, (_, _, lean, paired) in STUDY2_RUNS.items()}
        updates = pd.concat([update_timing(task, args.update_blocks, args.update_calls, args.study_gradient_steps,
                                           builds=builds, lockstep=tuple(args.lockstep_seeds)) for task in args.tasks],
                            ignore_index=True)
        print(write_lockstep(updates, out, "python -m laser_lib.bench " + " ".join(
            argv if argv is not None else sys.argv[1:])).to_string(index=False))
    if "bf16" in args.parts:
        table = pd.concat([bf16_comparison(task, args.bf16_updates) for task in args.tasks], ignore_index=True)
        table.to_csv(out / "bf16_comparison.csv", index=False)
        wide = table.pivot_table(index=["quantity", "run"], columns="task", values="value", sort=False).reset_index()
        (out / "bf16_comparison.md").write_text(
            f"# bf16 hidden-layer matmuls vs the fp32 update ({os.cpu_count()} cores, "
            f"{platform.processor() or platform.machine()})\n\nGenerated by `python -m laser_lib.bench --parts bf16`: "
            f"{args.bf16_updates} updates on one fixed random buffer (`bench.bf16_comparison`).\n\n"
            + _markdown(wide.round(5)) + "\n")
        print(wide.to_string(index=False))


def write(table: pd.DataFrame, out: Path, n_envs: int, rounds: int) -> pd.DataFrame:
    """Write ``throughput.csv`` (the rows) and ``throughput.md`` (ratios, then rows); return the ratios."""
    summary = ratios(table)
    table.to_csv(out / "throughput.csv", index=False)
    header = (f"# Training throughput ({os.cpu_count()} cores, {platform.processor() or platform.machine()}, "
              f"{n_envs} envs)\n\nGenerated by `python -m laser_lib.bench`; env steps per second. Stock (b) "
              f"and project (c) ran {rounds} alternating rounds; the first table pools each path's rounds "
              f"(all env steps / all seconds) and lists (c)/(b) of each round.\n\n")
    single = table[table["path"].str.startswith("single_")].pivot(index="task", columns="path",
                                                                   values="env_steps_per_s")
    single = pd.DataFrame({"task": single.index, "robosuite step": single["single_stock"].values,
                           "LeanStep": single["single_project"].values,
                           "ratio": (single["single_project"] / single["single_stock"]).round(2).values})
    (out / "throughput.md").write_text(header + _markdown(summary) + "\n\nOne env, steps/s:\n\n"
                                       + _markdown(single) + "\n\n" + _markdown(table) + "\n")
    return summary


if __name__ == "__main__":
    main()
