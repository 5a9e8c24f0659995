"""Each notebook's typed config: its fields are the notebook's parameters, checked when it is built.

    ExpertConfig      00_experts.ipynb       SAC expert on a base task + expert episodes (Exp1 data)
    OfflineConfig     01_offline, 02_transfer  SAC in original / OSC / offline-LASER space (Exp1, Exp2)
    OnlineConfig      03_online.ipynb        SAC with LASER learned online (Exp3)
    QualitativeConfig 04_qualitative.ipynb   latent dims, traversals, plane alignment, clips (Exp4)

``NOTEBOOK_CONFIGS`` maps each notebook to its config: the sweep builds every run's config before
any run starts (types, tasks of ``envs.TASKS``, variants), records it in the run's request
(``request_config``) and reads what the run depends on and leaves (``dependencies``,
``artefacts``); ``laser_lib.experiments`` runs them. The notebook's ``parameters`` cell repeats the
fields with literal defaults, and ``tests/test_notebooks.py`` checks that they match. Paths are
relative to the repository root (papermill runs the notebooks there).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from laser_lib.agents import WARMUPS, SACConfig, TrainConfig
from laser_lib.laser import VARIANTS, LaserConfig
from laser_lib.online import REFIT_ROWS
from laser_lib.runrecord import run_name

# Python types of the annotations the configs use (annotations are strings under PEP 563).
_TYPES = {"int": int, "float": float, "str": str, "bool": bool, "list": list}
# Names a notebook defines after its config cell; not parameters, so never "unknown" when rerun by hand.
NOTEBOOK_OUTPUT_NAMES = frozenset({"cfg", "result", "clip"})


def check_task(task: str) -> None:
    """Raise ValueError naming the valid tasks (envs.TASKS) when ``task`` is not one."""
    from laser_lib.envs import TASKS

    if task not in TASKS:
        raise ValueError(f"unknown task {task!r}; valid tasks: {sorted(TASKS)}")


def base_task(task: str) -> str:
    """The base task whose expert data and LASER a task uses: the task of the same robosuite env, suite
    and reading (door_damped -> door, wipe_circles -> wipe, door_damped_literal -> door_literal,
    door_damped_rs -> door_rs; paper Exp2 transfers a base task's LASER)."""
    from laser_lib.envs import LITERAL_TASKS, TASKS

    check_task(task)
    suffix = "_rs" if TASKS[task]["suite"] == "robosuite" else "_literal" if task in LITERAL_TASKS else ""
    base = TASKS[task]["env"].lower() + suffix
    if base not in TASKS:
        raise ValueError(f"task {task!r} has no base task ({base!r} is not in envs.TASKS)")
    return base


# Evaluation's env steps per training env step, at most, in the study's and the paper's profiles
# (tests/test_task_readings.py): at Wipe's horizon 1000 an evaluation episode costs 4x the literal one.
EVAL_SHARE_LIMIT = 0.15


def eval_share(task: str, total_steps: int, eval_every: int, eval_episodes: int, horizon: int = 0) -> float:
    """Upper bound on a run's evaluation env steps per training env step: an evaluation at step 0 and
    every ``eval_every`` env steps, each ``eval_episodes`` episodes of the task's horizon (``horizon``
    if non-zero; episodes that end early cost less)."""
    from laser_lib.envs import task_defaults

    length = horizon or task_defaults(task)["horizon"]
    return (total_steps // eval_every + 1) * eval_episodes * length / total_steps


class NotebookConfig:
    """A config whose fields are a notebook's parameters, checked when it is built: every value
    has its field's type (an int is taken for a float; a string is never taken for a bool or a
    number: YAML's '200' and papermill's ``-p retrain false`` are strings)."""

    @classmethod
    def from_namespace(cls, namespace: dict[str, Any], before: set[str] | None = None):
        """Build from a notebook's globals: every field is read from the parameter of its name.

        ``before``: the global names defined before the parameters cell; any other public name
        that is no field came from papermill's injected cell (a misspelt ``-p``) and raises.
        """
        names = {f.name for f in dataclasses.fields(cls)}
        if before is not None:
            unknown = sorted(n for n in set(namespace) - set(before) - names - NOTEBOOK_OUTPUT_NAMES
                             if not n.startswith("_"))
            if unknown:
                raise NameError(f"unknown {cls.__name__} parameter(s) {unknown}; valid: {sorted(names)}")
        missing = sorted(names - set(namespace))
        if missing:
            raise NameError(f"{cls.__name__}: the notebook defines no parameter(s) {missing}")
        return cls(**{n: namespace[n] for n in names})

    @classmethod
    def from_params(cls, params: dict[str, Any]):
        """Build from a notebook's parameters; unknown keys raise naming the valid ones."""
        names = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(params) - names)
        if unknown:
            raise ValueError(f"unknown {cls.__name__} parameter(s) {unknown}; valid: {sorted(names)}")
        return cls(**params)

    def __post_init__(self) -> None:
        self._check_types()

    def _check_types(self) -> None:
        """Raise TypeError naming the first field whose value is not of the field's type."""
        for f in dataclasses.fields(self):
            want = _TYPES[f.type if isinstance(f.type, str) else f.type.__name__]
            value = getattr(self, f.name)
            if want is float and isinstance(value, int) and not isinstance(value, bool):
                setattr(self, f.name, float(value))
            elif not isinstance(value, want) or (want is int and isinstance(value, bool)):
                hint = ""
                if isinstance(value, str) and want is bool:
                    hint = " (a string: write true/false unquoted in YAML; papermill's -p reads only True/False as booleans)"
                elif isinstance(value, str) and want in (int, float):
                    hint = " (a string: unquote it in YAML; YAML reads 5e-4 as a string, 5.0e-4 as a float)"
                raise TypeError(f"{type(self).__name__}.{f.name} must be {want.__name__}, "
                                f"got {type(value).__name__} {value!r}{hint}")

    # Fields added after runs were recorded with this config -> the value every such run had.
    # A field here enters a run's identity only when set to another value (request_config), so
    # the runs recorded before it keep their identity; changing its default still changes it.
    ADDED_FIELDS: ClassVar[dict[str, Any]] = {}

    def request_config(self) -> dict[str, Any]:
        """The config as a run's request records it (runrecord): every field, defaults included,
        but an ADDED_FIELDS field at the value the runs recorded before it had."""
        added = type(self).ADDED_FIELDS
        return {k: v for k, v in dataclasses.asdict(self).items() if k not in added or v != added[k]}

    def dependencies(self) -> list[Path]:
        """What this run reads that other runs or the repository made: run folders (their
        identity in status.json) and files (their checksum). They enter the run's identity."""
        return []

    def artefacts(self) -> list[str]:
        """Files (relative to run_dir) that later runs or the analysis read: a run is done only
        when each exists and matches the checksum recorded when the run finished."""
        return []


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
    horizon: int = 0  # episode length override; 0 keeps the task's default (Door 250, Wipe 1000, *_literal 250)
    sac_learning_rate: float = 5e-4  # SACConfig.learning_rate
    sac_batch_size: int = 128  # SACConfig.batch_size
    sac_gradient_steps: int = 8  # SACConfig.gradient_steps: updates per vector step
    sac_learning_starts: int = 2_000  # SACConfig.learning_starts: uniform random steps first
    sac_buffer_size: int = 1_000_000  # SACConfig.buffer_size
    sac_hidden: int = 256  # width of SAC's two hidden layers

    def train_config(self, warmup: str = "uniform", **kw: Any) -> TrainConfig:
        """The TrainConfig of this run; ``warmup``: SACConfig.warmup, the rest TrainConfig fields."""
        sac = SACConfig(learning_rate=self.sac_learning_rate, batch_size=self.sac_batch_size,
                        gradient_steps=self.sac_gradient_steps, learning_starts=self.sac_learning_starts,
                        buffer_size=self.sac_buffer_size, net_arch=(self.sac_hidden, self.sac_hidden),
                        warmup=warmup)
        overrides = {"horizon": self.horizon} if self.horizon else {}
        return TrainConfig(task=self.task, run_dir=self.run_dir, total_steps=self.total_steps,
                           n_envs=self.n_envs, vec_env=self.vec_env, seed=self.seed, eval_every=self.eval_every,
                           eval_episodes=self.eval_episodes, checkpoint_every=self.checkpoint_every,
                           run_id=Path(self.run_dir).name, env_overrides=overrides, sac=sac, **kw)

    def __post_init__(self) -> None:
        super().__post_init__()
        check_task(self.task)
        if self.vec_env not in ("workers", "subproc", "dummy"):
            raise ValueError(f"unknown vec_env {self.vec_env!r}; valid: workers, subproc, dummy")
        if self.horizon < 0:
            raise ValueError(f"horizon must be >= 0 (0 keeps the task's default), got {self.horizon}")
        # The ranges the training checks (TrainConfig, SACConfig: step counts, envs, batch, rates),
        # checked here too, so that a sweep refuses a bad value before any run starts, not in its kernel.
        self.train_config()

    def artefacts(self) -> list[str]:
        # The analysis reads the curve. The final policy (model_final.zip and actor.pt, git-ignored
        # like the checkpoints) is not required: a fresh clone of a committed run is done without it,
        # instead of training hours again for a file only Exp4's rollout clips read; those clip runs'
        # actors are committed (.gitignore) and run_qualitative checks them before any work.
        return ["curve.csv"]


@dataclass
class ExpertConfig(RunConfig):
    """A SAC expert in the original action space and its episodes (paper Sec. IV-C, Exp1)."""

    expert_episodes: int = 1_000  # episodes rolled out into expert.npz (paper: 1,000)
    reuse_expert: str = ""  # a committed model_final.zip to use instead of training (empty: train one)
    retrain: bool = False  # train even when reuse_expert exists

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.expert_episodes < 1:
            raise ValueError(f"expert_episodes must be >= 1, got {self.expert_episodes}")

    @property
    def reuses(self) -> bool:
        """Whether this run copies a committed policy instead of training one."""
        return bool(self.reuse_expert) and not self.retrain

    def dependencies(self) -> list[Path]:
        return [Path(self.reuse_expert)] if self.reuses else []

    def artefacts(self) -> list[str]:
        return ["model_final.zip", "expert.npz"]  # expert.npz: the data LASER is fitted on (Exp1)


# LASER's ablations (paper Sec. V-A, Fig. 2): variants no later run reads the LASER of
ABLATION_VARIANTS = ("CDAE", "CVAE", "CAE", "DVAE", "DAE", "VAE", "AE")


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
    laser_beta_kl: float = 0.01  # KL weight of the variational variants (paper Sec. V-A: 0.01); AE variants have none
    latent_box_sds: float = 0.0  # the latent box SAC acts in: 0 keeps the fitted quantile box (the first study's); s > 0 makes it the encoder means' mean +- s of their stds per dim (issue 41: 2, 1.5); LASER spaces only
    sac_warmup: str = "uniform"  # SAC's warm-up actions (SACConfig.warmup): "uniform" in the box (the first study's) or "prior", LASER's N(0, I) clipped to the latent box; LASER spaces only

    # issue 41's knobs of the LASER space, added after the first study: at these values a run is
    # the one recorded before them (same identity)
    ADDED_FIELDS: ClassVar[dict[str, Any]] = {"latent_box_sds": 0.0, "sac_warmup": "uniform"}

    def __post_init__(self) -> None:
        super().__post_init__()
        if not (np.isfinite(self.laser_beta_kl) and self.laser_beta_kl >= 0):
            raise ValueError(f"laser_beta_kl must be finite and >= 0, got {self.laser_beta_kl}")
        if self.variant not in ("original", "osc", *VARIANTS):
            raise ValueError(f"unknown variant {self.variant!r}; valid: original, osc, {list(VARIANTS)}")
        if not (np.isfinite(self.latent_box_sds) and self.latent_box_sds >= 0):
            raise ValueError(f"latent_box_sds must be finite and >= 0 (0: the quantile box), got {self.latent_box_sds}")
        if self.sac_warmup not in WARMUPS:
            raise ValueError(f"sac_warmup must be one of {WARMUPS}, got {self.sac_warmup!r}")
        if not self.uses_laser and (self.latent_box_sds != 0 or self.sac_warmup != "uniform"):
            raise ValueError(f"latent_box_sds and sac_warmup set the LASER space's latent box and warm-up; "
                             f"the {self.variant} space has neither (leave them at 0 and 'uniform')")
        if self.uses_laser:
            base_task(self.task)  # a LASER run needs a base task's expert data (raises when there is none)
            self.laser_config()  # its ranges (latent size, epochs, widths, batch, rate), before any run starts

    def laser_config(self) -> LaserConfig:
        """The config of the LASER this run fits (a LASER variant only)."""
        beta_kl = self.laser_beta_kl if VARIANTS[self.variant].variational else None  # None: the AE's 0
        return LaserConfig(variant=self.variant, latent_dim=self.latent_dim, epochs=self.laser_epochs,
                           hidden_sizes=(self.laser_hidden, self.laser_hidden), batch_size=self.laser_batch_size,
                           learning_rate=self.laser_learning_rate, beta_kl=beta_kl, seed=self.seed, progress=False)

    @property
    def uses_laser(self) -> bool:
        """Whether SAC acts in a LASER space (else original or OSC: no expert data needed)."""
        return self.variant not in ("original", "osc")

    @property
    def expert_dir(self) -> Path:
        """The base task's expert run (a transfer task uses its base task's expert, Exp2)."""
        return Path(self.experts_root) / run_name(base_task(self.task), seed=self.expert_seed)

    @property
    def laser_path(self) -> Path:
        """Where this run's LASER is: reused from <laser_from>/<base>-<variant>-s<seed>, or fitted here."""
        if self.laser_from:
            return Path(self.laser_from) / run_name(base_task(self.task), self.variant, seed=self.seed) / "laser.pt"
        return Path(self.run_dir) / "laser.pt"

    def dependencies(self) -> list[Path]:
        if not self.uses_laser:
            return []
        return [self.laser_path.parent] if self.laser_from else [self.expert_dir]

    def artefacts(self) -> list[str]:
        # transfer runs, Exp4 and issue 41's candidates read LASER's own (CDVAE) laser.pt; no run reads
        # an ablation's (Fig. 2's CDAE ... AE: 42 fits of ~0.95 MB in the second study), so git keeps
        # those out (.gitignore; issue 42's ~60 MB) and a fresh clone of such a run is done without it
        kept = self.uses_laser and not self.laser_from and self.variant not in ABLATION_VARIANTS
        return super().artefacts() + (["laser.pt"] if kept else [])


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
    laser_refit_rows: str = "buffer"  # normalisers refitted on the whole replay "buffer" or its "newest" rows (online.OnlineConfig.refit_rows)
    laser_action_std_floor: float = 0.1  # each action normaliser std at least this x the box's half-width (online.OnlineConfig.action_std_floor)
    latent_box_sds: float = 0.0  # the latent box: 0 the fitted quantile box (the first study's), s > 0 the encoder means' mean +- s stds per dim at each box fit (issue 41; online.OnlineConfig.latent_box_sds); online variants only

    # The first study's runs (params/online.yaml, study) were made before laser_refit_rows existed,
    # with what is now "newest"; their profile names it, and they keep their identity. Runs made
    # before laser_action_std_floor (the first study's, issue 38's validation) had no floor (0.0),
    # and before latent_box_sds the quantile box (0.0).
    ADDED_FIELDS: ClassVar[dict[str, Any]] = {"laser_refit_rows": "newest", "laser_action_std_floor": 0.0,
                                              "latent_box_sds": 0.0}

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.variant not in ("original", "online", "online_nograd"):
            raise ValueError(f"unknown variant {self.variant!r}; valid: original, online, online_nograd")
        if self.laser_refit_rows not in REFIT_ROWS:
            raise ValueError(f"laser_refit_rows must be one of {REFIT_ROWS}, got {self.laser_refit_rows!r}")
        if self.variant == "original" and self.latent_box_sds != 0:
            raise ValueError("latent_box_sds sets the online LASER's latent box; the original space has none (leave it 0)")
        if self.variant != "original":
            from laser_lib.online import OnlineConfig as OnlineLaserConfig

            OnlineLaserConfig(**self.online_settings())  # its ranges, before any run starts

    def online_settings(self) -> dict[str, Any]:
        """The online LASER's settings (``online.OnlineConfig`` fields) this run trains with."""
        return {"latent_dim": self.latent_dim, "laser_starts": self.laser_starts, "laser_every": self.laser_every,
                "laser_steps": self.laser_steps, "decoder_grad": self.variant == "online",
                "laser_warmup_steps": self.laser_warmup_steps, "refit_every": self.laser_refit_every,
                "refit_rows": self.laser_refit_rows, "action_std_floor": self.laser_action_std_floor,
                "latent_box_sds": self.latent_box_sds}

    def artefacts(self) -> list[str]:
        return super().artefacts() + (["laser_final.pt"] if self.variant != "original" else [])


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

    def __post_init__(self) -> None:
        super().__post_init__()
        check_task(self.task)
        bad = [r for r in self.clip_runs if not isinstance(r, str)]
        if bad:
            raise TypeError(f"QualitativeConfig.clip_runs must be a list of run folders (str), got {bad!r}")

    def dependencies(self) -> list[Path]:
        return [Path(self.laser_path).parent, Path(self.expert_dir), *(Path(r) for r in self.clip_runs)]

    def clip_files(self) -> list[str]:
        """Clip file names in run_dir, one per clip run."""
        return [f"clip_{Path(r).name}.gif" for r in self.clip_runs]

    def artefacts(self) -> list[str]:
        return ["encoder_means.csv", "latent_activity.csv", "plane_alignment.csv", "fig6_latent_dims.png",
                "fig7_traversals.png", "plane_alignment.png", *self.clip_files()]


# The config each notebook's parameters cell mirrors (tools/make_notebooks.py writes the cell from it).
NOTEBOOK_CONFIGS: dict[str, type[NotebookConfig]] = {
    "00_experts.ipynb": ExpertConfig,
    "01_offline.ipynb": OfflineConfig,
    "02_transfer.ipynb": OfflineConfig,
    "03_online.ipynb": OnlineConfig,
    "04_qualitative.ipynb": QualitativeConfig,
}
