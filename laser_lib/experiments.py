"""The paper's experiments as functions of one typed config each; the notebooks call these.

    ExpertConfig   -> run_expert     SAC expert on a base task + expert episodes (Exp1 data)
    OfflineConfig  -> run_offline    SAC in original / OSC / offline-LASER space (Exp1, and Exp2
                                     when the task is a transfer task and the data the base task's)
    OnlineConfig   -> run_online     SAC with LASER learned online (Exp3)
    QualitativeConfig -> run_qualitative  latent dims, traversals, plane alignment, clips (Exp4)

Every config field is a notebook parameter: the notebook's ``parameters`` cell repeats the
fields with literal defaults, and ``tests/test_notebooks.py`` checks that they match.
Paths are relative to the repository root (papermill runs the notebooks there).
"""

from __future__ import annotations

import dataclasses
import json
import shutil
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from laser_lib.agents import SACConfig, TrainConfig, collect, train
from laser_lib.laser import VARIANTS, Laser, LaserConfig

BASE_TASK = {"door": "door", "door_damped": "door", "wipe": "wipe", "wipe_circles": "wipe",
             "door_osc": "door", "wipe_osc": "wipe"}


class NotebookConfig:
    """A config whose fields are a notebook's parameters."""

    @classmethod
    def from_namespace(cls, namespace: dict[str, Any]):
        """Build from a notebook's globals: every field is read from the parameter of its name."""
        missing = [f.name for f in dataclasses.fields(cls) if f.name not in namespace]
        if missing:
            raise NameError(f"{cls.__name__}: the notebook defines no parameter(s) {missing}")
        return cls(**{f.name: namespace[f.name] for f in dataclasses.fields(cls)})

    @classmethod
    def from_params(cls, params: dict[str, Any]):
        """Build from a notebook's parameters; unknown keys raise naming the valid ones."""
        names = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(params) - names)
        if unknown:
            raise ValueError(f"unknown {cls.__name__} parameter(s) {unknown}; valid: {sorted(names)}")
        return cls(**params)


@dataclass
class RunConfig(NotebookConfig):
    """Fields shared by every SAC run (the paper gives no SAC settings: all ours, see params/)."""

    task: str = "door"  # env task (envs.TASKS)
    seed: int = 0  # seeds everything of this run
    run_dir: str = "results/manual"  # where the curve, checkpoints and models go
    total_steps: int = 100_000  # env steps of SAC training
    n_envs: int = 16  # parallel envs (paper: 16)
    vec_env: str = "workers"  # workers: a process per core (fast); subproc: a process per env; dummy: one process
    eval_every: int = 10_000  # env steps between evaluations
    eval_episodes: int = 5  # deterministic episodes per evaluation
    checkpoint_every: int = 25_000  # env steps between checkpoints (runs resume from them)
    horizon: int = 0  # episode length override; 0 keeps the task default of 250
    sac_learning_rate: float = 5e-4  # SACConfig.learning_rate
    sac_batch_size: int = 128  # SACConfig.batch_size
    sac_gradient_steps: int = 8  # SACConfig.gradient_steps: updates per vector step
    sac_learning_starts: int = 2_000  # SACConfig.learning_starts: uniform random steps first
    sac_buffer_size: int = 1_000_000  # SACConfig.buffer_size
    sac_hidden: int = 256  # width of SAC's two hidden layers

    def train_config(self, **kw: Any) -> TrainConfig:
        sac = SACConfig(learning_rate=self.sac_learning_rate, batch_size=self.sac_batch_size,
                        gradient_steps=self.sac_gradient_steps, learning_starts=self.sac_learning_starts,
                        buffer_size=self.sac_buffer_size, net_arch=(self.sac_hidden, self.sac_hidden))
        overrides = {"horizon": self.horizon} if self.horizon else {}
        return TrainConfig(task=self.task, run_dir=self.run_dir, total_steps=self.total_steps,
                           n_envs=self.n_envs, vec_env=self.vec_env, seed=self.seed, eval_every=self.eval_every,
                           eval_episodes=self.eval_episodes, checkpoint_every=self.checkpoint_every,
                           run_id=Path(self.run_dir).name, env_overrides=overrides, sac=sac, **kw)

@dataclass
class ExpertConfig(RunConfig):
    """A SAC expert in the original action space and its episodes (paper Sec. IV-C, Exp1)."""

    expert_episodes: int = 1_000  # episodes rolled out into expert.npz (paper: 1,000)
    reuse_expert: str = ""  # a committed model_final.zip to use instead of training (empty: train one)
    retrain: bool = False  # train even when reuse_expert exists


