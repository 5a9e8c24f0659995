"""Seeded sweeps of a notebook through papermill: ``python -m laser_lib.sweep params/<exp>.yaml``.

``python -m laser_lib.sweep status [results]`` lists every run: done / failed / running /
interrupted / pending, and its env steps done of its budget.

A params file (flat YAML, RL-Zoo style)::

    notebook: notebooks/01_offline.ipynb   # the notebook every run executes
    experiment: offline                    # results go to <results>/<experiment>/<run_id>/
    sweep: [task, variant]                 # parameters expanded as a cartesian product (with seeds)
    defaults: {...}                        # notebook parameters shared by all profiles
    profiles:
      smoke: {seeds: [0], task: [door], variant: [original], total_steps: 400, ...}
      quick: {...}
      paper: {...}

Every key of ``defaults`` and of each profile (but ``seeds``) must be a parameter of the notebook,
checked with papermill's ``inspect_notebook`` before any run starts. String values may name other
parameters and the results root as ``{results}``, ``{task}``, ``{seed}``...: they are formatted per run.

Each run folder holds the executed notebook, ``params.json`` (resolved parameters),
``provenance.json`` (git commit, package versions, seed, wall time, command) and ``status.json``
(done / failed with the traceback) written last and atomically. Runs with status done are skipped;
a failed run does not stop the others; the exit status is non-zero when any run failed.
Long runs resume from their own checkpoints (the notebooks train with ``resume=True``).
"""

from __future__ import annotations

import argparse
import itertools
import json
import os
import platform
import subprocess
import sys
import time
import traceback
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field
from importlib import metadata
from pathlib import Path
from typing import Any

import yaml

REPO = Path(__file__).resolve().parents[1]
RESERVED = {"seeds"}
PACKAGES = ("laser_lib", "torch", "robosuite", "mujoco", "stable_baselines3", "gymnasium", "numpy",
            "pandas", "papermill", "rliable")


@dataclass
class Run:
    """One notebook execution of a sweep."""

    run_id: str  # e.g. "door-CDVAE-s0": swept values and seed
    params: dict[str, Any]  # resolved notebook parameters (run_dir included)
    run_dir: Path  # <results>/<experiment>/<run_id>
    notebook: Path  # the notebook to execute


@dataclass
class Sweep:
    """A parsed, validated params file for one profile."""

    experiment: str
    notebook: Path
    profile: str
    runs: list[Run] = field(default_factory=list)


def notebook_parameters(notebook: Path) -> dict[str, Any]:
    """Names -> papermill's inspection (type, default, help) of the notebook's ``parameters`` cell."""
    import papermill as pm

    if not notebook.is_file():
        raise FileNotFoundError(f"notebook not found: {notebook}")
    return pm.inspect_notebook(str(notebook))


