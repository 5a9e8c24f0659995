"""Signal probes of issue 39 against one code root: a smoke sweep of two expert runs (door-s0,
wipe-s0) with a long budget; the signal is sent once training has begun (checkpoints/ exists)."""
import json, os, signal, subprocess, sys, tempfile, time
from pathlib import Path
import yaml

code, mode = Path(sys.argv[1]), sys.argv[2]
work = Path(tempfile.mkdtemp(prefix=f"sig-{mode}-", dir=None))
spec = yaml.safe_load((code / "params/experts.yaml").read_text())
spec["profiles"]["smoke"].update(total_steps=100_000, eval_every=50, checkpoint_every=50)
params = work / "experts.yaml"; params.write_text(yaml.safe_dump(spec))
tag = f"sigprobe-{os.getpid()}"
def default_int():  # a foreground terminal's Ctrl-C: SIGINT not ignored
    signal.signal(signal.SIGINT, signal.SIG_DFL)
def ignored_int():  # a background job of a shell without job control (`sweep ... &` in a script): SIGINT ignored
    signal.signal(signal.SIGINT, signal.SIG_IGN)
proc = subprocess.Popen([sys.executable, "-m", "laser_lib.sweep", str(params), "--profile", "smoke", "--results", str(work / "r")],
                        cwd=code, env={**os.environ, "PYTHONPATH": str(code), "PROBE_TAG": tag}, stdout=subprocess.PIPE,
                        stderr=subprocess.STDOUT, text=True, start_new_session=True,
                        preexec_fn=default_int if mode.endswith("default") else ignored_int if mode.endswith("ignored") else None)
run = work / "r/experts/door-s0"
t0 = time.monotonic()
while not (run / "checkpoints").is_dir() and proc.poll() is None and time.monotonic() - t0 < 400:
    time.sleep(0.5)
sig = signal.SIGTERM if mode == "term" else signal.SIGINT
proc.send_signal(sig); t_sig = time.monotonic()
if mode == "int-twice":
    time.sleep(1); proc.send_signal(signal.SIGINT)
try:
    out, _ = proc.communicate(timeout=60); rc = proc.returncode; waited = time.monotonic() - t_sig
except subprocess.TimeoutExpired:
    rc, waited = "still running 60 s after the signal (the probe killed it)", 60
    os.killpg(proc.pid, signal.SIGKILL); out, _ = proc.communicate()
def tagged():
    left = []
    for p in Path("/proc").glob("[0-9]*"):
        try:
            if f"PROBE_TAG={tag}".encode() in (p / "environ").read_bytes().split(b"\0"): left.append(p.name)
        except OSError: pass
    return left
time.sleep(2)
left = tagged()
for pid in left:
    try: os.kill(int(pid), signal.SIGKILL)
    except OSError: pass
status = json.loads((run / "status.json").read_text()) if (run / "status.json").is_file() else None
print(f"{mode}: exit {rc} ({waited:.0f} s after the signal); door-s0 status: "
      f"{None if status is None else status['status']}; running.json left: {(run / 'running.json').exists()}; "
      f"wipe-s0 started: {(work / 'r/experts/wipe-s0').exists()}; processes of the sweep left after it: {len(left)}")
print("   last lines: " + " | ".join(l for l in out.strip().splitlines()[-3:])[:400])
