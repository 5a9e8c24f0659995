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
    overrides:
      # Wipe's horizon is 1000 (2026-12-18): 25 episodes are the 25k transitions 100 were at 250, and
      # one evaluation episode every 5k steps costs 5,000 env steps of evaluation (5 cost 25,000).
      - match: {task: wipe}
        expert_episodes: 25
        eval_episodes: 1
  study:
    # The study (issue 19): original-space SAC on the paper's tasks until its curve has flattened,
    # 3 seeds, at the budgets where the paper decides the claims of the original space (Door
    # reaches 100 at 500k: 600k; Wipe 300 at 1.5M, beyond the campaign: 700k). These runs are also
    # Exp1's original-space runs (same settings and seeds as offline's 'original'). Flattened =
    # the last three evaluations (20 episodes each; one on Door, below) within 10% of their mean;
    # the expert is the seed with the best fresh 20-episode evaluation (offline's expert_seed,
    # `python -m laser_lib.experts`). Cost at the measured
    # ~213 env steps/s of the project's path: door 3 x 600k = 2.3 h, wipe 3 x 700k = 2.7 h, plus
    # 1,000 episodes (250k env steps, no updates) per seed.
    seeds: [0, 1, 2]
    total_steps: 600000
    eval_every: 25000
    eval_episodes: 20
    checkpoint_every: 25000
    expert_episodes: 1000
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
    seeds: [0]
    total_steps: 2000000  # "trained to convergence": more than the longest plotted range (Wipe, 1.5M)
    expert_episodes: 1000  # paper Sec. V-B, Exp1
    eval_every: 50000
    checkpoint_every: 50000