def load_sweep(path: str | Path, profile: str, results: str | Path = "results") -> Sweep:
    """Parse and validate a params file; expand ``profile`` into runs. Raises before any work."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"params file not found: {path}")
    spec = yaml.safe_load(path.read_text()) or {}
    unknown_top = sorted(set(spec) - {"notebook", "experiment", "sweep", "defaults", "profiles"})
    if unknown_top:
        raise ValueError(f"{path}: unknown top-level key(s) {unknown_top}")
    profiles = spec.get("profiles") or {}
    if profile not in profiles:
        raise ValueError(f"{path}: unknown profile {profile!r}; profiles: {sorted(profiles)}")
    notebook = REPO / spec["notebook"]
    valid = set(notebook_parameters(notebook))
    for name, block in [("defaults", spec.get("defaults") or {}), *profiles.items()]:
        bad = sorted(set(block) - valid - RESERVED)
        if bad:
            raise ValueError(f"{path}: {name}: key(s) {bad} are not parameters of {spec['notebook']}; "
                             f"valid: {sorted(valid)}")
    params = {**(spec.get("defaults") or {}), **profiles[profile]}
    swept = list(spec.get("sweep") or [])
    for key in swept:
        if not isinstance(params.get(key), list):
            raise ValueError(f"{path}: profile {profile}: swept key {key!r} must be a list")
    seeds = params.pop("seeds", [0])
    sweep = Sweep(experiment=spec["experiment"], notebook=notebook, profile=profile)
    root = Path(results) / spec["experiment"]
    for values in itertools.product(*(params[k] for k in swept), seeds):
        run_params = {**params, **dict(zip(swept, values[:-1])), "seed": int(values[-1])}
        run_id = "-".join([*(str(v) for v in values[:-1]), f"s{values[-1]}"])
        run_dir = root / run_id
        run_params["run_dir"] = str(run_dir)
        fmt = {**run_params, "results": str(results)}
        run_params = {k: _format(v, fmt) for k, v in run_params.items()}
        sweep.runs.append(Run(run_id=run_id, params=run_params, run_dir=run_dir, notebook=notebook))
    return sweep


def _format(value: Any, fields: dict[str, Any]) -> Any:
    """Format ``{name}`` placeholders in strings, also inside lists and dicts."""
    if isinstance(value, str):
        try:
            return value.format(**fields)
        except KeyError as err:
            raise ValueError(f"placeholder {err} in {value!r} names no parameter; known: {sorted(fields)}") from None
    if isinstance(value, list):
        return [_format(v, fields) for v in value]
    if isinstance(value, dict):
        return {k: _format(v, fields) for k, v in value.items()}
    return value


def run_status(run_dir: Path) -> dict[str, Any] | None:
    """The run's status.json, or None when it never finished (pending or running)."""
    path = run_dir / "status.json"
    return json.loads(path.read_text()) if path.is_file() else None


def _write_json_atomic(path: Path, obj: Any) -> None:
    tmp = path.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(obj, indent=1, default=str))
    os.replace(tmp, path)


def provenance(run: Run, wall_s: float) -> dict[str, Any]:
    """Git commit, package versions, machine and timing of a run."""
    def git(*args: str) -> str:
        try:
            return subprocess.run(["git", *args], cwd=REPO, capture_output=True, text=True, timeout=10).stdout.strip()
        except (OSError, subprocess.TimeoutExpired):
            return ""

    versions = {}
    for pkg in PACKAGES:
        try:
            versions[pkg] = metadata.version(pkg)
        except metadata.PackageNotFoundError:
            versions[pkg] = None
    return {"run_id": run.run_id, "seed": run.params.get("seed"), "git_commit": git("rev-parse", "HEAD"),
            # dirty = code differs from the commit; what runs write under results/ does not count
            "git_dirty": bool(git("status", "--porcelain", "--untracked-files=no", "--", ".", ":!results")),
            "packages": versions,
            "python": platform.python_version(), "machine": platform.machine(), "cpu_count": os.cpu_count(),
            "wall_s": round(wall_s, 2), "notebook": str(run.notebook.relative_to(REPO)),
            "command": " ".join(sys.argv)}


def execute_run(run: Run) -> dict[str, Any]:
    """Execute one run's notebook; never raises: the status says done or failed (with traceback)."""
    import papermill as pm

    run.run_dir.mkdir(parents=True, exist_ok=True)
    (run.run_dir / "status.json").unlink(missing_ok=True)
    _write_json_atomic(run.run_dir / "params.json", run.params)
    _write_json_atomic(run.run_dir / "running.json", {"pid": os.getpid(), "host": platform.node(),
                                                      "started": time.strftime("%Y-%m-%dT%H:%M:%S")})
    t0 = time.perf_counter()
    try:
        pm.execute_notebook(str(run.notebook), str(run.run_dir / run.notebook.name), parameters=run.params,
                            cwd=str(REPO), progress_bar=False, kernel_name="python3")
        status = {"status": "done"}
    except Exception as err:  # noqa: BLE001 - a failed run is recorded, the sweep goes on
        status = {"status": "failed", "error": f"{type(err).__name__}: {str(err)[-2000:]}",
                  "traceback": traceback.format_exc()[-8000:]}
    wall = time.perf_counter() - t0
    _write_json_atomic(run.run_dir / "provenance.json", provenance(run, wall))
    status.update(run_id=run.run_id, wall_s=round(wall, 2), finished=time.strftime("%Y-%m-%dT%H:%M:%S"))
    _write_json_atomic(run.run_dir / "status.json", status)  # last: marks the run complete
    (run.run_dir / "running.json").unlink(missing_ok=True)
    return status