@dataclass
class OfflineConfig(RunConfig):
    """SAC in one action space; LASER variants are fitted on a base task's expert data."""

    variant: str = "CDVAE"  # "original", "osc", or a LASER variant (laser.VARIANTS)
    experts_root: str = "results/experts"  # expert runs live in <experts_root>/<base task>-s<expert_seed>
    expert_seed: int = 0  # seed of the expert run whose data LASER is fitted on
    laser_from: str = ""  # results root of offline runs whose LASER to reuse (empty: fit one here)
    latent_dim: int = 4  # LASER latent size (paper: 4 on Wipe; our choice on Door)
    laser_epochs: int = 50  # LASER training epochs (ours)
    laser_hidden: int = 256  # width of LASER's two hidden layers (ours)
    laser_batch_size: int = 256  # LASER batch (ours)
    laser_learning_rate: float = 1e-3  # LASER Adam lr (ours)

    def __post_init__(self) -> None:
        if self.variant not in ("original", "osc", *VARIANTS):
            raise ValueError(f"unknown variant {self.variant!r}; valid: original, osc, {list(VARIANTS)}")
        if self.task not in BASE_TASK:
            raise ValueError(f"unknown task {self.task!r}; valid: {sorted(BASE_TASK)}")

    @property
    def expert_dir(self) -> Path:
        """The base task's expert run (a transfer task uses its base task's expert, Exp2)."""
        return Path(self.experts_root) / f"{BASE_TASK[self.task]}-s{self.expert_seed}"

    @property
    def laser_path(self) -> Path:
        """Where this run's LASER is: reused from <laser_from>/<base>-<variant>-s<seed>, or fitted here."""
        if self.laser_from:
            return Path(self.laser_from) / f"{BASE_TASK[self.task]}-{self.variant}-s{self.seed}" / "laser.pt"
        return Path(self.run_dir) / "laser.pt"


@dataclass
class OnlineConfig(RunConfig):
    """SAC with a LASER learned while the policy learns (paper Sec. IV-C, Exp3)."""

    variant: str = "online"  # "original", "online" (decoder gets actor gradients) or "online_nograd"
    latent_dim: int = 4  # LASER latent size
    laser_starts: int = 2_000  # env steps before the first LASER update (online.OnlineConfig)
    laser_every: int = 4  # policy gradient steps between LASER update phases
    laser_steps: int = 1  # LASER gradient steps per phase
    laser_warmup_steps: int = 500  # LASER steps on the warm-up data before the latent box is first fitted
    laser_refit_every: int = 10_000  # env steps between refits of LASER's normalisers and latent box (0: once)

    def __post_init__(self) -> None:
        if self.variant not in ("original", "online", "online_nograd"):
            raise ValueError(f"unknown variant {self.variant!r}; valid: original, online, online_nograd")


def expert_files(expert_dir: str | Path) -> tuple[Path, Path]:
    """(policy zip, expert dataset npz) inside an expert run folder."""
    return Path(expert_dir) / "model_final.zip", Path(expert_dir) / "expert.npz"


def run_expert(cfg: ExpertConfig) -> dict[str, Any]:
    """Train (or reuse) the expert, then roll it out; returns {"curve", "data"} (curve may be None)."""
    model_path, data_path = expert_files(cfg.run_dir)
    Path(cfg.run_dir).mkdir(parents=True, exist_ok=True)
    curve = None
    reuse = Path(cfg.reuse_expert) if cfg.reuse_expert else None
    if reuse is not None and reuse.is_file() and not cfg.retrain:
        shutil.copy2(reuse, model_path)
        (Path(cfg.run_dir) / "expert_source.json").write_text(json.dumps({"reused": str(reuse)}))
        reused_curve = reuse.parent / "curve.csv"
        curve = pd.read_csv(reused_curve) if reused_curve.is_file() else None
    else:
        curve = train(cfg.train_config(), resume=True)
    overrides = {"horizon": cfg.horizon} if cfg.horizon else {}
    data = collect(model_path, cfg.task, cfg.expert_episodes, seed=cfg.seed + 1, n_envs=cfg.n_envs,
                   vec_env=cfg.vec_env, progress=False, **overrides)
    data.save(data_path)
    return {"curve": curve, "data": data}


def fit_offline_laser(cfg: OfflineConfig) -> tuple[Laser, pd.DataFrame | None]:
    """The LASER for ``cfg``: loaded when reused (``laser_from``), else fitted on the expert data
    and saved to run_dir/laser.pt with its training history (laser_history.csv)."""
    from laser_lib.data import TransitionDataset

    if cfg.laser_from:
        return Laser.load(cfg.laser_path), None
    data = TransitionDataset.load(expert_files(cfg.expert_dir)[1])
    laser = Laser(LaserConfig(variant=cfg.variant, latent_dim=cfg.latent_dim, epochs=cfg.laser_epochs,
                              hidden_sizes=(cfg.laser_hidden, cfg.laser_hidden), batch_size=cfg.laser_batch_size,
                              learning_rate=cfg.laser_learning_rate, seed=cfg.seed, progress=False),
                  action_dim=data.action_dim, robot_state_dim=data.robot_state_dim, task=data.metadata["task"])
    history = laser.fit(data)
    laser.save(cfg.laser_path)
    history.to_csv(Path(cfg.run_dir) / "laser_history.csv", index=False)
    return laser, history


