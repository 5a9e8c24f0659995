"""Issue 17: offline LASER on committed-expert data, tanh vs linear decoder output (same seed, same data).

Run: PYTHONPATH=$PWD OMP_NUM_THREADS=1 .venv/bin/python results/measurements/offline_decoder_output.py wipe 40 30
(task, expert episodes, LASER epochs); output recorded in docs/laser_variants.md."""
import sys, time
import numpy as np
from laser_lib.agents import collect
from laser_lib.laser import Laser, LaserConfig

task, episodes, epochs = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
t0 = time.time()
data = collect(f"results/experts-committed/{task}-s0/model_final.zip", task, episodes, seed=1, n_envs=4,
               vec_env="workers", progress=False)
print(f"{task}: {len(data.action)} rows, |a| max {np.abs(data.action).max():.4f}, "
      f"share of entries within 1% of the edge {np.mean(np.abs(data.action) >= 0.99):.3f}, collect {time.time()-t0:.0f}s")
train, test = data.split(0.2, 0)
for output in ("linear", "tanh"):
    m = Laser(LaserConfig(variant="CDVAE", epochs=epochs, seed=0, progress=False, decoder_output=output),
              data.action_dim, data.robot_state_dim, task=task)
    h = m.fit(train)
    v = h[h.split == "val"].iloc[-1]
    rng = np.random.default_rng(0)
    z = rng.uniform(*m.latent_box(), size=(len(test.action), m.latent_dim)).astype(np.float32)
    a = m.decode(test.robot_state, z)
    print(f"  {output:6s}: val rec {v.rec:.3f} dyn {v.dyn:.3f} kl {v.kl:.2f} r2 {v.r2:.4f} | held-out r2 "
          f"{m.reconstruction_r2(test):.4f} | decoded from uniform z in the box: |a| max {np.abs(a).max():.2f}, "
          f"share outside [-1,1] {np.mean(np.abs(a) > 1):.3f}")
