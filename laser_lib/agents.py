"""SAC (stable-baselines3) in the original, LASER or OSC action space, with curves and checkpoints.

One run = one task x action space x seed, trained for ``total_steps`` env steps on ``n_envs``
parallel envs (the paper used 16, Sec. V-A). A run directory holds:

    curve.csv                 one row per evaluation (CURVE_COLUMNS), written atomically
    checkpoints/step_<N>/     model.zip (policy, critics, optimisers), replay_buffer.pkl,
                              curve.csv, state.json; written to a temp folder, then renamed
    model_final.zip           the final policy (SB3 zip: actor and critics, no Adam moments)
    actor.pt                  its actor alone (not for online-LASER runs): Exp4's rollout clips
    run.json                  the resolved TrainConfig

Evaluation: every ``eval_every`` env steps (and always at step 0, where the paper reads its
zero-shot claims) the deterministic policy runs ``eval_episodes`` episodes on a separate env whose
episode seeds are the same at every evaluation, so curve points differ only by the policy. The
same episodes' actions give the row's where-the-policy-acts columns (laser_lib/policy_stats.py:
latent entries near the latent box's edge, |z| in the encoder means' stds, action entries at the
action box's edge) and SAC's entropy coefficient then.

Resume: ``train(cfg, resume=True)`` continues from the latest complete checkpoint; evaluations
after it are recomputed, so the curve has no gap and no duplicated step. Interrupted episodes
restart (the vector env is reset), which is the only difference from an uninterrupted run.

Expert data (``collect``): roll a trained policy out for N episodes into a ``TransitionDataset``.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import tempfile
import time
from dataclasses import asdict, dataclass, field
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from stable_baselines3 import SAC

from laser_lib.envs import TASKS, make_env, robot_state
from laser_lib.policy_stats import EVAL_ACTION_COLUMNS
from laser_lib.runrecord import sha256
from laser_lib.sac import LeanUpdate, PairedUpdate
from laser_lib.seeding import seed_everything
from laser_lib.vecenv import OverlappedUpdates, make_vec_env

CURVE_COLUMNS = ["run_id", "task", "action_space", "variant", "seed", "env_steps", "return_mean",
                 "return_std", "success_rate", "episodes", "wall_s",
                 # online LASER only (NaN otherwise): mean LASER loss terms since the last evaluation
                 # and the space's health (OnlineLaserSAC.pop_laser_log, laser_lib/online.py)
                 "laser_rec", "laser_dyn", "laser_kl", "laser_kl_dims", "laser_edge_frac",
                 "laser_box_halfwidth", "laser_refit_shift",
                 # where the evaluated policy acts (every action space; latent columns NaN in the
                 # original and OSC spaces): over the deterministic actions of this row's evaluation
                 # episodes (evaluate(where_it_acts=True), laser_lib/policy_stats.py; issue 41)
                 *EVAL_ACTION_COLUMNS,
                 # online LASER only (NaN otherwise): its normalisers at the evaluation and the largest
                 # weight Eq. 1 gives an action entry (OnlineLaserSAC.normaliser_log)
                 "laser_action_std_min", "laser_action_std_max", "laser_state_std_min",
                 "laser_state_std_max", "laser_rec_weight_max",
                 # the task's progress in its own unit (envs.PROGRESS_UNITS: Door the hinge angle in
                 # rad, Wipe the markers wiped), the mean over this row's evaluation episodes of its
                 # value at the episode's end and of its largest value (evaluate(progress=True));
                 # issue 42: whether a return measures the task. Added 2026-12-24 (NaN in the rows
                 # of curves written before)
                 "progress_final", "progress_max"]
# original: the task's own actions; laser: an offline LASER (laser_path) via LatentActionWrapper;
# osc: the task's OSC_POSE twin; online: LASER learned while the policy learns (laser_lib.online).
ACTION_SPACES = ("original", "laser", "osc", "online")
# SACConfig.warmup: the warm-up's actions, uniform in the action box or LASER's prior (LASER spaces)
WARMUPS = ("uniform", "prior")
# the analytical baseline of each base task
OSC_TWINS = {"door": "door_osc", "wipe": "wipe_osc", "door_literal": "door_osc_literal",
             "wipe_literal": "wipe_osc_literal", "door_rs": "door_osc_rs", "wipe_rs": "wipe_osc_rs"}


@dataclass
class SACConfig:
    """SAC hyperparameters. The paper gives none; these are ours (see REFERENCE.md: SB3's defaults
    are not tuned for robosuite; published robosuite SAC runs used lr ~5e-4-1e-3, batch 128 and
    target updates every few steps)."""

    net_arch: tuple[int, ...] = (256, 256)  # hidden sizes of actor and both critics
    learning_rate: float = 5e-4  # Adam lr of actor, critics and entropy coefficient
    batch_size: int = 128  # replay batch per gradient update
    buffer_size: int = 1_000_000  # replay capacity (transitions)
    gamma: float = 0.99  # discount
    tau: float = 0.005  # Polyak factor of the target critics
    ent_coef: str | float = "auto"  # "auto" tunes the entropy coefficient to target_entropy
    target_entropy: str | float = "auto"  # "auto" = -action_dim
    learning_starts: int = 2_000  # env steps of uniform random actions before the first update
    # What those warm-up steps act: "uniform" in the action box (SB3's); "prior" = LASER's prior
    # N(0, I) clipped to the latent box, for a LASER space only (issue 41: the box's outer region
    # decodes to actions unlike any expert's, and the critic first learns from the warm-up).
    warmup: str = "uniform"
    gradient_steps: int = 8  # updates per vector step; with 16 envs, 8 = update-to-data 1/2
    target_update_interval: int = 5  # gradient steps between target-critic updates
    # Run a vector step's updates while a WorkerVecEnv simulates it (vecenv.OverlappedUpdates):
    # same updates, each sampling the buffer before that step's n_envs transitions. False = SB3's order.
    overlap_updates: bool = True
    # torch's fused Adam kernel for the actor and critics: the same Adam update,
    # ~25% less time per SAC update on this CPU (measured, batch 128, [256, 256]).
    fused_adam: bool = True
    # sac.LeanUpdate: SB3's update op for op (bitwise the same weights) without its per-update
    # Python (distribution objects, logger, .item()s); False = SB3's SAC.train.
    lean_update: bool = True
    # Within the lean update, sac.PairedUpdate: both critics as one batched network (stacked
    # weights, one bmm per layer), bitwise the same weights as LeanUpdate (tests/test_agents.py),
    # fewer dispatches; False = LeanUpdate's per-critic calls.
    paired_critics: bool = True

    def __post_init__(self) -> None:
        self.net_arch = tuple(int(h) for h in self.net_arch)
        if self.learning_rate <= 0 or self.batch_size < 1 or self.gradient_steps < 1:
            raise ValueError("learning_rate, batch_size and gradient_steps must be positive, got "
                             f"{self.learning_rate}, {self.batch_size}, {self.gradient_steps}")
        if self.buffer_size < 1 or self.learning_starts < 0 or not all(h >= 1 for h in self.net_arch):
            raise ValueError(f"buffer_size must be >= 1, learning_starts >= 0 and the hidden widths >= 1, got "
                             f"{self.buffer_size}, {self.learning_starts}, {self.net_arch}")
        if self.warmup not in WARMUPS:
            raise ValueError(f"warmup must be one of {WARMUPS}, got {self.warmup!r}")


@dataclass
class TrainConfig:
    """One SAC run."""

    task: str  # a key of envs.TASKS; with action_space="osc", its OSC twin is used (door -> door_osc)
    run_dir: str  # folder of this run's curve, checkpoints and final model
    action_space: str = "original"  # "original", "laser" (needs laser_path), "osc" or "online"
    laser_path: str | None = None  # LASER checkpoint (laser.Laser.save) for action_space="laser"
    variant: str = ""  # label on the curve (e.g. the LASER variant); defaults to the action space
    total_steps: int = 100_000  # env steps (summed over the parallel envs)
    n_envs: int = 16  # parallel envs (paper: 16)
    seed: int = 0  # seeds Python, NumPy, torch, SAC and envs (env i gets seed + i)
    eval_every: int = 10_000  # env steps between evaluations
    eval_episodes: int = 5  # deterministic-policy episodes per evaluation
    checkpoint_every: int = 25_000  # env steps between checkpoints
    keep_checkpoints: int = 2  # newest checkpoints kept on disk
    run_id: str = ""  # id on the curve; defaults to the run folder's name
    vec_env: str = "workers"  # vecenv.VEC_ENVS: "workers" (a process per core), "subproc" (per env), "dummy"
    env_overrides: dict[str, Any] = field(default_factory=dict)  # make_env overrides (e.g. horizon)
    sac: SACConfig = field(default_factory=SACConfig)
    online: dict[str, Any] = field(default_factory=dict)  # online.OnlineConfig fields (action_space="online")

    def __post_init__(self) -> None:
        if isinstance(self.sac, dict):
            self.sac = SACConfig(**self.sac)
        if self.action_space not in ACTION_SPACES:
            raise ValueError(f"action_space must be one of {ACTION_SPACES}, got {self.action_space!r}")
        if self.task not in TASKS:
            raise ValueError(f"unknown task {self.task!r}; valid tasks: {sorted(TASKS)}")
        if self.action_space == "laser" and not self.laser_path:
            raise ValueError("action_space='laser' needs laser_path")
        if self.action_space == "laser" and not Path(self.laser_path).is_file():
            raise FileNotFoundError(f"LASER checkpoint not found: {self.laser_path}")
        if self.sac.warmup == "prior" and self.action_space != "laser":
            raise ValueError(f"warmup='prior' samples LASER's latent prior: an offline LASER space "
                             f"(action_space='laser') only, got action_space={self.action_space!r}")
        _ = self.env_task  # raises when action_space="osc" and the task has no OSC twin
        for name in ("total_steps", "n_envs", "eval_every", "eval_episodes", "checkpoint_every", "keep_checkpoints"):
            if getattr(self, name) < 1:
                raise ValueError(f"{name} must be >= 1, got {getattr(self, name)}")
        self.variant = self.variant or self.action_space
        self.run_id = self.run_id or Path(self.run_dir).name

    @property
    def env_task(self) -> str:
        """The task the env is built as: the OSC twin for action_space='osc'."""
        if self.action_space != "osc" or self.task.endswith("_osc"):
            return self.task
        if self.task not in OSC_TWINS:
            raise ValueError(f"no OSC twin for task {self.task!r}; OSC runs exist for {sorted(OSC_TWINS)}")
        return OSC_TWINS[self.task]


# --------------------------------------------------------------------------------------------
# Atomic files and checkpoints
# --------------------------------------------------------------------------------------------


def write_csv_atomic(frame: pd.DataFrame, path: Path) -> None:
    """Write ``frame`` to ``path`` through a temp file and rename (never a half-written curve)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(path.suffix + ".tmp")
    frame.to_csv(tmp, index=False)
    os.replace(tmp, path)


