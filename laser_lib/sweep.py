"""Seeded sweeps of a notebook through papermill: ``python -m laser_lib.sweep params/<exp>.yaml``.

``python -m laser_lib.sweep status [results]`` lists every run: done / failed / running /
interrupted / pending, its env steps done of its budget, and a failed run's error.

A params file (flat YAML, RL-Zoo style)::

    notebook: notebooks/01_offline.ipynb   # the notebook every run executes
    experiment: offline                    # results go to <results>/<experiment>/<run_id>/
    sweep: [task, variant]                 # parameters expanded as a cartesian product (with seeds)
    defaults: {...}                        # notebook parameters shared by all profiles
    profiles:
      smoke: {seeds: [0], task: [door], variant: [original], total_steps: 400, ...}
      quick: {...}
      study: {..., overrides: [{match: {variant: original}, total_steps: 600000}]}
      paper: {...}

A profile's ``overrides`` (a list) set parameters for the runs whose swept values equal its
``match`` (e.g. a longer budget for one variant): each entry is ``match`` (swept key -> value) plus
the parameters it sets; later entries win. Its keys are checked like the profile's.

Before any run starts, every file of the command is checked: each key of ``defaults`` and of
each profile (but ``seeds``) must be a parameter of the notebook (papermill's
``inspect_notebook``), and every run's resolved parameters must build the notebook's typed config
(``configs.NOTEBOOK_CONFIGS``: types, tasks of ``envs.TASKS``, variants); what a run reads
from other runs must be done or made by an earlier file of the same command. String values may
name other parameters and the results root as ``{results}``, ``{task}``, ``{seed}``...: they are
formatted per run. Relative paths are relative to the repository root (papermill runs there).

Each run folder holds the executed notebook, ``params.json`` (resolved parameters),
``request.json`` (parameters + the identities of what the run reads, hashed into its identity:
``laser_lib.runrecord``), ``provenance.json`` (git commit, package versions, CPU, seed, wall time,
command, the checksums of what it read, the records of its earlier executions) and
``status.json`` (done with the identity and artefact checksums / failed with the error and
traceback), written last and atomically. A run is skipped only when it is done: its
identity is the one asked for and every artefact later runs read is there with its checksum (a
fresh clone lacks the git-ignored ones, so their runs are rebuilt). A folder that recorded other
parameters is refused before any run starts, naming what differs; ``--replace`` moves it to
``<results>/.replaced/`` and reruns. A failed run does not stop the others; the exit status is
non-zero when any run failed. Long runs resume from their own checkpoints (``resume=True``).

Sweeps may run side by side with overlapping runs (the study's campaign runs several): a run is
executed only by the process that holds its folder's ``run.lock`` (``flock``, released when that
process ends, however it ends); another sweep that reaches it meanwhile leaves it alone and says
so; a run held elsewhere is not a failure (the exit status is 0 when no run failed).

SIGINT (Ctrl-C) and SIGTERM stop a sweep (``python -m laser_lib.sweep``) within seconds: the
notebook executing is stopped and its kernel shut down (with the env workers it started), the run
is recorded as interrupted (``status.json``; the next sweep resumes it from its newest checkpoint),
no further run starts, and the exit status is 128 + the signal's number (130, 143).
"""

from __future__ import annotations

import argparse
import dataclasses
import fcntl
import hashlib
import itertools
import json
import os
import platform
import signal
import subprocess
import sys
import time
import traceback
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from dataclasses import dataclass, field
from importlib import metadata
from pathlib import Path
from typing import Any

import yaml

from laser_lib import runrecord as rr

REPO = Path(__file__).resolve().parents[1]
RESERVED = {"seeds", "overrides"}
LOCK = "run.lock"  # in each run folder: held by the process executing the run (``hold``)
RUNNING = "running.json"  # in each run folder while it executes: pid, host, start time
KERNEL_TAG = "LASER_SWEEP_RUN"  # set in the environment a run's kernel inherits (and its env workers)
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)
PACKAGES = ("laser_lib", "torch", "robosuite", "mujoco", "stable_baselines3", "gymnasium", "numpy",
            "pandas", "papermill", "rliable")


