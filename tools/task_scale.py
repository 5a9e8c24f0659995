"""The scale of the paper's tasks: return and episode length of simple policies (README table).

For ``door`` and ``wipe`` and their transfer variants (``door_damped``, ``wipe_circles``): zero actions, uniform random actions and a hand-written policy that reads
the simulator (``tools/scripted.py``), 20 episodes each (reset seeds 0-19, the random actions seeded
likewise), and the policy of any expert given with ``--expert
task=path/model_final.zip`` (deterministic), so a reader sees where the paper's thresholds
(Door 100, Wipe 300) sit. Writes ``results/measurements/task_scale.csv`` and ``.md``.

    .venv/bin/python tools/task_scale.py [--episodes 20] [--tasks door wipe] [--expert door=results/.../model_final.zip]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import pandas as pd

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tools"))
from laser_lib.analysis import PAPER_THRESHOLDS  # noqa: E402
from laser_lib.envs import make_env  # noqa: E402
from scripted import door_push, wipe_nearest_marker  # noqa: E402


def episode(env, policy, seed: int) -> tuple[float, int, bool]:
    """(return, length, ended early) of one episode from reset seed ``seed``."""
    obs, _ = env.reset(seed=seed)
    total, steps = 0.0, 0
    while True:
        obs, reward, terminated, truncated, _ = env.step(policy(obs))
        total, steps = total + reward, steps + 1
        if terminated or truncated:
            return total, steps, bool(terminated)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=20)
    parser.add_argument("--tasks", nargs="+", default=["door", "wipe", "door_damped", "wipe_circles"])
    parser.add_argument("--expert", action="append", default=[], help="task=path to an SB3 model_final.zip")
    parser.add_argument("--out", default=str(ROOT / "results" / "measurements" / "task_scale"))
    args = parser.parse_args(argv)
    experts = dict(item.split("=", 1) for item in args.expert)
    rows = []
    for task in args.tasks:
        env = make_env(task, seed=0)
        policies = {"zero actions": lambda obs: np.zeros(env.action_space.shape, np.float32),
                    "uniform random": lambda obs: env.action_space.sample()}
        if task.startswith("door"):
            policies["scripted: full-torque push"] = door_push(env)
        else:
            policies["scripted: nearest marker"] = wipe_nearest_marker(env)
        if task in experts:
            from stable_baselines3 import SAC

            model = SAC.load(experts[task], device="cpu")
            policies[f"expert ({experts[task]})"] = lambda obs: model.predict(obs, deterministic=True)[0]
        for name, policy in policies.items():
            results = [episode(env, policy, seed) for seed in range(args.episodes)]
            returns, lengths, early = map(np.array, zip(*results))
            rows.append({"task": task, "policy": name, "episodes": len(results),
                         "return_mean": returns.mean(), "return_std": returns.std(ddof=1),
                         "return_min": returns.min(), "return_max": returns.max(),
                         "length_mean": lengths.mean(), "ended_early": int(early.sum()),
                         "paper_threshold": PAPER_THRESHOLDS[task]})
        env.close()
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
