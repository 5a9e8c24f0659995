"""A params file's runs, and which of them a sweep executes (``python -m laser_lib.sweep``, whose
docstring describes the params files and the run folders).

``load_sweep`` parses and validates a params file and expands a profile into ``Run``s (each with its
typed config, ``laser_lib.configs``); ``plan`` sets each run's dependencies' identities and its own
(``laser_lib.runrecord``) and splits the runs into those to execute and those done or refused;
``only`` and ``fitting`` narrow a sweep (``--only``, ``--max-steps-left``); ``unfinished`` lists the
runs without a finished folder; ``rebuild_command`` names the command that makes one run folder.
"""

from __future__ import annotations

import dataclasses
import itertools
import json
import os
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from laser_lib import runrecord as rr
from laser_lib.runlock import held_elsewhere, running_info

REPO = Path(__file__).resolve().parents[1]
RESERVED = {"seeds", "overrides"}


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


def repo_path(path: str | Path) -> Path:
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
        matching = [entry for entry in overrides if _matches(point, entry["match"])]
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
        sweep.runs.append(Run(run_id=run_id, params=run_params, run_dir=repo_path(run_dir), notebook=notebook,
                              config=cfg.request_config() if cfg else dict(run_params),
                              dependencies=[str(d) for d in cfg.dependencies()] if cfg else [],
                              artefacts=cfg.artefacts() if cfg else []))
    return sweep


def _matches(point: dict[str, Any], match: dict[str, Any]) -> bool:
    """Whether a run's swept values fit an override's ``match``: each key's value equal, or one of
    the list's (``variant: [CDVAE, CDAE]``: the LASER variants, not the original or OSC)."""
    return all(point[k] in v if isinstance(v, list) else point[k] == v for k, v in match.items())


def _check_overrides(overrides: Any, swept: list[str], valid: set[str], where: str) -> list[dict[str, Any]]:
    """Validate a profile's ``overrides``: a list of mappings, each with ``match`` (swept keys only,
    each a value or a non-empty list of values) and notebook parameters to set (not swept keys),
    and/or ``seeds``: the seeds of the runs it matches (a subset of the profile's, e.g. 3 seeds for an
    ablation, 5 for the claim's variant)."""
    if not isinstance(overrides, list):
        raise ValueError(f"{where}: overrides must be a list of mappings, got {overrides!r}")
    for i, entry in enumerate(overrides):
        if not isinstance(entry, dict) or not isinstance(entry.get("match"), dict) or not entry["match"]:
            raise ValueError(f"{where}: overrides[{i}] needs a non-empty 'match' mapping, got {entry!r}")
        bad_match = sorted(set(entry["match"]) - set(swept))
        if bad_match:
            raise ValueError(f"{where}: overrides[{i}]: match key(s) {bad_match} are not swept; swept: {swept}")
        empty = sorted(k for k, v in entry["match"].items() if isinstance(v, list) and not v)
        if empty:
            raise ValueError(f"{where}: overrides[{i}]: match {empty} lists no value (a list matches any of its values)")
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


class ChangedRunError(RuntimeError):
    """A run folder recorded another request than the one asked for now."""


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
    full = repo_path(dep)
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
    spec = yaml.safe_load(repo_path(params_file).read_text())
    recorded = (rr.read_json(repo_path(run_dir) / rr.REQUEST) or {}).get("config")
    chosen = "quick"
    for profile in spec.get("profiles", {}):
        try:
            runs = [r for r in load_sweep(repo_path(params_file), profile, shown).runs if r.run_id == run_dir.name]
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