@dataclass
class Run:
    """One notebook execution of a sweep."""

    run_id: str  # e.g. "door-CDVAE-s0": swept values and seed
    params: dict[str, Any]  # resolved notebook parameters (run_dir included, as given: relative to REPO)
    run_dir: Path  # <results>/<experiment>/<run_id>, absolute
    notebook: Path  # the notebook to execute
    config: dict[str, Any] = field(default_factory=dict)  # every config field, defaults included (identity;
    #   but a field added later at the value earlier runs had: NotebookConfig.request_config)
    dependencies: list[str] = field(default_factory=list)  # run folders / files it reads (config.dependencies())
    artefacts: list[str] = field(default_factory=list)  # files later runs read (config.artefacts())
    depends: dict[str, str] = field(default_factory=dict)  # dependency -> its identity; set at the run's turn
    identity: str | None = None  # runrecord.identity of the request; set with depends
    warnings: list[str] = field(default_factory=list)  # e.g. skipped corrupt checkpoints, recorded in status

    def request(self) -> dict[str, Any]:
        """What this run is asked to do (hashed into its identity): the notebook, the config, the
        identities of what it reads and, for a task whose definition was revised, its revision."""
        from laser_lib.envs import task_revision

        out = {"notebook": str(self.notebook.relative_to(REPO)), "config": self.config, "depends": self.depends}
        task = self.config.get("task")
        if task is not None and (revision := task_revision(task)) > 1:
            out["task_revision"] = revision
        return out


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


def _abs(path: str | Path) -> Path:
    """A path as the notebooks see it: relative paths are relative to the repository root."""
    path = Path(path)
    return path if path.is_absolute() else REPO / path


def _typed_config(notebook: Path, params: dict[str, Any], where: str):
    """The notebook's typed config built from ``params`` (None for a notebook without one);
    raises the config's error prefixed with ``where``."""
    from laser_lib.configs import NOTEBOOK_CONFIGS

    cls = NOTEBOOK_CONFIGS.get(notebook.name)
    if cls is None:
        return None
    try:
        return cls.from_params(params)
    except (TypeError, ValueError) as err:
        raise type(err)(f"{where}: {err}") from None


