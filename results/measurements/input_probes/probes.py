"""Cheap probes of issue 39, run against one code root (PYTHONPATH): prints one line per probe."""
import json, os, subprocess, sys, tempfile, traceback
from pathlib import Path
import numpy as np, pandas as pd, yaml

code = Path(sys.argv[1]); work = Path(tempfile.mkdtemp(prefix="p39-", dir=None))
os.chdir(work)

def probe(name, fn):
    try:
        out = fn()
        print(f"{name}: OK/accepted: {out}")
    except BaseException as e:
        print(f"{name}: {type(e).__name__}: {' '.join(str(e).split())[:400]}")

from laser_lib import sweep, analysis, report, runrecord as rr
from laser_lib.envs import make_env

def horizon():
    env = make_env("door", horizon=2.5); env.reset(seed=0)
    for i in range(1, 10):
        if env.step(np.zeros(env.action_space.shape))[3]:
            return f"truncated at step {i}"
probe("P9 make_env('door', horizon=2.5)", horizon)

def nan_action():
    env = make_env("door"); env.reset(seed=0)
    a = np.zeros(env.action_space.shape); a[0] = np.nan
    obs, r, *_ = env.step(a)
    return f"reward {r:.3f}, obs finite {np.isfinite(obs).all()}, MUJOCO_LOG.TXT written: {Path('MUJOCO_LOG.TXT').exists()}"
probe("P7/P8 env.step(NaN action)", nan_action)

def missing_results():
    m = work / "missing"
    out = subprocess.run([sys.executable, "-m", "laser_lib.analysis", "--results", str(m)], capture_output=True, text=True,
                         env={**os.environ, "PYTHONPATH": str(code)})
    return f"rc {out.returncode}, folder created: {m.exists()}, REPORT.md: {(m / 'REPORT.md').exists()}, stderr: {out.stderr.strip().splitlines()[-1][:200] if out.stderr.strip() else ''}"
probe("P10 analysis --results <missing>", missing_results)

spec = yaml.safe_load((code / "params/experts.yaml").read_text())
def params_with(name, **smoke):
    s = json.loads(json.dumps(spec)); s["profiles"]["smoke"].update(smoke)
    p = work / f"{name}.yaml"; p.write_text(yaml.safe_dump(s)); return p
bad_yaml = work / "bad_yaml.yaml"; bad_yaml.write_text((code / "params/experts.yaml").read_text().replace("smoke:", "smoke: [", 1))
probe("P11 params file with a YAML syntax error", lambda: len(sweep.load_sweep(bad_yaml, "smoke", work / "r").runs))
for key, value in (("total_steps", 0), ("total_steps", -200), ("horizon", -5), ("n_envs", 0), ("total_steps", 2.5e5)):
    probe(f"P12-15 {key}: {value} at planning", lambda: f"{len(sweep.load_sweep(params_with(key, **{key: value}), 'smoke', work / 'r').runs)} runs planned")

def finished_run(run_dir, returns, record=True):
    run_dir.mkdir(parents=True)
    pd.DataFrame({"run_id": run_dir.name, "task": "door", "action_space": "original", "variant": "original", "seed": 0,
                  "env_steps": [100 * i for i in range(len(returns))], "return_mean": returns}).to_csv(run_dir / "curve.csv", index=False)
    (run_dir / "params.json").write_text("{}"); (run_dir / "request.json").write_text(json.dumps({"identity": "a"}))
    arts = {"curve.csv": rr.sha256(run_dir / "curve.csv")} if record else {}
    (run_dir / "status.json").write_text(json.dumps({"status": "done", "identity": "a", "artefacts": arts}))
root = work / "res"
finished_run(root / "offline/door-original-s0", [50.0, 80.0, 120.0, 150.0])
cut = root / "offline/door-original-s0/curve.csv"; cut.write_text("".join(cut.read_text().splitlines(True)[:3]))
def damaged():
    curves = analysis.load_curves(root, "offline")
    s = analysis.summarise(curves, thresholds={"t": {"door": 100.0}}, reps=100) if len(curves) else None
    st = sweep.describe_runs(root)
    return (f"curves used: {curves['run_id'].nunique() if len(curves) else 0} run(s), rows {len(curves)}; "
            f"steps_to[100]: {None if s is None else s.loc[s.statistic == 'steps_to[t]', 'iqm'].tolist()}; "
            f"sweep status: {st['state'].tolist()} {st['error'].tolist()}; report lists it: "
            f"{any('door-original-s0' in l for l in report.runs_not_done(root))}")
probe("P4/P6 a done run's curve, last row removed (head -n 3)", damaged)
root2 = work / "res2"
finished_run(root2 / "experts/door-s0", [50.0, 80.0, 120.0, 150.0], record=False)
c2 = root2 / "experts/door-s0/curve.csv"; c2.write_bytes(c2.read_bytes()[:-10])
def midline():
    curves = analysis.load_curves(root2, "experts")
    return analysis.expert_summary(curves).to_dict("records")
probe("P5 a curve cut mid-line (head -c)", midline)

junk = work / "junk.pt"; junk.write_bytes(b"not a checkpoint")
from laser_lib.laser import Laser
probe("P18 corrupt LASER checkpoint", lambda: Laser.load(junk))
def runjson():
    from laser_lib.agents import TrainConfig, train
    cfg = TrainConfig(task="door", run_dir=str(work / "run19"), action_space="laser", laser_path=str(junk), total_steps=10,
                      n_envs=1, vec_env="dummy")
    try:
        train(cfg)
    finally:
        print(f"    (P19 run.json written before the check: {(work / 'run19/run.json').exists()})")
probe("P19 train() with a corrupt LASER", runjson)
