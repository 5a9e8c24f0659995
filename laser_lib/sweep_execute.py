"""Executing a sweep's runs: each run's notebook through papermill in its locked folder, with the
records it leaves (params.json, request.json, provenance.json, status.json last), stoppable by
SIGINT / SIGTERM; the runs one after another, in a process pool or as Ray tasks (``run_sweep``).
"""

from __future__ import annotations

import hashlib
import json
import os
import platform
import signal
import subprocess
import sys
import time
import traceback
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from dataclasses import dataclass
from importlib import metadata
from pathlib import Path
from typing import Any

from laser_lib import runrecord as rr
from laser_lib.runlock import RUNNING, hold, pid_alive, running_info
from laser_lib.sweep_plan import REPO, Run, Sweep, plan, repo_path

KERNEL_TAG = "LASER_SWEEP_RUN"  # set in the environment a run's kernel inherits (and its env workers)
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)
PACKAGES = ("laser_lib", "torch", "robosuite", "mujoco", "stable_baselines3", "gymnasium", "numpy",
            "pandas", "papermill", "rliable")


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
    # dirty = code differs from the commit; what runs write under results/ does not count. The
    # changed files and a checksum of their diff are kept too: a bare flag left two Door runs'
    # dirt to be inferred from the commit times (results/measurements/dirty_runs.md).
    changed = git("diff", "HEAD", "--name-only", "--", ".", ":!results").splitlines()
    return {"run_id": run.run_id, "seed": run.params.get("seed"), "git_commit": git("rev-parse", "HEAD"),
            "git_dirty": bool(changed), "git_dirty_files": changed,
            "git_diff_sha256": hashlib.sha256(git("diff", "HEAD", "--", ".", ":!results").encode()).hexdigest()
            if changed else None,
            "packages": versions,
            "python": platform.python_version(), "machine": platform.machine(), "cpu_model": cpu_model(),
            "cpu_count": os.cpu_count(), "wall_s": round(wall_s, 2), "notebook": str(run.notebook.relative_to(REPO)),
            "command": " ".join(sys.argv)}


def cpu_model() -> str:
    """The CPU's model name (/proc/cpuinfo), or platform.processor() where there is none. Recorded
    because rollouts are bitwise reproducible on one machine but not across CPUs: an expert's
    episodes collected again on another CPU differed in their checksum (results/measurements/
    expert_rebuild.md)."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor()


def artefacts_read(run: Run) -> dict[str, dict[str, str]]:
    """{dependency run folder: the checksums of its artefacts, as its status.json records them} for
    each run folder the run reads: which data it was given (an expert's ``expert.npz`` is collected
    again on each fresh clone, and its checksum differs across CPUs; the identity names the expert
    run, not these bytes)."""
    read = {}
    for dep in run.depends:
        if status := rr.read_json(repo_path(dep) / rr.STATUS):  # None for a file dependency
            read[dep] = status.get("artefacts", {})
    return read


def earlier_sittings(run_dir: Path) -> list[dict[str, Any]]:
    """The executions of this run folder before the one starting now, oldest first: each its
    provenance.json record with the status and artefact checksums its status.json gave. A rerun
    keeps them (an expert rolled out again on a fresh clone keeps the record of its training)."""
    prov = rr.read_json(run_dir / "provenance.json")
    if prov is None:
        return []
    earlier = prov.pop("earlier", [])
    status = rr.read_json(run_dir / rr.STATUS) or {}
    prov.update({k: status[k] for k in ("status", "finished", "artefacts") if k in status})
    return [*earlier, prov]


def error_line(err: BaseException) -> str:
    """``Type: message`` of what failed, on one line: for a failed notebook (papermill's
    PapermillExecutionError) the exception raised in the notebook, not papermill's banner."""
    name, message = getattr(err, "ename", None), getattr(err, "evalue", None)
    if name is None:
        name, message = type(err).__name__, str(err)
    return " ".join(f"{name}: {message}".split())[:2000]


class Interrupted(KeyboardInterrupt):
    """SIGINT or SIGTERM reached the sweep while a notebook executed (raised in the main thread, a
    KeyboardInterrupt so that asyncio and papermill pass it up and shut the kernel down)."""


@dataclass
class StopRequest:
    """What the sweep's signal handler saw: set by ``on_stop_signal``, read between runs."""

    signame: str | None = None  # "SIGINT" / "SIGTERM" once one arrived; None: go on
    armed: bool = False  # a notebook is executing: the first signal raises Interrupted at once


STOP = StopRequest()


def on_stop_signal(signum: int, _frame) -> None:
    """The handler of SIGINT and SIGTERM while ``main`` runs: the first signal is recorded (no run
    starts after it) and, while a notebook executes, stops it; later ones change nothing (the
    records of the interrupted run are being written: one Ctrl-C is enough)."""
    first = STOP.signame is None
    STOP.signame = STOP.signame or signal.Signals(signum).name
    if first and STOP.armed:
        raise Interrupted(STOP.signame)
    print(f"{signal.Signals(signum).name}: stopping after the records of the current run are written",
          file=sys.stderr)