def load_sweep(path: str | Path, profile: str, results: str | Path = "results") -> Sweep:
    """Parse and validate a params file; expand ``profile`` into runs. Raises before any work."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"params file not found: {path}")
    try:
        with open(path) as stream:  # read from the file, the parser's messages name it (not "<unicode string>")
            spec = yaml.safe_load(stream) or {}
    except yaml.YAMLError as err:
        raise ValueError(f"{path}: not valid YAML: {' '.join(str(err).split())}") from None
    if not isinstance(spec, dict):
        raise ValueError(f"{path}: a params file is a mapping (notebook, experiment, ...), got {type(spec).__name__}")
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
    overrides = _check_overrides(params.pop("overrides", []), swept, valid, f"{path}: profile {profile}")
    for key in swept:
        if not isinstance(params.get(key), list):
            raise ValueError(f"{path}: profile {profile}: swept key {key!r} must be a list")
    seeds = params.pop("seeds", [0])
    if not isinstance(seeds, list) or not all(isinstance(x, int) and not isinstance(x, bool) for x in seeds):
        raise TypeError(f"{path}: profile {profile}: seeds must be a list of ints, got {seeds!r}")
    for i, entry in enumerate(overrides):
        if not set(entry.get("seeds", seeds)) <= set(seeds):
            raise ValueError(f"{path}: profile {profile}: overrides[{i}]: seeds {entry['seeds']} are not all among "
                             f"the profile's seeds {seeds} (an override narrows them)")
    sweep = Sweep(experiment=spec["experiment"], notebook=notebook, profile=profile)
    root = Path(results) / spec["experiment"]
    for values in itertools.product(*(params[k] for k in swept), seeds):
        point = dict(zip(swept, values[:-1]))
        run_params = {**params, **point, "seed": int(values[-1])}
        matching = [entry for entry in overrides if all(point[k] == v for k, v in entry["match"].items())]
        point_seeds = next((e["seeds"] for e in reversed(matching) if "seeds" in e), seeds)
        if int(values[-1]) not in point_seeds:  # an override's seeds: the runs it matches get only these
            continue
        for entry in matching:  # per-run settings of the profile (later entries win)
            run_params.update({k: v for k, v in entry.items() if k not in ("match", "seeds")})
        run_id = rr.run_name(*values[:-1], seed=values[-1])
        run_dir = root / run_id
        run_params["run_dir"] = str(run_dir)
        fmt = {**run_params, "results": str(results)}
        run_params = {k: _format(v, fmt) for k, v in run_params.items()}
        cfg = _typed_config(notebook, run_params, f"{path}: profile {profile}: run {run_id}")
        sweep.runs.append(Run(run_id=run_id, params=run_params, run_dir=_abs(run_dir), notebook=notebook,
                              config=cfg.request_config() if cfg else dict(run_params),
                              dependencies=[str(d) for d in cfg.dependencies()] if cfg else [],
                              artefacts=cfg.artefacts() if cfg else []))
    return sweep


def _check_overrides(overrides: Any, swept: list[str], valid: set[str], where: str) -> list[dict[str, Any]]:
    """Validate a profile's ``overrides``: a list of mappings, each with ``match`` (swept keys only)
    and notebook parameters to set (not swept keys), and/or ``seeds``: the seeds of the runs it
    matches (a subset of the profile's, e.g. 3 seeds for an ablation, 5 for the claim's variant)."""
    if not isinstance(overrides, list):
        raise ValueError(f"{where}: overrides must be a list of mappings, got {overrides!r}")
    for i, entry in enumerate(overrides):
        if not isinstance(entry, dict) or not isinstance(entry.get("match"), dict) or not entry["match"]:
            raise ValueError(f"{where}: overrides[{i}] needs a non-empty 'match' mapping, got {entry!r}")
        bad_match = sorted(set(entry["match"]) - set(swept))
        if bad_match:
            raise ValueError(f"{where}: overrides[{i}]: match key(s) {bad_match} are not swept; swept: {swept}")
        sets = set(entry) - {"match", "seeds"}
        bad = sorted((sets - valid) | (sets & (set(swept) | RESERVED)))
        if bad or not (sets or "seeds" in entry):
            raise ValueError(f"{where}: overrides[{i}] sets {bad or 'nothing'}; it may set notebook parameters "
                             f"that are not swept: {sorted(valid - set(swept))}, or seeds")
        seeds = entry.get("seeds", [0])
        if not isinstance(seeds, list) or not seeds or not all(isinstance(x, int) and not isinstance(x, bool) for x in seeds):
            raise TypeError(f"{where}: overrides[{i}]: seeds must be a non-empty list of ints, got {seeds!r}")
    return overrides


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
        if status := rr.read_json(_abs(dep) / rr.STATUS):  # None for a file dependency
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


def running_info(run_dir: Path) -> dict[str, Any]:
    """The run's running.json (pid, host, started), or {} when it has none: never started, or finished
    (the executing process removes it at the end, possibly between a check and a read)."""
    try:
        return json.loads((run_dir / RUNNING).read_text())
    except FileNotFoundError:
        return {}


def hold(run_dir: Path):
    """``run_dir/run.lock`` opened and exclusively locked (the run is this process's while the file
    stays open), or None when another process holds it. flock, not a pid file: the lock goes with
    its process, so a killed sweep leaves nothing stale behind."""
    run_dir.mkdir(parents=True, exist_ok=True)
    lock = open(run_dir / LOCK, "a")  # noqa: SIM115 - held open for the run's whole execution
    try:
        fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        lock.close()
        return None
    return lock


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
        while time.monotonic() < deadline and any(_pid_alive(pid) for pid in tagged()):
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


def checkpoint_warnings(run: Run) -> list[str]:
    """One line per checkpoint the run's resume will skip (newer than its newest intact one)."""
    from laser_lib.agents import checkpoint_problem

    out = []
    for folder in sorted((run.run_dir / "checkpoints").glob("step_*"), reverse=True):
        problem = checkpoint_problem(folder)
        if problem is None:
            break
        out.append(f"{run.run_id}: skipping checkpoint {folder.name}: {problem}")
    return out