CHECKPOINT_FILES = ("model.zip", "replay_buffer.pkl", "curve.csv")


def checkpoint_problem(folder: Path) -> str | None:
    """Why ``folder`` is not a usable checkpoint (missing state, file or checksum mismatch), or None."""
    try:
        state = json.loads((folder / "state.json").read_text())
    except (OSError, json.JSONDecodeError) as err:
        return f"unreadable state.json ({err})"
    for name in CHECKPOINT_FILES:
        if not (folder / name).is_file():
            return f"missing {name}"
        if state.get("sha256", {}).get(name) != sha256(folder / name):
            return f"checksum mismatch in {name} (corrupt or truncated)"
    return None


def latest_checkpoint(run_dir: Path) -> Path | None:
    """Newest checkpoint of a run whose files match their checksums, or None. A corrupt or
    truncated newer one is reported (a warning) and skipped, so the previous one is used."""
    import warnings

    for folder in sorted((run_dir / "checkpoints").glob("step_*"), reverse=True):
        problem = checkpoint_problem(folder)
        if problem is None:
            return folder
        warnings.warn(f"skipping checkpoint {folder}: {problem}", RuntimeWarning, stacklevel=2)
    return None


def _save_checkpoint(model, run_dir: Path, curve: pd.DataFrame, state: dict[str, Any], keep: int) -> Path:
    root = run_dir / "checkpoints"
    root.mkdir(parents=True, exist_ok=True)
    final = root / f"step_{model.num_timesteps:010d}"
    tmp = Path(tempfile.mkdtemp(prefix=".tmp_", dir=root))
    model.save(tmp / "model.zip")
    model.save_replay_buffer(tmp / "replay_buffer.pkl")
    curve.to_csv(tmp / "curve.csv", index=False)
    state = dict(state, sha256={name: sha256(tmp / name) for name in CHECKPOINT_FILES})
    (tmp / "state.json").write_text(json.dumps(state))  # written last: marks the folder complete
    if final.exists():
        shutil.rmtree(final)
    os.replace(tmp, final)
    for old in sorted(root.glob("step_*"))[:-keep]:
        shutil.rmtree(old, ignore_errors=True)
    return final


