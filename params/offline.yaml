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
    # The second study (issue 42), on the calibrated tasks (issue 36), fixed before any of its runs
    # (2026-12-19). The original-space side is the experts' runs (params/experts.yaml: same SAC and
    # seeds, Door 600k, Wipe 1.5M), joined by the analysis as variant 'original'.
    # - Exp1 Door (LASER > 100 zero-shot; the original space needs 500k to reach 100): CDVAE 5 seeds
    #   x 300k (zero-shot, then 3 consecutive evaluations at or above 100, well inside 300k if the
    #   paper's effect shows; 5 seeds: IQM and 95% CIs); OSC 3 x 300k (not a paper claim: the
    #   Cartesian space at the same budget).
    # - Exp1 Wipe (300 at 600k with LASER vs 1.5M): CDVAE 5 x 800k (600k plus room to keep 300 for 3
    #   evaluations), OSC 3 x 500k.
    # - The ablations of Fig. 2 (no claim in the text): CDAE, CVAE, CAE, DVAE, DAE, VAE, AE, 3 seeds
    #   x 100k on both tasks, as the first study.
    # - Evaluation: Door 1 episode every 10k; Wipe 1 episode every 10k at 100k (11%) and 3 episodes
    #   every 25k on the long runs (12%; experiments.EVAL_SHARE_LIMIT 15%).
    # - The LASER space's settings (latent box, warm-up: latent_box_sds, sac_warmup) are issue 41's
    #   choice on the base tasks (its rule is in params/laser_space.yaml, written before its runs);
    #   they are set here for every LASER variant before any run of this profile. The original and
    #   OSC spaces have no such knob.
    # - expert_seed: the seed `python -m laser_lib.experts` chooses for each task, set here when the
    #   experts finish (the sweep refuses a LASER run on a seed the choice does not name).
    # Cost: door 5 x 300k + 3 x 300k + 21 x 100k = 4.5M, wipe 5 x 800k + 3 x 500k + 21 x 100k = 7.6M
    # env steps, plus a LASER fit per LASER run (~8 min on 250k rows beside another training).
    seeds: [0, 1, 2, 3, 4]
    variant: [CDVAE, osc, CDAE, CVAE, CAE, DVAE, DAE, VAE, AE]
    total_steps: 100000
    eval_every: 10000
    eval_episodes: 1
    checkpoint_every: 25000
    overrides:
      # Issue 41's choice (results/laser_space/choice.md, made 2026-12-24 by params/laser_space.yaml's
      # rule: total 1.329 against 1.229 for the runner-up, 1.5 / uniform; the first study's 0 / uniform
      # scored 0.957): latent box +-2 encoder-mean stds, warm-up from LASER's prior. Every LASER
      # variant; OSC has no such knob (and refuses it).
      - match: {variant: [CDVAE, CDAE, CVAE, CAE, DVAE, DAE, VAE, AE]}
        latent_box_sds: 2.0
        sac_warmup: prior
      # 3 seeds for OSC and the ablations (seeds of an override: the runs it matches get these)
      - match: {variant: osc}
        seeds: [0, 1, 2]
      - {match: {variant: CDAE}, seeds: [0, 1, 2]}
      - {match: {variant: CVAE}, seeds: [0, 1, 2]}
      - {match: {variant: CAE}, seeds: [0, 1, 2]}
      - {match: {variant: DVAE}, seeds: [0, 1, 2]}
      - {match: {variant: DAE}, seeds: [0, 1, 2]}
      - {match: {variant: VAE}, seeds: [0, 1, 2]}
      - {match: {variant: AE}, seeds: [0, 1, 2]}
      - match: {task: door, variant: CDVAE}
        total_steps: 300000
      - match: {task: door, variant: osc}
        total_steps: 300000
      - match: {task: wipe, variant: CDVAE}
        total_steps: 800000
        eval_every: 25000
        eval_episodes: 3
      - match: {task: wipe, variant: osc}
        total_steps: 500000
        eval_every: 25000
        eval_episodes: 3
      # Door's expert: seed 3 (results/experts/choice.md, 2026-12-23: fresh return 3,172 against
      # 2,930 / 2,581 / 2,280 / 903 for seeds 1 / 0 / 2 / 4), for the LASER variants only: OSC reads
      # no expert, and its runs keep expert_seed 0 in their record
      - match: {task: door, variant: [CDVAE, CDAE, CVAE, CAE, DVAE, DAE, VAE, AE]}
        expert_seed: 3
      # Wipe's expert: seed 0, the default (results/experts/choice.md, 2026-12-24: fresh return 352
      # against 323 / 291 / 274 / 148 for seeds 1 / 3 / 2 / 4): no override
  paper:
    seeds: [0, 1, 2, 3, 4]
    variant: [original, osc, CDVAE, CDAE, CVAE, CAE, DVAE, DAE, VAE, AE]
    total_steps: 1500000  # the longest plotted range (Wipe, original space: 1.5M)
    eval_every: 25000
    # 3 episodes: at Wipe's horizon 1000 an evaluation costs 3,000 env steps, 12% of the 25k between
    # them (experiments.EVAL_SHARE_LIMIT: 15%)
    eval_episodes: 3
    checkpoint_every: 50000