def _pid_alive(pid: int, started: str | None = None) -> bool:
    """Whether process ``pid`` runs on this host (a killed, not yet reaped zombie does not) and, given
    ``started`` (running.json's local ``%Y-%m-%dT%H:%M:%S``), began by then: after a reboot or a new
    session the number may belong to another process (seen: a kernel worker thread)."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    try:  # Linux: the state letter follows the parenthesised command name; field 22 the start time
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
        if fields[0] == "Z":
            return False
        if started is None:
            return True
        boot = next(float(line.split()[1]) for line in Path("/proc/stat").read_text().splitlines()
                    if line.startswith("btime"))
        began = boot + int(fields[19]) / os.sysconf("SC_CLK_TCK")
        return began <= time.mktime(time.strptime(started, "%Y-%m-%dT%H:%M:%S")) + 5  # 5 s: rounding, clock
    except (OSError, IndexError, ValueError, StopIteration):
        return True


def steps_evaluated(run_dir: Path) -> int:
    """The last env step of a run folder's curve.csv (0 without one)."""
    import pandas as pd

    curve = run_dir / "curve.csv"
    return int(pd.read_csv(curve)["env_steps"].max()) if curve.is_file() and curve.stat().st_size else 0


def describe_runs(results: str | Path) -> "pd.DataFrame":
    """Every run folder under ``results/<experiment>/``: state and env steps done / budget.

    state: done (its artefacts match their checksums), incomplete (finished, its curve is used, but
    an artefact later runs read is missing, as git-ignored ones are in a fresh clone: the next sweep
    rebuilds it), damaged (finished, but a file it recorded changed: ``runrecord.finished``; its
    curve is not used, the next sweep reruns it), legacy (finished before run identities: the next
    sweep reruns it), failed, running (its process is alive on this host), interrupted (stopped by
    a signal, or started and its process is gone: the next sweep resumes it from its checkpoint) or
    pending.
    """
    import pandas as pd

    rows = []
    for params_file in sorted(_abs(results).glob("*/*/params.json")):
        run_dir = params_file.parent
        params = json.loads(params_file.read_text())
        status = run_status(run_dir)
        info = running_info(run_dir) if status is None else {}
        if status is not None and status["status"] == "done":
            ident, why = rr.done_identity(run_dir, own_artefacts(run_dir))
            legacy = not (run_dir / rr.REQUEST).is_file()
            broken = None if legacy else rr.damaged(run_dir)
            state = "done" if ident else "legacy" if legacy else "damaged" if broken else "incomplete"
            status = status if ident or legacy else {**status, "error": broken or why}
        elif status is not None:
            state = status["status"]
        elif info:
            alive = info.get("host") == platform.node() and _pid_alive(int(info["pid"]), info.get("started"))
            state = "running" if alive else "interrupted"
        else:
            state = "pending"
        steps = steps_evaluated(run_dir)
        rows.append({"experiment": run_dir.parent.name, "run_id": run_dir.name, "state": state,
                     "env_steps": steps, "budget": params.get("total_steps"),
                     "error": (status or {}).get("error", "")[:200]})
    return pd.DataFrame(rows, columns=["experiment", "run_id", "state", "env_steps", "budget", "error"])


def profile_progress(results: str | Path, profile: str, params_dir: str | Path = REPO / "params") -> "pd.DataFrame":
    """How far ``profile`` of every params file is: one row per experiment and a ``total`` row.

    Columns: runs, finished (runs), env_steps_budget (the runs' budgets summed), env_steps_done
    (finished runs' budgets plus the last evaluated step of each unfinished run's curve: a run
    resumes from a checkpoint at or after it), env_steps_left (budget - done). Qualitative runs
    have no budget. Read from the run folders alone, as ``describe_runs``."""
    import pandas as pd

    rows = []
    for params_file in sorted(Path(params_dir).glob("*.yaml")):
        sweep = load_sweep(params_file, profile, results)
        todo = {run.run_id for run in unfinished(sweep)}
        budget = done = 0
        for run in sweep.runs:
            steps = int(run.params.get("total_steps", 0))
            partial = steps_evaluated(run.run_dir) if run.run_id in todo else 0
            budget, done = budget + steps, done + (partial if run.run_id in todo else steps)
        rows.append({"experiment": sweep.experiment, "runs": len(sweep.runs), "finished": len(sweep.runs) - len(todo),
                     "env_steps_budget": budget, "env_steps_done": done})
    table = pd.DataFrame(rows, columns=["experiment", "runs", "finished", "env_steps_budget", "env_steps_done"])
    table.loc[len(table)] = ["total", *table.drop(columns="experiment").sum()]
    return table.assign(env_steps_left=table["env_steps_budget"] - table["env_steps_done"])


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


class ChangedRunError(RuntimeError):
    """A run folder recorded another request than the one asked for now."""


