# Exp1 (paper Fig. 2): SAC in the original, OSC and offline-LASER action spaces on Door and Wipe.
notebook: notebooks/01_offline.ipynb
experiment: offline
sweep: [task, variant]
defaults:
  task: [door, wipe]
  experts_root: "{results}/experts"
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
  paper:
    seeds: [0, 1, 2, 3, 4]
    variant: [original, osc, CDVAE, CDAE, CVAE, CAE, DVAE, DAE, VAE, AE]
    total_steps: 1500000  # the longest plotted range (Wipe, original space: 1.5M)
    eval_every: 25000
    checkpoint_every: 50000