def _pid_alive(pid: int) -> bool:
    """Whether process ``pid`` runs on this host (a killed, not yet reaped zombie does not)."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    try:  # Linux: the state letter follows the parenthesised command name
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except (OSError, IndexError):
        return True


def describe_runs(results: str | Path) -> "pd.DataFrame":
    """Every run folder under ``results/<experiment>/``: state and env steps done / budget.

    state: done, failed, running (its process is alive on this host), interrupted (started, its
    process is gone: the next sweep resumes it from its checkpoint) or pending (not started).
    """
    import pandas as pd

    rows = []
    for params_file in sorted(Path(results).glob("*/*/params.json")):
        run_dir = params_file.parent
        params = json.loads(params_file.read_text())
        status = run_status(run_dir)
        running = run_dir / "running.json"
        if status is not None:
            state = status["status"]
        elif running.is_file():
            info = json.loads(running.read_text())
            alive = info.get("host") == platform.node() and _pid_alive(int(info["pid"]))
            state = "running" if alive else "interrupted"
        else:
            state = "pending"
        curve = run_dir / "curve.csv"
        steps = int(pd.read_csv(curve)["env_steps"].max()) if curve.is_file() and curve.stat().st_size else 0
        rows.append({"experiment": run_dir.parent.name, "run_id": run_dir.name, "state": state,
                     "env_steps": steps, "budget": params.get("total_steps"),
                     "error": (status or {}).get("error", "")[:120]})
    return pd.DataFrame(rows, columns=["experiment", "run_id", "state", "env_steps", "budget", "error"])


# Resident memory, measured on Door and Wipe: one robosuite env in its own process (SubprocVecEnv)
# ~0.7 GB; one more env in a WorkerVecEnv worker ~0.2 GB (a worker holding 8 envs: ~1.7 GB).
MEMORY_PER_ENV_PROCESS = 0.75e9  # bytes
MEMORY_PER_ENV_IN_WORKER = 0.25e9  # bytes
MEMORY_LEARNER = 1.0e9  # bytes: the kernel with torch, SAC and its replay buffer


def run_needs(run: Run) -> tuple[float, float]:
    """(CPUs, bytes of memory) a run needs: its env processes plus the learner."""
    vec_env, n_envs = run.params.get("vec_env", "workers"), int(run.params.get("n_envs", 1))
    cpus = 1 if vec_env == "dummy" else max(1, min(n_envs, 16))  # dummy: every env in the learner's process
    per_env = MEMORY_PER_ENV_PROCESS if vec_env == "subproc" else MEMORY_PER_ENV_IN_WORKER
    return float(cpus), MEMORY_LEARNER + per_env * n_envs


def _run_ray(todo: list[Run], address: str | None, jobs: int, bar) -> list[dict[str, Any]]:
    """Each run as a Ray task declaring its CPUs and memory (capped at what the cluster has, so a
    16-env run still schedules on a 2-CPU laptop). Runs write to the shared results folder."""
    import ray

    if not ray.is_initialized():
        ray.init(address=address, num_cpus=None if address else jobs, include_dashboard=False,
                 log_to_driver=False, configure_logging=False)
    total = ray.cluster_resources()
    task = ray.remote(execute_run)
    refs = {}
    for run in todo:
        cpus, memory = run_needs(run)
        cpus = min(cpus, total.get("CPU", 1))
        opts = {"num_cpus": cpus, "memory": min(memory, 0.9 * total.get("memory", memory)), "max_retries": 0,
                # a WorkerVecEnv starts one worker per CPU the task declared, not per core of the node
                "runtime_env": {"env_vars": {"LASER_N_WORKERS": str(int(cpus))}}}
        refs[task.options(**opts).remote(run)] = run
    results = []
    pending = list(refs)
    while pending:
        ready, pending = ray.wait(pending, num_returns=1)
        try:
            results.append(ray.get(ready[0]))
        except (ray.exceptions.RayError, OSError) as err:
            # The task's process or node died (execute_run itself never raises). No status.json is
            # written, so the run stays "interrupted" and the next sweep resumes it from its checkpoint.
            run = refs[ready[0]]
            results.append({"status": "failed", "run_id": run.run_id, "error": f"Ray task lost: {err}"[:2000]})
        bar.update(1)
    return results


def run_sweep(sweep: Sweep, jobs: int = 1, progress: bool = True, executor: str = "local",
              address: str | None = None) -> list[dict[str, Any]]:
    """Execute the pending runs of ``sweep``; returns every run's status.

    ``executor="local"`` runs ``jobs`` at a time in a process pool (1: in this process);
    ``executor="ray"`` submits each run as a Ray task, to a new local instance with ``jobs`` CPUs
    or to the cluster at ``address`` ("auto" = the one this machine belongs to).
    """
    from tqdm import tqdm

    todo = [r for r in sweep.runs if (run_status(r.run_dir) or {}).get("status") != "done"]
    done = [run_status(r.run_dir) for r in sweep.runs if r not in todo]
    bar = tqdm(total=len(sweep.runs), initial=len(done), desc=f"{sweep.experiment}/{sweep.profile}",
               disable=not progress)
    results = list(done)
    if executor == "ray":
        results += _run_ray(todo, address, max(jobs, 1), bar)
    elif jobs <= 1:
        for run in todo:
            bar.set_postfix_str(run.run_id)
            results.append(execute_run(run))
            bar.update(1)
    else:
        with ProcessPoolExecutor(max_workers=jobs) as pool:
            for fut in as_completed([pool.submit(execute_run, r) for r in todo]):
                results.append(fut.result())
                bar.update(1)
    bar.close()
    return results


def check_writable(results: Path) -> None:
    """Fail before any run when the results folder cannot be written."""
    probe = results / f".write_probe_{os.getpid()}"
    try:
        results.mkdir(parents=True, exist_ok=True)
        probe.write_text("ok")
        probe.unlink()
    except OSError as err:
        raise PermissionError(f"results folder {results} is not writable: {err}") from None


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if argv[:1] == ["status"]:
        status = argparse.ArgumentParser(prog="python -m laser_lib.sweep status")
        status.add_argument("results", nargs="?", default="results")
        table = describe_runs(status.parse_args(argv[1:]).results)
        print(table.to_string(index=False) if len(table) else "no runs")
        return 0
    parser = argparse.ArgumentParser(prog="python -m laser_lib.sweep", description=__doc__.split("\n")[0])
    parser.add_argument("params", nargs="+", help="params/<experiment>.yaml (several run in order)")
    parser.add_argument("--profile", default="quick")
    parser.add_argument("--results", default="results", help="results root")
    parser.add_argument("--jobs", type=int, default=1, help="runs in parallel (local) / CPUs of a new Ray instance")
    parser.add_argument("--executor", choices=("local", "ray"), default="local")
    parser.add_argument("--address", default=None, help="Ray cluster address (e.g. auto); default: a new local instance")
    args = parser.parse_args(argv)
    sweeps = [load_sweep(p, args.profile, args.results) for p in args.params]  # all validated first
    check_writable(Path(args.results))
    failures = []
    for sweep in sweeps:
        statuses = run_sweep(sweep, jobs=args.jobs, executor=args.executor, address=args.address)
        failures += [s for s in statuses if s.get("status") != "done"]
    for f in failures:
        print(f"FAILED {f['run_id']}: {f.get('error', '')[:300]}", file=sys.stderr)
    print(f"{sum(len(s.runs) for s in sweeps) - len(failures)} runs done, {len(failures)} failed")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