# --------------------------------------------------------------------------------------------
# Training
# --------------------------------------------------------------------------------------------


def _make_train_env(cfg: TrainConfig):
    return make_vec_env(cfg.env_task, n_envs=cfg.n_envs, seed=cfg.seed, vec_env=cfg.vec_env,
                        laser_path=cfg.laser_path if cfg.action_space == "laser" else None, **cfg.env_overrides)


def _make_eval_env(cfg: TrainConfig):
    env = make_env(cfg.env_task, seed=cfg.seed + 10_000, **cfg.env_overrides)
    if cfg.action_space == "laser":
        from laser_lib.wrappers import wrap_with_laser

        env = wrap_with_laser(env, cfg.laser_path)
    return env


def save_policy(model, path: str | Path) -> Path:
    """A finished run's final model as an SB3 zip (``SAC.load`` reads it, its policy's weights, actor
    and critics, bitwise the model's) without the optimizers' Adam moments: 1.6 MB instead of 3.5
    for a study expert, so the experts' policies stay under the 2 MB a committed file may have
    without a reason (issue 42: the repository grows by at most ~60 MB). Later runs only predict
    with it; training resumes from the run's checkpoints, which keep the moments."""
    from collections import defaultdict

    optimizers = [getattr(model, "ent_coef_optimizer", None), model.actor.optimizer, model.critic.optimizer]
    kept = [(opt, opt.state) for opt in optimizers if opt is not None]
    try:
        for opt, _ in kept:
            opt.state = defaultdict(dict)  # a fresh optimizer's: no step taken
        model.save(path)
    finally:
        for opt, state in kept:
            opt.state = state
    return Path(path)


