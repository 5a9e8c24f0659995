"""The paper's experiments as functions of one typed config each (``laser_lib.configs``); the
notebooks call these.

    run_expert       SAC expert on a base task + expert episodes (Exp1 data)
    run_offline      SAC in original / OSC / offline-LASER space (Exp1, and Exp2 when the task is a
                     transfer task and the data the base task's)
    run_online       SAC with LASER learned online (Exp3)
    run_qualitative  latent dims, traversals, plane alignment, clips (Exp4)

Paths are relative to the repository root (papermill runs the notebooks there).
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from laser_lib.agents import collect, latest_checkpoint, train
from laser_lib.configs import ExpertConfig, OfflineConfig, OnlineConfig, QualitativeConfig
from laser_lib.laser import VARIANTS, Laser


def expert_files(expert_dir: str | Path) -> tuple[Path, Path]:
    """(policy zip, expert dataset npz) inside an expert run folder."""
    return Path(expert_dir) / "model_final.zip", Path(expert_dir) / "expert.npz"


def training_finished(run_dir: str | Path, total_steps: int) -> bool:
    """Whether ``run_dir`` holds a finished training: the final policy (``agents.train`` writes it
    after the last update) and a curve that reached ``total_steps``. A fresh clone has both for a
    committed expert, whose git-ignored episodes then need collecting again, not hours of training."""
    model, curve = expert_files(run_dir)[0], Path(run_dir) / "curve.csv"
    if not (model.is_file() and curve.is_file()):
        return False
    steps = pd.read_csv(curve)["env_steps"]
    return len(steps) > 0 and int(steps.iloc[-1]) >= total_steps


def run_expert(cfg: ExpertConfig) -> dict[str, Any]:
    """Train (or reuse) the expert, then roll it out; returns {"curve", "data"} (curve may be None).
    A run whose training finished before (``training_finished``) only rolls its policy out again."""
    model_path, data_path = expert_files(cfg.run_dir)
    Path(cfg.run_dir).mkdir(parents=True, exist_ok=True)
    curve = None
    reuse = Path(cfg.reuse_expert) if cfg.reuses else None
    if reuse is not None and not reuse.is_file():
        raise FileNotFoundError(f"reuse_expert {reuse} not found (set retrain=True to train an expert instead)")
    if reuse is not None:
        shutil.copy2(reuse, model_path)
        (Path(cfg.run_dir) / "expert_source.json").write_text(json.dumps({"reused": str(reuse)}))
        reused_curve = reuse.parent / "curve.csv"
        curve = pd.read_csv(reused_curve) if reused_curve.is_file() else None
    elif training_finished(cfg.run_dir, cfg.total_steps):  # e.g. a fresh clone of a committed expert
        curve = pd.read_csv(Path(cfg.run_dir) / "curve.csv")
    else:
        curve = train(cfg.train_config(), resume=True)
    overrides = {"horizon": cfg.horizon} if cfg.horizon else {}
    data = collect(model_path, cfg.task, cfg.expert_episodes, seed=cfg.seed + 1, n_envs=cfg.n_envs,
                   vec_env=cfg.vec_env, progress=False, **overrides)
    data.save(data_path)
    return {"curve": curve, "data": data}


def _fitted_laser(cfg: OfflineConfig, unfitted: Laser) -> tuple[Laser, pd.DataFrame] | None:
    """The LASER this run fitted before it was interrupted (run_dir's laser.pt and laser_history.csv,
    same config, dims and task as ``unfitted``), or None when there is none yet.

    A resumed run reuses it instead of fitting again: the fit is seeded and gives the same bits
    (tools/thread_check.py), so refitting only cost minutes at each resume (8.5 min on Door's
    250k rows). A laser.pt with another config beside SAC checkpoints is an error: those
    checkpoints were trained in its action space.
    """
    history_path = Path(cfg.run_dir) / "laser_history.csv"
    if not (cfg.laser_path.is_file() and history_path.is_file()):
        return None
    stored = Laser.load(cfg.laser_path)
    same = ({**stored.config.to_dict(), "progress": False} == unfitted.config.to_dict()
            and (stored.action_dim, stored.robot_state_dim, stored.task)
            == (unfitted.action_dim, unfitted.robot_state_dim, unfitted.task))
    if same:
        return stored, pd.read_csv(history_path)
    if latest_checkpoint(Path(cfg.run_dir)) is not None:
        raise ValueError(f"{cfg.laser_path} was fitted with another LASER config than {cfg.run_dir}'s request "
                         "asks for, and the run's SAC checkpoints were trained in its action space: "
                         "use a new run_dir (or delete this one)")
    return None


def fit_offline_laser(cfg: OfflineConfig) -> tuple[Laser, pd.DataFrame | None]:
    """The LASER for ``cfg``: loaded when reused (``laser_from``), else fitted on the expert data
    and saved to run_dir/laser.pt with its training history (laser_history.csv)."""
    from laser_lib.data import TransitionDataset

    if cfg.laser_from:
        return Laser.load(cfg.laser_path), None
    data_path = expert_files(cfg.expert_dir)[1]
    if not data_path.is_file():  # expert.npz is git-ignored: a fresh clone makes it first
        from laser_lib.sweep_plan import rebuild_command

        command = rebuild_command(cfg.expert_dir, "params/experts.yaml")
        raise FileNotFoundError(f"expert data {data_path} not found; make it with `{command}` (minutes: a finished "
                                "expert only rolls its policy out again) or point experts_root at expert runs")
    data = TransitionDataset.load(data_path)
    beta_kl = cfg.laser_beta_kl if VARIANTS[cfg.variant].variational else None  # None: the AE's 0
    laser = Laser(cfg.laser_config(), action_dim=data.action_dim, robot_state_dim=data.robot_state_dim,
                  task=data.metadata["task"])
    fitted = _fitted_laser(cfg, laser)
    if fitted is not None:
        return fitted
    history = laser.fit(data)
    laser.save(cfg.laser_path)
    history.to_csv(Path(cfg.run_dir) / "laser_history.csv", index=False)
    # latent usage (active dims, KL per dim) on the data it was fitted on: issue 19's beta_kl sweep
    laser.latent_activity(data).assign(beta_kl=beta_kl).to_csv(Path(cfg.run_dir) / "latent_activity.csv", index=False)
    return laser, history


def run_offline(cfg: OfflineConfig) -> dict[str, Any]:
    """SAC on cfg.task in cfg.variant's action space; returns {"curve", "laser_history"}."""
    Path(cfg.run_dir).mkdir(parents=True, exist_ok=True)
    if cfg.variant in ("original", "osc"):
        return {"curve": train(cfg.train_config(action_space=cfg.variant, variant=cfg.variant), resume=True),
                "laser_history": None}
    laser, history = fit_offline_laser(cfg)
    tcfg = cfg.train_config(action_space="laser", laser_path=str(sac_space(cfg, laser)), variant=cfg.variant,
                            warmup=cfg.sac_warmup)
    return {"curve": train(tcfg, resume=True), "laser_history": history}


