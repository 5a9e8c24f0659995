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

This module is the command; its parts: ``sweep_plan`` (params files into runs; which to execute),
``sweep_checks`` (what is refused before any run), ``sweep_execute`` (executing runs: notebooks,
records, signals, pool, Ray), ``sweep_status`` (``status``), ``runlock`` (who executes a run) and
``runrecord`` (what a run folder records, and when that makes it done).
"""

from __future__ import annotations

import argparse
import signal
import sys

from laser_lib import sweep_execute
from laser_lib.sweep_checks import (check_dependencies, check_expert_choice, check_requests, check_space_choice,
                                   check_writable)
from laser_lib.sweep_plan import ChangedRunError, fitting, load_sweep, only, repo_path
from laser_lib.sweep_status import describe_runs, profile_progress, recent_rate


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if argv[:1] == ["status"]:
        status = argparse.ArgumentParser(prog="python -m laser_lib.sweep status")
        status.add_argument("results", nargs="?", default="results")
        status.add_argument("--profile", default=None, help="also: how far this profile of every params file is")
        status.add_argument("--rate", action="store_true",
                            help="only print the env steps/s runs train at now (recent_rate), or nothing")
        args = status.parse_args(argv[1:])
        if args.rate:
            rate = recent_rate(args.results)
            print("" if rate is None else int(rate))
            return 0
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
    stop = sweep_execute.STOP
    stop.signame, stop.armed = None, False
    previous = {sig: signal.signal(sig, sweep_execute.on_stop_signal) for sig in sweep_execute.STOP_SIGNALS}
    try:
        return _sweep_command(args)
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)


def _sweep_command(args: argparse.Namespace) -> int:
    """``main``'s sweep, its signal handler installed: every file checked, then each sweep in order;
    the exit status (0: every run done or held elsewhere; 1: a run failed; 128 + signal: stopped)."""
    stop = sweep_execute.STOP  # set by the signal handler
    sweeps = [only(load_sweep(p, args.profile, args.results), args.only) for p in args.params]  # all validated first
    if args.max_steps_left is not None:
        sweeps = [fitting(s, args.max_steps_left) for s in sweeps]
    check_writable(repo_path(args.results))
    check_requests(sweeps, args.replace)
    check_dependencies(sweeps)
    check_expert_choice(sweeps)
    check_space_choice(sweeps, args.results)
    statuses = []
    for sweep in sweeps:
        if stop.signame is not None:
            break
        statuses += sweep_execute.run_sweep(sweep, jobs=args.jobs, executor=args.executor, address=args.address,
                                            replace=args.replace)
    by_state = {state: [s for s in statuses if s.get("status") == state] for state in ("done", "held", "interrupted")}
    failed = [s for s in statuses if s.get("status") not in by_state]
    for state, rows in (("HELD", by_state["held"]), ("INTERRUPTED", by_state["interrupted"]), ("FAILED", failed)):
        for row in rows:
            print(f"{state} {row['run_id']}: {row.get('error', '')[:300]}", file=sys.stderr)
    held = f", {len(by_state['held'])} held by another process (it is executing them; not a failure)"
    print(f"{len(by_state['done'])} runs done, {len(failed)} failed" + (held if by_state["held"] else ""))
    if stop.signame is not None:
        left = sum(len(s.runs) for s in sweeps) - len(statuses)
        print(f"stopped by {stop.signame}: {len(by_state['interrupted'])} run(s) recorded as interrupted (the same "
              f"command resumes them from their newest checkpoint), {left} not started", file=sys.stderr)
        return 128 + int(getattr(signal, stop.signame))
    return 1 if failed else 0


if __name__ == "__main__":
    try:
        sys.exit(main())
    except (ChangedRunError, FileNotFoundError, PermissionError, TypeError, ValueError) as err:
        # refused before any run: the message is the whole story, no traceback
        print(f"error: {type(err).__name__}: {err}", file=sys.stderr)
        sys.exit(2)
