#!/usr/bin/env bash
# How the committed experts were made (quick profile reuses them; `retrain: true` trains anew).
# door_rs-s0 (then door-s0, on what is now task door_rs): the 100k-step SAC run of results/measurements (same command, copied here).
# wipe_rs-s0 (then wipe-s0; the task was then called wipe): the command below. Resumable: rerun to continue from the latest checkpoint.
set -u
cd "$(dirname "$0")/../.."
OMP_NUM_THREADS=1 .venv/bin/python -m laser_lib.agents train --task wipe_rs --action-space original \
  --steps 100000 --n-envs 16 --seed 0 --eval-every 10000 --eval-episodes 5 --checkpoint-every 10000 \
  --run-dir results/experts-committed/wipe_rs-s0 --resume
