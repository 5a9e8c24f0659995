# Issue 41: the LASER space's own settings, chosen on the base tasks (door, wipe) by a rule fixed
# here before any of these runs (2026-12-19), never on the transfer tasks. The choice applies to
# every LASER variant and every task of the second study (params/offline.yaml, transfer.yaml,
# beta_kl.yaml; online.yaml its latent box). Made 2026-12-24: latent_box_sds 2, sac_warmup prior
# (results/laser_space/choice.md). The original and OSC spaces have no such knob: this is tuning that only the LASER
# side of each comparison gets, and the report says so.
#
# Candidates (3 x 2 = 6): the latent box SAC acts in, latent_box_sds 0 (the fitted quantile box,
# the first study's), 2 or 1.5 (the encoder means' mean +- that many stds per dim); the warm-up,
# sac_warmup uniform in the box (the first study's) or prior (LASER's N(0, I) clipped to the box).
# Each x 2 seeds x 100k env steps on each base task, on the CDVAE of the task's chosen expert, fitted
# once per task and seed (params/laser_fits.yaml) and reused by all six.
#
# The rule: for each candidate, the mean over its 2 seeds of the area under the evaluation curve
# from 0 to 100k env steps (trapezoids over the evaluations, divided by 100k: a mean return), divided
# by the task's expert return (the chosen expert's fresh 20-episode return, results/experts/choice.csv),
# summed over the two tasks; the highest sum wins. Ties (equal to 3 significant digits) go to the
# first study's setting (0, uniform), then to the wider box, then to the uniform warm-up. The table of every candidate (return at 0, lowest, at 100k, area) and the
# choice: `python -m laser_lib.laser_space` (results/laser_space/choice.md).
#
# Item 3's question, fixed here on 2026-12-24, after Door's candidate runs and before any of Wipe's:
# a candidate *stops the fall* on a task when the mean over its seeds of its return at 100k (each
# seed's mean of its last 3 evaluations, the second study's rule) is at or above the mean of their
# step-0 returns. choice.md says it for every candidate and task; if no candidate stops the fall on
# Wipe, the report says so with the numbers and issue 41 proposes the next mechanism rather than a
# larger search (more knobs tuned on these runs would make the comparison less fair).
#
# Evaluation: door 1 episode every 10k (2.5%); wipe 1 episode every 10k (11%): the area averages 11
# evaluations and 2 seeds. Cost: 24 runs, 2.4M env steps (no LASER fit: reused).
notebook: notebooks/01_offline.ipynb
experiment: laser_space
sweep: [task, variant, latent_box_sds, sac_warmup]
defaults:
  task: [door, wipe]
  variant: [CDVAE]
  latent_box_sds: [0.0, 2.0, 1.5]
  sac_warmup: [uniform, prior]
  experts_root: "{results}/experts"
  laser_from: "{results}/laser_fits"
profiles:
  smoke:  # seconds: tiny nets, 2 envs, 20-step episodes; checks the plumbing only
    seeds: [0]
    task: [door]
    latent_box_sds: [0.0, 1.5]
    sac_warmup: [prior]
    total_steps: 200
    n_envs: 2
    vec_env: dummy
    horizon: 20
    eval_every: 100
    eval_episodes: 1
    checkpoint_every: 100
    sac_hidden: 32
    sac_batch_size: 16
    sac_gradient_steps: 1
    sac_learning_starts: 50
    sac_buffer_size: 5000
    laser_epochs: 2
    laser_hidden: 32
  study:
    # expert_seed: as params/laser_fits.yaml (the chosen expert of each task), set when the experts finish.
    seeds: [0, 1]
    total_steps: 100000
    eval_every: 10000
    eval_episodes: 1
    checkpoint_every: 25000
    overrides:
      # Door's expert: seed 3 (results/experts/choice.md, 2026-12-23: fresh return 3,172 against
      # 2,930 / 2,581 / 2,280 / 903 for seeds 1 / 0 / 2 / 4)
      - match: {task: door}
        expert_seed: 3
      # Wipe's expert: seed 0, the default (results/experts/choice.md, 2026-12-24: fresh return 352
      # against 323 / 291 / 274 / 148 for seeds 1 / 3 / 2 / 4): no override
  quick:  # one seed, 10k env steps a candidate: 12 runs, 120k env steps (a pipeline check, not a choice)
    seeds: [0]
    total_steps: 10000
    eval_every: 5000
    eval_episodes: 1
    checkpoint_every: 5000
  paper:  # the paper chose no LASER-space setting this way; the study's selection
    seeds: [0, 1]
    total_steps: 100000
    eval_every: 10000
    eval_episodes: 1
    checkpoint_every: 25000
