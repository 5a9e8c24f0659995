"""Does torch's thread count change what a run computes? One command, both thread counts.

The campaign's first sweeps ran without ``OMP_NUM_THREADS`` (torch's default here: 2 threads) and
later ones with 1, as ``make reproduce`` exports. SAC's updates, its evaluations and the online
LASER's refits run inside ``learn``, which ``vecenv.OverlappedUpdates`` holds at 1 thread either
way; what ran at the default were the expert-data collection (a batch-16 policy forward and its
sampling) and the offline LASER fit. This script runs both in a child process per thread count
(the count is fixed when torch starts) and compares the outputs bitwise:

    .venv/bin/python tools/thread_check.py            # ~3 min on 2 cores

1. ``agents.collect``: 32 episodes of Door's expert (``results/literal/experts/door-s0``, the first
   study's), seed 0, 16 envs; also against the first episode of each env in the committed
   ``expert.npz`` (1,000 episodes, collected at 2 threads), when present.
2. ``Laser.fit``: CDVAE, 3 epochs on those 8,000 rows, seed 0; every weight compared.
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
EXPERT = ROOT / "results/literal/experts/door-s0"  # the first study's Door expert
EPISODES, N_ENVS, EPOCHS = 32, 16, 3


def child(out: str) -> None:
    """Collect, fit, save both to ``out`` (.npz) at the thread count this process started with."""
    import torch

    from laser_lib.agents import collect
    from laser_lib.laser import Laser, LaserConfig

    data = collect(EXPERT / "model_final.zip", "door", episodes=EPISODES, seed=0, n_envs=N_ENVS, progress=False)
    laser = Laser(LaserConfig(variant="CDVAE", epochs=EPOCHS, seed=0, progress=False),
                  action_dim=data.action_dim, robot_state_dim=data.robot_state_dim, task="door")
    laser.fit(data)
    weights = {f"w/{k}": v.detach().numpy() for k, v in laser.state_dict().items() if torch.is_tensor(v)}
    np.savez(out, threads=torch.get_num_threads(), action=data.action, obs=data.obs, reward=data.reward, **weights)


def compare(a: dict, b: dict, keys: list[str]) -> list[str]:
    """One line per key: bitwise equal, or the largest absolute difference."""
    lines = []
    for k in keys:
        same = a[k].shape == b[k].shape and np.array_equal(a[k], b[k])
        lines.append(f"{k}: {'bitwise equal' if same else f'differ, max |d| {np.abs(a[k] - b[k]).max():.3g}'}")
    return lines


def main() -> None:
    if not (EXPERT / "model_final.zip").is_file():
        raise SystemExit(f"needs Door's committed expert policy: {EXPERT / 'model_final.zip'}")
    runs = {}
    with tempfile.TemporaryDirectory() as tmp:
        for threads in (1, 2):
            out = f"{tmp}/t{threads}.npz"
            env = {**os.environ, "OMP_NUM_THREADS": str(threads), "MKL_NUM_THREADS": str(threads),
                   "PYTHONPATH": str(ROOT)}
            subprocess.run([sys.executable, __file__, "--child", out], env=env, check=True, cwd=ROOT)
            runs[threads] = dict(np.load(out))
    one, two = runs[1], runs[2]
    print(f"torch threads {int(one['threads'])} vs {int(two['threads'])}")
    data_keys = ["action", "obs", "reward"]
    weight_keys = sorted(k for k in one if k.startswith("w/"))
    print(f"collect ({EPISODES} episodes, {N_ENVS} envs):", *compare(one, two, data_keys), sep="\n  ")
    committed = EXPERT / "expert.npz"
    if committed.is_file():
        stored = np.load(committed)
        rows = N_ENVS * (len(one["reward"]) // EPISODES)  # each env's first episode (fixed horizon)
        print(f"1 thread vs the committed expert.npz, first {rows} rows:",
              *compare({k: one[k][:rows] for k in data_keys}, {k: stored[k][:rows] for k in data_keys}, data_keys),
              sep="\n  ")
    lines = compare(one, two, weight_keys)
    differ = [line for line in lines if "differ" in line]
    print(f"LASER fit (CDVAE, {EPOCHS} epochs): {len(lines) - len(differ)} of {len(lines)} tensors bitwise equal",
          *differ, sep="\n  ")


if __name__ == "__main__":
    if sys.argv[1:2] == ["--child"]:
        child(sys.argv[2])
    else:
        main()