def save_actor(model, path: str | Path) -> Path:
    """The final policy's actor alone (SB3 ``Actor.save``: its weights and constructor arguments;
    ~0.3 MB where the whole zip is ~1.6 MB): all a deterministic rollout needs, so the runs whose
    clips Exp4 renders commit it instead of a SAC zip (issue 42: "no other SAC zip"). Its actions
    are in the run's action space (a LASER run's latent: ``wrappers.wrap_with_laser`` decodes)."""
    model.actor.save(str(path))
    return Path(path)


def load_actor(path: str | Path):
    """An ``actor.pt`` (``save_actor``) on the CPU: ``.predict(obs, deterministic=True)`` gives the
    actions ``SAC.load(model_final.zip).predict`` gives, bit for bit (tests/test_agents.py). Stochastic
    actions differ in their random draws: ``SAC.load`` reseeds torch with the run's seed and builds
    the critics first, so ``collect`` keeps reading the zip."""
    from stable_baselines3.sac.policies import Actor

    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"actor file not found: {path}")
    return Actor.load(str(path), device="cpu")


def evaluate(model, env, episodes: int, seed: int, where_it_acts: bool = False,
             progress: bool = False) -> dict[str, float]:
    """Deterministic-policy return over ``episodes`` episodes whose reset seeds are seed, seed+1, ...

    Returns return_mean, return_std (sum of rewards per episode), success_rate (robosuite's
    success at any step of the episode) and episodes. With ``where_it_acts``, also the
    ``policy_stats.EVAL_ACTION_COLUMNS`` over these episodes' deterministic actions (every step
    of every episode: ``_where_it_acts``); reading them draws no random number and changes no action.
    With ``progress``, also progress_final and progress_max: the mean over episodes of
    ``env.unwrapped.task_progress()`` at the episode's end and its largest value in the episode
    (Door: hinge angle in rad; Wipe: markers wiped; ``envs.PROGRESS_UNITS``), read the same way.
    """
    returns, successes, finals, peaks = [], [], [], []
    steps: dict[str, list] = {"obs": [], "action": [], "decoded": []}
    for k in range(episodes):
        obs, _ = env.reset(seed=seed + k)
        total, success, done, peak = 0.0, False, False, -np.inf
        while not done:
            action, _ = model.predict(obs, deterministic=True)
            steps["obs"].append(obs)
            steps["action"].append(action)
            obs, reward, terminated, truncated, info = env.step(action)
            steps["decoded"].append(info.get("decoded_action", action))
            total += reward
            success = success or bool(info.get("is_success", False))
            done = terminated or truncated
            if progress:
                peak = max(peak, env.unwrapped.task_progress())
        returns.append(total)
        successes.append(success)
        if progress:
            finals.append(env.unwrapped.task_progress())
            peaks.append(peak)
    out = {"return_mean": float(np.mean(returns)), "return_std": float(np.std(returns)),
           "success_rate": float(np.mean(successes)), "episodes": episodes}
    if progress:
        out.update(progress_final=float(np.mean(finals)), progress_max=float(np.mean(peaks)))
    if where_it_acts:
        out.update(_where_it_acts(model, env, *(np.asarray(steps[k]) for k in ("obs", "action", "decoded"))))
    return out


