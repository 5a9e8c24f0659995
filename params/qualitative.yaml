# Exp4 (paper Figs. 6-7) on the offline Wipe LASER, plus rollout clips of final policies.
notebook: notebooks/04_qualitative.ipynb
experiment: qualitative
sweep: [task]
defaults:
  task: [wipe]
  laser_path: "{results}/offline/wipe-CDVAE-s0/laser.pt"
  expert_dir: "{results}/experts/wipe-s0"
profiles:
  smoke:
    seeds: [0]
    n_rollouts: 2
    n_traversals: 2
    traversal_steps: 10
    clip_runs: ["{results}/offline/door-CDVAE-s0"]
    clip_steps: 5
  quick:
    seeds: [0]
    n_traversals: 40  # 2 x 40 traversals of 100 steps: ~1 min
    clip_runs: ["{results}/offline/door-CDVAE-s0", "{results}/offline/wipe-CDVAE-s0",
                "{results}/transfer/door_damped-CDVAE-s0", "{results}/transfer/wipe_circles-CDVAE-s0"]
  study:
    # Exp4 on the study's Wipe LASER (offline wipe-CDVAE-s0, fitted on the Wipe expert's data). The
    # second study (issue 42): expert_dir names the Wipe expert `python -m laser_lib.experts` chooses,
    # set here when the experts finish (the default is seed 0's). Chosen 2026-12-24: seed 0
    # (results/experts/choice.md), so the default stands.
    seeds: [0]
    n_traversals: 200  # paper Fig. 7
    clip_runs: ["{results}/offline/door-CDVAE-s0", "{results}/offline/wipe-CDVAE-s0",
                "{results}/transfer/door_damped-CDVAE-s0", "{results}/transfer/wipe_circles-CDVAE-s0"]
  paper:
    seeds: [0]
    n_traversals: 200  # paper Fig. 7
    clip_runs: ["{results}/offline/door-CDVAE-s0", "{results}/offline/wipe-CDVAE-s0",
                "{results}/transfer/door_damped-CDVAE-s0", "{results}/transfer/wipe_circles-CDVAE-s0"]