def check_requests(sweeps: list[Sweep], replace: bool = False) -> None:
    """Before any run: refuse the command when a run folder recorded other parameters (a legacy
    folder included), listing every such run and what differs. With ``replace`` they are moved
    aside at their turn instead."""
    conflicts = []
    for sw in sweeps:
        for run in sw.runs:
            state, why = rr.record_state(run.run_dir, run.params, run.config, None, run.artefacts)
            if state != "conflict":
                why = _request_changes(run)
            if state == "conflict" or why:
                conflicts.append(f"  {sw.experiment}/{run.run_id} ({run.run_dir}): {why}")
    if conflicts and not replace:
        raise ChangedRunError("these run folders hold runs asked to do something else; nothing was run. "
                              "Use another --results root, or --replace to move them to <results>/.replaced/ "
                              "and rerun:\n" + "\n".join(conflicts))


def _request_changes(run: Run) -> str:
    """What a run folder's recorded request holds beside its config and dependencies (a task's
    revision, the notebook) that differs from what ``run`` asks, known before any run; '' if nothing."""
    recorded = rr.read_json(run.run_dir / rr.REQUEST)
    if recorded is None:
        return ""
    skip = ("identity", "config", "depends")
    changes = rr.diff({k: v for k, v in recorded.items() if k not in skip},
                      {k: v for k, v in run.request().items() if k not in skip})
    return "request changed: " + "; ".join(changes) if changes else ""


def check_dependencies(sweeps: list[Sweep]) -> None:
    """Before any run: everything a run reads is a file that exists, a done run folder, or a run
    of an earlier params file of this command."""
    made: set[Path] = set()
    problems = []
    for sw in sweeps:
        for run in sw.runs:
            for dep in run.dependencies:
                full = _abs(dep)
                if full in made or full.is_file():
                    continue
                ident, why = rr.done_identity(full, own_artefacts(full))
                if ident is None:
                    problems.append(f"  {dep} (read by {sw.experiment}/{run.run_id}): {why}")
        made |= {run.run_dir for run in sw.runs}
    if problems:
        raise FileNotFoundError("runs read what is neither there nor made by an earlier params file of this "
                                "command (list e.g. params/experts.yaml before params/offline.yaml); nothing was "
                                "run:\n" + "\n".join(problems))


def check_expert_choice(sweeps: list[Sweep]) -> None:
    """Before any run: a LASER fitted on a base task's expert data uses the expert seed that
    ``<experts_root>/choice.csv`` chose for that task (``python -m laser_lib.experts``), when that
    choice exists; a params file still naming another seed is refused, naming the value to set, and
    so is a task whose choice is still waiting for seeds to finish. Exp4's ``expert_dir`` (the expert
    it rolls out, ``<experts_root>/<task>-s<seed>``) is held to the same choice."""
    from laser_lib.configs import base_task
    from laser_lib.expert_choice import task_choice

    problems = []
    for sw in sweeps:
        for run in sw.runs:
            cfg = run.config
            if "expert_dir" in cfg:  # Exp4 rolls out the expert whose data its LASER was fitted on
                expert = Path(cfg["expert_dir"])
                task, seed = rr.parse_run_name(expert.name)
                if seed is None:
                    continue  # not an experts run folder (<task>-s<seed>): nothing to compare
                cfg = {"task": task, "experts_root": str(expert.parent), "expert_seed": seed}
            elif "expert_seed" not in cfg or cfg.get("variant") in ("original", "osc") or cfg.get("laser_from"):
                continue  # no expert data read (original / OSC space, or a LASER reused from another run)
            task = base_task(cfg["task"])
            chosen, pending = task_choice(_abs(cfg["experts_root"]), task)
            if pending:  # the best of the task's seeds is not known yet
                problems.append(f"  {sw.experiment}/{run.run_id}: {cfg['experts_root']}/choice.csv has no expert for "
                                f"{task} yet (seeds {pending} not finished; rerun `python -m laser_lib.experts` "
                                "once they have)")
            elif chosen is not None and chosen != cfg["expert_seed"]:
                what = f"expert_dir {run.config['expert_dir']}" if "expert_dir" in run.config else \
                    f"expert_seed {cfg['expert_seed']}"
                problems.append(f"  {sw.experiment}/{run.run_id}: {what}, but "
                                f"{cfg['experts_root']}/choice.csv chose seed {chosen} for {task}")
    if problems:
        raise ValueError("LASER runs would be fitted on (or Exp4 would roll out) another expert than the chosen "
                         "one, or before one is chosen; set expert_seed (an override matching the task) or "
                         "expert_dir in their params file, or wait for the choice; nothing was run:\n"
                         + "\n".join(problems))


