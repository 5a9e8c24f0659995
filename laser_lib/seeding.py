"""The one seeding function of the study.

`seed_everything(seed, env=...)` seeds Python's `random`, NumPy's global RNG, torch (CPU), and,
when given, environments: their robosuite RNG (through `reset(seed=...)`, see `envs.TaskEnv.reset`)
and their action space. Every notebook, CLI and test calls this function and nothing else seeds.
"""

from __future__ import annotations

import os
import random
from typing import Any, Iterable

import numpy as np
import torch


def seed_everything(seed: int, envs: Any | Iterable[Any] | None = None) -> None:
    """Seed every source of randomness the study uses.

    Args:
        seed: non-negative integer.
        envs: optional gymnasium env, list of envs, or a stable-baselines3 VecEnv. Env ``i`` of a
            list or VecEnv gets ``seed + i`` so that parallel envs do not replay each other.
            Each env is reset with its seed (robosuite's own RNG is re-seeded there) and its
            action space is seeded.
    """
    if not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed must be a non-negative integer, got {seed!r}")
    seed = int(seed)
    random.seed(seed)
    np.random.seed(seed % 2**32)
    torch.manual_seed(seed)
    # Hash randomisation only matters for subprocesses started from here; set it for them.
    os.environ.setdefault("PYTHONHASHSEED", str(seed))
    if envs is None:
        return
    if hasattr(envs, "env_method") and hasattr(envs, "num_envs"):  # a stable-baselines3 VecEnv
        envs.seed(seed)
        envs.action_space.seed(seed)
        envs.reset()
        return
    env_list = list(envs) if isinstance(envs, (list, tuple)) else [envs]
    for i, env in enumerate(env_list):
        env.reset(seed=seed + i)
        env.action_space.seed(seed + i)
