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
"""

from __future__ import annotations

import argparse
import os
import platform
import time
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pandas as pd

from laser_lib.envs import TASKS, make_env, make_vec_env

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
    from functools import partial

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


def sac_training(venv, task: str, measured_steps: int, overlap: bool | None, seed: int = 0) -> tuple[int, float]:
    """Env steps and seconds of SAC training after ``learning_starts``, one update per vector step.

    ``overlap=None`` is stable-baselines3's own SAC with the project's hyperparameters; True/False
    the project's model exactly as training builds it (``agents._build_model``: CheckedSAC, fused
    Adam) with or without overlapped updates.
    """
    from stable_baselines3 import SAC
    from stable_baselines3.common.callbacks import BaseCallback

    from laser_lib.agents import SACConfig, TrainConfig, _build_model

    warmup = 10 * venv.num_envs
    s = SACConfig(gradient_steps=1, learning_starts=warmup, buffer_size=warmup + measured_steps + 1024,
                  overlap_updates=bool(overlap))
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


def _markdown(frame: pd.DataFrame) -> str:
    lines = ["| " + " | ".join(map(str, frame.columns)) + " |", "|" + "---|" * len(frame.columns)]
    lines += ["| " + " | ".join(map(str, row)) + " |" for row in frame.itertuples(index=False)]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> None:
    from tqdm import tqdm

    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--tasks", nargs="+", default=["door", "wipe"], choices=sorted(TASKS))
    parser.add_argument("--n-envs", type=int, default=16)
    # Defaults time two full 250-step episodes per env, so each path pays its resets.
    parser.add_argument("--random-steps", type=int, default=8000, help="env steps of random actions per path")
    parser.add_argument("--sac-steps", type=int, default=8000, help="env steps of SAC training timed per path")
    parser.add_argument("--rounds", type=int, default=2, help="alternating stock/project rounds per task")
    parser.add_argument("--out", default="results/benchmarks")
    args = parser.parse_args(argv)
    if min(args.n_envs, args.random_steps, args.sac_steps, args.rounds) < 1:
        parser.error("--n-envs, --random-steps, --sac-steps and --rounds must be positive")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    with tqdm(total=len(args.tasks), desc="benchmark (tasks)") as bar:
        table = run(args.tasks, args.n_envs, args.random_steps, args.sac_steps, args.rounds, bar)
    print(write(table, out, args.n_envs, args.rounds).to_string(index=False))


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
