# Issue 41's selection (params/laser_space.yaml) compares six LASER-space settings on one LASER per
# task and seed: that LASER is fitted here, once, and the six candidates reuse it (laser_from). A run
# here fits the CDVAE on the chosen expert's episodes, exactly as an offline run would (same config,
# same seed), and trains SAC only through its warm-up (2,000 random steps, no update): its curve is
# the fit's plumbing check, not a result.
notebook: notebooks/01_offline.ipynb
experiment: laser_fits
sweep: [task, variant]
defaults:
  task: [door, wipe]
  variant: [CDVAE]
  experts_root: "{results}/experts"
profiles:
  smoke:  # seconds: tiny nets, 2 envs, 20-step episodes; checks the plumbing only
    seeds: [0]
    task: [door]
    total_steps: 100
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
    # The second study: seeds 0 and 1 (issue 41: 2 seeds a candidate), the LASER of offline's CDVAE
    # (50 epochs, 4 latent dims, KL 0.01). expert_seed: the chosen expert of each task, set here
    # (override {match: {task: ...}, expert_seed: N}) when the experts finish.
    seeds: [0, 1]
    total_steps: 2000
    eval_every: 2000
    eval_episodes: 1
    checkpoint_every: 2000
    overrides:
      # Door's expert: seed 3 (results/experts/choice.md, 2026-12-23: fresh return 3,172 against
      # 2,930 / 2,581 / 2,280 / 903 for seeds 1 / 0 / 2 / 4)
      - match: {task: door}
        expert_seed: 3
      # Wipe's expert: seed 0, the default (results/experts/choice.md, 2026-12-24: fresh return 352
      # against 323 / 291 / 274 / 148 for seeds 1 / 3 / 2 / 4): no override
  quick:  # one seed, the LASER of the quick profile (params/offline.yaml: 30 epochs)
    seeds: [0]
    total_steps: 2000
    eval_every: 2000
    eval_episodes: 1
    checkpoint_every: 2000
    laser_epochs: 30
  paper:  # the paper chose no LASER-space setting this way; the study's fits
    seeds: [0, 1]
    total_steps: 2000
    eval_every: 2000
    eval_episodes: 1
    checkpoint_every: 2000