def own_artefacts(run_dir: Path) -> list[str] | None:
    """The artefacts a done run folder must hold: its notebook config's ``artefacts()``, the config
    rebuilt from its request.json, as ``record_state`` checks a run of the current sweep; None (every
    artefact its status recorded) for a record without a typed config or one that no longer builds."""
    from laser_lib.configs import NOTEBOOK_CONFIGS

    request = rr.read_json(run_dir / rr.REQUEST) or {}
    cls = NOTEBOOK_CONFIGS.get(Path(str(request.get("notebook", ""))).name)
    if cls is None or not isinstance(request.get("config"), dict):
        return None
    try:
        return cls.from_params(request["config"]).artefacts()
    except (TypeError, ValueError):
        return None


def dependency_identity(dep: str) -> str:
    """A file's ``sha256:<checksum>``, or a done run folder's identity; raises when not done."""
    full = _abs(dep)
    if full.is_file():
        return "sha256:" + rr.sha256(full)
    ident, why = rr.done_identity(full, own_artefacts(full))
    if ident is None:
        raise FileNotFoundError(f"{dep} is not done: {why}")
    return ident


def rebuild_command(run_dir: str | Path, params_file: str | Path) -> str:
    """The sweep command that makes ``run_dir`` (``<results>/<experiment>/<run_id>``) as its records
    ask: the profile of ``params_file`` whose run of that name has the config its request.json
    recorded (any other would be refused as a changed run), ``--results`` its root and ``--only``
    its swept values and seed, so that only that run is made (a done one is skipped; a fresh clone's
    expert only rolls its committed policy out again). A folder without a record: the quick profile."""
    run_dir, params_file = Path(run_dir), Path(params_file)
    root = run_dir.parents[1]
    shown = root.relative_to(REPO) if root.is_relative_to(REPO) else root
    spec = yaml.safe_load(_abs(params_file).read_text())
    recorded = (rr.read_json(_abs(run_dir) / rr.REQUEST) or {}).get("config")
    chosen = "quick"
    for profile in spec.get("profiles", {}):
        try:
            runs = [r for r in load_sweep(_abs(params_file), profile, shown).runs if r.run_id == run_dir.name]
        except (OSError, TypeError, ValueError):
            continue
        if runs and recorded is not None and runs[0].config == recorded:
            chosen = profile
            break
    swept = [*(spec.get("sweep") or []), "seed"]
    task, seed = rr.parse_run_name(run_dir.name)
    values = dict(zip(swept, [*task.split("-"), seed])) if seed is not None else {}
    only = "".join(f" --only {k}={v}" for k, v in values.items() if len(values) == len(swept))
    return f"python -m laser_lib.sweep {params_file} --profile {chosen} --results {shown}{only}"


def _move_aside(run: Run) -> Path:
    """Move a conflicting run folder to <results>/.replaced/<experiment>/<run_id>-<time>; nothing is deleted."""
    dest = run.run_dir.parents[1] / ".replaced" / run.run_dir.parent.name / f"{run.run_id}-{time.strftime('%Y%m%dT%H%M%S')}"
    dest.parent.mkdir(parents=True, exist_ok=True)
    os.replace(run.run_dir, dest)
    return dest


def plan(sweep: Sweep, replace: bool = False, say=print) -> tuple[list[Run], list[dict[str, Any]]]:
    """(runs to execute, statuses of runs not executed: done, or failed for want of a dependency).
    Sets each run's ``depends`` and ``identity`` from what it reads as of now."""
    todo, settled = [], []
    for run in sweep.runs:
        try:
            run.depends = {d: dependency_identity(d) for d in run.dependencies}
        except FileNotFoundError as err:
            settled.append({"status": "failed", "run_id": run.run_id, "error": f"DependencyError: {err}"})
            say(f"[{sweep.experiment}] {run.run_id}: not run: {err}")
            continue
        request = run.request()
        run.identity = rr.identity(request)
        state, why = rr.record_state(run.run_dir, run.params, run.config, run.identity, run.artefacts, run.depends,
                                     request)
        if state == "conflict" and not replace:
            raise ChangedRunError(f"{sweep.experiment}/{run.run_id} ({run.run_dir}): {why}; nothing more was run "
                                  "(use --replace to move it aside and rerun)")
        if state == "conflict":
            say(f"[{sweep.experiment}] {run.run_id}: {why}; moved to {_move_aside(run)}")
            why = "replaced"
        if state == "done":
            settled.append(rr.read_json(run.run_dir / rr.STATUS))
            say(f"[{sweep.experiment}] {run.run_id}: done (identity {run.identity[:12]}), skipped")
            continue
        run.warnings = checkpoint_warnings(run)
        for line in run.warnings:
            say(f"WARNING {line}")
        if held_elsewhere(run.run_dir):  # its record is another process's work in progress, not an interruption
            why = f"held by another process (pid {running_info(run.run_dir).get('pid', '?')}), which is executing it"
        say(f"[{sweep.experiment}] {run.run_id}: {why}")
        todo.append(run)
    return todo, settled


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


