#!/usr/bin/env bash
# Issue 17's short check: does the online LASER's space hold together while SAC trains it?
# The quick profile's online settings on wipe (16 envs, eval every 2k, 3 episodes, refits every
# 2.5k) for 20k env steps, seed 0; compare results/online/wipe-online-s0/curve.csv (10k steps,
# the earlier unbounded decoder and fixed box). Run from anywhere; nice'd (shared CPUs).
set -eu
cd "$(dirname "$0")/../.."
STEPS=${STEPS:-20000}
OMP_NUM_THREADS=1 MKL_NUM_THREADS=1 PYTHONPATH=$PWD nice -n 5 .venv/bin/python - "$STEPS" <<'PY'
import sys
from laser_lib import experiments as ex
cfg = ex.OnlineConfig(task="wipe", seed=0, run_dir="results/measurements/online_space_wipe_s0",
                      total_steps=int(sys.argv[1]), eval_every=2000, eval_episodes=3,
                      checkpoint_every=5000, laser_refit_every=2500)
curve = ex.run_online(cfg)["curve"]
print(curve[["env_steps", "return_mean", "laser_rec", "laser_dyn", "laser_kl", "laser_kl_dims",
             "laser_edge_frac", "laser_box_halfwidth", "laser_refit_shift", "wall_s"]].to_string())
PY
