# What the paper leaves open (issue 19, item 4): LASER's latent usage (active dims, KL per dim:
# each run's latent_activity.csv) and SAC's return in its space as the KL weight goes 0.01 (the
# paper's), 0.1, 1. With 0.01 our LASER keeps all 4 dims active; the paper reports 2 on Wipe
# (Exp4a). CDVAE only, fitted on the same expert data as offline's (experts_root, expert_seed).
notebook: notebooks/01_offline.ipynb
experiment: beta_kl
sweep: [task, laser_beta_kl]
defaults:
  task: [door, wipe]
  variant: CDVAE
  laser_beta_kl: [0.01, 0.1, 1.0]
  experts_root: "{results}/experts"
  # expert_seed (default 0): the expert run whose episodes LASER is fitted on, the one
  # `python -m laser_lib.experts` chose: in the first study (results/literal/experts/choice.md), Door
  # seed 0 (fresh return 313.6 against 157.1 and 162.3); Wipe not chosen yet. Another choice is set
  # as an override here ({match: {task: wipe}, expert_seed: N}); the sweep refuses a LASER run on
  # another seed.
profiles:
  smoke:  # seconds: tiny nets, 2 envs, 20-step episodes; checks the plumbing only
    seeds: [0]
    task: [door]
    laser_beta_kl: [0.01, 1.0]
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
    # One seed of 10k env steps per weight (as offline's quick): latent usage is decided by the
    # fit alone; the returns are early-learning only.
    seeds: [0]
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
    # The second study (issue 42), fixed before any of its runs (2026-12-19): the KL weights 0.01
    # (the paper's), 0.1 and 1, one seed per task and weight, 150k env steps (ours: the paper has no
    # such runs; no claim, descriptive). Issue 41's LASER-space settings, as params/offline.yaml.
    # Evaluation: door 1 episode every 10k (2.5%), wipe 1 episode every 10k (11%).
    # Cost: 6 runs, 900k env steps.
    seeds: [0]
    total_steps: 150000
    eval_every: 10000
    eval_episodes: 1
    checkpoint_every: 25000
    # Issue 41's choice (results/laser_space/choice.md, made 2026-12-24 by params/laser_space.yaml's
    # rule): latent box +-2 encoder-mean stds, warm-up from LASER's prior, as params/offline.yaml.
    latent_box_sds: 2.0
    sac_warmup: prior
    overrides:
      # Door's expert: seed 3 (results/experts/choice.md, 2026-12-23: fresh return 3,172 against
      # 2,930 / 2,581 / 2,280 / 903 for seeds 1 / 0 / 2 / 4)
      - match: {task: door}
        expert_seed: 3
      # Wipe's expert: seed 0, the default (results/experts/choice.md, 2026-12-24: fresh return 352
      # against 323 / 291 / 274 / 148 for seeds 1 / 3 / 2 / 4): no override
  paper:
    seeds: [0, 1, 2]
    total_steps: 600000  # Wipe's LASER reaches 300 at 600k in the paper
    eval_every: 25000
    # 3 episodes: at Wipe's horizon 1000 an evaluation costs 3,000 env steps, 12% of the 25k between
    # them (experiments.EVAL_SHARE_LIMIT: 15%)
    eval_episodes: 3
    checkpoint_every: 50000
