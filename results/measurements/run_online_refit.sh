#!/usr/bin/env bash
# Issue 38: why did the online LASER diverge on Wipe (results/online/wipe-online-s1: laser_rec
# 78,900 at 150k; -s2: 185,000 at 325k)? Reruns the study's wipe online seed 1 (its settings:
# 16 envs, SAC 256x256, refits every 10k on the newest 50k rows) to STEPS env steps with the
# normaliser columns on the curve, an evaluation every EVAL_EVERY steps (EVAL_EPISODES episodes,
# fewer than the study's 20: the evaluation is not what is measured here) and two traces:
#   refits.csv  one row per normaliser refit: per action entry the old std, the new std (of the
#               REFIT_ROWS rows), the std of the whole replay buffer (what LASER's batches are
#               drawn from), and Eq. 1 per entry on 4096 uniform buffer rows under the old and the
#               new normaliser (z = mu; the refit is function-preserving, so only the weights move)
#   trace.csv   every TRACE_EVERY-th LASER step: env steps, rec / dyn / kl of the step, the LASER
#               gradient's norm, and Eq. 1 per action entry on the step's batch (z = mu)
# REFIT_ROWS (default newest, the study's rule) / BOX_WINDOW (default the study's 50k) set
# OnlineConfig.refit_rows / box_window. FROM=<checkpoint
# folder> continues that checkpoint (copied into the run folder) under them instead of starting
# afresh: the same model, LASER, optimisers and replay buffer, another normaliser rule.
# REFIT_EVERY (default 10000, the study's) and RUN_DIR for a quick check of the script itself.
# One process (vec_env dummy), nice'd (shared CPUs). Run from anywhere:
#   results/measurements/run_online_refit.sh          -> online_refit_wipe_s1 (55k of 175k were run)
#   FROM=results/measurements/online_refit_wipe_s1/checkpoints/step_0000050000 STEPS=70000 \
#     BOX_WINDOW=10000 results/measurements/run_online_refit.sh  -> ..._window10000_fromstep_0000050000
#   same with REFIT_ROWS=buffer (no BOX_WINDOW)          -> ..._buffer_fromstep_0000050000
set -eu
cd "$(dirname "$0")/../.."
export STEPS=${STEPS:-175000} TASK=${TASK:-wipe} SEED=${SEED:-1} EVAL_EVERY=${EVAL_EVERY:-5000} \
    EVAL_EPISODES=${EVAL_EPISODES:-2} TRACE_EVERY=${TRACE_EVERY:-20} REFIT_ROWS=${REFIT_ROWS:-newest} \
    REFIT_EVERY=${REFIT_EVERY:-10000} RUN_DIR=${RUN_DIR:-} BOX_WINDOW=${BOX_WINDOW:-} FROM=${FROM:-}
OMP_NUM_THREADS=1 MKL_NUM_THREADS=1 PYTHONPATH=$PWD PYTHONUNBUFFERED=1 nice -n 5 .venv/bin/python \
    results/measurements/online_refit_trace.py
