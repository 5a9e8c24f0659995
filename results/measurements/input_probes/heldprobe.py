"""Probe P16/P17: a run another sweep is executing (lock held, running.json, request.json written)."""
import json, subprocess, sys, tempfile, io, contextlib
from pathlib import Path
import yaml
code = Path(sys.argv[1])
from laser_lib import sweep
import papermill
papermill.execute_notebook = lambda *a, **k: None
work = Path(tempfile.mkdtemp(prefix="held-", dir=None))
spec = yaml.safe_load((code / "params/experts.yaml").read_text()); spec["defaults"]["task"] = ["door"]
params = work / "experts.yaml"; params.write_text(yaml.safe_dump(spec))
run_dir = work / "r/experts/door-s0"; run_dir.mkdir(parents=True)
sw = sweep.load_sweep(params, "smoke", work / "r")
sweep.plan(sw, say=lambda l: None)
run = sw.runs[0]
holder = subprocess.Popen([sys.executable, "-c", "import fcntl, json, os, sys, time; d = sys.argv[1]; "
    "lock = open(d + '/run.lock', 'a'); fcntl.flock(lock, fcntl.LOCK_EX); "
    "json.dump({'pid': os.getpid()}, open(d + '/running.json', 'w')); print('held', flush=True); time.sleep(60)", str(run_dir)],
    stdout=subprocess.PIPE, text=True)
holder.stdout.readline()
(run_dir / "request.json").write_text(json.dumps({"identity": run.identity, **run.request()}))
out, err = io.StringIO(), io.StringIO()
with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
    rc = sweep.main([str(params), "--profile", "smoke", "--results", str(work / "r")])
holder.kill()
lines = [l for l in (err.getvalue() + out.getvalue()).splitlines() if "door-s0" in l or "runs done" in l]
print(f"exit {rc}; " + " | ".join(l.strip() for l in lines if "%|" not in l))
