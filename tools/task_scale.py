"""The scale of the paper's tasks: return and episode length of simple policies (docs/tasks.md).

For each task (default: the calibrated ``door``, ``door_damped``, ``wipe``, ``wipe_circles`` and their
literal readings ``*_literal``): zero actions, uniform random actions, the deterministic policy of an
untrained SAC (the project's network sizes, seeds 0-3: what SAC does at step 0 before it learns), a
hand-written policy that reads the simulator (``tools/scripted.py``), and the policy of any expert
given with ``--expert task=path/model_final.zip`` (deterministic). Each policy runs ``--episodes``
episodes (reset seeds 0, 1, ...; the untrained SAC's split over its four seeds; the random actions
seeded likewise), so a reader sees where the paper's thresholds (Door 100, Wipe 300) sit. Writes
``results/measurements/yardsticks.csv`` and ``.md``. (``results/measurements/task_scale.csv`` is the
same table for the literal reading as measured on 2026-12-13, which the first study's report reads.)

    .venv/bin/python tools/task_scale.py [--episodes 20] [--tasks door wipe] [--expert door=results/.../model_final.zip]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import pandas as pd
from tqdm import tqdm

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tools"))
from laser_lib.agents import SACConfig  # noqa: E402
from laser_lib.thresholds import PAPER_THRESHOLDS  # noqa: E402
from laser_lib.envs import calibrated_task, make_env  # noqa: E402
from scripted import door_opener, wipe_nearest_marker  # noqa: E402

TASKS = ["door", "door_damped", "wipe", "wipe_circles",
         "door_literal", "door_damped_literal", "wipe_literal", "wipe_circles_literal"]
SAC_SEEDS = (0, 1, 2, 3)  # untrained SAC policies, one network each


def episode(env, policy, seed: int) -> tuple[float, int, bool, bool]:
    """(return, length, ended early, success at any step) of one episode from reset seed ``seed``."""
    obs, _ = env.reset(seed=seed)
    total, steps, success = 0.0, 0, False
    while True:
        obs, reward, terminated, truncated, info = env.step(policy(obs))
        total, steps, success = total + reward, steps + 1, success or info["is_success"]
        if terminated or truncated:
            return total, steps, bool(terminated), success


def untrained_sac(env, seed: int):
    """An SB3 SAC with the project's network sizes, never trained: its deterministic action, tanh(mu(s))."""
    from stable_baselines3 import SAC

    model = SAC("MlpPolicy", env, seed=seed, device="cpu", learning_starts=0, buffer_size=1,
                policy_kwargs={"net_arch": list(SACConfig().net_arch)})
    return lambda obs: model.predict(obs, deterministic=True)[0]


def policies(task: str, env, experts: dict[str, str]) -> dict[str, list]:
    """Policy name -> one policy per episode block (the untrained SAC has one per seed)."""
    out = {"zero actions": [lambda obs: np.zeros(env.action_space.shape, np.float32)],
           "uniform random": [lambda obs: env.action_space.sample()],
           "untrained SAC (deterministic, 4 seeds)": [untrained_sac(env, s) for s in SAC_SEEDS]}
    if calibrated_task(task).startswith("door"):
        out["scripted: opener (`tools/scripted.py`)"] = [door_opener(env)]
    else:
        out["scripted: nearest marker (`tools/scripted.py`)"] = [wipe_nearest_marker(env)]
    if task in experts:
        from stable_baselines3 import SAC

        model = SAC.load(experts[task], device="cpu")
        out[f"expert ({experts[task]})"] = [lambda obs: model.predict(obs, deterministic=True)[0]]
    return out


def measure(task: str, episodes: int, experts: dict[str, str]) -> list[dict]:
    env = make_env(task, seed=0)
    rows = []
    for name, blocks in policies(task, env, experts).items():
        seeds = np.array_split(np.arange(episodes), len(blocks))
        results = [episode(env, policy, int(seed)) for policy, block in zip(blocks, seeds) for seed in block]
        returns, lengths, early, success = map(np.array, zip(*results))
        rows.append({"task": task, "policy": name, "episodes": len(results), "horizon": env.sim_env.horizon,
                     "return_mean": returns.mean(), "return_std": returns.std(ddof=1),
                     "return_min": returns.min(), "return_max": returns.max(),
                     "length_mean": lengths.mean(), "ended_early": int(early.sum()),
                     "success": int(success.sum()), "paper_threshold": PAPER_THRESHOLDS[task]})
    env.close()
    return rows


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=20)
    parser.add_argument("--tasks", nargs="+", default=TASKS)
    parser.add_argument("--expert", action="append", default=[], help="task=path to an SB3 model_final.zip")
    parser.add_argument("--out", default=str(ROOT / "results" / "measurements" / "yardsticks"))
    args = parser.parse_args(argv)
    unknown = sorted(set(args.tasks) - set(PAPER_THRESHOLDS))
    if unknown or args.episodes < len(SAC_SEEDS):
        parser.error(f"tasks must be paper tasks ({sorted(PAPER_THRESHOLDS)}), got {unknown}; "
                     f"--episodes must be >= {len(SAC_SEEDS)}")
    experts = dict(item.split("=", 1) for item in args.expert)
    rows = [row for task in tqdm(args.tasks, desc="tasks") for row in measure(task, args.episodes, experts)]
    table = pd.DataFrame(rows)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    table.to_csv(out.with_suffix(".csv"), index=False)
    header = "| " + " | ".join(table.columns) + " |\n|" + "---|" * len(table.columns) + "\n"
    body = "".join("| " + " | ".join(f"{v:.4g}" if isinstance(v, float) else str(v) for v in row) + " |\n"
                   for row in table.itertuples(index=False))
    out.with_suffix(".md").write_text(header + body)
    print(table.to_string(index=False))


if __name__ == "__main__":
    main()