def run_offline(cfg: OfflineConfig) -> dict[str, Any]:
    """SAC on cfg.task in cfg.variant's action space; returns {"curve", "laser_history"}."""
    Path(cfg.run_dir).mkdir(parents=True, exist_ok=True)
    if cfg.variant in ("original", "osc"):
        return {"curve": train(cfg.train_config(action_space=cfg.variant, variant=cfg.variant), resume=True),
                "laser_history": None}
    _, history = fit_offline_laser(cfg)
    tcfg = cfg.train_config(action_space="laser", laser_path=str(cfg.laser_path), variant=cfg.variant)
    return {"curve": train(tcfg, resume=True), "laser_history": history}


def run_online(cfg: OnlineConfig) -> dict[str, Any]:
    """SAC in the original space or with online LASER; returns {"curve"}."""
    Path(cfg.run_dir).mkdir(parents=True, exist_ok=True)
    if cfg.variant == "original":
        return {"curve": train(cfg.train_config(action_space="original", variant="original"), resume=True)}
    online = {"latent_dim": cfg.latent_dim, "laser_starts": cfg.laser_starts, "laser_every": cfg.laser_every,
              "laser_steps": cfg.laser_steps, "decoder_grad": cfg.variant == "online",
              "laser_warmup_steps": cfg.laser_warmup_steps, "refit_every": cfg.laser_refit_every}
    tcfg = cfg.train_config(action_space="online", variant=cfg.variant, online=online)
    return {"curve": train(tcfg, resume=True)}


@dataclass
class QualitativeConfig(NotebookConfig):
    """Exp4 on Wipe: latent dims (Fig. 6), traversals (Fig. 7), plane alignment, rollout clips."""

    task: str = "wipe"  # task of the LASER and the traversals (paper: Wipe)
    seed: int = 0  # seeds traversal phases, frequencies and env resets
    run_dir: str = "results/qualitative/wipe-s0"  # figures and tables go here
    laser_path: str = "results/offline/wipe-CDVAE-s0/laser.pt"  # the offline LASER to inspect
    expert_dir: str = "results/experts/wipe-s0"  # its expert data (rollouts for Fig. 6)
    n_rollouts: int = 10  # expert rollouts in Fig. 6 (paper: 10)
    n_traversals: int = 200  # sinusoidal traversals in Fig. 7 (paper: 200)
    traversal_steps: int = 100  # env steps per traversal
    traversal_period: float = 50.0  # env steps per sinusoid period (before a random 0.5-1.5x rate)
    clip_runs: list = dataclasses.field(default_factory=list)  # run folders whose final policy is rendered
    clip_steps: int = 100  # env steps per rollout clip


def run_qualitative(cfg: QualitativeConfig) -> dict[str, Any]:
    """Compute and save Exp4's tables and figures under cfg.run_dir; return the tables and paths."""
    from laser_lib import qualitative as q
    from laser_lib.data import TransitionDataset

    out = Path(cfg.run_dir)
    out.mkdir(parents=True, exist_ok=True)
    laser = Laser.load(cfg.laser_path)
    data = TransitionDataset.load(expert_files(cfg.expert_dir)[1])
    means = q.encoder_means(laser, data, cfg.n_rollouts)
    activity = laser.latent_activity(data)
    lat = q.traversals(cfg.task, cfg.n_traversals, cfg.traversal_steps, cfg.traversal_period, laser, cfg.seed)
    orig = q.traversals(cfg.task, cfg.n_traversals, cfg.traversal_steps, cfg.traversal_period, None, cfg.seed)
    shares = {"LASER": q.plane_share(lat), "original": q.plane_share(orig)}
    alignment = pd.DataFrame([{"action_space": k, "trajectory": i, "plane_share": v}
                              for k, vals in shares.items() for i, v in enumerate(vals)])
    means.to_csv(out / "encoder_means.csv", index=False)
    activity.to_csv(out / "latent_activity.csv", index=False)
    alignment.to_csv(out / "plane_alignment.csv", index=False)
    np.save(out / "traversals_laser.npy", lat)
    from laser_lib.envs import make_env

    table_z = float(make_env(cfg.task).sim_env.table_offset[2])
    figs = {"fig6": q.plot_encoder_means(means, out / "fig6_latent_dims.png"),
            "fig7": q.plot_traversals(lat, table_z, out / "fig7_traversals.png"),
            "alignment": q.plot_plane_share(shares, out / "plane_alignment.png")}
    clips = [q.render_clip(r, out / f"clip_{Path(r).name}.gif", cfg.clip_steps, cfg.seed) for r in cfg.clip_runs]
    return {"encoder_means": means, "activity": activity, "alignment": alignment, "figures": figs, "clips": clips}
