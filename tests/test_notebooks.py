"""Notebooks, params files and sweeps: static checks, and every notebook run through papermill on
the smoke profile into a temporary results folder, then aggregated."""

from __future__ import annotations

import ast
import dataclasses
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import nbformat
import pandas as pd
import pytest
import yaml

from laser_lib import analysis, configs, stats, sweep, sweep_execute, sweep_plan, sweep_status
from laser_lib import runrecord as rr
from test_policy_stats import check_where_it_acts

REPO = Path(__file__).resolve().parents[1]
NOTEBOOK_CONFIGS = configs.NOTEBOOK_CONFIGS
PARAMS = sorted((REPO / "params").glob("*.yaml"))
ORDER = ["experts", "offline", "laser_fits", "laser_space", "beta_kl", "transfer", "online", "qualitative"]  # each builds on the previous


@pytest.mark.parametrize("name", sorted(NOTEBOOK_CONFIGS))
def test_notebook_is_stripped_tagged_and_matches_its_config(name):
    nb = nbformat.read(REPO / "notebooks" / name, as_version=4)
    assert nb.metadata["kernelspec"]["name"] == "python3"
    assert not any(c.get("outputs") or c.get("execution_count") for c in nb.cells if c.cell_type == "code")
    tagged = [c for c in nb.cells if "parameters" in c.metadata.get("tags", [])]
    assert len(tagged) == 1
    params = sweep_plan.notebook_parameters(REPO / "notebooks" / name)
    fields = {f.name: f for f in dataclasses.fields(NOTEBOOK_CONFIGS[name])}
    assert set(params) == set(fields), "notebook parameters and config fields differ"
    for key, info in params.items():
        assert info["help"], f"{name}: parameter {key} has no comment"
        want = fields[key].type if isinstance(fields[key].type, str) else fields[key].type.__name__
        assert info["inferred_type_name"] == want, f"{name}: {key} typed {info['inferred_type_name']}, config {want}"
        # tools/make_notebooks.py gives each notebook its own example task/run folder; all else is the config's
        if fields[key].default is not dataclasses.MISSING and key not in ("task", "run_dir", "laser_from"):
            default = ast.literal_eval(info["default"])
            assert default == fields[key].default, f"{name}: {key} defaults to {default!r}, config to {fields[key].default!r}"


@pytest.mark.parametrize("path", PARAMS, ids=[p.stem for p in PARAMS])
def test_every_yaml_key_of_every_profile_is_a_notebook_parameter(path, tmp_path):
    spec = yaml.safe_load(path.read_text())
    assert {"smoke", "quick", "paper"} <= set(spec["profiles"])
    for profile in spec["profiles"]:
        runs = sweep_plan.load_sweep(path, profile, tmp_path).runs  # validates every key
        assert runs and all(isinstance(r.params["seed"], int) for r in runs)
        assert all("seeds" in spec["profiles"][profile] for _ in [0]), f"{profile} has no explicit seeds"


def test_unknown_yaml_key_fails_before_any_run(tmp_path):
    bad = yaml.safe_load((REPO / "params/experts.yaml").read_text())
    bad["profiles"]["smoke"]["totl_steps"] = 10
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(bad))
    with pytest.raises(ValueError, match=r"\['totl_steps'\] are not parameters of notebooks/00_experts.ipynb"):
        sweep.main([str(path), "--profile", "smoke", "--results", str(tmp_path / "results")])
    assert not (tmp_path / "results").exists()
    with pytest.raises(ValueError, match="unknown profile 'quik'"):
        sweep_plan.load_sweep(REPO / "params/experts.yaml", "quik")
    with pytest.raises(FileNotFoundError, match="params file not found"):
        sweep_plan.load_sweep(tmp_path / "missing.yaml", "smoke")