def stop_tagged_processes(tag: str, grace_s: float = 5.0) -> list[int]:
    """SIGTERM, then after ``grace_s`` SIGKILL, to every process whose environment holds
    ``KERNEL_TAG=tag``: a run's kernel and the env workers it started (they inherit its environment,
    and keep it when papermill's shutdown of the kernel left them orphaned). Returns their pids."""
    def tagged() -> list[int]:
        needle = f"{KERNEL_TAG}={tag}".encode()
        pids = []
        for proc in Path("/proc").glob("[0-9]*"):
            try:
                if int(proc.name) != os.getpid() and needle in (proc / "environ").read_bytes().split(b"\0"):
                    pids.append(int(proc.name))
            except (OSError, ValueError):
                continue  # gone meanwhile, or not ours to read
        return pids

    found = tagged()
    for sig, wait_s in ((signal.SIGTERM, grace_s), (signal.SIGKILL, 0.0)):
        for pid in tagged():
            try:
                os.kill(pid, sig)
            except ProcessLookupError:
                pass
        deadline = time.monotonic() + wait_s
        while time.monotonic() < deadline and any(pid_alive(pid) for pid in tagged()):
            time.sleep(0.1)
    return found


def _execute_notebook(run: Run) -> None:
    """papermill on the run's notebook, stoppable by SIGINT / SIGTERM (``Interrupted``) while ``main``
    handles them; the kernel's environment carries ``KERNEL_TAG`` so that what it started can be found."""
    import papermill as pm

    os.environ[KERNEL_TAG] = f"{os.getpid()}:{run.run_dir}"
    STOP.armed = True
    try:
        if STOP.signame is not None:  # arrived between the check before this run and now
            raise Interrupted(STOP.signame)
        pm.execute_notebook(str(run.notebook), str(run.run_dir / run.notebook.name), parameters=run.params,
                            cwd=str(REPO), progress_bar=False, kernel_name="python3")
    finally:
        STOP.armed = False
        os.environ.pop(KERNEL_TAG, None)
    strip_media(run.run_dir / run.notebook.name)


MEDIA_NOTE = ("[figure not kept in this executed copy (issue 42: the repository grows by at most ~60 MB); "
              "the cell above redraws it from the run's files]")


def strip_media(notebook: Path) -> int:
    """Drop the images an executed notebook embeds (a curve figure is ~55 KB of base64; the study's
    figures are drawn from the curves under ``results/figures``), each output keeping its text with
    ``MEDIA_NOTE`` in place of the picture, so executed copies stay small (the style's rule: media
    as files beside them, not embedded). Rewrites ``notebook`` when it had any; returns how many."""
    import nbformat

    if not notebook.is_file():  # nothing executed (papermill writes it from the first cell on)
        return 0
    nb = nbformat.read(notebook, as_version=4)
    dropped = 0
    for cell in nb.cells:
        for out in cell.get("outputs", []):
            images = [k for k in out.get("data", {}) if k.startswith("image/")]
            for key in images:
                del out["data"][key]
                dropped += 1
            if images:
                out["data"]["text/plain"] = MEDIA_NOTE
    if dropped:
        tmp = notebook.with_name(f".{notebook.name}.tmp")
        nbformat.write(nb, tmp)
        os.replace(tmp, notebook)
    return dropped


def execute_run(run: Run) -> dict[str, Any]:
    """Execute one run's notebook; never raises: the status says done or failed (with traceback),
    or held when another process is executing the run (its folder is left as it is)."""
    lock = hold(run.run_dir)
    if lock is None:
        pid = running_info(run.run_dir).get("pid", "?")
        return {"status": "held", "run_id": run.run_id,
                "error": f"HeldRun: another process (pid {pid}) is executing it; not run here"}
    with lock:
        return _execute_held(run)


