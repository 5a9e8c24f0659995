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
    # The second study (issue 42), on the calibrated tasks (issue 36: Door at 10 Nm per unit action,
    # Wipe's horizon 1000). These runs are the experts and Exp1's / Exp3's original-space baselines
    # (offline's 'original', joined by the analysis). Fixed before any of them ran (2026-12-19):
    # - 5 seeds: Exp1's claims get IQM and 95% bootstrap CIs over 5 seeds a side (issue 42's rules).
    # - Budgets where the paper decides the original space's side: Door reaches 100 at 500k (paper
    #   Sec. V-B) -> 600k; Wipe reaches 300 at 1.5M (paper Fig. 2) -> 1.5M, the paper's plotted range.
    # - Evaluation: Door's start and deterministic policy are the same every episode (no init noise:
    #   tests/test_paper_tasks.py), so 1 episode (250 steps) every 10k (2.5% of training), fine enough for
    #   "3 consecutive evaluations" reaching; Wipe's markers are random, 3 episodes (3,000 steps) every
    #   25k (12%: experiments.EVAL_SHARE_LIMIT 15%).
    # - Expert data: 250k transitions a task, the paper's 1,000 episodes x 250 steps: Door 1,000
    #   episodes, Wipe 250 episodes of 1000 steps.
    # - The expert is the seed with the best fresh 20-episode evaluation (`python -m laser_lib.experts`).
    # Cost at the measured two-lane rate (results/benchmarks/study2_lanes/lanes.md): door 5 x 600k =
    # 3M, wipe 5 x 1.5M = 7.5M env steps; collection 1.25M env steps a task without updates.
    seeds: [0, 1, 2, 3, 4]
    total_steps: 600000
    eval_every: 10000
    eval_episodes: 1
    checkpoint_every: 25000
    expert_episodes: 1000
    overrides:
      - match: {task: wipe}
        total_steps: 1500000
        eval_every: 25000
        eval_episodes: 3
        expert_episodes: 250
  paper:
    seeds: [0]
    total_steps: 2000000  # "trained to convergence": more than the longest plotted range (Wipe, 1.5M)
    expert_episodes: 1000  # paper Sec. V-B, Exp1
    eval_every: 50000
    checkpoint_every: 50000