@pytest.mark.parametrize("executor", ["local", "ray"])
def test_unwritable_results_folder_or_bad_yaml_fails_before_any_run(tmp_path, executor, monkeypatch):
    monkeypatch.setattr(sweep_execute, "run_sweep", lambda *a, **k: pytest.fail("a run started"))
    blocker = tmp_path / "a_file"
    blocker.write_text("not a folder")
    with pytest.raises(PermissionError, match="is not writable"):
        sweep.main([str(REPO / "params/experts.yaml"), "--profile", "smoke", "--results", str(blocker / "results"),
                    "--executor", executor])
    bad = yaml.safe_load((REPO / "params/experts.yaml").read_text())
    bad["profiles"]["smoke"]["n_env"] = 2
    (tmp_path / "bad.yaml").write_text(yaml.safe_dump(bad))
    with pytest.raises(ValueError, match=r"\['n_env'\] are not parameters"):
        sweep.main([str(tmp_path / "bad.yaml"), "--profile", "smoke", "--results", str(tmp_path / "r"),
                    "--executor", executor])
    assert not (tmp_path / "r").exists()


def test_status_lists_done_failed_interrupted_pending_legacy_and_incomplete_runs(tmp_path):
    results = tmp_path / "results"
    done = {"identity": "abc"}
    records = [("a-s0", done, {"status": "done", "identity": "abc", "artefacts": {}}, None),
               ("b-s0", done, {"status": "failed", "error": "ValueError: boom"}, None),
               ("c-s0", done, None, {"pid": 2**22 + 7, "host": __import__("platform").node()}),
               ("d-s0", None, None, None),
               ("e-s0", None, {"status": "done"}, None),  # finished before run identities
               ("f-s0", done, {"status": "done", "identity": "abc", "artefacts": {"expert.npz": "0" * 64}}, None)]
    for run_id, request, status, running in records:
        run_dir = results / "exp" / run_id
        run_dir.mkdir(parents=True)
        (run_dir / "params.json").write_text(json.dumps({"total_steps": 100}))
        for name, content in [("request.json", request), ("status.json", status), ("running.json", running)]:
            if content:
                (run_dir / name).write_text(json.dumps(content))
    table = sweep_status.describe_runs(results).set_index("run_id")
    assert table["state"].to_dict() == {"a-s0": "done", "b-s0": "failed", "c-s0": "interrupted", "d-s0": "pending",
                                        "e-s0": "legacy", "f-s0": "incomplete"}
    assert table.loc["b-s0", "error"] == "ValueError: boom"
    assert table.loc["f-s0", "error"] == "expert.npz is missing"


def test_profile_progress_counts_finished_budgets_and_the_steps_an_unfinished_run_has_evaluated(tmp_path):
    """`sweep status --profile`: a finished run counts its whole budget, a run still training (or
    interrupted) the last step of its curve, a run not started nothing; the total row adds them up."""
    (tmp_path / "params").mkdir()
    shutil.copy(REPO / "params/online.yaml", tmp_path / "params")
    results = tmp_path / "results"
    runs = sweep_plan.load_sweep(tmp_path / "params/online.yaml", "study", results).runs
    finished, training = runs[0], runs[1]
    for run in (finished, training):
        run.run_dir.mkdir(parents=True)
        (run.run_dir / "request.json").write_text("{}")
    (finished.run_dir / "status.json").write_text(json.dumps({"status": "done"}))
    (training.run_dir / "curve.csv").write_text("env_steps,return_mean\n0,1.0\n25008,2.0\n")
    table = sweep_status.profile_progress(results, "study", tmp_path / "params").set_index("experiment")
    budget = sum(int(run.params["total_steps"]) for run in runs)
    done = int(finished.params["total_steps"]) + 25008
    assert table.loc["online"].tolist() == [len(runs), 1, budget, done, budget - done]
    assert table.loc["total"].tolist() == table.loc["online"].tolist()


def _sweep_cmd(exp: str, results: Path) -> list[str]:
    return [sys.executable, "-m", "laser_lib.sweep", str(REPO / "params" / f"{exp}.yaml"), "--profile", "smoke",
            "--results", str(results)]


