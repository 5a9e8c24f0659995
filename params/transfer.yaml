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
    # The second study (issue 42), fixed before any of its runs (2026-12-19). The LASERs are the
    # offline study's (laser_from), fitted on the base task's expert, with issue 41's LASER-space
    # settings, set here as in params/offline.yaml before any run of this profile.
    # - Exp2 Door damped (100 zero-shot with LASER vs > 200k in the original space): original 3 x
    #   300k, CDVAE 3 x 150k (zero-shot, and 3 consecutive evaluations at or above 100).
    # - Exp2 Wipe circles (300 at 600k with LASER vs 1.4M): original 3 x 1.5M, CDVAE 3 x 800k.
    # - 3 seeds: the mean and the seeds' range, at most "direction only" unless every seed of one
    #   side beats every seed of the other (issue 42's rules).
    # - Evaluation: door_damped 1 episode every 10k (2.5%); wipe_circles 3 episodes every 25k (12%).
    # Cost: door_damped 0.9M + 0.45M, wipe_circles 4.5M + 2.4M env steps.
    seeds: [0, 1, 2]
    total_steps: 1500000
    eval_every: 25000
    eval_episodes: 3
    checkpoint_every: 25000
    overrides:
      # Issue 41's choice (results/laser_space/choice.md, made 2026-12-24 by params/laser_space.yaml's
      # rule: total 1.329 against 1.229 for the runner-up, 1.5 / uniform; the first study's 0 / uniform
      # scored 0.957): latent box +-2 encoder-mean stds, warm-up from LASER's prior. The LASER
      # side only; the original space has no such knob.
      - match: {variant: CDVAE}
        latent_box_sds: 2.0
        sac_warmup: prior
      - match: {task: door_damped}
        eval_every: 10000
        eval_episodes: 1
      - match: {task: door_damped, variant: original}
        total_steps: 300000
      - match: {task: door_damped, variant: CDVAE}
        total_steps: 150000
      - match: {task: wipe_circles, variant: CDVAE}
        total_steps: 800000
  paper:
    seeds: [0, 1, 2, 3, 4]
    total_steps: 1500000
    eval_every: 25000
    # 3 episodes: at Wipe's horizon 1000 an evaluation costs 3,000 env steps, 12% of the 25k between
    # them (experiments.EVAL_SHARE_LIMIT: 15%)
    eval_episodes: 3
    checkpoint_every: 50000
