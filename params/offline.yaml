# Exp1 (paper Fig. 2): SAC in the original, OSC and offline-LASER action spaces on Door and Wipe.
notebook: notebooks/01_offline.ipynb
experiment: offline
sweep: [task, variant]
defaults:
  task: [door, wipe]
  experts_root: "{results}/experts"
  # expert_seed (default 0): the expert run whose episodes LASER is fitted on, the one
  # `python -m laser_lib.experts` chose: in the first study (results/literal/experts/choice.md), Door
  # seed 0 (fresh return 313.6 against 157.1 and 162.3); Wipe not chosen yet. Another choice is set
  # as an override here ({match: {task: wipe}, expert_seed: N}); the sweep refuses a LASER run on
  # another seed.
profiles:
  smoke:
    seeds: [0]
    variant: [original, CDVAE]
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
  quick:
    # 2 cores run SAC (16 envs, 8 updates per vector step: update-to-data 1/2) at ~100 env steps/s
    # (measured), plus ~25 s to start 16 env workers and ~15 s of evaluations a run: 12 runs of 10k
    # steps take ~30 min. 10k steps is far below the paper's ranges (0.5-1.5M): quick can show
    # zero-shot and early-learning differences, not the paper's convergence claims. One 16-env run
    # holds ~11 GB (each robosuite env process ~0.7 GB), so runs go one at a time on 24 GB.
    seeds: [0, 1]
    variant: [original, osc, CDVAE]
    total_steps: 10000
    eval_every: 2000
    eval_episodes: 3
    checkpoint_every: 5000
    laser_epochs: 30
    overrides:
      # Wipe's horizon is 1000 (2026-12-18): one episode every 5k steps costs 3,000 env steps of
      # evaluation a run, less than the 4,500 of 3 episodes every 2k at the literal horizon 250.
      - match: {task: wipe}
        eval_every: 5000
        eval_episodes: 1
  study:
    # The study (issue 19), each claim at the budget where the paper decides it: Exp1 Door, LASER
    # > 100 zero-shot against the original space's 500k (CDVAE and OSC 200k); Exp1 Wipe, 300 at
    # 600k with LASER (CDVAE 700k, OSC 300k); the ablations of Fig. 2, 100k on both tasks. The
    # original-space side is the experts' study runs (params/experts.yaml: same SAC, same seeds,
    # 600k / 700k), which the analysis joins as variant 'original' instead of training them twice.
    # Cost at ~200 env steps/s (measured with the bitwise LeanUpdate path): door 2 x 3 x 200k +
    # 7 x 3 x 100k = 3.3M (4.6 h), wipe 3 x (700k + 300k) + 2.1M = 5.1M (7.1 h). Plus one LASER
    # fit per LASER run, 24 a task: 8.5 min each for CDVAE on Door's 250k rows (50 epochs, beside
    # another training; door-CDVAE-s0), ~3.4 h a task; a resumed run reuses its fit.
    seeds: [0, 1, 2]
    variant: [CDVAE, osc, CDAE, CVAE, CAE, DVAE, DAE, VAE, AE]
    total_steps: 100000
    eval_every: 10000
    eval_episodes: 20
    checkpoint_every: 25000
    overrides:
      # Door's start and the deterministic policy are the same in every evaluation episode (no init
      # noise: door_open.py overwrites it; the door stands still): one episode measures what 20 would
      # (tests/test_paper_tasks.py; on the earlier door, door-s0's 25 evaluations of 20 had return sd
      # < 1e-12: results/legacy-door-lever). On the study's Door runs 20 episodes every 10k steps
      # cost as many env steps as half the training.
      - match: {task: door}
        eval_episodes: 1
      - match: {variant: CDVAE}
        total_steps: 200000
      - match: {variant: osc}
        total_steps: 200000
      - match: {task: wipe, variant: CDVAE}
        total_steps: 700000
        eval_every: 25000
      - match: {task: wipe, variant: osc}
        total_steps: 300000
        eval_every: 25000
  paper:
    seeds: [0, 1, 2, 3, 4]
    variant: [original, osc, CDVAE, CDAE, CVAE, CAE, DVAE, DAE, VAE, AE]
    total_steps: 1500000  # the longest plotted range (Wipe, original space: 1.5M)
    eval_every: 25000
    # 3 episodes: at Wipe's horizon 1000 an evaluation costs 3,000 env steps, 12% of the 25k between
    # them (experiments.EVAL_SHARE_LIMIT: 15%)
    eval_episodes: 3
    checkpoint_every: 50000