def sac_space(cfg: OfflineConfig, laser: Laser) -> Path:
    """The LASER file SAC acts through: the fitted (or reused) laser.pt itself with its quantile
    box, or, for latent_box_sds > 0, a copy in run_dir (laser_space.pt) whose latent box is the
    encoder means' mean +- latent_box_sds stds (``Laser.set_latent_box_sds``; same weights)."""
    if cfg.latent_box_sds == 0:
        return cfg.laser_path
    laser.set_latent_box_sds(cfg.latent_box_sds)
    return laser.save(Path(cfg.run_dir) / "laser_space.pt")


def run_online(cfg: OnlineConfig) -> dict[str, Any]:
    """SAC in the original space or with online LASER; returns {"curve"}."""
    Path(cfg.run_dir).mkdir(parents=True, exist_ok=True)
    if cfg.variant == "original":
        return {"curve": train(cfg.train_config(action_space="original", variant="original"), resume=True)}
    tcfg = cfg.train_config(action_space="online", variant=cfg.variant, online=cfg.online_settings())
    return {"curve": train(tcfg, resume=True)}


def run_qualitative(cfg: QualitativeConfig) -> dict[str, Any]:
    """Compute and save Exp4's tables and figures under cfg.run_dir; return the tables and paths."""
    from laser_lib import qualitative as q
    from laser_lib.data import TransitionDataset

    missing = [str(Path(r) / "actor.pt") for r in cfg.clip_runs if not (Path(r) / "actor.pt").is_file()]
    if missing:
        raise FileNotFoundError(f"the rollout clips need these runs' final actors, which are not here: {missing} "
                                "(git keeps a run's actor.pt only where .gitignore lets it: the study's clip runs; "
                                "online-LASER runs write none); rerun those runs or drop them from clip_runs")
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

    env = make_env(cfg.task)
    table_z, dt = float(env.sim_env.table_offset[2]), 1.0 / env.params["control_freq"]  # m, s per step
    env.close()
    from functools import partial

    import matplotlib.pyplot as plt

    figs = {"fig6": (q.plot_encoder_means, (means,), "fig6_latent_dims.png"),
            "fig7": (partial(q.plot_traversals, dt=dt), (lat, table_z), "fig7_traversals.png"),
            "alignment": (q.plot_plane_share, (shares,), "plane_alignment.png")}
    for key, (plot, args, name) in figs.items():
        plt.close(plot(*args, out / name))  # saved, then closed: the notebook shows each file once
        figs[key] = out / name
    clips = [q.render_clip(r, out / name, cfg.clip_steps, cfg.seed) for r, name in zip(cfg.clip_runs, cfg.clip_files())]
    return {"encoder_means": means, "activity": activity, "alignment": alignment, "figures": figs, "clips": clips}
