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
    # The second study (issue 42), Exp3, fixed before any of its runs (2026-12-19): online LASER
    # against the original space (the experts' runs, joined by the analysis) at the experts' budgets,
    # Door 600k and Wipe 1.5M, 3 seeds (mean and range; "direction only" unless every seed of one side
    # beats every seed of the other). The online LASER refits its normalisers on the whole replay
    # buffer (issue 38's fix; its validation: the profile 'validation' below, before these runs).
    # Evaluation: Door 1 episode every 10k (2.5%); Wipe 3 episodes every 25k (12%).
    # Cost: door 1.8M, wipe 4.5M env steps (the LASER updates add ~20% to a run's wall time).
    # laser_action_std_floor (the default, 0.1 of the action box's half-width: Eq. 1 weighs no
    # action entry over 100) was added on 2026-12-23, before any of these runs, after the
    # validation's wipe-online-s1 was seen: once the replay buffer is full (1M rows; Wipe runs to
    # 1.5M) the whole-buffer refit is a refit on the newest 1M rows (laser_lib/online.py, module doc).
    seeds: [0, 1, 2]
    total_steps: 1500000
    eval_every: 25000
    eval_episodes: 3
    checkpoint_every: 25000
    laser_refit_rows: buffer
    laser_action_std_floor: 0.1
    # Issue 41's choice (results/laser_space/choice.md, made 2026-12-24): the latent box +-2 of the
    # encoder means' stds at each box fit; its warm-up acts in the original space (no LASER yet), so
    # the choice's sac_warmup has no counterpart here. Issue 38's validation runs (below) had the
    # quantile box (0): these runs' box differs from the validated one.
    latent_box_sds: 2.0
    overrides:
      - match: {task: door}
        total_steps: 600000
        eval_every: 10000
        eval_episodes: 1
  validation:
    # Issue 38's check of the fix (normalisers refitted on the whole replay buffer), on the calibrated
    # tasks, before any Exp3 run of the second study: wipe to 300k (the first study's divergences came
    # at 150k and 325k; the fix acts from the first refit, at 10k) and door to 200k, 3 seeds each
    # (the issue asks 2 on door; a third costs 200k env steps). Passing = no run diverged by the
    # report's rule (final reconstruction loss over 10x the run's lowest) and every evaluation's
    # reconstruction loss under 10 after the warm-up. Descriptive: these runs decide no claim and are
    # not the study's Exp3 runs. Evaluation: door 1 episode every 10k (2.5%); wipe 1 episode every 10k
    # (10%), fine-grained for the loss columns. Results root: results/validation (Makefile).
    # laser_action_std_floor 0.0: these runs began before the floor existed (their identity keeps
    # it out); the floor would bind only where an action std falls below 0.1, which
    # `python -m laser_lib.validation` checks run by run (it did in none: their numbers are then
    # those of the floored LASER, the Exp3 runs' above).
    seeds: [0, 1, 2]
    total_steps: 300000
    eval_every: 10000
    eval_episodes: 1
    checkpoint_every: 25000
    laser_refit_rows: buffer
    laser_action_std_floor: 0.0
    overrides:
      - match: {task: door}
        total_steps: 200000
  paper:
    seeds: [0, 1, 2, 3, 4]
    variant: [online, online_nograd]
    total_steps: 1500000
    eval_every: 25000
    # 3 episodes: at Wipe's horizon 1000 an evaluation costs 3,000 env steps, 12% of the 25k between
    # them (experiments.EVAL_SHARE_LIMIT: 15%)
    eval_episodes: 3
    checkpoint_every: 50000
