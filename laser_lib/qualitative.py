"""Exp4 (paper Sec. V-B): what the learned latent space looks like, plus rollout clips.

- ``encoder_means``: mean of each latent dim of the encoder output over each of N expert
  rollouts (Fig. 6: only 2 of the 4 dims are used on Wipe).
- ``traversals``: end-effector paths under sinusoidal latent actions decoded by LASER (Fig. 7),
  and, as the baseline the paper did not show, under sinusoidal actions in the original space.
- ``plane_share``: the share of end-effector step displacement that lies in the table (xy)
  plane, E[dx^2 + dy^2] / E[|dp|^2] over all steps; 2/3 for isotropic motion, 1 for motion
  parallel to the table.
- ``render_clip``: a GIF file of a trained run's final policy, rendered headless on the CPU.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd

from laser_lib.captions import place_caption, save_png
from laser_lib.envs import TASKS, make_env, robot_state


def encoder_means(laser, dataset, n_rollouts: int = 10) -> pd.DataFrame:
    """Per rollout (expert episode) and latent dim: mean of the encoder's mu over the episode.

    Returns columns rollout, dim, mean_mu, std_mu (over the episode's steps).
    """
    if dataset.episode is None:
        raise ValueError("the dataset has no episode index")
    rows = []
    for ep in np.unique(dataset.episode)[:n_rollouts]:
        mask = dataset.episode == ep
        mu, _ = laser.encode(dataset.action[mask], dataset.robot_state[mask])
        for d in range(mu.shape[1]):
            rows.append({"rollout": int(ep), "dim": d, "mean_mu": float(mu[:, d].mean()),
                         "std_mu": float(mu[:, d].std())})
    return pd.DataFrame(rows)


def _sinusoid(n_steps: int, low: np.ndarray, high: np.ndarray, period: float, rng) -> np.ndarray:
    """(n_steps, k) actions: per dim, centre + half-width * sin(2 pi t / period + random phase)."""
    t = np.arange(n_steps)[:, None]
    phase = rng.uniform(0, 2 * np.pi, size=low.shape)
    freq = rng.uniform(0.5, 1.5, size=low.shape) / period  # dims at different rates trace areas
    return ((low + high) / 2 + (high - low) / 2 * np.sin(2 * np.pi * freq * t + phase)).astype(np.float32)


def traversals(task: str, n_traj: int, n_steps: int, period: float, laser=None, seed: int = 0,
               **env_overrides) -> np.ndarray:
    """End-effector positions (n_traj, n_steps + 1, 3), m, under sinusoidal actions.

    With ``laser`` the sinusoid runs over its latent box and is decoded with the current robot
    state (Exp4b); without, it runs over the task's original action box.
    """
    if TASKS[task]["env"] == "Wipe":  # a traversal must not stop at Wipe's early terminations
        env_overrides = {"early_terminations": False, **env_overrides}
    env = make_env(task, seed=seed, **env_overrides)
    eef = env.layout.slices["robot0_eef_pos"]
    low, high = laser.latent_box() if laser is not None else (env.action_space.low, env.action_space.high)
    rng = np.random.default_rng(seed)
    paths = np.zeros((n_traj, n_steps + 1, 3))
    for i in range(n_traj):
        obs, _ = env.reset(seed=seed + i)
        paths[i, 0] = obs[eef]
        for t, act in enumerate(_sinusoid(n_steps, low, high, period, rng)):
            if laser is not None:
                act = np.clip(laser.decode(robot_state(obs, task), act), env.action_space.low, env.action_space.high)
            obs, _, terminated, truncated, _ = env.step(act)
            paths[i, t + 1] = obs[eef]
            if terminated or truncated:
                paths[i, t + 2:] = obs[eef]
                break
    env.close()
    return paths


def plane_share(paths: np.ndarray) -> np.ndarray:
    """Per trajectory: E[dx^2 + dy^2] / E[|dp|^2] of its step displacements; (n_traj,)."""
    d = np.diff(paths, axis=1)
    sq = (d**2).sum(axis=1)  # (n_traj, 3): summed squared displacement per axis
    total = sq.sum(axis=1)
    return np.where(total > 0, (sq[:, 0] + sq[:, 1]) / np.maximum(total, 1e-300), np.nan)


def plot_encoder_means(means: pd.DataFrame, path: str | Path | None = None):
    """Fig. 6: mean of each latent dim's encoder mu per expert rollout, one column of points per dim
    (the rollouts are separate episodes: points, no lines), legend outside the axes."""
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.5, 3.6))
    dims = sorted(means["dim"].unique())
    for i, d in enumerate(dims):
        g = means[means["dim"] == d]
        jitter = np.linspace(-0.15, 0.15, len(g)) if len(g) > 1 else np.zeros(1)
        ax.plot(i + jitter, g["mean_mu"], "o", ms=4, label=f"dim {d}")
    ax.axhline(0, color="k", lw=0.5)
    ax.set(xticks=range(len(dims)), xticklabels=[f"dim {d}" for d in dims], ylabel="mean of encoder mu",
           title="Exp4a: latent dims over expert rollouts")
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    place_caption(fig, f"Each point: one expert rollout's mean of the encoder's mu in that latent dim "
                  f"({means['rollout'].nunique()} rollouts, spread sideways within each dim). A dim whose "
                  "points sit at 0 is unused.")
    if path is not None:
        save_png(fig, path, dpi=120)
    return fig


def plot_traversals(paths: np.ndarray, table_z: float | None = None, path: str | Path | None = None,
                    title: str = "Exp4b: end-effector paths under latent traversals", dt: float | None = None):
    """Fig. 7: 3-D end-effector paths (n_traj, n_steps, 3) in m, coloured by time (colour bar: step,
    or seconds with ``dt`` s per step), with the table plane at ``table_z``."""
    import matplotlib.pyplot as plt
    from matplotlib.cm import ScalarMappable
    from matplotlib.colors import Normalize

    fig = plt.figure(figsize=(6.5, 5.4))
    ax = fig.add_subplot(projection="3d")
    n_steps = paths.shape[1]
    end = (n_steps - 1) * (dt or 1.0)
    norm = Normalize(0.0, end)
    times = np.linspace(0.0, end, n_steps)
    for p in paths:
        ax.scatter(p[:, 0], p[:, 1], p[:, 2], c=times, cmap="viridis", norm=norm, s=2)
    if table_z is not None:
        x, y = np.meshgrid(np.linspace(paths[..., 0].min(), paths[..., 0].max(), 2),
                           np.linspace(paths[..., 1].min(), paths[..., 1].max(), 2))
        ax.plot_surface(x, y, np.full_like(x, table_z), color="tab:blue", alpha=0.25)
    ax.set(xlabel="x (m)", ylabel="y (m)", zlabel="z (m)")
    fig.suptitle(title)
    fig.colorbar(ScalarMappable(norm=norm, cmap="viridis"), ax=ax, shrink=0.6, pad=0.1,
                 label="time (s)" if dt else "time (control step)")
    caption = f"{len(paths)} traversals of {n_steps} steps each"
    place_caption(fig, caption + ("; the shaded plane is the table top" if table_z is not None else ""), top=0.95)
    if path is not None:
        save_png(fig, path, dpi=120)
    return fig


def plot_plane_share(shares: dict[str, np.ndarray], path: str | Path | None = None):
    """Alignment figure: share of displacement in the table plane per action space, IQM over
    traversals with its 95% bootstrap CI as error bars."""
    import matplotlib.pyplot as plt

    from laser_lib.stats import iqm_ci

    fig, ax = plt.subplots(figsize=(5.5, 3.8))
    for i, (name, values) in enumerate(shares.items()):
        iqm, lo, hi = iqm_ci(values)
        ax.bar(i, iqm, yerr=[[iqm - lo], [hi - iqm]], capsize=4, label=f"{name} (n={len(values)})")
    ax.axhline(2 / 3, color="k", ls="--", lw=0.8, label="isotropic (2/3)")
    ax.set(xticks=range(len(shares)), xticklabels=list(shares), ylim=(0, 1.05),
           ylabel="share of displacement in xy-plane", title="Exp4b: end-effector motion in the table plane")
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    place_caption(fig, "Bars: interquartile mean over traversals of the share of squared end-effector displacement "
                  "in the table's xy-plane; error bars: its 95% stratified-bootstrap CI. Isotropic motion gives 2/3.")
    if path is not None:
        save_png(fig, path, dpi=120)
    return fig


def shrink_frames(frames: list[np.ndarray], size: int, stride: int) -> list[np.ndarray]:
    """Every ``stride``-th frame, resized to ``size`` x ``size`` px (Lanczos): a clip file well
    under 2 MB (4 s of Wipe at 256 px and 25 fps was ~4.5 MB; at 160 px and 12.5 fps ~0.9 MB)."""
    from PIL import Image

    return [np.asarray(Image.fromarray(np.asarray(f)[..., :3]).resize((size, size), Image.LANCZOS))
            for f in frames[::stride]]


def render_clip(run_dir: str | Path, out: str | Path, n_steps: int = 100, seed: int = 0, size: int = 160,
                stride: int = 2) -> Path:
    """Render ``run_dir``'s final SAC actor (``actor.pt``, deterministic) for ``n_steps`` steps into a
    GIF file at ``out`` (every ``stride``-th step, ``size`` px square; the notebook links the file, never embeds it)."""
    import imageio

    from laser_lib.agents import TrainConfig, load_actor

    run_dir = Path(run_dir)
    cfg = TrainConfig(**json.loads((run_dir / "run.json").read_text()))
    model = load_actor(run_dir / "actor.pt")  # deterministic: the zip's actions, bit for bit
    env = make_env(cfg.env_task, seed=seed, render_mode="rgb_array", **cfg.env_overrides)
    if cfg.action_space == "laser":  # the actor acts in the latent space: the wrapper decodes
        from laser_lib.wrappers import wrap_with_laser

        env = wrap_with_laser(env, cfg.laser_path)
    obs, _ = env.reset(seed=seed)
    frames = [env.render()]
    for _ in range(n_steps):
        action, _ = model.predict(obs, deterministic=True)
        obs, _, terminated, truncated, _ = env.step(action)
        frames.append(env.render())
        if terminated or truncated:
            break
    env.close()
    Path(out).parent.mkdir(parents=True, exist_ok=True)
    ms_per_step = 1000 / 25  # 25 fps at stride 1, as the clips were before they were shrunk
    imageio.mimsave(out, shrink_frames(frames, size, stride), duration=ms_per_step * stride, loop=0)
    return Path(out)
