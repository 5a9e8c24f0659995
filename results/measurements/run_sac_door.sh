#!/usr/bin/env bash
# Issue 4's measurement: SAC on door and door_osc, 100k env steps each, 16 envs, default SACConfig.
# Resumable: rerun the script and each run continues from its latest checkpoint.
set -u
cd "$(dirname "$0")/../.."
for space in original osc; do
  OMP_NUM_THREADS=1 .venv/bin/python -m laser_lib.agents train --task door --action-space "$space" \
    --steps 100000 --n-envs 16 --seed 0 --eval-every 10000 --eval-episodes 5 --checkpoint-every 10000 \
    --run-dir "results/measurements/sac_door_${space}_s0" --resume
done
