"""Issue 38: does a normaliser refit that shrinks one action entry's std make the online LASER's
Eq. 4 training diverge on whole-buffer batches? LASER-only, from a checkpoint of an online run.

From the checkpoint (model.zip + replay_buffer.pkl of ``agents.train``) each condition reloads the
model (LASER, its Adam state), applies one refit of the normalisers (function-preserving,
``Laser.refit_normalisers``: nothing LASER computes changes, only how Eq. 1-2 weigh entries and how
large the encoder's normalised inputs are), then runs ``--steps`` LASER steps
(``OnlineLaserSAC._laser_step``: batches drawn from the whole replay buffer, as online) with no
SAC update in between, and records rec / kl every 25 steps:

    none       no refit
    buffer     refit on the whole replay buffer (the fix, OnlineConfig.refit_rows="buffer")
    newest     refit on the newest box_window rows (the first study's rule)
    newest_N   refit on the newest N rows: what the 50k window holds later in a run, once all of it
               is the policy's (the rule at, e.g., 150k env steps, emulated on an earlier buffer)
    shrink_R   refit on the whole buffer, but entry j's std divided by R (R = 3, 10, 30), j the entry
               whose std in the newest 10k rows is smallest (the one the policy pins). The first study's
               final normalisers had min std 0.072 (s1) and 0.030 (s2) against ~0.58 of uniform
               actions: R ~ 8 and ~ 19.

    PYTHONPATH=$PWD OMP_NUM_THREADS=1 nice -n 5 .venv/bin/python results/measurements/online_refit_dose.py \\
        results/measurements/online_refit_wipe_s1/checkpoints/<step> --steps 2500 --out <csv>
"""

from __future__ import annotations

import argparse
import csv
import time
from pathlib import Path

import numpy as np
import torch

from laser_lib.online import OnlineLaserSAC
from laser_lib.seeding import seed_everything


def shrunk(rows: dict, j: int, factor: float) -> dict:
    """``rows`` with action entry j squeezed toward its mean by ``factor``: its std / factor."""
    out = dict(rows, action=rows["action"].copy())
    a = out["action"][:, j]
    out["action"][:, j] = a.mean() + (a - a.mean()) / factor
    return out


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("checkpoint", type=Path)
    parser.add_argument("--steps", type=int, default=2500)
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--conditions", default="none,buffer,newest,newest_10000,shrink_3,shrink_10,shrink_30")
    args = parser.parse_args()
    torch.set_num_threads(1)
    model = OnlineLaserSAC.load(args.checkpoint / "model.zip", device="cpu")
    model.load_replay_buffer(args.checkpoint / "replay_buffer.pkl")
    buffer = model.replay_buffer
    everything, newest = model._replay_rows(), model._replay_rows(model.online.box_window)
    j = int(np.argmin(model._replay_rows(10_000)["action"].std(0)))  # the entry the policy pins
    print(f"{args.checkpoint}: {model.num_timesteps} env steps, {len(everything['action'])} buffer rows; "
          f"normaliser std now {np.round(model.laser.action_std.numpy(), 4)}")
    print(f"  buffer std {np.round(everything['action'].std(0), 4)}")
    print(f"  newest {len(newest['action'])} rows std {np.round(newest['action'].std(0), 4)}; entry {j} has the "
          "smallest std in the newest 10k rows")
    rows_out = []
    for cond in args.conditions.split(","):
        model = OnlineLaserSAC.load(args.checkpoint / "model.zip", device="cpu")
        model.replay_buffer = buffer
        seed_everything(0)  # the same batches and latent noise in every condition
        if cond == "buffer":
            model.laser.refit_normalisers(everything)
        elif cond == "newest":
            model.laser.refit_normalisers(newest)
        elif cond.startswith("newest_"):
            model.laser.refit_normalisers(model._replay_rows(int(cond.split("_")[1])))
        elif cond.startswith("shrink_"):
            model.laser.refit_normalisers(shrunk(everything, j, float(cond.split("_")[1])))
        std = model.laser.action_std.numpy()
        t0 = time.perf_counter()
        for step in range(args.steps):
            terms = model._laser_step()
            if step % 25 == 0 or step == args.steps - 1:
                rows_out.append({"condition": cond, "step": step, "rec": terms["rec"].item(),
                                 "kl": terms["kl"].item(), "dyn": terms["dyn"].item(),
                                 "std_min": float(std.min()), "weight_max": float(1 / std.min() ** 2)})
        tail = [r for r in rows_out if r["condition"] == cond]
        print(f"  {cond:>10}: std_min {std.min():.4f} weight_max {1 / std.min() ** 2:9.1f} | rec first "
              f"{tail[0]['rec']:.3g}, max {max(r['rec'] for r in tail):.4g}, last 10% mean "
              f"{np.mean([r['rec'] for r in tail[-len(tail) // 10:]]):.4g} | kl max {max(r['kl'] for r in tail):.4g}, "
              f"last {tail[-1]['kl']:.4g} ({time.perf_counter() - t0:.0f} s)", flush=True)
        args.out.parent.mkdir(parents=True, exist_ok=True)
        with open(args.out, "w", newline="") as f:  # after each condition: a cut-off run keeps them
            writer = csv.DictWriter(f, fieldnames=list(rows_out[0]))
            writer.writeheader()
            writer.writerows(rows_out)


if __name__ == "__main__":
    main()
