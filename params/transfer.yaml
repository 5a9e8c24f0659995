# Exp2 (paper Fig. 3): the offline LASER of a base task drives SAC on its transfer task.
# LASERs are reused from the offline experiment (laser_from), so run offline first.
notebook: notebooks/02_transfer.ipynb
experiment: transfer
sweep: [task, variant]
defaults:
  task: [door_damped, wipe_circles]
  variant: [original, CDVAE]
  experts_root: "{results}/experts"
  laser_from: "{results}/offline"
profiles:
  smoke:
    seeds: [0]
    variant: [CDVAE]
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
  quick:
    # 8 runs x 10k steps at ~100 env steps/s plus start-up: ~20 min. The paper's Door claim is zero-shot (step 0),
    # which quick measures; its Wipe claim (300 at 600k) is beyond this budget.
    seeds: [0, 1]
    total_steps: 10000
    eval_every: 2000
    eval_episodes: 3
    checkpoint_every: 5000
    overrides:
      # Wipe's horizon is 1000 (2026-12-18): one episode every 5k steps costs 3,000 env steps of
      # evaluation a run, less than the 4,500 of 3 episodes every 2k at the literal horizon 250.
      - match: {task: wipe_circles}
        eval_every: 5000
        eval_episodes: 1
  study:
    # The study (issue 19): Exp2 Door damped, 100 zero-shot with LASER against > 200k in the
    # original space (original 300k, CDVAE 100k); Exp2 Wipe circles, 300 at 600k against 1.4M
    # (both 700k). Cost at ~200 env steps/s: door 1.2M (1.7 h), wipe 4.2M (5.8 h).
    seeds: [0, 1, 2]
    total_steps: 700000
    eval_every: 25000
    eval_episodes: 20
    checkpoint_every: 25000
    overrides:
      # Door's start and the deterministic policy are the same in every evaluation episode (no init
      # noise: door_open.py overwrites it; the door stands still): one episode measures what 20 would
      # (tests/test_paper_tasks.py; on the earlier door, door-s0's 25 evaluations of 20 had return sd
      # < 1e-12: results/legacy-door-lever). On the study's Door runs 20 episodes every 10k steps
      # cost as many env steps as half the training.
      - match: {task: door_damped}
        eval_episodes: 1
      - match: {task: door_damped, variant: original}
        total_steps: 300000
        eval_every: 10000
      - match: {task: door_damped, variant: CDVAE}
        total_steps: 100000
        eval_every: 10000
  paper:
    seeds: [0, 1, 2, 3, 4]
    total_steps: 1500000
    eval_every: 25000
    # 3 episodes: at Wipe's horizon 1000 an evaluation costs 3,000 env steps, 12% of the 25k between
    # them (experiments.EVAL_SHARE_LIMIT: 15%)
    eval_episodes: 3
    checkpoint_every: 50000
