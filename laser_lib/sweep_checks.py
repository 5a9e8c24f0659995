"""The sweep command's checks of every params file before any run starts: the results folder is
writable, no run folder recorded another request, everything a run reads is there or made by an
earlier file of the command, LASER runs use the chosen expert and, on the study profile, issue 41's
choice of the LASER space's settings. Each raises naming every run it refuses; nothing has run then.
"""

from __future__ import annotations

import os
from pathlib import Path

from laser_lib import runrecord as rr
from laser_lib.sweep_plan import ChangedRunError, Run, Sweep, own_artefacts, repo_path

def check_writable(results: Path) -> None:
    """Fail before any run when the results folder cannot be written."""
    probe = results / f".write_probe_{os.getpid()}"
    try:
        results.mkdir(parents=True, exist_ok=True)
        probe.write_text("ok")
        probe.unlink()
    except OSError as err:
        raise PermissionError(f"results folder {results} is not writable: {err}") from None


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
                full = repo_path(dep)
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
    so is a task whose choice is still waiting for seeds to finish, or that an existing choice file
    names no expert for. Exp4's ``expert_dir`` (the expert it rolls out,
    ``<experts_root>/<task>-s<seed>``) is held to the same choice."""
    from laser_lib.configs import base_task
    from laser_lib.expert_choice import read_choice, task_choice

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
            chosen, pending = task_choice(repo_path(cfg["experts_root"]), task)
            if pending:  # the best of the task's seeds is not known yet
                problems.append(f"  {sw.experiment}/{run.run_id}: {cfg['experts_root']}/choice.csv has no expert for "
                                f"{task} yet (seeds {pending} not finished; rerun `python -m laser_lib.experts` "
                                "once they have)")
            elif chosen is None and read_choice(repo_path(cfg["experts_root"])) is not None:
                # choice.csv is written a task at a time (`--when-complete`): a task it does not name
                # has no expert yet, not a free choice of seed
                problems.append(f"  {sw.experiment}/{run.run_id}: {cfg['experts_root']}/choice.csv has no expert for "
                                f"{task} yet (rerun `python -m laser_lib.experts` once its seeds have finished)")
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


# The profiles whose LASER runs take issue 41's choice of the LASER space's settings (the second
# study's claims); the quick and smoke profiles check the pipeline and keep the defaults.
SPACE_CHOICE_PROFILES = ("study",)
SPACE_KEYS = ("latent_box_sds", "sac_warmup")  # the online LASER has the box only (its warm-up is original-space)


def check_space_choice(sweeps: list[Sweep], results: str | Path) -> None:
    """Before any run: on the study profile, every LASER-space run but the candidates themselves
    (experiment ``laser_space``) uses the settings ``<results>/laser_space/choice.json`` chose
    (``python -m laser_lib.laser_space``, issue 41: one choice for every LASER variant and task); a
    run is refused while that choice is pending or missing, and when its params name other values."""
    from laser_lib.configs import NOTEBOOK_CONFIGS

    choice_file = repo_path(results) / "laser_space" / "choice.json"
    choice = rr.read_json(choice_file) if choice_file.is_file() else None
    problems = []
    for sw in sweeps:
        if sw.profile not in SPACE_CHOICE_PROFILES or sw.experiment == "laser_space":
            continue
        cls = NOTEBOOK_CONFIGS.get(sw.notebook.name)
        for run in sw.runs:
            # the typed config: run.config leaves out a field added later at its old default
            cfg = vars(cls.from_params(run.config)) if cls else {}
            if "latent_box_sds" not in cfg or cfg.get("variant") in ("original", "osc"):
                continue  # no LASER space to set (original / OSC space, or no SAC: Exp4)
            if not choice or choice.get("pending"):
                problems.append(f"  {sw.experiment}/{run.run_id}: {choice_file} has no choice yet "
                                "(run `python -m laser_lib.laser_space --results <results>` once every candidate has finished)")
                continue
            wrong = [f"{key} {cfg[key]!r} (chosen: {choice[key]!r})" for key in SPACE_KEYS
                     if key in cfg and cfg[key] != choice[key]]
            if wrong:
                problems.append(f"  {sw.experiment}/{run.run_id}: " + ", ".join(wrong))
    if problems:
        raise ValueError("LASER-space runs of the study must use issue 41's choice of the latent box and warm-up "
                         "(set latent_box_sds and sac_warmup in their params file's profile); nothing was run:\n"
                         + "\n".join(problems))