def _where_it_acts(model, env, obs: np.ndarray, action: np.ndarray, decoded: np.ndarray) -> dict[str, float]:
    """``policy_stats.EVAL_ACTION_COLUMNS`` of an evaluation's steps: obs (N, d_o), the policy's
    action (N, d) and the action the task env got (N, d_a). In an offline LASER space (the eval
    env is a ``LatentActionWrapper``) the policy's action is the latent z and the env got its
    decoding; with an online LASER the policy's action is already decoded and z is read from its
    actor (``OnlineLaserSAC.latent_actions``); in the original and OSC spaces there is no z."""
    from laser_lib.policy_stats import ent_coef, eval_action_stats
    from laser_lib.wrappers import LatentActionWrapper

    if isinstance(env, LatentActionWrapper):
        space, latent, laser = env.env.action_space, action, env.laser
    elif hasattr(model, "latent_actions"):
        space, latent, laser = env.action_space, model.latent_actions(obs), model.laser
    else:
        space, latent, laser = env.action_space, None, None
    return {**eval_action_stats(decoded, (space.low, space.high), latent, laser), "ent_coef": ent_coef(model)}


class CheckedSAC(OverlappedUpdates, SAC):
    """SB3's SAC, stopping with FloatingPointError when a loss turns NaN/inf (no poisoned curve).

    One saving, with the same update bitwise (``tests/test_agents.py``): SB3's actor loss
    backpropagates through both critics, which also computes the critics' weight gradients;
    nothing reads them (the next critic ``zero_grad`` drops them). The critics' parameters stop
    requiring gradients from the critic's optimizer step to the actor's, so the actor's backward
    computes only what reaches the actor (7-9% of an update on this CPU, batch 128, [256, 256]).

    With ``lean_update`` (default) the updates run in ``sac.LeanUpdate``, the same update bitwise
    without SB3's per-update Python, and with ``paired_critics`` (default) in its subclass
    ``sac.PairedUpdate`` (both critics batched, bitwise the same again); models they do not
    cover fall back to ``LeanUpdate`` and to SB3's ``train``.
    """

    def __init__(self, *args: Any, lean_update: bool = True, paired_critics: bool = True,
                 warmup: str = "uniform", **kwargs: Any):
        self.lean_update, self.paired_critics, self.warmup = lean_update, paired_critics, warmup
        super().__init__(*args, **kwargs)

    def _sample_action(self, learning_starts: int, action_noise: Any = None,
                       n_envs: int = 1) -> tuple[np.ndarray, np.ndarray]:
        """SB3's, but for ``warmup="prior"`` (SACConfig.warmup) the warm-up's actions are N(0, I)
        clipped to the action box (the latent box of a LASER space), drawn from the action
        space's seeded generator as SB3's uniform ones are; (env action, replay-buffer action)."""
        if self.warmup != "prior" or self.num_timesteps >= learning_starts:
            return super()._sample_action(learning_starts, action_noise, n_envs)
        space = self.action_space
        draws = np.clip(space.np_random.standard_normal((n_envs, *space.shape)), space.low, space.high)
        scaled = self.policy.scale_action(draws.astype(space.dtype))
        return self.policy.unscale_action(scaled), scaled

    def _setup_model(self) -> None:
        super()._setup_model()
        critic = list(self.critic.parameters())
        # torch keeps step hooks out of an optimizer's pickled state; a loaded model registers them here
        self.critic.optimizer.register_step_post_hook(partial(_hook_requires_grad, critic, False))
        self.actor.optimizer.register_step_post_hook(partial(_hook_requires_grad, critic, True))

    def train(self, gradient_steps: int, batch_size: int = 64) -> None:
        try:
            if self.lean_update and LeanUpdate.supports(self):
                self._lean_train(gradient_steps, batch_size)
            else:
                super().train(gradient_steps, batch_size)
        finally:  # an exception between the two optimizer steps must not leave the critics frozen
            _hook_requires_grad(list(self.critic.parameters()), True)
        for key in ("train/actor_loss", "train/critic_loss", "train/ent_coef_loss"):
            value = self.logger.name_to_value.get(key)
            if value is not None and not np.isfinite(value):
                raise FloatingPointError(f"non-finite SAC {key.split('/')[1]} ({value}) "
                                         f"at {self.num_timesteps} env steps")


    def _lean_train(self, gradient_steps: int, batch_size: int) -> None:
        """``sac.LeanUpdate``'s updates, logged under SB3's keys (once per call, as SB3 logs)."""
        update = PairedUpdate if self.paired_critics and PairedUpdate.supports(self) else LeanUpdate
        means = update(self).train(gradient_steps, batch_size)
        self.logger.record("train/n_updates", self._n_updates, exclude="tensorboard")
        for name, value in means.items():
            self.logger.record(f"train/{name}", value)


def _hook_requires_grad(params: list, flag: bool, *_hook_args: Any) -> None:
    """Set ``requires_grad`` of ``params`` (used as a torch optimizer step hook)."""
    for p in params:
        p.requires_grad_(flag)