def check_writable(results: Path) -> None:
    """Fail before any run when the results folder cannot be written."""
    probe = results / f".write_probe_{os.getpid()}"
    try:
        results.mkdir(parents=True, exist_ok=True)
        probe.write_text("ok")
        probe.unlink()
    except OSError as err:
        raise PermissionError(f"results folder {results} is not writable: {err}") from None


def unfinished(sweep: Sweep) -> list[Run]:
    """The runs of ``sweep`` without a finished run folder (not started, training, interrupted or
    failed), as the report's list of runs not done and the expert choice's pending seeds read it."""
    return [run for run in sweep.runs if not run.run_dir.is_dir() or not rr.finished_run(run.run_dir)]


def only(sweep: Sweep, selections: list[str]) -> Sweep:
    """``sweep`` with only the runs whose parameters match every ``KEY=VALUE`` (values compared as
    text, e.g. ``task=wipe``, ``seed=0``); a key no run has, or a selection that leaves no run, is an
    error before anything runs. The runs kept are the same runs (same identity) as in the full sweep."""
    runs = sweep.runs
    for selection in selections:
        key, sep, value = selection.partition("=")
        if not sep or not key:
            raise ValueError(f"--only takes KEY=VALUE, got {selection!r}")
        if not any(key in run.params for run in sweep.runs):
            raise ValueError(f"--only {selection}: {key!r} is not a parameter of {sweep.experiment}'s runs")
        runs = [run for run in runs if str(run.params.get(key)) == value]
    if selections and not runs:
        raise ValueError(f"--only {' '.join(selections)}: no run of {sweep.experiment} matches")
    return dataclasses.replace(sweep, runs=runs)


def steps_to_train(run: Run) -> int:
    """Env steps ``run`` has still to train: 0 once finished, else its budget (``total_steps``; 0
    for a run without one, e.g. qualitative) less the step of its newest checkpoint, where it
    resumes. An unfinished run without checkpoints (not started, or on a new machine, which has
    only what git holds) trains from 0. Read from checkpoint names alone: a scheduling estimate."""
    if (run_status(run.run_dir) or {}).get("status") == "done":
        return 0
    steps = sorted((run.run_dir / "checkpoints").glob("step_*"))
    done = int(steps[-1].name.removeprefix("step_")) if steps else 0
    return max(int(run.params.get("total_steps", 0) or 0) - done, 0)


def held_elsewhere(run_dir: Path) -> bool:
    """Is another process executing the run in ``run_dir`` now (its ``run.lock`` taken)? The lock is
    probed and let go at once; a folder without a lock file (never started) is not held."""
    if not (run_dir / LOCK).exists():
        return False
    lock = hold(run_dir)
    if lock is None:
        return True
    lock.close()  # closing the file releases the flock
    return False


