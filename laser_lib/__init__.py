"""laser_lib: the library behind the LASER reproduction study.

Modules, each named for what it holds, in layers, lowest first: a module imports only modules of
its own layer or of one listed before it, and no imports go round in a circle (tests/test_layers.py).

tasks              tasks, paper_tasks (the Door and Wipe definitions), sensors, fastsim, fastwipe
                   (robosuite's step, leaner), envs (the task family as gymnasium envs, robot state)
models and spaces  seeding, data (the (s, a, s') dataset), policy_stats, runrecord (a run folder's
                   records), laser (the LASER model, paper Sec. IV), sac, vecenv (make_vec_env),
                   wrappers (act in a LASER space), captions (figure captions and PNG files),
                   online, online_plots, agents (SAC runs), bench
run configs/plans  configs (each notebook's typed config), runlock, sweep_plan (params files into runs)
experiments        stats (IQM and CI), qualitative (Exp4), experiments (what notebooks run)
runs               expert_choice, sweep_checks, sweep_execute, sweep_status, sweep (the command)
results            thresholds, curves, experts, laser_space, report, analysis (tables, figures)
"""

__version__ = "0.1.0"