def _sac_class(cfg: TrainConfig):
    if cfg.action_space == "online":
        from laser_lib.online import OnlineLaserSAC

        return OnlineLaserSAC
    return CheckedSAC


def _optimizer_kwargs(s: SACConfig) -> dict[str, Any]:
    return {"optimizer_kwargs": {"fused": True}} if s.fused_adam else {}


def _build_model(cfg: TrainConfig, venv):
    s = cfg.sac
    extra = {}
    if cfg.action_space == "online":
        from laser_lib.online import online_model_kwargs

        extra = online_model_kwargs(cfg, venv)  # the LASER, its schedule and the latent policy
    return _sac_class(cfg)("MlpPolicy", venv, learning_rate=s.learning_rate, buffer_size=s.buffer_size,
               learning_starts=s.learning_starts, batch_size=s.batch_size, tau=s.tau, gamma=s.gamma,
               train_freq=1, gradient_steps=s.gradient_steps, ent_coef=s.ent_coef,
               target_entropy=s.target_entropy, target_update_interval=s.target_update_interval,
               policy_kwargs={"net_arch": list(s.net_arch), **_optimizer_kwargs(s), **extra.pop("policy_kwargs", {})},
               seed=cfg.seed, device="cpu", verbose=0, overlap_updates=s.overlap_updates,
               **({} if cfg.action_space == "online" else {"lean_update": s.lean_update,
                                                           "paired_critics": s.paired_critics, "warmup": s.warmup}),
               **extra)