def _execute_held(run: Run) -> dict[str, Any]:
    """execute_run's work, once the run's lock is held."""
    earlier = earlier_sittings(run.run_dir)  # read before this execution replaces them
    (run.run_dir / rr.STATUS).unlink(missing_ok=True)
    _write_json_atomic(run.run_dir / "params.json", run.params)
    _write_json_atomic(run.run_dir / rr.REQUEST, {"identity": run.identity, **run.request()})
    _write_json_atomic(run.run_dir / RUNNING, {"pid": os.getpid(), "host": platform.node(),
                                                      "started": time.strftime("%Y-%m-%dT%H:%M:%S")})
    # the code the run starts from (a commit landing while it trains must not be credited with it)
    at_start = provenance(run, 0.0)
    read = artefacts_read(run)
    t0 = time.perf_counter()
    try:
        _execute_notebook(run)
        recorded, missing = rr.checksums(run.run_dir, run.artefacts)
        status = {"status": "done", "identity": run.identity, "artefacts": recorded}
        if missing:
            status = {"status": "failed", "error": f"MissingArtefact: the notebook finished without writing {missing}"}
    except Interrupted as err:  # papermill has shut the kernel down; what it started is stopped here
        stop_tagged_processes(f"{os.getpid()}:{run.run_dir}")
        status = {"status": "interrupted", "error": f"Interrupted: {err} stopped the sweep during this run; the next "
                  "sweep resumes it from its newest checkpoint"}
    except Exception as err:  # noqa: BLE001 - a failed run is recorded, the sweep goes on
        status = {"status": "failed", "error": error_line(err), "traceback": traceback.format_exc()[-8000:]}
    wall = time.perf_counter() - t0
    at_end = provenance(run, wall)
    record = {**at_end, **{k: at_start[k] for k in ("git_commit", "git_dirty", "git_dirty_files", "git_diff_sha256")}}
    if at_end["git_commit"] != at_start["git_commit"]:
        record["git_commit_at_end"] = at_end["git_commit"]  # commits landed while it ran
    if read:
        record["read"] = read
    if earlier:
        record["earlier"] = earlier
    _write_json_atomic(run.run_dir / "provenance.json", record)
    status.update(run_id=run.run_id, wall_s=round(wall, 2), finished=time.strftime("%Y-%m-%dT%H:%M:%S"),
                  warnings=run.warnings)
    _write_json_atomic(run.run_dir / rr.STATUS, status)  # last: marks the run complete
    (run.run_dir / RUNNING).unlink(missing_ok=True)
    return status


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


def _run_ray(todo: list[Run], address: str | None, jobs: int, bar, on_done=lambda status: None) -> list[dict[str, Any]]:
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
        on_done(results[-1])
        bar.update(1)
    return results


def _report(sweep: Sweep, status: dict[str, Any], say) -> None:
    """One console line per run executed or tried: done, held by another process, or failed with the error."""
    if status.get("status") == "done":
        say(f"[{sweep.experiment}] {status['run_id']}: done in {status.get('wall_s', 0):.0f} s")
    elif status.get("status") == "held":
        say(f"[{sweep.experiment}] {status['run_id']}: {status['error']}")
    else:
        say(f"[{sweep.experiment}] {status['run_id']}: FAILED after {status.get('wall_s', 0):.0f} s: "
            f"{status.get('error', '')[:500]}")


def run_sweep(sweep: Sweep, jobs: int = 1, progress: bool = True, executor: str = "local",
              address: str | None = None, replace: bool = False) -> list[dict[str, Any]]:
    """Execute the runs of ``sweep`` that are not done; returns every run's status.

    ``executor="local"`` runs ``jobs`` at a time in a process pool (1: in this process);
    ``executor="ray"`` submits each run as a Ray task, to a new local instance with ``jobs`` CPUs
    or to the cluster at ``address`` ("auto" = the one this machine belongs to).
    """
    from tqdm import tqdm

    def say(line: str) -> None:
        tqdm.write(line, file=sys.stderr)

    todo, results = plan(sweep, replace, say)
    bar = tqdm(total=len(sweep.runs), initial=len(results), desc=f"{sweep.experiment}/{sweep.profile}",
               disable=not progress)
    if executor == "ray":
        results += _run_ray(todo, address, max(jobs, 1), bar, on_done=lambda status: _report(sweep, status, say))
    elif jobs <= 1:
        for run in todo:
            if STOP.signame is not None:  # SIGINT / SIGTERM: no further run starts
                break
            bar.set_postfix_str(run.run_id)
            results.append(execute_run(run))
            _report(sweep, results[-1], say)
            bar.update(1)
    else:
        results += _run_pool(todo, jobs, on_done=lambda status: (_report(sweep, status, say), bar.update(1)))
    bar.close()
    return results


def _run_pool(todo: list[Run], jobs: int, on_done) -> list[dict[str, Any]]:
    """``todo`` in a pool of ``jobs`` processes (forked: they inherit the signal handler). A stop
    signal to the sweep is passed on to the workers (each records its run as interrupted) and the
    runs not started are cancelled."""
    results = []
    with ProcessPoolExecutor(max_workers=jobs) as pool:
        pending = {pool.submit(execute_run, r) for r in todo}
        forwarded = False
        while pending:
            done, pending = wait(pending, timeout=0.5, return_when=FIRST_COMPLETED)
            for fut in done:
                if not fut.cancelled():
                    results.append(fut.result())
                    on_done(results[-1])
            if STOP.signame is not None and not forwarded:
                forwarded = True
                for fut in pending:
                    fut.cancel()
                for proc in list(getattr(pool, "_processes", {}).values()):
                    os.kill(proc.pid, signal.SIGTERM)
    return results
