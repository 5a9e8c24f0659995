"""The second study's update paths at its workload as the campaign runs it: two lanes side by side.

``python tools/bench_lanes.py`` times `sac.LeanUpdate` (the first study's path) against
`sac.PairedUpdate` (bitwise the same update, issue 37) the way the campaign runs: two SAC runs at
once on the 2 cores (two sweep lanes, each a main process and its `WorkerVecEnv` workers), 16 envs,
8 updates per vector step, with evaluation as the study profile does it (`agents.train`, unchanged).
For each task and path, both lanes train seeds 0 and 1 for ``--steps`` env steps after the
warm-up; the paths alternate (lean first on the first task, paired first on the next) so a drift of
the machine's speed falls on both.

Each lane times its own phases: ``agents.evaluate`` is wrapped to record the wall of every
evaluation, so a lane's **training rate** (env steps/s in the evaluation-free part after the
warm-up) and its **evaluation rate** (evaluation env steps/s) are measured apart. The hours of a
budget then count both: ``train_steps / train_rate + eval_steps / eval_rate``, with the evaluation
schedule of the second study's experts (Door 1 episode of 250 steps every 10k; Wipe 3 episodes of
1000 steps every 25k). Output: ``results/benchmarks/study2_lanes/lanes.csv`` and ``lanes.md``.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pandas as pd

from laser_lib.bench import _markdown

REPO = Path(__file__).resolve().parents[1]
PATHS = {"lean": "paired_critics=false", "paired": "paired_critics=true"}  # JSON values (agents._parse_sets)
# The second study's experts (params/experts.yaml, profile study): (evaluation episodes, episode
# length, env steps between evaluations, budget per seed).
STUDY = {"door": (1, 250, 10_000, 600_000), "wipe": (3, 1000, 25_000, 1_500_000)}
STUDY2_ENV_STEPS = 38_000_000  # issue 42's estimate of the second study's env steps
WARMUP = 2_000  # SACConfig.learning_starts


def lane(task: str, path: str, seed: int, steps: int, eval_every: int, out: Path) -> None:
    """One lane: ``agents.train`` with ``agents.evaluate`` timed; writes ``out`` (JSON phases)."""
    from laser_lib import agents

    phases: list[dict] = []
    inner = agents.evaluate

    def timed_evaluate(model, env, episodes, seed, where_it_acts=False):
        t0 = time.perf_counter()
        result = inner(model, env, episodes, seed, where_it_acts)
        phases.append({"env_steps": int(model.num_timesteps), "eval_wall": time.perf_counter() - t0,
                       "t_end": time.perf_counter(), "episodes": episodes})
        return result

    agents.evaluate = timed_evaluate
    used = {"LeanUpdate": 0, "PairedUpdate": 0}  # which update class ran (PairedUpdate falls back where not bitwise)
    for name in used:
        base = getattr(agents, name)
        setattr(agents, name, type(name, (base,), {"train": _counted(base.train, used, name)}))
    episodes = STUDY[task][0]
    with tempfile.TemporaryDirectory() as run_dir:
        cfg = agents.TrainConfig(task=task, run_dir=run_dir, total_steps=WARMUP + steps, seed=seed,
                                 eval_every=eval_every, eval_episodes=episodes, checkpoint_every=10**9,
                                 sac=agents.SACConfig(**agents._parse_sets([PATHS[path]])))
        t0 = time.perf_counter()
        agents.train(cfg)
        wall = time.perf_counter() - t0
    out.write_text(json.dumps({"task": task, "path": path, "seed": seed, "wall": wall, "phases": phases,
                               "update_calls": used}))


def _counted(train, used: dict, name: str):
    def counted(self, *args, **kwargs):
        used[name] += 1
        return train(self, *args, **kwargs)
    return counted


def measure(task: str, path: str, steps: int, eval_every: int, tmp: Path) -> list[dict]:
    """Both lanes at once; one row per lane."""
    procs, files = [], []
    for seed in (0, 1):
        f = tmp / f"{task}-{path}-s{seed}.json"
        files.append(f)
        procs.append(subprocess.Popen([sys.executable, __file__, "--lane", task, path, str(seed), str(steps),
                                       str(eval_every), str(f)], cwd=REPO))
    for p in procs:
        if p.wait() != 0:
            raise RuntimeError(f"lane of {task}/{path} failed (rc {p.returncode})")
    return [row(json.loads(f.read_text()), steps) for f in files]


def row(rec: dict, steps: int) -> dict:
    """Training rate between the first evaluation after the warm-up and the last one (evaluations
    subtracted), and evaluation env steps/s over every evaluation."""
    ph = rec["phases"]
    after = [p for p in ph if p["env_steps"] >= WARMUP]
    first, last = after[0], after[-1]
    evals_between = sum(p["eval_wall"] for p in after[1:])
    train_wall = (last["t_end"] - first["t_end"]) - evals_between
    length = STUDY[rec["task"]][1]
    eval_steps = sum(p["episodes"] * length for p in ph)
    return {"task": rec["task"], "path": rec["path"], "seed": rec["seed"],
            "train_env_steps": last["env_steps"] - first["env_steps"], "train_wall_s": round(train_wall, 2),
            "train_steps_per_s": (last["env_steps"] - first["env_steps"]) / train_wall,
            "eval_env_steps": eval_steps, "eval_wall_s": round(sum(p["eval_wall"] for p in ph), 2),
            "eval_steps_per_s": eval_steps / sum(p["eval_wall"] for p in ph), "lane_wall_s": round(rec["wall"], 1),
            "update_class": "+".join(k for k, v in rec["update_calls"].items() if v)}


def summary(table: pd.DataFrame) -> pd.DataFrame:
    """Per task and path: mean rates over lanes and the hours of one expert and of the 38M."""
    rows = []
    for (task, path), g in table.groupby(["task", "path"], sort=False):
        episodes, length, every, budget = STUDY[task]
        train, ev = g.train_steps_per_s.mean(), g.eval_steps_per_s.mean()
        eval_share = episodes * length / every
        per_step_s = 1 / train + eval_share / ev  # wall seconds per training env step, evaluation counted
        rows.append({"task": task, "path": path, "train_steps_per_s": round(train, 1),
                     "eval_steps_per_s": round(ev, 1), "eval_share": eval_share,
                     "steps_per_s_with_eval": round(1 / per_step_s, 1),
                     "h_per_expert": round(budget * per_step_s / 3600, 2),
                     "h_study_2_lanes": round(STUDY2_ENV_STEPS * per_step_s / 3600 / 2, 1)})
    out = pd.DataFrame(rows)
    base = out[out.path == "lean"].set_index("task").steps_per_s_with_eval
    out["ratio_vs_lean"] = [round(r.steps_per_s_with_eval / base[r.task], 3) for r in out.itertuples()]
    return out


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--tasks", nargs="+", default=["door", "wipe"], choices=sorted(STUDY))
    parser.add_argument("--steps", type=int, default=10_000, help="env steps per lane after the warm-up")
    parser.add_argument("--eval-every", type=int, default=5_000,
                        help="evaluations in the timed window (their wall is measured and subtracted)")
    parser.add_argument("--out", default=str(REPO / "results/benchmarks/study2_lanes"))
    parser.add_argument("--lane", nargs=6, help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.lane:
        task, path, seed, steps, every, out = args.lane
        lane(task, path, int(seed), int(steps), int(every), Path(out))
        return
    if args.eval_every > args.steps or args.steps < 1:
        parser.error("--steps must be >= 1 and --eval-every <= --steps (the timed window needs two evaluations)")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    rows, t0 = [], time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        for i, task in enumerate(args.tasks):
            for path in (["lean", "paired"] if i % 2 == 0 else ["paired", "lean"]):
                print(f"[{time.perf_counter() - t0:7.0f} s] {task} {path}: two lanes", flush=True)
                rows += measure(task, path, args.steps, args.eval_every, Path(tmp))
    table = pd.DataFrame(rows)
    summ = summary(table)
    table.to_csv(out / "lanes.csv", index=False)
    load = os.getloadavg()
    command = "python tools/bench_lanes.py " + " ".join(argv if argv is not None else sys.argv[1:])
    text = (f"# The second study's update paths, two lanes, evaluation counted\n\n"
            f"`{command}` ({time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, {os.cpu_count()} cores, "
            f"load average at the end {load[0]:.2f}/{load[1]:.2f}/{load[2]:.2f}). Two SAC runs at once "
            f"(seeds 0 and 1), 16 envs each, 8 updates per vector step, {args.steps:,} env steps per lane "
            f"after the {WARMUP:,}-step warm-up. Training rate: env steps/s of a lane with its evaluations' "
            f"wall subtracted; evaluation rate: evaluation env steps/s; `steps_per_s_with_eval` counts the "
            f"second study's experts' evaluation schedule (`eval_share` = evaluation env steps per training "
            f"env step). `h_study_2_lanes`: the {STUDY2_ENV_STEPS / 1e6:.0f}M env steps at that task's rate "
            f"on two lanes.\n\n{_markdown(summ)}\n\nPer lane (`lanes.csv`):\n\n"
            f"{_markdown(table.round(2))}\n")
    (out / "lanes.md").write_text(text)
    print(text)


if __name__ == "__main__":
    main()
