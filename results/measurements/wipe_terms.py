"""One deterministic episode of each Wipe expert (args: seeds), its reward split into the task's terms
(results/measurements/wipe_markers.md). Run from the repo root: .venv/bin/python results/measurements/wipe_terms.py 0 1 2 3 4"""
import collections, numpy as np, sys
from stable_baselines3 import SAC
from laser_lib.envs import make_env
from laser_lib.experts import FRESH_SEED
for seed in map(int, sys.argv[1:]):
    env = make_env("wipe", seed=FRESH_SEED, lean=False)
    sim = env.sim_env
    totals = collections.Counter(); forces = []
    orig = type(sim)._reward_terms
    def rec(self=sim):
        t = orig(self); totals.update(t); return t
    sim._reward_terms = rec
    model = SAC.load(f"results/experts/wipe-s{seed}/model_final.zip", device="cpu")
    obs, _ = env.reset(seed=FRESH_SEED); ret = 0.0; n = 0; done = False
    while not done:
        a, _ = model.predict(obs, deterministic=True)
        obs, r, term, trunc, _ = env.step(a); ret += r; n += 1; done = term or trunc
        forces.append(float(np.linalg.norm(sim._sensor(sim._force_slice))))
    f = np.array(forces)
    print(f"seed {seed}: return {ret:.1f} over {n} steps, markers wiped {int(sim._wiped.sum())}; terms: "
          + ", ".join(f"{k} {v:.1f}" for k, v in sorted(totals.items())) +
          f"; force (N) median {np.median(f):.1f}, share of steps 5-30 N {np.mean((f > 5) & (f <= 30)):.2f}")
    env.close()