def fitting(sweep: Sweep, max_steps: int) -> Sweep:
    """``sweep`` with at most one run: the first not finished, not held by another process, and with
    at most ``max_steps`` env steps still to train (``steps_to_train``). tools/campaign.sh takes the
    runs that can finish before a session's hard end first; one run a call, because the time left
    shrinks while a run trains: the caller recomputes ``max_steps`` before the next. Unlike ``only``,
    it may leave no run (nothing fits). The run kept is the same run (same identity)."""
    if max_steps < 0:
        raise ValueError(f"--max-steps-left must be >= 0, got {max_steps}")
    for run in sweep.runs:
        done = (run_status(run.run_dir) or {}).get("status") == "done"
        if not done and steps_to_train(run) <= max_steps and not held_elsewhere(run.run_dir):
            return dataclasses.replace(sweep, runs=[run])
    return dataclasses.replace(sweep, runs=[])


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if argv[:1] == ["status"]:
        status = argparse.ArgumentParser(prog="python -m laser_lib.sweep status")
        status.add_argument("results", nargs="?", default="results")
        status.add_argument("--profile", default=None, help="also: how far this profile of every params file is")
        args = status.parse_args(argv[1:])
        table = describe_runs(args.results)
        print(table.to_string(index=False) if len(table) else "no runs")
        if args.profile:
            print(f"\nthe {args.profile} profile:")
            print(profile_progress(args.results, args.profile).to_string(index=False))
        return 0
    parser = argparse.ArgumentParser(prog="python -m laser_lib.sweep", description=__doc__.split("\n")[0])
    parser.add_argument("params", nargs="+", help="params/<experiment>.yaml (several run in order)")
    parser.add_argument("--profile", default="quick")
    parser.add_argument("--results", default="results", help="results root")
    parser.add_argument("--jobs", type=int, default=1, help="runs in parallel (local) / CPUs of a new Ray instance")
    parser.add_argument("--executor", choices=("local", "ray"), default="local")
    parser.add_argument("--address", default=None, help="Ray cluster address (e.g. auto); default: a new local instance")
    parser.add_argument("--replace", action="store_true",
                        help="move run folders that recorded other parameters to <results>/.replaced/ and rerun them")
    parser.add_argument("--only", action="append", default=[], metavar="KEY=VALUE",
                        help="run only the runs whose swept KEY (or seed) is VALUE; repeat to narrow (e.g. task=wipe)")
    parser.add_argument("--max-steps-left", type=int, default=None, metavar="N",
                        help="then only the first run not done, not held by another process, with at most N env "
                             "steps still to train (from its newest checkpoint); may leave none")
    args = parser.parse_args(argv)
    STOP.signame, STOP.armed = None, False
    previous = {sig: signal.signal(sig, on_stop_signal) for sig in STOP_SIGNALS}
    try:
        return _sweep_command(args)
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)


def _sweep_command(args: argparse.Namespace) -> int:
    """``main``'s sweep, its signal handler installed: every file checked, then each sweep in order;
    the exit status (0: every run done or held elsewhere; 1: a run failed; 128 + signal: stopped)."""
    sweeps = [only(load_sweep(p, args.profile, args.results), args.only) for p in args.params]  # all validated first
    if args.max_steps_left is not None:
        sweeps = [fitting(s, args.max_steps_left) for s in sweeps]
    check_writable(_abs(args.results))
    check_requests(sweeps, args.replace)
    check_dependencies(sweeps)
    check_expert_choice(sweeps)
    statuses = []
    for sweep in sweeps:
        if STOP.signame is not None:
            break
        statuses += run_sweep(sweep, jobs=args.jobs, executor=args.executor, address=args.address,
                              replace=args.replace)
    by_state = {state: [s for s in statuses if s.get("status") == state] for state in ("done", "held", "interrupted")}
    failed = [s for s in statuses if s.get("status") not in by_state]
    for state, rows in (("HELD", by_state["held"]), ("INTERRUPTED", by_state["interrupted"]), ("FAILED", failed)):
        for row in rows:
            print(f"{state} {row['run_id']}: {row.get('error', '')[:300]}", file=sys.stderr)
    held = f", {len(by_state['held'])} held by another process (it is executing them; not a failure)"
    print(f"{len(by_state['done'])} runs done, {len(failed)} failed" + (held if by_state["held"] else ""))
    if STOP.signame is not None:
        left = sum(len(s.runs) for s in sweeps) - len(statuses)
        print(f"stopped by {STOP.signame}: {len(by_state['interrupted'])} run(s) recorded as interrupted (the same "
              f"command resumes them from their newest checkpoint), {left} not started", file=sys.stderr)
        return 128 + int(getattr(signal, STOP.signame))
    return 1 if failed else 0


if __name__ == "__main__":
    try:
        sys.exit(main())
    except (ChangedRunError, FileNotFoundError, PermissionError, TypeError, ValueError) as err:
        # refused before any run: the message is the whole story, no traceback
        print(f"error: {type(err).__name__}: {err}", file=sys.stderr)
        sys.exit(2)