def _curve_callback(cfg: TrainConfig, run_dir: Path, eval_env, curve_rows: list[dict], state: dict):
    """An SB3 callback that evaluates and checkpoints on the run's schedule (built lazily: SB3 import)."""
    from stable_baselines3.common.callbacks import BaseCallback

    class CurveCallback(BaseCallback):
        def _on_training_start(self) -> None:
            self._t0 = time.perf_counter() - state["wall_s"]
            if not curve_rows:
                self._evaluate()

        def _evaluate(self) -> None:
            steps = int(self.model.num_timesteps)
            row = {"run_id": cfg.run_id, "task": cfg.task, "action_space": cfg.action_space,
                   "variant": cfg.variant, "seed": cfg.seed, "env_steps": steps,
                   **evaluate(self.model, eval_env, cfg.eval_episodes, seed=cfg.seed + 20_000, where_it_acts=True,
                               progress=True)}
            # Online LASER: mean loss terms since the last evaluation (OnlineLaserSAC.pop_laser_log).
            row.update(getattr(self.model, "pop_laser_log", dict)())
            row["wall_s"] = round(time.perf_counter() - self._t0, 2)
            curve_rows.append(row)
            state["next_eval"] = (steps // cfg.eval_every + 1) * cfg.eval_every
            write_csv_atomic(pd.DataFrame(curve_rows, columns=CURVE_COLUMNS), run_dir / "curve.csv")

        def _on_step(self) -> bool:
            steps = self.model.num_timesteps
            if steps >= state["next_eval"]:
                self._evaluate()
            if steps >= state["next_checkpoint"]:
                state["next_checkpoint"] = (steps // cfg.checkpoint_every + 1) * cfg.checkpoint_every
                state["wall_s"] = time.perf_counter() - self._t0
                _save_checkpoint(self.model, run_dir, pd.DataFrame(curve_rows, columns=CURVE_COLUMNS),
                                 dict(state, num_timesteps=int(steps)), cfg.keep_checkpoints)
            return True

        def _on_training_end(self) -> None:
            if not curve_rows or curve_rows[-1]["env_steps"] < self.model.num_timesteps:
                self._evaluate()
            state["wall_s"] = time.perf_counter() - self._t0

    return CurveCallback()


def train(cfg: TrainConfig, resume: bool = False, progress: bool = False) -> pd.DataFrame:
    """Train SAC as ``cfg`` says; return the reward curve (CURVE_COLUMNS, one row per evaluation).

    With ``resume=True`` and a checkpoint in ``cfg.run_dir``, continue from it; otherwise start
    fresh (an existing curve in the folder is replaced).
    """
    run_dir = Path(cfg.run_dir)
    if cfg.action_space == "laser":  # a corrupt LASER is refused before anything of the run is written
        from laser_lib.laser import Laser

        Laser.load(cfg.laser_path)
    run_dir.mkdir(parents=True, exist_ok=True)
    (run_dir / "run.json").write_text(json.dumps(asdict(cfg), indent=1, default=str))
    seed_everything(cfg.seed)
    venv = _make_train_env(cfg)
    eval_env = _make_eval_env(cfg)
    ckpt = latest_checkpoint(run_dir) if resume else None
    if ckpt is None:
        model = _build_model(cfg, venv)
        curve_rows: list[dict] = []
        state = {"next_eval": 0, "next_checkpoint": cfg.checkpoint_every, "wall_s": 0.0}
    else:
        model = _sac_class(cfg).load(ckpt / "model.zip", env=venv, device="cpu")
        model.load_replay_buffer(ckpt / "replay_buffer.pkl")
        # round_trip: the rows already written come back to the last digit (pandas' default parser
        # may change the 17th significant digit, so a resumed curve would differ from an unbroken one)
        curve_rows = pd.read_csv(ckpt / "curve.csv", float_precision="round_trip").to_dict("records")
        state = json.loads((ckpt / "state.json").read_text())
        state.pop("sha256", None)
    callback = _curve_callback(cfg, run_dir, eval_env, curve_rows, state)
    remaining = max(cfg.total_steps - model.num_timesteps, 0)
    try:
        model.learn(remaining, callback=callback, reset_num_timesteps=ckpt is None, progress_bar=progress)
    finally:
        venv.close()
        eval_env.close()
    save_policy(model, run_dir / "model_final.zip")
    if hasattr(model, "save_laser"):  # online LASER: the learned space, reusable like an offline one
        model.save_laser(run_dir / "laser_final.pt")
    else:  # an online actor holds its LASER and decodes inside SAC's policy: SB3's Actor.load cannot rebuild it
        save_actor(model, run_dir / "actor.pt")
    curve = pd.DataFrame(curve_rows, columns=CURVE_COLUMNS)
    write_csv_atomic(curve, run_dir / "curve.csv")
    return curve


# --------------------------------------------------------------------------------------------
# Expert data
# --------------------------------------------------------------------------------------------


def collect(model_path: str | Path, task: str, episodes: int, seed: int = 0, n_envs: int = 16,
            deterministic: bool = False, progress: bool = True, vec_env: str = "workers", **env_overrides: Any):
    """Roll the SAC policy at ``model_path`` out for ``episodes`` episodes on ``task``.

    Actions are sampled from the policy (``deterministic=False``, default) so the data covers the
    expert's action distribution, not only its mode. Returns a ``TransitionDataset`` with obs,
    robot_state, action (original units), next_robot_state, next_obs, reward, done, episode, and
    metadata: task, source (the checkpoint), seed, the expert's return mean/std over these episodes.
    """
    from tqdm import tqdm

    from laser_lib.data import TransitionDataset

    if episodes < 1:
        raise ValueError(f"episodes must be >= 1, got {episodes}")
    model_path = Path(model_path)
    if not model_path.is_file():
        raise FileNotFoundError(f"expert checkpoint not found: {model_path}")
    seed_everything(seed)
    n_envs = min(n_envs, episodes)
    venv = make_vec_env(task, n_envs=n_envs, seed=seed, vec_env=vec_env if n_envs > 1 else "dummy",
                        **env_overrides)
    model = SAC.load(model_path, device="cpu")
    rows: dict[str, list] = {k: [] for k in ("obs", "action", "next_obs", "reward", "done", "episode")}
    episode_ids = np.arange(n_envs)  # the episode each env is currently running
    next_id, returns, ep_return = n_envs, [], np.zeros(n_envs)
    obs = venv.reset()
    bar = tqdm(total=episodes, desc=f"collect {task}", disable=not progress)
    while len(returns) < episodes:
        action, _ = model.predict(obs, deterministic=deterministic)
        next_obs, reward, done, infos = venv.step(action)
        for i in range(n_envs):
            if episode_ids[i] >= episodes:
                continue  # this env's episode is beyond the requested count
            true_next = infos[i]["terminal_observation"] if done[i] else next_obs[i]
            for key, value in (("obs", obs[i]), ("action", action[i]), ("next_obs", true_next),
                               ("reward", reward[i]), ("done", done[i]), ("episode", episode_ids[i])):
                rows[key].append(value)
            ep_return[i] += reward[i]
            if done[i]:
                returns.append(ep_return[i])
                ep_return[i], episode_ids[i], next_id = 0.0, next_id, next_id + 1
                bar.update(1)
        obs = next_obs
    bar.close()
    venv.close()
    arrays = {k: np.asarray(v) for k, v in rows.items()}
    return TransitionDataset(
        robot_state=robot_state(arrays["obs"], task).astype(np.float32),
        action=arrays["action"].astype(np.float32),
        next_robot_state=robot_state(arrays["next_obs"], task).astype(np.float32),
        obs=arrays["obs"].astype(np.float32), next_obs=arrays["next_obs"].astype(np.float32),
        reward=arrays["reward"].astype(np.float32), done=arrays["done"].astype(bool),
        episode=arrays["episode"].astype(np.int64),
        metadata={"task": task, "source": f"expert:{model_path}", "seed": seed, "episodes": episodes,
                  "deterministic": deterministic, "expert_return_mean": float(np.mean(returns)),
                  "expert_return_std": float(np.std(returns))})


# --------------------------------------------------------------------------------------------
# Command line: one entry per step, so each can run outside a notebook
# --------------------------------------------------------------------------------------------


def fit_laser(data_path: str | Path, out: str | Path, **config: Any) -> pd.DataFrame:
    """Fit a LASER (``laser.LaserConfig(**config)``) on the dataset at ``data_path``; save to ``out``."""
    from laser_lib.data import TransitionDataset
    from laser_lib.laser import Laser, LaserConfig

    data = TransitionDataset.load(data_path)
    laser = Laser(LaserConfig(**config), action_dim=data.action_dim, robot_state_dim=data.robot_state_dim,
                  task=data.metadata.get("task"))
    history = laser.fit(data)
    laser.save(out)
    return history


def _parse_sets(pairs: list[str]) -> dict[str, Any]:
    """``["key=value", ...]`` -> dict, values parsed as JSON where they parse (numbers, lists, true)."""
    out = {}
    for pair in pairs:
        key, sep, value = pair.partition("=")
        if not sep:
            raise SystemExit(f"--set expects key=value, got {pair!r}")
        try:
            out[key] = json.loads(value)
        except json.JSONDecodeError:
            out[key] = value
    return out


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="python -m laser_lib.agents", description=__doc__.split("\n")[0])
    sub = parser.add_subparsers(dest="command", required=True)
    tr = sub.add_parser("train", help="train SAC; writes curve.csv, checkpoints and model_final.zip")
    tr.add_argument("--task", required=True, choices=sorted(TASKS))
    tr.add_argument("--run-dir", required=True)
    tr.add_argument("--action-space", default="original", choices=ACTION_SPACES)
    tr.add_argument("--laser", dest="laser_path", help="LASER checkpoint for --action-space laser")
    tr.add_argument("--variant", default="")
    tr.add_argument("--steps", dest="total_steps", type=int, default=100_000)
    tr.add_argument("--n-envs", type=int, default=16)
    tr.add_argument("--seed", type=int, default=0)
    tr.add_argument("--eval-every", type=int, default=10_000)
    tr.add_argument("--eval-episodes", type=int, default=5)
    tr.add_argument("--checkpoint-every", type=int, default=25_000)
    tr.add_argument("--resume", action="store_true", help="continue from the latest checkpoint")
    tr.add_argument("--sac", nargs="*", default=[], metavar="KEY=VALUE", help="SACConfig fields")
    tr.add_argument("--env", nargs="*", default=[], metavar="KEY=VALUE", help="make_env overrides")
    co = sub.add_parser("collect", help="roll an expert out into a TransitionDataset (.npz)")
    co.add_argument("--expert", required=True, help="SAC model.zip")
    co.add_argument("--task", required=True, choices=sorted(TASKS))
    co.add_argument("--episodes", type=int, default=1000)
    co.add_argument("--out", required=True)
    co.add_argument("--seed", type=int, default=0)
    co.add_argument("--n-envs", type=int, default=16)
    co.add_argument("--deterministic", action="store_true")
    fl = sub.add_parser("fit-laser", help="fit a LASER on a TransitionDataset")
    fl.add_argument("--data", required=True)
    fl.add_argument("--out", required=True)
    fl.add_argument("--config", nargs="*", default=[], metavar="KEY=VALUE", help="LaserConfig fields")
    args = parser.parse_args(argv)
    if args.command == "train":
        fields = {k: v for k, v in vars(args).items() if k not in ("command", "resume", "sac", "env")}
        cfg = TrainConfig(**fields, sac=SACConfig(**_parse_sets(args.sac)), env_overrides=_parse_sets(args.env))
        curve = train(cfg, resume=args.resume, progress=True)
        print(curve.to_string(index=False))
    elif args.command == "collect":
        data = collect(args.expert, args.task, args.episodes, seed=args.seed, n_envs=args.n_envs,
                       deterministic=args.deterministic)
        data.save(args.out)
        print(f"{len(data)} transitions -> {args.out}; expert return "
              f"{data.metadata['expert_return_mean']:.2f} +- {data.metadata['expert_return_std']:.2f}")
    else:
        history = fit_laser(args.data, args.out, **_parse_sets(args.config))
        print(history.tail(2).to_string(index=False))


if __name__ == "__main__":
    main()
