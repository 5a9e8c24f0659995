"""Issue 38's trace of the online LASER's normaliser refits (run by run_online_refit.sh, which
says what it records; settings from the environment variables it sets)."""

import csv
import dataclasses
import os
import shutil
from pathlib import Path

import numpy as np
import torch

from laser_lib import experiments as ex
from laser_lib import online as ol
from laser_lib.agents import train

env = os.environ
suffix = ("" if env["REFIT_ROWS"] == "newest" else f"_{env['REFIT_ROWS']}") + \
    (f"_window{env['BOX_WINDOW']}" if env["BOX_WINDOW"] else "") + ("_from" + Path(env["FROM"]).name if env["FROM"] else "")
run_dir = Path(env["RUN_DIR"] or f"results/measurements/online_refit_{env['TASK']}_s{env['SEED']}{suffix}")
run_dir.mkdir(parents=True, exist_ok=True)
TRACE_EVERY = int(env["TRACE_EVERY"])


def per_entry_rec(laser, s, a) -> np.ndarray:
    """Eq. 1 per action entry, batch mean, z = mu (d_a,)."""
    with torch.no_grad():
        s_n = laser._norm_s(s)
        mu, _ = laser._encode_n(laser._norm_a(a), s_n)
        return (((a - laser._decode_a(s_n, mu)) / laser.action_std) ** 2).mean(0).double().numpy()


def append(name: str, row: dict) -> None:
    path = run_dir / name
    new = not path.exists()
    with open(path, "a", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(row))
        if new:
            w.writeheader()
        w.writerow(row)


def fmt(x) -> str:
    return ";".join(f"{v:.4g}" for v in np.asarray(x, float))


real_refit = ol.OnlineLaserSAC._refit_space


def traced_refit(self) -> None:
    laser, d_r = self.laser, self.robot_state_dim
    data = self.replay_buffer.sample(4096, env=self._vec_normalize_env)
    s, a = data.observations[:, :d_r], data.actions
    old_std, rec_old = laser.action_std.double().numpy().copy(), per_entry_rec(laser, s, a)
    everything = self._replay_rows()
    real_refit(self)
    new_std = laser.action_std.double().numpy()
    rec_new = per_entry_rec(laser, s, a)
    append("refits.csv", {"env_steps": self.num_timesteps, "buffer_rows": len(everything["action"]),
                          "old_std": fmt(old_std), "new_std": fmt(new_std),
                          "buffer_std": fmt(everything["action"].std(0)),
                          "rec_old": fmt(rec_old), "rec_new": fmt(rec_new),
                          "rec_old_sum": rec_old.sum(), "rec_new_sum": rec_new.sum(),
                          "new_state_std_min": float(laser.state_std.min())})


def traced_step(self) -> dict:
    d_r = self.robot_state_dim
    data = self.replay_buffer.sample(self.online.batch_size, env=self._vec_normalize_env)
    s, a, s2 = data.observations[:, :d_r], data.actions, data.next_observations[:, :d_r]
    terms = self.laser.loss_terms(s, a, s2)
    for name in (*ol.LASER_TERMS, "loss"):
        ol._check_finite(f"LASER {name}", terms[name])
    self.laser_optimizer.zero_grad()
    terms["loss"].backward()
    if self._n_laser_updates % TRACE_EVERY == 0:
        grad = torch.sqrt(sum((p.grad ** 2).sum() for p in self.laser.parameters() if p.grad is not None))
        append("trace.csv", {"env_steps": self.num_timesteps, "laser_step": self._n_laser_updates,
                             **{k: float(terms[k]) for k in ol.LASER_TERMS}, "grad_norm": float(grad),
                             "rec_entries": fmt(per_entry_rec(self.laser, s, a)),
                             "action_std": fmt(self.laser.action_std.numpy())})
    self.laser_optimizer.step()
    self._n_laser_updates += 1
    return terms


ol.OnlineLaserSAC._refit_space = traced_refit
ol.OnlineLaserSAC._laser_step = traced_step
for name in ("refits.csv", "trace.csv"):
    (run_dir / name).unlink(missing_ok=True)
overrides = {k: v for k, v in (("refit_rows", env["REFIT_ROWS"]), ("box_window", env["BOX_WINDOW"])) if v}
overrides = {k: int(v) if k == "box_window" else v for k, v in overrides.items()}
if env["FROM"]:  # continue that checkpoint (its model, LASER, optimisers, replay buffer) under `overrides`
    target = run_dir / "checkpoints" / Path(env["FROM"]).name
    if not target.exists():
        shutil.copytree(env["FROM"], target)
    real_load = ol.OnlineLaserSAC.load.__func__

    def load(cls, *args, **kwargs):
        model = real_load(cls, *args, **kwargs)
        model.online = dataclasses.replace(model.online, **overrides)
        print("resumed with", model.online, flush=True)
        return model

    ol.OnlineLaserSAC.load = classmethod(load)
cfg = ex.OnlineConfig(task=env["TASK"], seed=int(env["SEED"]), run_dir=str(run_dir), total_steps=int(env["STEPS"]),
                      vec_env="dummy", eval_every=int(env["EVAL_EVERY"]), eval_episodes=int(env["EVAL_EPISODES"]),
                      checkpoint_every=25000, laser_refit_every=int(env["REFIT_EVERY"]))
keep = {"keep_checkpoints": 8}  # the checkpoints before a divergence, to rerun from them
online = {"latent_dim": cfg.latent_dim, "laser_starts": cfg.laser_starts, "laser_every": cfg.laser_every,
          "laser_steps": cfg.laser_steps, "decoder_grad": True, "laser_warmup_steps": cfg.laser_warmup_steps,
          "refit_every": cfg.laser_refit_every}
online.update(overrides)
curve = train(cfg.train_config(action_space="online", variant="online", online=online, **keep),
              resume=bool(env["FROM"]))
print(curve[["env_steps", "return_mean", "laser_rec", "laser_kl", "laser_action_std_min",
             "laser_rec_weight_max", "laser_box_halfwidth", "wall_s"]].to_string())
