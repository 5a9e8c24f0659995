# SAC experts in the original action space of each base task, and their expert episodes (Exp1 data).
notebook: notebooks/00_experts.ipynb
experiment: experts
sweep: [task]
defaults:
  task: [door, wipe]
profiles:
  smoke:  # seconds: tiny nets, 2 envs, 20-step episodes; checks the plumbing only
    seeds: [0]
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
    expert_episodes: 3
  quick:
    # Training an expert to convergence costs hours on 2 cores. The committed experts
    # (results/experts-committed/) are of the stock tasks door_rs / wipe_rs and do not fit the
    # paper's tasks, so until the study's experts on door / wipe are committed, quick trains a
    # short expert (20k env steps: a pipeline check, not an expert; the report says so).
    # 100 episodes (25k transitions) instead of the paper's 1,000 keep collection to ~2 min a task.
    seeds: [0]
    total_steps: 20000
    eval_every: 5000
    checkpoint_every: 5000
    expert_episodes: 100
  paper:
    seeds: [0]
    total_steps: 2000000  # "trained to convergence": more than the longest plotted range (Wipe, 1.5M)
    expert_episodes: 1000  # paper Sec. V-B, Exp1
    eval_every: 50000
    checkpoint_every: 50000
