# Exp3 (paper Fig. 4): LASER learned online; the original-space baseline comes from the offline
# experiment's runs (same settings and seeds) and is joined to these curves by the aggregation.
notebook: notebooks/03_online.ipynb
experiment: online
sweep: [task, variant]
defaults:
  task: [door, wipe]
  variant: [online]
profiles:
  smoke:
    seeds: [0]
    task: [door]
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
    laser_starts: 50
    laser_warmup_steps: 20
    laser_refit_every: 100
  quick:
    # 4 runs x 10k steps; the LASER updates add ~20% to an SAC run's wall time.
    seeds: [0, 1]
    total_steps: 10000
    eval_every: 2000
    eval_episodes: 3
    checkpoint_every: 5000
    laser_refit_every: 2500  # 3 refits of LASER's normalisers and box within the 10k steps (paper: 10k)
    overrides:
      # Wipe's horizon is 1000 (2026-12-18): one episode every 5k steps costs 3,000 env steps of
      # evaluation a run, less than the 4,500 of 3 episodes every 2k at the literal horizon 250.
      - match: {task: wipe}
        eval_every: 5000
        eval_episodes: 1
  study:
    # The study (issue 19): Exp3, online LASER against the original space (the experts' study
    # runs, joined by the analysis) at 600k on Door and 700k on Wipe. Cost at ~170 env steps/s
    # (LASER updates add ~20%): door 1.8M (2.9 h), wipe 2.1M (3.4 h).
    seeds: [0, 1, 2]
    total_steps: 600000
    eval_every: 25000
    eval_episodes: 20
    checkpoint_every: 25000
    # The rule these runs were made with (before laser_refit_rows existed; it keeps their identity):
    # normalisers refitted on the newest 50k replay rows. Wipe diverged in 2 of 3 seeds under it
    # (issue 38, results/measurements/online_refit.md); later runs refit on the whole buffer.
    laser_refit_rows: newest
    overrides:
      # Door's start and the deterministic policy are the same in every evaluation episode (no init
      # noise: door_open.py overwrites it; the door stands still): one episode measures what 20 would
      # (tests/test_paper_tasks.py; on the earlier door, door-s0's 25 evaluations of 20 had return sd
      # < 1e-12: results/legacy-door-lever). On the study's Door runs 20 episodes every 10k steps
      # cost as many env steps as half the training.
      - match: {task: door}
        eval_episodes: 1
      - match: {task: wipe}
        total_steps: 700000
  paper:
    seeds: [0, 1, 2, 3, 4]
    variant: [online, online_nograd]
    total_steps: 1500000
    eval_every: 25000
    # 3 episodes: at Wipe's horizon 1000 an evaluation costs 3,000 env steps, 12% of the 25k between
    # them (experiments.EVAL_SHARE_LIMIT: 15%)
    eval_episodes: 3
    checkpoint_every: 50000
