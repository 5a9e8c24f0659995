#!/usr/bin/env bash
# Issue 17's short check: does the online LASER's space hold together while SAC trains it?
# The quick profile's online settings on wipe (16 envs, eval every 2k, 3 episodes, refits every
# 2.5k) for 20k env steps, seed 0; compare results/online/wipe-online-s0/curve.csv (10k steps,
# the earlier unbounded decoder and fixed box). Run from anywhere; nice'd (shared CPUs).
#   results/measurements/run_online_space.sh                         -> online_space_wipe_s0
#   BOX_DATA=replay results/measurements/run_online_space.sh         -> ..._replaybox (box on replay rows)
#   DECODER=linear results/measurements/run_online_space.sh          -> ..._linear (unbounded D + clamp_st)
set -eu
cd "$(dirname "$0")/../.."
export STEPS=${STEPS:-20000} TASK=${TASK:-wipe} DECODER=${DECODER:-tanh} BOX_DATA=${BOX_DATA:-warmup}
OMP_NUM_THREADS=1 MKL_NUM_THREADS=1 PYTHONPATH=$PWD nice -n 5 .venv/bin/python - <<'PY'
import os
from laser_lib import experiments as ex
from laser_lib.agents import train

env = os.environ
suffix = ("" if env["DECODER"] == "tanh" else f"_{env['DECODER']}") + \
    ("" if env["BOX_DATA"] == "warmup" else f"_{env['BOX_DATA']}box")
cfg = ex.OnlineConfig(task=env["TASK"], seed=0, run_dir=f"results/measurements/online_space_{env['TASK']}_s0{suffix}",
                      total_steps=int(env["STEPS"]), eval_every=2000, eval_episodes=3,
                      checkpoint_every=5000, laser_refit_every=2500)
online = {"latent_dim": cfg.latent_dim, "laser_starts": cfg.laser_starts, "laser_every": cfg.laser_every,
          "laser_steps": cfg.laser_steps, "decoder_grad": True, "laser_warmup_steps": cfg.laser_warmup_steps,
          "refit_every": cfg.laser_refit_every, "decoder_output": env["DECODER"], "box_data": env["BOX_DATA"]}
curve = train(cfg.train_config(action_space="online", variant="online", online=online), resume=True)
print(curve[["env_steps", "return_mean", "laser_rec", "laser_dyn", "laser_kl", "laser_kl_dims",
             "laser_edge_frac", "laser_box_halfwidth", "laser_refit_shift", "wall_s"]].to_string())
PY