@pytest.fixture(scope="module")
def smoke_results(tmp_path_factory):
    """Every experiment's smoke sweep, in order; the offline sweep is SIGKILLed after its first
    finished run and started again."""
    results = tmp_path_factory.mktemp("results")
    env = dict(os.environ, OMP_NUM_THREADS="1")
    subprocess.run(_sweep_cmd("experts", results), cwd=REPO, env=env, check=True, capture_output=True)
    subprocess.run([sys.executable, "-m", "laser_lib.experts", "--results", str(results), "--profile", "smoke",
                    "--episodes", "2"], cwd=REPO, env=env, check=True, capture_output=True)  # as the campaign does
    proc = subprocess.Popen(_sweep_cmd("offline", results), cwd=REPO, env=env, start_new_session=True,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.time() + 300
    while not list((results / "offline").glob("*/status.json")) and time.time() < deadline:
        time.sleep(0.5)
    os.killpg(proc.pid, signal.SIGKILL)  # the sweep and the kernel it is running die mid-run
    proc.wait()
    first = {p.parent.name: json.loads(p.read_text()) for p in (results / "offline").glob("*/status.json")}
    assert first, "no offline run finished before the kill"
    for exp in ORDER[1:]:
        done = subprocess.run(_sweep_cmd(exp, results), cwd=REPO, env=env, capture_output=True, text=True)
        assert done.returncode == 0, done.stderr[-3000:]
    analysis.build_study(results, reps=200, profile="smoke")  # issue 41's choice too, over the smoke candidates
    return results, first


def test_killed_sweep_resumes_without_redoing_finished_runs(smoke_results):
    results, first = smoke_results
    statuses = {p.parent.name: json.loads(p.read_text()) for p in (results / "offline").glob("*/status.json")}
    assert len(statuses) == len(sweep_plan.load_sweep(REPO / "params/offline.yaml", "smoke", results).runs)
    assert all(s["status"] == "done" for s in statuses.values())
    for run_id, status in first.items():
        assert statuses[run_id]["finished"] == status["finished"], f"{run_id} was run again"


def test_every_run_has_its_artefacts_and_provenance(smoke_results):
    results, _ = smoke_results
    for exp in ORDER:
        for run in sweep_plan.load_sweep(REPO / f"params/{exp}.yaml", "smoke", results).runs:
            assert sweep_plan.run_status(run.run_dir)["status"] == "done", run.run_id
            assert (run.run_dir / run.notebook.name).is_file()
            prov = json.loads((run.run_dir / "provenance.json").read_text())
            assert prov["seed"] == run.params["seed"] and prov["git_commit"] and prov["packages"]["torch"]
            assert json.loads((run.run_dir / "params.json").read_text()) == run.params
            request = json.loads((run.run_dir / "request.json").read_text())
            assert request["identity"] == sweep_plan.run_status(run.run_dir)["identity"] == rr.identity(
                {k: v for k, v in request.items() if k != "identity"})  # notebook, config, depends, task revision
            assert set(sweep_plan.run_status(run.run_dir)["artefacts"]) == set(run.artefacts)
            if exp != "qualitative":
                curve = pd.read_csv(run.run_dir / "curve.csv")
                assert list(curve.columns) == analysis_columns()
                check_where_it_acts(curve)  # every row; all four columns in a LASER space (issue 41)


def analysis_columns() -> list[str]:
    from laser_lib.agents import CURVE_COLUMNS

    return CURVE_COLUMNS


def test_the_laser_space_choice_is_made_from_the_smoke_candidates(smoke_results):
    results, _ = smoke_results
    made = subprocess.run([sys.executable, "-m", "laser_lib.laser_space", "--results", str(results), "--profile",
                           "smoke"], cwd=REPO, check=True, capture_output=True, text=True).stdout
    assert made.strip() == (results / "laser_space" / "choice.md").read_text().strip()  # the command and the build agree
    table = pd.read_csv(results / "laser_space" / "choice.csv")
    assert len(table) == 2 and table["score"].notna().all()  # 2 boxes x the prior warm-up on door, seed 0
    assert "**Choice: latent_box_sds" in (results / "laser_space" / "choice.md").read_text()
    assert set(json.loads((results / "laser_space" / "choice.json").read_text())) == {"latent_box_sds", "sac_warmup"}


def test_aggregation_tables_and_figures(smoke_results):
    results, _ = smoke_results
    for exp, fig in analysis.FIGURES.items():
        summary = pd.read_csv(results / exp / "summary.csv")
        # the second study's rules (the smoke root is not the literal reading): each side's estimate and
        # interval named (under 5 seeds the seeds' mean and range, never a "95% CI"), mean and range beside
        assert list(summary.columns) == ["task", "variant", "statistic", "estimate", "point", "interval", "low",
                                         "high", "mean", "min", "max", "seeds", "reached", "values"]
        assert set(zip(summary["estimate"], summary["interval"])) == {("mean", "range")}  # smoke: < 5 seeds
        assert "zero_shot" in set(summary["statistic"])
        assert any(s.startswith("steps_to[") for s in summary["statistic"])
        tidy = pd.read_parquet(results / exp / "curves.parquet")
        assert {"experiment", "run_id", "env_steps", "return_mean"} <= set(tidy.columns)
        assert (results / "figures" / fig).stat().st_size > 0
    online = pd.read_parquet(results / "online" / "curves.parquet")
    assert {"online", "original"} <= set(online["variant"]), "Exp3 lacks its original-space baseline"
    for name in ("fig6_latent_dims.png", "fig7_traversals.png", "plane_alignment.png"):
        assert (results / "figures" / name).stat().st_size > 0
    usage = pd.read_csv(results / "beta_kl" / "summary.csv")  # the KL-weight sweep (issue 19, item 4)
    assert sorted(usage["beta_kl"]) == [0.01, 1.0] and (usage["active_dims"] <= usage["latent_dim"]).all()
    assert all(len(kl.split(";")) == n for kl, n in zip(usage["kl_per_dim"], usage["latent_dim"]))
    assert (results / "figures" / "beta_kl_latent_usage.png").stat().st_size > 0
    assert "## LASER's KL weight" in (results / "REPORT.md").read_text()
    # issue 41: every smoke LASER-space run in the head-start table, where it acts at its end filled
    head = pd.read_csv(results / "head_start.csv")
    laser_runs = {(exp, p.parent.name) for exp in ("offline", "transfer", "laser_space")
                  for p in (results / exp).glob("*/curve.csv") if pd.read_csv(p)["action_space"].iloc[0] == "laser"}
    assert laser_runs and set(zip(head["experiment"], head["run_id"])) == laser_runs and len(head) == len(laser_runs)
    assert head[["edge_frac_end", "absz_end"]].notna().all().all() and set(head["study"]) == {"second"}
    assert "## The head start (issue 41)" in (results / "REPORT.md").read_text()
    assert (results / "figures" / "head_start.png").stat().st_size > 0
    qual = results / "qualitative" / "wipe-s0"
    assert list(qual.glob("clip_*.gif")), "no rollout clip"
    alignment = pd.read_csv(qual / "plane_alignment.csv")
    assert set(alignment["action_space"]) == {"LASER", "original"}
    assert alignment["plane_share"].between(0, 1).all()


def test_ray_executor_gives_the_local_executors_curves(smoke_results, tmp_path):
    results, _ = smoke_results
    ray_results = tmp_path / "ray"
    assert sweep.main([str(REPO / "params/experts.yaml"), "--profile", "smoke", "--results", str(ray_results),
                       "--executor", "ray", "--jobs", "2"]) == 0
    cols = ["env_steps", "return_mean", "return_std", "success_rate"]
    for run in sweep_plan.load_sweep(REPO / "params/experts.yaml", "smoke", results).runs:
        local = pd.read_csv(run.run_dir / "curve.csv")[cols]
        remote = pd.read_csv(ray_results / "experts" / run.run_id / "curve.csv")[cols]
        pd.testing.assert_frame_equal(local, remote)


HOLD_HOOK = """# IPython startup file (tests only): the first checkpoint any kernel saves holds the run there.
import os, pathlib, time
from laser_lib import agents

_marker = pathlib.Path(os.environ["LASER_TEST_HOLD_MARKER"])
_save = agents._save_checkpoint


def _save_then_hold(*args, **kwargs):
    path = _save(*args, **kwargs)
    if not _marker.exists():  # once: the resumed run (marker written) goes on
        _marker.write_text(str(path))
        while True:  # held at a known point until the test kills the run
            time.sleep(1)
    return path


agents._save_checkpoint = _save_then_hold
"""


def held_env(tmp_path: Path) -> tuple[dict[str, str], Path]:
    """(environment whose notebook kernels hold at their first saved checkpoint, the marker file
    that says a run is held there). The hook is an IPython startup file: no project code changes."""
    startup = tmp_path / "ipython" / "profile_default" / "startup"
    startup.mkdir(parents=True)
    (startup / "00-hold.py").write_text(HOLD_HOOK)
    marker = tmp_path / "held"
    return dict(os.environ, OMP_NUM_THREADS="1", IPYTHONDIR=str(tmp_path / "ipython"),
                LASER_TEST_HOLD_MARKER=str(marker), PYTHONPATH=str(REPO)), marker


@pytest.mark.parametrize("executor", ["local", "ray"])
def test_training_run_killed_after_its_first_checkpoint_resumes_to_a_complete_curve(tmp_path, executor):
    """kill -9 of the sweep (and with Ray, of the local Ray instance it started: machine loss)
    while its run is held just after its first checkpoint, so the kill cannot come too late."""
    spec = yaml.safe_load((REPO / "params/experts.yaml").read_text())
    spec["defaults"]["task"] = ["door"]
    spec["profiles"]["smoke"].update(total_steps=1200, checkpoint_every=400, eval_every=200, expert_episodes=1)
    params = tmp_path / "long.yaml"
    params.write_text(yaml.safe_dump(spec))
    results = tmp_path / "results"
    cmd = [sys.executable, "-m", "laser_lib.sweep", str(params), "--profile", "smoke", "--results", str(results),
           "--executor", executor, "--jobs", "2"]
    env, held = held_env(tmp_path)
    proc = subprocess.Popen(cmd, cwd=REPO, env=env, start_new_session=True,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    run_dir = results / "experts" / "door-s0"
    deadline = time.time() + 300
    while not held.exists() and proc.poll() is None and time.time() < deadline:
        time.sleep(0.2)
    assert held.exists(), "the run never reached its first checkpoint"
    os.killpg(proc.pid, signal.SIGKILL)  # kill -9 the sweep, its kernel and the training inside it
    proc.wait()
    deadline = time.time() + 20  # the run's own process (a pool or Ray worker) dies a moment later
    while sweep_status.describe_runs(results)["state"].tolist() == ["running"] and time.time() < deadline:
        time.sleep(0.2)
    assert sweep_status.describe_runs(results)["state"].tolist() == ["interrupted"]
    checkpoint = Path(held.read_text())
    assert checkpoint.name == "step_0000000400"
    killed = pd.read_csv(checkpoint / "curve.csv")
    assert killed["env_steps"].max() == 400
    assert subprocess.run(cmd, cwd=REPO, env=env, capture_output=True).returncode == 0
    curve = pd.read_csv(run_dir / "curve.csv")
    assert curve["env_steps"].tolist() == list(range(0, 1201, 200))  # complete, no gap, no duplicate
    # Resumed, not retrained: the rows up to the checkpoint are the killed run's, wall clock included.
    pd.testing.assert_frame_equal(curve.iloc[: len(killed)], killed)
    assert sweep_plan.run_status(run_dir)["status"] == "done"


@pytest.mark.parametrize("executor", ["local", "ray"])
def test_a_run_that_raises_is_recorded_and_the_others_finish(tmp_path, executor, capsys):
    """One run of two fails inside its notebook (a learning rate of 1e30: SAC's loss turns -inf, which
    no config check can foresee; a batch size of 0 is refused before any run): its error and traceback
    are recorded, the other run completes, the exit status is 1, and a rerun skips the finished run."""
    spec = yaml.safe_load((REPO / "params/experts.yaml").read_text())
    spec["sweep"] = ["task", "sac_learning_rate"]
    spec["defaults"] = {"task": ["door"]}
    spec["profiles"]["smoke"]["sac_learning_rate"] = [1e30, 5e-4]
    params = tmp_path / "faulty.yaml"
    params.write_text(yaml.safe_dump(spec))
    results = tmp_path / "results"
    argv = [str(params), "--profile", "smoke", "--results", str(results), "--executor", executor, "--jobs", "2"]
    assert sweep.main(argv) == 1
    err = capsys.readouterr().err
    bad, good = "door-1e+30-s0", "door-0.0005-s0"
    failed, done = sweep_plan.run_status(results / "experts" / bad), sweep_plan.run_status(results / "experts" / good)
    # the notebook's exception (type and message), not papermill's banner, on the console and in the status
    assert failed["status"] == "failed" and failed["error"].startswith("FloatingPointError: non-finite SAC")
    assert f"FAILED {bad}: {failed['error'][:100]}" in err
    assert f"{bad}: FAILED after" in err and "PapermillExecutionError" not in err
    assert "Traceback" in failed["traceback"] or "PapermillExecutionError" in failed["traceback"]
    assert done["status"] == "done" and (results / "experts" / good / "model_final.zip").is_file()
    table = sweep_status.describe_runs(results).set_index("run_id")
    assert table["state"].to_dict() == {bad: "failed", good: "done"}
    assert table.loc[bad, "error"] == failed["error"][:200]
    assert sweep.main(argv) == 1  # the failed run is retried (and fails again); the done one is skipped
    assert sweep_plan.run_status(results / "experts" / good)["finished"] == done["finished"]


LARGE = 2_000_000  # bytes; larger tracked files need a reason in docs/large_files.md


def test_no_committed_file_above_2_mb_without_a_written_reason():
    tracked = subprocess.run(["git", "ls-files", "-z"], cwd=REPO, capture_output=True, text=True, check=True).stdout
    large = sorted(f for f in tracked.split("\0") if f and (REPO / f).is_file() and (REPO / f).stat().st_size > LARGE)
    reasons = (REPO / "docs/large_files.md").read_text()
    listed = {line.split("|")[1].strip().strip("`") for line in reasons.splitlines()
              if line.startswith("| `") and line.split("|")[2].strip()}
    assert [f for f in large if f not in listed] == [], "files above 2 MB without a reason in docs/large_files.md"


def test_executed_notebooks_embed_no_media_and_link_their_clips(smoke_results):
    """Executed run notebooks stay small (issue 42): no image is embedded (each figure's output says
    so, sweep_execute.strip_media), clips are files beside the notebook, linked; Exp4's figures are
    files beside its notebook too."""
    from laser_lib.sweep_execute import MEDIA_NOTE

    results, _ = smoke_results
    notes = 0
    for path in sorted(results.glob("*/*/*.ipynb")):
        nb = nbformat.read(path, as_version=4)
        outputs = [o for c in nb.cells if c.cell_type == "code" for o in c.outputs]
        assert not any(k.startswith("image/") for o in outputs for k in o.get("data", {})), f"{path}: media embedded"
        notes += sum(o.get("data", {}).get("text/plain") == MEDIA_NOTE for o in outputs)
    assert notes > 0  # the runs' figures were there, and each says where it went
    qual = sorted(results.glob("qualitative/*/04_qualitative.ipynb"))
    assert qual
    text = qual[0].read_text()
    for clip in qual[0].parent.glob("clip_*.gif"):
        assert f"]({clip.name})" in text, f"{clip.name} is not linked from the notebook"
        assert clip.stat().st_size < LARGE
    assert len(list(qual[0].parent.glob("*.png"))) >= 3  # Fig. 6, Fig. 7, the alignment chart, as files


def test_figures_notebook_is_stripped_and_tagged():
    nb = nbformat.read(REPO / "notebooks" / "05_figures.ipynb", as_version=4)
    assert nb.metadata["kernelspec"]["name"] == "python3"
    assert not any(c.get("outputs") or c.get("execution_count") for c in nb.cells if c.cell_type == "code")
    params = sweep_plan.notebook_parameters(REPO / "notebooks" / "05_figures.ipynb")
    assert set(params) == {"results", "bootstrap_reps", "profile"} and all(p["help"] for p in params.values())
    assert ast.literal_eval(params["bootstrap_reps"]["default"]) == stats.BOOTSTRAP_REPS  # make figures' tables


def test_figures_notebook_renders_every_figure_from_results_alone(smoke_results, tmp_path):
    """What `make figures` runs: the notebook rebuilds the tables, figures and report from the run
    files and links each figure (relative to its own folder, the results root) without embedding it."""
    import papermill as pm

    results, _ = smoke_results
    out = results / "05_figures.ipynb"
    pm.execute_notebook(str(REPO / "notebooks/05_figures.ipynb"), str(out), parameters={"results": str(results),
                        "bootstrap_reps": 200, "profile": "smoke"}, cwd=str(results), kernel_name="python3",
                        progress_bar=False)
    nb = nbformat.read(out, as_version=4)
    outputs = [o for c in nb.cells if c.cell_type == "code" for o in c.outputs]
    assert not any("image/png" in o.get("data", {}) for o in outputs), "a figure is embedded"
    text = out.read_text()
    names = [*analysis.FIGURES.values(), "experts.png", "fig6_latent_dims.png", "fig7_traversals.png",
             "plane_alignment.png", "beta_kl_latent_usage.png", "head_start.png"]
    for name in names:
        assert f"](figures/{name})" in text, f"{name} is not shown"
        assert (results / "figures" / name).stat().st_size > 0
    assert "| claim | paper | ours: LASER vs baseline | budget (env steps) | verdict |" in text  # the report is shown
    assert "profile not finished yet" not in text  # every smoke run finished (no section of runs not finished)
    assert "have finished; none is missing" in text  # and the report says so
    with pytest.raises(pm.PapermillExecutionError, match="results folder not found"):
        pm.execute_notebook(str(REPO / "notebooks/05_figures.ipynb"), str(tmp_path / "bad.ipynb"),
                            parameters={"results": str(tmp_path / "missing")}, kernel_name="python3",
                            progress_bar=False)


def test_both_readings_side_by_side_claim_by_claim(smoke_results, tmp_path):
    """Issue 42: the paper's sentences against both readings' verdicts (the literal reading's as its
    committed REPORT.md states them), and the figure of each claim, the literal reading beside."""
    from laser_lib import both_studies

    results, _ = smoke_results
    literal = REPO / "results" / "literal"
    table = [line.split(" | ") for line in (literal / "REPORT.md").read_text().splitlines()
             if line.startswith("| Exp") or line.startswith("| LASER vs")]
    stated = {cells[0].lstrip("| "): cells[-1].rsplit(" (", 1)[0] for cells in table}
    assert both_studies.claim_verdicts(literal) == stated
    lines = both_studies.sentence_lines(results, literal)
    assert len([line for line in lines if line.startswith("| Exp") or line.startswith("| LASER vs")]) == 8
    assert any("takes 500,000 steps" in line and "| not measurable on this task |" in line for line in lines)
    assert both_studies.sentence_lines(results, tmp_path / "none") == []  # no literal reading beside: no section
    fig = both_studies.plot_both_studies(literal, results, tmp_path / "both.png", reps=50)
    assert len(fig.axes) == 2 * len(both_studies.DRAWN) and (tmp_path / "both.png").stat().st_size > 0
    titles = [ax.get_title() for ax in fig.axes]
    assert titles[0] == "Exp1 Door: literal reading (results/literal)" and titles[1].endswith("second study (results)")
