"""Run identity, "done", and bad input: the sweep machinery with papermill replaced by a fake that
writes each run's artefacts (milliseconds a run), and papermill itself where a notebook must refuse."""

from __future__ import annotations

import hashlib
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from laser_lib import configs, runlock, sweep, sweep_checks, sweep_execute, sweep_plan, sweep_status
from laser_lib import runrecord as rr

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture
def fake_papermill(monkeypatch):
    """papermill.execute_notebook replaced: writes the run's artefacts (fresh bytes each call) and
    the output notebook; returns the list of run folders it executed, in order."""
    import papermill

    calls = []

    def execute_notebook(input_path, output_path, parameters, **_):
        cfg = configs.NOTEBOOK_CONFIGS[Path(input_path).name].from_params(parameters)
        run_dir = sweep_plan.repo_path(cfg.run_dir)
        for name in cfg.artefacts():
            (run_dir / name).write_text(f"{name} of call {len(calls)}")
        Path(output_path).write_text('{"cells": [], "metadata": {}, "nbformat": 4, "nbformat_minor": 5}')
        calls.append(run_dir.name)

    monkeypatch.setattr(papermill, "execute_notebook", execute_notebook)
    return calls


def write_params(tmp_path: Path, experiment: str, name: str = None, text_edit=None, **profile) -> Path:
    """params/<experiment>.yaml with its smoke profile updated by ``profile`` (door only)."""
    spec = yaml.safe_load((REPO / f"params/{experiment}.yaml").read_text())
    spec["defaults"]["task"] = ["door"]
    spec["profiles"]["smoke"].update(profile)
    path = tmp_path / f"{name or experiment}.yaml"
    text = yaml.safe_dump(spec)
    path.write_text(text_edit(text) if text_edit else text)
    return path


def snapshot(root: Path) -> dict[str, bytes]:
    """Every file under ``root`` -> its bytes (to show nothing computed was touched)."""
    return {str(p.relative_to(root)): p.read_bytes() for p in sorted(root.rglob("*")) if p.is_file()}


def main(*params: Path, results: Path, extra: tuple[str, ...] = ()) -> int:
    return sweep.main([*map(str, params), "--profile", "smoke", "--results", str(results), *extra])



def campaign_copy(tmp_path: Path, python: str | None = None) -> Path:
    """tools/campaign.sh copied into ``tmp_path`` (the campaign's tests run it there); with ``python``,
    a stand-in ``.venv/bin/python`` holding that bash script. Returns the stand-in's path."""
    (tmp_path / "tools").mkdir()
    (tmp_path / "tools/campaign.sh").write_bytes((REPO / "tools/campaign.sh").read_bytes())
    fake = tmp_path / ".venv/bin/python"
    if python is not None:
        fake.parent.mkdir(parents=True)
        fake.write_text(python)
        fake.chmod(0o755)
    return fake


def test_run_names_are_the_swept_values_then_the_seed_and_parse_back():
    assert rr.run_name("wipe_circles", "CDVAE", seed=2) == "wipe_circles-CDVAE-s2"
    assert rr.run_name("door", seed=0) == "door-s0"  # an expert run
    assert rr.parse_run_name("wipe_circles-CDVAE-s2") == ("wipe_circles-CDVAE", 2)
    assert rr.parse_run_name("door-s10") == ("door", 10)
    for no_seed in ("door", "door-sx", "-s0", "door-CDVAE"):
        assert rr.parse_run_name(no_seed) == (no_seed, None)
    # the sweep names its runs so: every study run of offline.yaml parses back to its task, variant, seed
    for run in sweep_plan.load_sweep(REPO / "params/offline.yaml", "study", "results").runs:
        assert rr.parse_run_name(run.run_id) == (f"{run.params['task']}-{run.params['variant']}", run.params["seed"])

def test_done_runs_are_skipped_and_a_missing_or_changed_artefact_is_rebuilt(tmp_path, fake_papermill):
    experts, results = write_params(tmp_path, "experts"), tmp_path / "results"
    assert main(experts, results=results) == 0
    assert fake_papermill == ["door-s0"]
    assert main(experts, results=results) == 0 and fake_papermill == ["door-s0"]  # done: skipped
    (results / "experts/door-s0/expert.npz").unlink()  # as in a fresh clone: git-ignored
    assert sweep_status.describe_runs(results)["state"].tolist() == ["incomplete"]
    assert main(experts, results=results) == 0 and fake_papermill == ["door-s0"] * 2
    (results / "experts/door-s0/model_final.zip").write_text("truncated")
    run = sweep_plan.load_sweep(experts, "smoke", results).runs[0]
    todo, _ = sweep_plan.plan(sweep_plan.load_sweep(experts, "smoke", results), say=lambda line: None)
    assert [r.run_id for r in todo] == ["door-s0"]
    assert rr.record_state(run.run_dir, run.params, run.config, todo[0].identity, run.artefacts)[1] == \
        "rebuilding: model_final.zip does not match its recorded checksum"


def test_a_changed_parameter_is_refused_naming_what_differs_and_nothing_is_lost(tmp_path, fake_papermill):
    results = tmp_path / "results"
    assert main(write_params(tmp_path, "experts"), results=results) == 0
    before = snapshot(results)
    with pytest.raises(sweep_plan.ChangedRunError, match=r"door-s0 .*: parameters changed: total_steps: 200 -> 400"):
        main(write_params(tmp_path, "experts", "longer", total_steps=400), results=results)
    # a default no profile sets is part of the identity too (here: retrain, set to its default)
    with pytest.raises(sweep_plan.ChangedRunError, match="expert_episodes: 3 -> 4"):
        main(write_params(tmp_path, "experts", "more", expert_episodes=4, retrain=False), results=results)
    assert snapshot(results) == before and fake_papermill == ["door-s0"]


def test_profiles_share_a_folder_only_when_their_parameters_are_equal(tmp_path, fake_papermill):
    results = tmp_path / "results"
    assert main(write_params(tmp_path, "experts"), results=results) == 0
    quick = write_params(tmp_path, "experts", "quick")
    with pytest.raises(sweep_plan.ChangedRunError, match="total_steps: 200 -> 20000"):
        sweep.main([str(quick), "--profile", "quick", "--results", str(results)])
    same = write_params(tmp_path, "experts", "same")  # another file, equal parameters: same run
    assert main(same, results=results) == 0 and fake_papermill == ["door-s0"]


def test_replace_moves_the_changed_run_aside_and_reruns_it(tmp_path, fake_papermill):
    results = tmp_path / "results"
    assert main(write_params(tmp_path, "experts"), results=results) == 0
    before = snapshot(results / "experts/door-s0")
    assert main(write_params(tmp_path, "experts", "longer", total_steps=400), results=results, extra=("--replace",)) == 0
    (moved,) = (results / ".replaced/experts").iterdir()
    assert moved.name.startswith("door-s0-") and snapshot(moved) == before
    assert json.loads((results / "experts/door-s0/request.json").read_text())["config"]["total_steps"] == 400
    assert fake_papermill == ["door-s0", "door-s0"]


def test_a_dependency_that_changed_makes_its_dependants_conflict(tmp_path, fake_papermill):
    results = tmp_path / "results"
    experts = write_params(tmp_path, "experts")
    offline = write_params(tmp_path, "offline", variant=["CDVAE"])
    assert main(experts, offline, results=results) == 0
    request = json.loads((results / "offline/door-CDVAE-s0/request.json").read_text())
    expert_identity = sweep_plan.run_status(results / "experts/door-s0")["identity"]
    assert request["depends"] == {f"{results}/experts/door-s0": expert_identity}
    assert main(write_params(tmp_path, "experts", "more", expert_episodes=5), results=results, extra=("--replace",)) == 0
    with pytest.raises(sweep_plan.ChangedRunError, match=r"door-CDVAE-s0 .*: dependencies changed: .*experts/door-s0"):
        main(offline, results=results)
    assert main(write_params(tmp_path, "experts", "more", expert_episodes=5), offline, results=results,
                extra=("--replace",)) == 0  # the offline run, moved aside, reruns on the new expert
    # Rebuilding an artefact keeps the identity (it is what was asked), so dependants stay done.
    (results / "experts/door-s0/expert.npz").unlink()
    assert main(write_params(tmp_path, "experts", "more", expert_episodes=5), offline, results=results) == 0
    assert fake_papermill == ["door-s0", "door-CDVAE-s0", "door-s0", "door-CDVAE-s0", "door-s0"]


def test_a_run_whose_dependency_is_not_done_fails_before_any_run(tmp_path, fake_papermill):
    offline = write_params(tmp_path, "offline", variant=["original", "CDVAE"])
    with pytest.raises(FileNotFoundError, match=r"experts/door-s0 \(read by offline/door-CDVAE-s0\): does not exist"):
        main(offline, results=tmp_path / "results")
    with pytest.raises(FileNotFoundError, match=r"made by an earlier params file"):  # order matters
        main(offline, write_params(tmp_path, "experts"), results=tmp_path / "results")
    assert fake_papermill == []


def test_legacy_records_rerun_in_place_when_equal_and_conflict_otherwise(tmp_path):
    run = sweep_plan.load_sweep(write_params(tmp_path, "experts"), "smoke", tmp_path / "results").runs[0]
    run.run_dir.mkdir(parents=True)
    (run.run_dir / "status.json").write_text(json.dumps({"status": "done"}))
    (run.run_dir / "params.json").write_text(json.dumps(run.params))
    assert rr.record_state(run.run_dir, run.params, run.config, None, run.artefacts) == \
        ("todo", "legacy record without an identity: run again")
    (run.run_dir / "params.json").write_text(json.dumps({**run.params, "total_steps": 9}))
    state, why = rr.record_state(run.run_dir, run.params, run.config, None, run.artefacts)
    assert state == "conflict" and "total_steps: 9 -> 200" in why


BAD_VALUES = [  # (experiment, profile update or raw YAML edit, error type, message)
    ("experts", {"total_steps": "200"}, TypeError, r"run door-s0: ExpertConfig.total_steps must be int, got str '200'"),
    ("experts", {"retrain": "false"}, TypeError, r"ExpertConfig.retrain must be bool, got str 'false'"),
    ("experts", lambda t: t.replace("sac_batch_size: 16", "sac_learning_rate: 5e-4\n    sac_batch_size: 16"),
     TypeError, r"sac_learning_rate must be float, got str '5e-4'"),
    ("experts", {"task": ["door", "dor"]}, ValueError, r"run dor-s0: unknown task 'dor'; valid tasks: \['door'"),
    ("offline", {"variant": ["CDVEA"]}, ValueError, r"unknown variant 'CDVEA'; valid: original, osc"),
    ("experts", {"seeds": ["0"]}, TypeError, r"seeds must be a list of ints"),
    ("experts", {"totl_steps": 200}, ValueError, r"\['totl_steps'\] are not parameters of notebooks/00_experts"),
    # ranges the training checks, refused at planning (no kernel started, no run folder written)
    ("experts", {"total_steps": 0}, ValueError, r"run door-s0: total_steps must be >= 1, got 0"),
    ("experts", {"total_steps": -200}, ValueError, r"run door-s0: total_steps must be >= 1, got -200"),
    ("experts", {"horizon": -5}, ValueError, r"run door-s0: horizon must be >= 0 \(0 keeps the task's default\), got -5"),
    ("experts", {"n_envs": 0}, ValueError, r"run door-s0: n_envs must be >= 1, got 0"),
    ("experts", {"sac_buffer_size": 0}, ValueError, r"buffer_size must be >= 1"),
    ("experts", {"total_steps": 2.5e5}, TypeError, r"ExpertConfig.total_steps must be int, got float 250000.0"),
    ("offline", {"laser_epochs": 0}, ValueError, r"run door-CDVAE-s0: epochs must be >= 1, got 0"),
    ("online", {"laser_every": 0}, ValueError, r"run door-online-s0: laser_every must be >= 1, got 0"),
    ("experts", lambda t: t.replace("smoke:", "smoke: [", 1), ValueError, r"bad.yaml: not valid YAML: .* in \".*bad.yaml\", line \d+"),
]


@pytest.mark.parametrize("experiment, edit, error, message", BAD_VALUES,
                         ids=["str-int", "str-bool", "str-float", "task", "variant", "seeds", "unknown-key",
                              "steps-0", "steps-negative", "horizon-negative", "n_envs-0", "buffer-0", "steps-float",
                              "laser_epochs-0", "laser_every-0", "yaml-syntax"])
def test_a_bad_value_in_a_params_file_fails_before_any_run_and_loses_nothing(tmp_path, fake_papermill, experiment,
                                                                            edit, error, message):
    results = tmp_path / "results"
    assert main(write_params(tmp_path, "experts"), results=results) == 0  # something computed
    before = snapshot(results)
    bad = write_params(tmp_path, experiment, "bad", **edit) if isinstance(edit, dict) else \
        write_params(tmp_path, experiment, "bad", text_edit=edit)
    with pytest.raises(error, match=message):
        main(write_params(tmp_path, "experts", "good"), bad, results=results)  # the good file first: nothing runs
    assert snapshot(results) == before and fake_papermill == ["door-s0"]


def test_a_skipped_corrupt_checkpoint_is_a_console_warning_and_recorded(tmp_path, fake_papermill, capsys):
    experts, results = write_params(tmp_path, "experts"), tmp_path / "results"
    broken = results / "experts/door-s0/checkpoints/step_0000000100"
    broken.mkdir(parents=True)
    (broken / "state.json").write_text("{")
    assert main(experts, results=results) == 0
    line = "door-s0: skipping checkpoint step_0000000100: unreadable state.json"
    assert f"WARNING {line}" in capsys.readouterr().err
    assert sweep_plan.run_status(results / "experts/door-s0")["warnings"][0].startswith(line)


@pytest.mark.parametrize("option, message", [
    (["-p", "totl_steps", "200"], r"NameError: unknown ExpertConfig parameter\(s\) \['totl_steps'\]; valid: \[.*'total_steps'"),
    (["-p", "retrain", "false"], r"TypeError: ExpertConfig.retrain must be bool, got str 'false'"),
    (["-p", "total_steps", "2O0"], r"TypeError: ExpertConfig.total_steps must be int, got str '2O0'"),
], ids=["misspelt", "bool", "int"])
def test_papermill_with_a_bad_parameter_fails_at_the_config_cell(tmp_path, option, message):
    """What papermill's injected cell defines is checked before any work: the notebook stops at
    the cell after the parameters, naming the parameter (and, misspelt, the valid ones)."""
    run_dir = tmp_path / "run"
    out = subprocess.run([sys.executable, "-m", "papermill", "notebooks/00_experts.ipynb", str(tmp_path / "out.ipynb"),
                          "--cwd", ".", *option, "-p", "run_dir", str(run_dir)], cwd=REPO, capture_output=True, text=True)
    assert out.returncode != 0
    assert __import__("re").search(message, out.stdout + out.stderr), (out.stdout + out.stderr)[-2000:]
    assert not run_dir.exists()  # nothing trained, nothing written
    executed = json.loads((tmp_path / "out.ipynb").read_text())["cells"]
    failed = [c for c in executed if c["cell_type"] == "code" and any(o.get("output_type") == "error" for o in c["outputs"])]
    assert len(failed) == 1 and "from_namespace" in "".join(failed[0]["source"])


def test_a_failed_notebook_shows_its_exception_on_the_console_in_status_and_in_the_report(tmp_path, monkeypatch,
                                                                                          capsys):
    import papermill
    from papermill.exceptions import PapermillExecutionError

    from laser_lib.report import runs_not_done

    def fail(*_, **__):
        raise PapermillExecutionError(3, 3, "ex.run_expert(cfg)", "ValueError", "batch_size must be\npositive",
                                      ["Traceback ...", "ValueError: batch_size must be positive"])

    monkeypatch.setattr(papermill, "execute_notebook", fail)
    results = tmp_path / "results"
    assert main(write_params(tmp_path, "experts"), results=results) == 1
    err = capsys.readouterr().err
    assert "[experts] door-s0: FAILED after 0 s: ValueError: batch_size must be positive" in err
    assert "FAILED door-s0: ValueError: batch_size must be positive" in err
    table = sweep_status.describe_runs(results)
    assert table["error"].tolist() == ["ValueError: batch_size must be positive"]
    assert "| experts | door-s0 | ValueError: batch_size must be positive |" in runs_not_done(results)


def test_profile_overrides_set_parameters_per_matching_run(tmp_path):
    """A profile's overrides give matching runs their own settings (the study's per-variant budgets)."""
    path = write_params(tmp_path, "offline", variant=["original", "CDVAE"], total_steps=200,
                        overrides=[{"match": {"variant": "original"}, "total_steps": 600},
                                   {"match": {"task": "door", "variant": "original"}, "eval_every": 300}])
    runs = {r.run_id: r.params for r in sweep_plan.load_sweep(path, "smoke", tmp_path / "results").runs}
    assert runs["door-original-s0"]["total_steps"] == 600 and runs["door-original-s0"]["eval_every"] == 300
    assert runs["door-CDVAE-s0"]["total_steps"] == 200 and runs["door-CDVAE-s0"]["eval_every"] == 100


def test_an_override_matching_a_list_sets_each_run_with_one_of_its_values(tmp_path):
    """The chosen expert's seed goes to a task's LASER variants only: OSC and the original space
    read no expert, and a setting they were recorded without would change their identity."""
    path = write_params(tmp_path, "offline", variant=["original", "osc", "CDVAE", "CDAE"], task=["door", "wipe"],
                        overrides=[{"match": {"task": "door", "variant": ["CDVAE", "CDAE"]}, "expert_seed": 3}])
    runs = {r.run_id: r.params for r in sweep_plan.load_sweep(path, "smoke", tmp_path / "results").runs}
    assert {k: v.get("expert_seed", 0) for k, v in runs.items()} == {
        "door-original-s0": 0, "door-osc-s0": 0, "door-CDVAE-s0": 3, "door-CDAE-s0": 3,
        "wipe-original-s0": 0, "wipe-osc-s0": 0, "wipe-CDVAE-s0": 0, "wipe-CDAE-s0": 0}


def test_an_override_narrows_the_seeds_of_the_runs_it_matches(tmp_path):
    """The second study's offline profile: 5 seeds for the claim's CDVAE, 3 for OSC (params/offline.yaml)."""
    path = write_params(tmp_path, "offline", variant=["osc", "CDVAE"], seeds=[0, 1, 2],
                        overrides=[{"match": {"variant": "osc"}, "seeds": [0, 2]},
                                   {"match": {"variant": "osc"}, "total_steps": 400}])
    runs = {r.run_id: r.params for r in sweep_plan.load_sweep(path, "smoke", tmp_path / "results").runs}
    assert sorted(runs) == ["door-CDVAE-s0", "door-CDVAE-s1", "door-CDVAE-s2", "door-osc-s0", "door-osc-s2"]
    assert runs["door-osc-s2"]["total_steps"] == 400 and "seeds" not in runs["door-osc-s2"]


@pytest.mark.parametrize("overrides, message", [
    ({"variant": "original"}, "must be a list"),
    ([{"match": {"variant": "original"}, "seeds": [0, 7]}], r"seeds \[0, 7\] are not all among"),
    ([{"match": {"variant": "original"}, "seeds": []}], "seeds must be a non-empty list"),
    ([{"total_steps": 5}], "needs a non-empty 'match'"),
    ([{"match": {"variant": []}, "total_steps": 5}], r"match \['variant'\] lists no value"),
    ([{"match": {"seed": 0}, "total_steps": 5}], r"match key\(s\) \['seed'\] are not swept"),
    ([{"match": {"variant": "original"}, "totl_steps": 5}], r"sets \['totl_steps'\]"),
    ([{"match": {"variant": "original"}, "variant": "CDVAE"}], r"sets \['variant'\]"),
    ([{"match": {"variant": "original"}, "total_steps": "600"}], "total_steps"),  # typed like any value
])
def test_bad_overrides_are_refused_before_any_run(tmp_path, overrides, message):
    path = write_params(tmp_path, "offline", variant=["original"], overrides=overrides)
    results = tmp_path / "results"
    with pytest.raises((ValueError, TypeError), match=message):
        main(path, results=results)
    assert not results.exists()


def test_provenance_names_the_commit_the_run_started_from(tmp_path, fake_papermill, monkeypatch):
    """A commit landing while a run trains (a campaign commits finished runs) is not credited with
    the run: ``git_commit`` is the one at its start, the later one is ``git_commit_at_end``."""
    experts, results = write_params(tmp_path, "experts"), tmp_path / "results"
    heads = iter(["a" * 40, "b" * 40])
    real = sweep_execute.provenance
    monkeypatch.setattr(sweep_execute, "provenance", lambda run, wall: {**real(run, wall), "git_commit": next(heads)})
    assert main(experts, results=results) == 0
    record = json.loads((results / "experts/door-s0/provenance.json").read_text())
    assert record["git_commit"] == "a" * 40 and record["git_commit_at_end"] == "b" * 40


def test_provenance_keeps_earlier_sittings_and_names_the_bytes_a_run_read(tmp_path, fake_papermill):
    """An expert rolled out again (a fresh clone lacks its episodes) keeps the record of the sitting
    before it; a run reading it records the checksums of the expert's artefacts it was given."""
    experts, results = write_params(tmp_path, "experts"), tmp_path / "results"
    offline = write_params(tmp_path, "offline", variant=["CDVAE"])
    assert main(experts, offline, results=results) == 0
    expert_dir = results / "experts/door-s0"
    first = json.loads((expert_dir / rr.STATUS).read_text())
    record = json.loads((results / "offline/door-CDVAE-s0/provenance.json").read_text())
    assert record["read"] == {str(expert_dir): first["artefacts"]} and "earlier" not in record
    assert record["cpu_model"] == sweep_execute.cpu_model() != ""
    (expert_dir / "expert.npz").unlink()  # as in a fresh clone: git-ignored, rebuilt
    assert main(experts, results=results) == 0 and fake_papermill == ["door-s0", "door-CDVAE-s0", "door-s0"]
    (expert_dir / "expert.npz").unlink()
    assert main(experts, results=results) == 0
    record = json.loads((expert_dir / "provenance.json").read_text())
    assert [e["artefacts"]["expert.npz"] for e in record["earlier"]] == [
        first["artefacts"]["expert.npz"], hashlib.sha256(b"expert.npz of call 2").hexdigest()]
    assert all(e["status"] == "done" and "earlier" not in e for e in record["earlier"])
    assert json.loads((expert_dir / rr.STATUS).read_text())["artefacts"]["expert.npz"] == \
        hashlib.sha256(b"expert.npz of call 3").hexdigest()


def test_provenance_names_the_changed_files_of_a_dirty_tree(tmp_path, monkeypatch):
    """A run started from a tree with uncommitted code changes names those files and a checksum of
    their diff (two runs with the same checksum ran the same code); what runs write under
    results/ does not make a tree dirty."""
    repo = tmp_path / "repo"
    (repo / "laser_lib").mkdir(parents=True)
    (repo / "results").mkdir()
    (repo / "laser_lib/x.py").write_text("a = 1\n")
    (repo / "results/r.txt").write_text("run output\n")
    for args in (["init", "-q"], ["add", "."], ["-c", "user.name=t", "-c", "user.email=t@t", "commit", "-qm", "c"]):
        subprocess.run(["git", *args], cwd=repo, check=True)
    monkeypatch.setattr(sweep_execute, "REPO", repo)  # where provenance reads it
    run = sweep_plan.Run("door-s0", {"seed": 0}, repo / "results", repo / "nb.ipynb", config={})
    clean = sweep_execute.provenance(run, 1.0)
    (repo / "results/r.txt").write_text("another run's output\n")
    assert (clean["git_dirty"], clean["git_dirty_files"], clean["git_diff_sha256"]) == (False, [], None)
    assert sweep_execute.provenance(run, 1.0)["git_dirty"] is False
    diffs = []
    for body in ("a = 2\n", "a = 3\n"):
        (repo / "laser_lib/x.py").write_text(body)
        dirty = sweep_execute.provenance(run, 1.0)
        assert dirty["git_dirty"] is True and dirty["git_dirty_files"] == ["laser_lib/x.py"]
        diffs.append(dirty["git_diff_sha256"])
    assert len(set(diffs)) == 2 and sweep_execute.provenance(run, 1.0)["git_diff_sha256"] == diffs[1]


def test_a_revised_task_definition_makes_its_runs_conflict(tmp_path, fake_papermill, monkeypatch):
    """A run made on an earlier definition of its task (e.g. the first study's ``door``, revision 2,
    now ``door_literal``) is refused naming the revision; revision 1 is not hashed (records from
    before revisions stay valid)."""
    from laser_lib import envs

    experts, results = write_params(tmp_path, "experts"), tmp_path / "results"
    with monkeypatch.context() as patch:  # the run as the first study made it
        patch.setitem(envs.TASK_REVISIONS, "door", 2)
        assert main(experts, results=results) == 0
    request = json.loads((results / "experts/door-s0" / rr.REQUEST).read_text())
    assert request["task_revision"] == 2 and envs.task_revision("door") == 3
    literal = sweep_plan.Run("wipe_literal-s0", {}, tmp_path, REPO / "notebooks/00_experts.ipynb",
                        config={"task": "wipe_literal"})
    assert "task_revision" not in literal.request()
    with pytest.raises(sweep_plan.ChangedRunError, match=r"request changed: task_revision: 2 -> 3"):
        main(experts, results=results)
    assert fake_papermill == ["door-s0"]


def test_only_runs_the_selected_runs_as_the_same_runs_of_the_full_sweep(tmp_path, fake_papermill):
    both = write_params(tmp_path, "experts", text_edit=lambda t: t.replace("task:\n  - door", "task:\n  - door\n  - wipe"))
    results = tmp_path / "results"
    assert [r.run_id for r in sweep_plan.load_sweep(both, "smoke", results).runs] == ["door-s0", "wipe-s0"]
    assert main(both, results=results, extra=("--only", "task=wipe")) == 0 and fake_papermill == ["wipe-s0"]
    assert main(both, results=results) == 0 and fake_papermill == ["wipe-s0", "door-s0"]  # wipe-s0: done, skipped
    for bad, message in (("colour=red", "'colour' is not a parameter"), ("task=sofa", "no run of experts matches"),
                         ("task", "KEY=VALUE")):
        with pytest.raises(ValueError, match=message):
            main(both, results=results, extra=("--only", bad))
    assert fake_papermill == ["wipe-s0", "door-s0"]


def test_max_steps_left_runs_only_the_first_run_that_can_finish_in_that_many_env_steps(tmp_path, fake_papermill):
    """--max-steps-left N keeps the first run not done, not held by another process, with at most N
    env steps still to train: the budget (smoke: 200) less the newest checkpoint's step; a run without
    checkpoints trains from 0, a finished run has 0 left. One run a call, even when several fit each
    alone (the caller recomputes N from the time left before the next). It may keep no run (nothing
    fits: no error), and the run it keeps is the same run."""
    both = write_params(tmp_path, "experts", text_edit=lambda t: t.replace("task:\n  - door", "task:\n  - door\n  - wipe"))
    results = tmp_path / "results"
    runs = {run.run_id: run for run in sweep_plan.load_sweep(both, "smoke", results).runs}
    assert {i: sweep_plan.steps_to_train(r) for i, r in runs.items()} == {"door-s0": 200, "wipe-s0": 200}
    (runs["wipe-s0"].run_dir / "checkpoints/step_0000000150").mkdir(parents=True)
    (runs["wipe-s0"].run_dir / "checkpoints/step_0000000050").mkdir()
    assert sweep_plan.steps_to_train(runs["wipe-s0"]) == 50  # from the newest checkpoint
    assert main(both, results=results, extra=("--max-steps-left", "49")) == 0 and fake_papermill == []
    assert main(both, results=results, extra=("--max-steps-left", "50")) == 0 and fake_papermill == ["wipe-s0"]
    assert sweep_plan.steps_to_train(runs["wipe-s0"]) == 0  # finished
    assert main(both, results=results) == 0 and fake_papermill == ["wipe-s0", "door-s0"]  # wipe-s0: done, skipped


def test_max_steps_left_takes_one_run_a_call_and_passes_over_a_run_held_elsewhere(tmp_path, fake_papermill):
    """Two runs that each fit alone: a capped call runs the first only (the second would start after
    the first has used the time the cap was computed from); a run another process holds is passed
    over for the next that fits, and a finished run is not the one taken."""
    both = write_params(tmp_path, "experts", text_edit=lambda t: t.replace("task:\n  - door", "task:\n  - door\n  - wipe"))
    results = tmp_path / "results"
    runs = {run.run_id: run for run in sweep_plan.load_sweep(both, "smoke", results).runs}
    order = list(runs)  # the sweep's own order
    assert main(both, results=results, extra=("--max-steps-left", "1000")) == 0 and fake_papermill == order[:1]
    assert main(both, results=results, extra=("--max-steps-left", "1000")) == 0 and fake_papermill == order
    assert main(both, results=results, extra=("--max-steps-left", "1000")) == 0 and fake_papermill == order  # none left
    fresh = tmp_path / "fresh"
    runs = {run.run_id: run for run in sweep_plan.load_sweep(both, "smoke", fresh).runs}
    assert runlock.held_elsewhere(runs[order[0]].run_dir) is False  # never started: no lock file
    runs[order[0]].run_dir.mkdir(parents=True)
    child = subprocess.Popen([sys.executable, "-c", f"""
import fcntl, sys, time
f = open({str(runs[order[0]].run_dir / runlock.LOCK)!r}, 'a'); fcntl.flock(f, fcntl.LOCK_EX)
print('locked', flush=True); time.sleep(60)"""], stdout=subprocess.PIPE, text=True)
    try:
        assert child.stdout.readline().strip() == "locked"
        assert runlock.held_elsewhere(runs[order[0]].run_dir) is True
        before = len(fake_papermill)
        assert main(both, results=fresh, extra=("--max-steps-left", "1000")) == 0
        assert fake_papermill[before:] == order[1:2]  # the held run passed over
    finally:
        child.kill()
        child.wait()
    assert runlock.held_elsewhere(runs[order[0]].run_dir) is False  # the lock went with its process
    with pytest.raises(ValueError, match="must be >= 0"):
        main(both, results=results, extra=("--max-steps-left", "-1"))


def test_the_report_lists_the_profiles_runs_not_finished_from_the_records_alone(tmp_path, fake_papermill):
    from laser_lib.report import runs_not_done

    both = write_params(tmp_path, "experts", text_edit=lambda t: t.replace("task:\n  - door", "task:\n  - door\n  - wipe"))
    results = tmp_path / "results"
    assert main(both, results=results, extra=("--only", "task=door")) == 0
    lines = "\n".join(runs_not_done(results, "smoke"))
    # the repository's params files, smoke profile: experts asks for door-s0 (done) and wipe-s0
    # with their budgets' env steps (smoke: 200 a run)
    assert "| experts | 1 of 2 | 200 | wipe-s0 |" in lines
    assert "| offline | 4 of 4 | 800 | door-original-s0, door-CDVAE-s0, wipe-original-s0, wipe-CDVAE-s0 |" in lines
    assert "| qualitative | 1 of 1 | - | wipe-s0 |" in lines  # no training budget
    assert "not finished yet" not in "\n".join(runs_not_done(results))  # no profile: no plan
    assert "training rate" not in lines  # no finished run has a curve: no rate to project with
    # a finished run that trained 1,000 env steps in 10 s: the budgets left take (left / 100) s
    (results / "experts/door-s0/curve.csv").write_text("env_steps,return_mean,wall_s\n0,1.0,0.1\n1000,2.0,10.0\n")
    lines = "\n".join(runs_not_done(results, "smoke"))
    left = int(lines.split("add up to ")[1].split(" env steps")[0].replace(",", ""))
    assert "(100 env steps/s a run" in lines and f"~{left / 100 / 3600:.3g} h of training summed" in lines


def test_a_laser_run_on_another_expert_than_the_chosen_one_is_refused_before_any_run(tmp_path, fake_papermill):
    results = tmp_path / "results"
    experts, offline = write_params(tmp_path, "experts"), write_params(tmp_path, "offline", variant=["original", "CDVAE"])
    assert main(experts, results=results) == 0
    choice = "task,seed,fresh_return_mean,expert\ndoor,0,10.0,False\ndoor,1,12.0,True\nwipe,0,5.0,True\n"
    (results / "experts/choice.csv").write_text(choice)
    before = snapshot(results)
    with pytest.raises(ValueError, match=r"offline/door-CDVAE-s0: expert_seed 0, but .*choice.csv chose seed 1 for door"):
        main(offline, results=results)
    assert snapshot(results) == before and fake_papermill == ["door-s0"]  # nothing run, nothing touched
    chosen = write_params(tmp_path, "offline", "chosen", variant=["CDVAE"], expert_seed=1)
    sweep_checks.check_expert_choice([sweep_plan.load_sweep(chosen, "smoke", results)])  # the chosen seed passes
    no_expert = choice.replace("door,1,12.0,True", "door,1,12.0,False")
    no_row = "task,seed,fresh_return_mean,expert\nwipe,0,5.0,True\n"  # choice.csv is written a task at a time
    for text in (no_expert, no_row):
        (results / "experts/choice.csv").write_text(text)
        with pytest.raises(ValueError, match=r"offline/door-CDVAE-s0: .*choice.csv has no expert for door yet \(rerun"):
            sweep_checks.check_expert_choice([sweep_plan.load_sweep(offline, "smoke", results)])
    (results / "experts/choice.csv").unlink()  # no choice file (the quick profile's): not checked
    sweep_checks.check_expert_choice([sweep_plan.load_sweep(offline, "smoke", results)])


def test_a_laser_run_whose_task_still_waits_for_its_expert_choice_is_refused(tmp_path, fake_papermill):
    """Door's seeds 1 and 2 still training: its LASER runs wait (its original-space runs need no expert)."""
    results = tmp_path / "results"
    experts, offline = write_params(tmp_path, "experts"), write_params(tmp_path, "offline", variant=["original", "CDVAE"])
    assert main(experts, results=results) == 0
    (results / "experts/choice.csv").write_text(
        "task,seed,fresh_return_mean,expert,seeds_pending\ndoor,0,10.0,False,\"1, 2\"\nwipe,0,5.0,True,\n")
    with pytest.raises(ValueError, match=r"offline/door-CDVAE-s0: .*choice.csv has no expert for door yet "
                                         r"\(seeds 1, 2 not finished"):
        main(offline, results=results)
    assert fake_papermill == ["door-s0"]  # nothing run
    original = write_params(tmp_path, "offline", "original", variant=["original"])
    sweep_checks.check_expert_choice([sweep_plan.load_sweep(original, "smoke", results)])  # no expert data read: goes
    (results / "experts/choice.csv").write_text(
        "task,seed,fresh_return_mean,expert,seeds_pending\ndoor,0,10.0,True,\n")
    sweep_checks.check_expert_choice([sweep_plan.load_sweep(offline, "smoke", results)])  # chosen: goes


def test_the_studys_laser_runs_are_refused_until_they_use_issue_41s_choice(tmp_path, fake_papermill, monkeypatch):
    """The study's LASER-space runs (not the candidates) wait for laser_space/choice.json and must name
    its latent box and warm-up; original-space runs and other profiles are not held to it."""
    results = tmp_path / "results"
    offline = write_params(tmp_path, "offline", variant=["original", "CDVAE"])
    online = write_params(tmp_path, "online")
    sweeps = lambda *files: [sweep_plan.load_sweep(f, "smoke", results) for f in files]
    sweep_checks.check_space_choice(sweeps(offline, online), results)  # smoke is not the study: not checked
    monkeypatch.setattr(sweep_checks, "SPACE_CHOICE_PROFILES", ("smoke",))
    choice = results / "laser_space/choice.json"
    for text in (None, '{"pending": true}'):
        if text:
            choice.parent.mkdir(parents=True, exist_ok=True)
            choice.write_text(text)
        with pytest.raises(ValueError, match=r"offline/door-CDVAE-s0: .*choice.json has no choice yet") as err:
            sweep_checks.check_space_choice(sweeps(offline), results)
        assert "door-original-s0" not in str(err.value)  # the original space has no such knob
    choice.write_text('{"latent_box_sds": 1.5, "sac_warmup": "prior"}')
    with pytest.raises(ValueError, match=r"offline/door-CDVAE-s0: latent_box_sds 0.0 \(chosen: 1.5\), "
                                         r"sac_warmup 'uniform' \(chosen: 'prior'\)"):
        main(write_params(tmp_path, "experts"), offline, results=results)
    assert fake_papermill == []  # refused before any run, the experts' included
    with pytest.raises(ValueError, match=r"online/door-online-s0: latent_box_sds 0.0 \(chosen: 1.5\)$"):
        sweep_checks.check_space_choice(sweeps(online), results)  # the online LASER: its box only
    chosen = write_params(tmp_path, "offline", "chosen", variant=["CDVAE"], latent_box_sds=1.5, sac_warmup="prior")
    sweep_checks.check_space_choice(sweeps(chosen, write_params(tmp_path, "online", "chosen_online", latent_box_sds=1.5)),
                                    results)
    candidates = write_params(tmp_path, "laser_space")  # the candidates are the choice's own runs
    sweep_checks.check_space_choice(sweeps(candidates), results)


def test_the_study_profiles_name_the_committed_choice_of_the_laser_space():
    """Once issue 41's choice is made (results/laser_space/choice.json), every LASER-space run of the
    study profile outside the candidates names it: one choice for every LASER variant and task."""
    choice = rr.read_json(REPO / "results/laser_space/choice.json")
    if not choice or choice.get("pending"):
        pytest.skip("issue 41's choice is not made yet")
    experiments = ("offline", "transfer", "beta_kl", "online")
    sweep_checks.check_space_choice([sweep_plan.load_sweep(REPO / f"params/{e}.yaml", "study", "results")
                                     for e in experiments], "results")


def test_exp4_on_another_expert_than_the_chosen_one_or_before_the_choice_is_refused(tmp_path):
    results = tmp_path / "results"
    (results / "experts").mkdir(parents=True)
    qualitative = sweep_plan.load_sweep(REPO / "params/qualitative.yaml", "smoke", results)  # expert_dir: wipe-s0
    (results / "experts/choice.csv").write_text("task,seed,fresh_return_mean,expert\nwipe,0,5.0,False\n"
                                                "wipe,1,6.0,True\n")
    with pytest.raises(ValueError, match=r"qualitative/wipe-s0: expert_dir .*wipe-s0, but .*chose seed 1 for wipe"):
        sweep_checks.check_expert_choice([qualitative])
    (results / "experts/choice.csv").write_text("task,seed,fresh_return_mean,expert,seeds_pending\n"
                                                "wipe,0,5.0,False,\"1, 2\"\n")
    with pytest.raises(ValueError, match=r"qualitative/wipe-s0: .*no expert for wipe yet"):
        sweep_checks.check_expert_choice([qualitative])
    (results / "experts/choice.csv").write_text("task,seed,fresh_return_mean,expert\nwipe,0,5.0,True\n")
    sweep_checks.check_expert_choice([qualitative])  # the chosen seed passes


def test_a_run_another_process_is_executing_is_left_alone_until_that_process_ends(tmp_path, fake_papermill,
                                                                                   capsys):
    """Two sweeps over one run (the campaign's lanes overlap): the second leaves the first's run
    folder untouched and says so; once the first is killed (SIGKILL: no clean-up), the run is free."""
    experts, results = write_params(tmp_path, "experts"), tmp_path / "results"
    run_dir = results / "experts/door-s0"
    run_dir.mkdir(parents=True)
    holder = subprocess.Popen(  # another sweep in the middle of the run: lock held, running.json written
        [sys.executable, "-c", "import fcntl, json, os, sys, time; d = sys.argv[1]; "
         "lock = open(d + '/run.lock', 'a'); fcntl.flock(lock, fcntl.LOCK_EX); "
         "json.dump({'pid': os.getpid()}, open(d + '/running.json', 'w')); print('held', flush=True); time.sleep(120)",
         str(run_dir)], stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline() == "held\n"
        before = snapshot(results)
        assert main(experts, results=results) == 0  # held elsewhere is not a failure: `sweep && analysis` goes on
        assert fake_papermill == [] and snapshot(results) == before
        captured = capsys.readouterr()
        assert f"HELD door-s0: HeldRun: another process (pid {holder.pid}) is executing it" in captured.err
        assert f"door-s0: held by another process (pid {holder.pid}), which is executing it" in captured.err
        assert "started, not finished" not in captured.err  # it is the holder's run in progress
        assert "0 runs done, 0 failed, 1 held by another process" in captured.out
    finally:
        holder.kill()
        holder.wait()
    assert main(experts, results=results) == 0 and fake_papermill == ["door-s0"]


def test_a_recorded_pid_that_another_process_took_over_reads_as_not_alive():
    import time

    now = time.strftime("%Y-%m-%dT%H:%M:%S")
    assert runlock.pid_alive(os.getpid(), now)  # this process began before now: it is the run's
    assert not runlock.pid_alive(os.getpid(), "2000-01-01T00:00:00")  # began after the run started: not it
    assert runlock.pid_alive(os.getpid())  # no start time recorded: the pid alone


def test_the_campaign_lanes_cover_every_run_of_the_study_profile():
    """tools/campaign.sh splits `make reproduce PROFILE=study` by --only: its lanes' sweeps name every
    study run of every params file (the Makefile's experiments and issue 41's selection). The claims'
    LASER runs are among them: the sweep itself refuses them until issue 41's choice is in their
    params files (test_the_studys_laser_runs_are_refused_until_they_use_issue_41s_choice). Both lanes
    run the same sweeps (run.lock shares their runs out)."""
    import re

    script = (REPO / "tools/campaign.sh").read_text()
    calls = re.findall(r"^\s*sweep (params/\S+\.yaml)((?: --only \S+)*)\s*(?:#.*)?$", script, flags=re.M)
    assert calls, "no sweep lines found in tools/campaign.sh"
    assert len(calls) == len(re.findall(r"^\s*sweep ", script, flags=re.M)), "a sweep line the test cannot read"
    lanes: dict[str, set[str]] = {}
    for params, only in calls:
        sw = sweep_plan.only(sweep_plan.load_sweep(REPO / params, "study", "results"), only.split()[1::2])
        lanes.setdefault(sw.experiment, set()).update(run.run_id for run in sw.runs)
    makefile = (REPO / "Makefile").read_text()
    experiments = re.search(r"^EXPERIMENTS := (.+)$", makefile, flags=re.M).group(1).split()
    for experiment in [*experiments, "laser_fits", "laser_space"]:
        runs = {run.run_id for run in sweep_plan.load_sweep(REPO / f"params/{experiment}.yaml", "study", "results").runs}
        assert lanes.get(experiment, set()) == runs, experiment


def test_a_campaign_lane_passes_over_the_rest_again_while_a_pass_finishes_a_run(tmp_path):
    """A lane ends with `settle`: a pass over the rest that finished a run is followed by another
    (a sweep it skipped may read that run); after an idle pass the lane waits and passes again while
    the other lane is executing a run, and ends otherwise (two idle lanes must not wait on each other
    for ever). The sweeps are faked: a stand-in python logs each call, and finishes a run at the
    first sweep of issue 41's selection (laser_space) only."""
    fake = campaign_copy(tmp_path, '''#!/bin/bash
echo "$*" >> calls.log
if [[ "$*" == *"laser_space.yaml --profile study --results results --only task=door" ]] \\
   && [ ! -e results/laser_space/door-CDVAE-0.0-uniform-s0 ]; then
  mkdir -p results/laser_space/door-CDVAE-0.0-uniform-s0 &&
    echo '{"status": "done"}' > results/laser_space/door-CDVAE-0.0-uniform-s0/status.json
fi
''')
    subprocess.run(["bash", str(tmp_path / "tools/campaign.sh"), "lane_b"], cwd=tmp_path, check=True,
                   capture_output=True, timeout=60)
    calls = (tmp_path / "calls.log").read_text().splitlines()
    last = "params/transfer.yaml --profile study --results results --only task=wipe_circles --only variant=original"
    assert sum(last in c for c in calls) == 2, calls  # the pass that finished a run, then an idle one
    assert calls[0].startswith("-m laser_lib.sweep params/experts.yaml --profile study --results results --only task=wipe")

    # the other lane alive and executing a run (`sweep status` shows one running, once): after an
    # idle pass the lane waits (SETTLE_WAIT_S) and passes again; then, nothing running, it ends
    (tmp_path / "calls.log").unlink()
    (tmp_path / "results/laser_space/door-CDVAE-0.0-uniform-s0").rename(tmp_path / "results/laser_space/before")
    fake.write_text(fake.read_text() + '''
if [[ "$1 $2 $3" == "-m laser_lib.sweep status" ]] && [ ! -e shown ]; then
  touch shown && echo "   offline wipe-CDVAE-s1 running 25000 700000"
fi
''')
    # its command line names lane a ("; true": a lone command would be exec'd, losing the names)
    other = subprocess.Popen(["bash", "-c", "sleep 60; true", "lane_a.sh", "lane_a"])
    try:
        (tmp_path / "campaign-logs").mkdir()
        (tmp_path / "campaign-logs/lane_a.pid").write_text(str(other.pid))
        subprocess.run(["bash", str(tmp_path / "tools/campaign.sh"), "lane_b"], cwd=tmp_path, check=True,
                       capture_output=True, timeout=60, env={**os.environ, "SETTLE_WAIT_S": "0"})
    finally:
        other.kill()
    calls = (tmp_path / "calls.log").read_text().splitlines()
    assert sum(last in c for c in calls) == 3, calls  # run finished; idle, wait; idle, nothing running
    assert sum(c.startswith("-m laser_lib.sweep status") for c in calls) == 2


def test_recent_rate_is_the_median_last_interval_of_the_curves_written_lately(tmp_path, capsys):
    """`sweep status --rate`: env steps over wall_s between each recent curve's last two rows, the
    median over curves; an old curve, a one-row curve and one without wall_s do not count."""
    import time

    import pandas as pd

    from laser_lib.sweep_status import recent_rate

    def curve(name: str, steps: list[int], wall: list[float] | None, age_s: float = 0.0):
        path = tmp_path / "results" / name / "curve.csv"
        path.parent.mkdir(parents=True)
        pd.DataFrame({"env_steps": steps, **({"wall_s": wall} if wall else {})}).to_csv(path, index=False)
        os.utime(path, (time.time() - age_s, time.time() - age_s))

    assert recent_rate(tmp_path / "results") is None
    curve("experts/a", [0, 25_000, 50_000], [0.0, 100.0, 200.0])  # 250 a second at its end
    curve("experts/b", [0, 10_000], [0.0, 100.0])  # 100
    curve("experts/c", [0, 25_000, 50_000], [0.0, 50.0, 100.0])  # 500
    curve("experts/old", [0, 10_000], [0.0, 1.0], age_s=3600)  # written an hour ago
    curve("experts/one", [0], [0.0])
    curve("experts/nowall", [0, 10_000], None)
    assert recent_rate(tmp_path / "results") == pytest.approx(250.0)
    assert recent_rate(tmp_path / "results", within_s=7200) == pytest.approx((250 + 500) / 2)  # 4 curves
    capsys.readouterr()
    assert sweep.main(["status", str(tmp_path / "results"), "--rate"]) == 0
    assert capsys.readouterr().out.strip() == "250"


def test_with_a_session_end_a_lane_first_passes_over_the_rest_with_the_runs_that_finish_before_it(tmp_path):
    """`start UNTIL` keeps the session's end in campaign-logs/until. While it lies ahead, each pass of
    `settle` runs the rest's sweeps with --max-steps-left first (the env steps that fit in the time
    left less FIT_S, at RATE), then, when that pass finished no run, without it; an end that has
    passed is ignored. The sweeps are faked: a stand-in python logs each call."""
    import re
    import time

    fake = campaign_copy(tmp_path, '#!/bin/bash\necho "$*" >> calls.log\n')
    (tmp_path / "campaign-logs").mkdir()

    def rest_calls(until: float) -> list[str]:
        (tmp_path / "campaign-logs/until").write_text(f"{int(until)}\n")
        (tmp_path / "calls.log").unlink(missing_ok=True)
        subprocess.run(["bash", str(tmp_path / "tools/campaign.sh"), "lane_b"], cwd=tmp_path, check=True,
                       capture_output=True, timeout=60)
        # the sweeps (the fake logs every python call: the expert choice's and the rate's too)
        return [c for c in (tmp_path / "calls.log").read_text().splitlines()
                if c.startswith("-m laser_lib.sweep") and not c.startswith("-m laser_lib.sweep status")]

    script = (tmp_path / "tools/campaign.sh").read_text()
    rate, fit_s = (int(re.search(rf"^{k}=(\d+)", script, flags=re.M).group(1)) for k in ("RATE_B", "FIT_S"))  # lane b's
    calls = rest_calls(time.time() + 3600)
    n_rest = sum(c.startswith("-m laser_lib.sweep") for c in calls) // 2
    capped = calls[:n_rest]
    assert all("--max-steps-left" in c for c in capped), capped
    assert not any("--max-steps-left" in c for c in calls[n_rest:]), calls  # then the same pass without it
    left = int(capped[0].split("--max-steps-left ")[1])
    assert (3600 - fit_s - 60) * rate <= left <= (3600 - fit_s) * rate
    assert [c.split(" --max-steps-left")[0] for c in capped] == calls[n_rest:]  # same sweeps, same order
    assert not any("--max-steps-left" in c for c in rest_calls(time.time() - 60))  # an end that has passed

    # a rate measured now (`sweep status --rate` prints one) replaces the lane's RATE
    fake.write_text('#!/bin/bash\necho "$*" >> calls.log\n[[ "$*" == *"status results --rate"* ]] && echo 7\n')
    left = int(rest_calls(time.time() + 3600)[0].split("--max-steps-left ")[1])
    assert (3600 - fit_s - 60) * 7 <= left <= (3600 - fit_s) * 7
    fake.write_text('#!/bin/bash\necho "$*" >> calls.log\n')

    # the end passes during a FITTING pass (here: at its first sweep): the pass's later sweeps are
    # capped at 0, and the next pass, uncapped, starts again from the rest's first sweep
    fake.write_text('#!/bin/bash\necho "$*" >> calls.log\n[ -e moved ] || { touch moved; echo 1 > campaign-logs/until; }\n')
    calls = rest_calls(time.time() + 3600)
    assert int(calls[0].split("--max-steps-left ")[1]) > 0, calls[0]
    assert all(c.endswith("--max-steps-left 0") for c in calls[1:n_rest]), calls[1:n_rest]
    assert calls[n_rest:] == [c.split(" --max-steps-left")[0] for c in capped]  # then from the top, uncapped


def test_a_fitting_pass_repeats_a_sweep_while_it_finishes_runs_before_the_next(tmp_path):
    """A FITTING sweep call runs one run (--max-steps-left), so the lane calls the same params file
    again while a call finishes a run: all its fitting runs go before the next file's (issue 41's
    candidates before a 1.5M-step transfer run). Faked: each capped laser_space call on wipe
    finishes one of 3 candidates."""
    import time

    campaign_copy(tmp_path, '''#!/bin/bash
echo "$*" >> calls.log
if [[ "$*" == *"laser_space.yaml --profile study --results results --only task=wipe --max-steps-left"* ]]; then
  for k in 1 2 3; do
    d=results/laser_space/wipe-$k
    [ -e $d ] || { mkdir -p $d && echo '{"status": "done"}' > $d/status.json; break; }
  done
fi
''')
    (tmp_path / "campaign-logs").mkdir()
    (tmp_path / "campaign-logs/until").write_text(f"{int(time.time() + 3600)}\n")
    subprocess.run(["bash", str(tmp_path / "tools/campaign.sh"), "lane_b"], cwd=tmp_path, check=True,
                   capture_output=True, timeout=60)
    calls = [c.split(" --profile")[0].removeprefix("-m laser_lib.sweep ") + " " + c.split("--results results ")[1]
             for c in (tmp_path / "calls.log").read_text().splitlines()
             if c.startswith("-m laser_lib.sweep params/") and "--results results " in c]
    first_pass = calls[:calls.index(next(c for c in calls if "--max-steps-left" not in c))]
    wipe = [i for i, c in enumerate(first_pass) if c.startswith("params/laser_space.yaml --only task=wipe")]
    # 3 finished and 1 idle call in a row, then the next file; the pass finished runs, so `settle`
    # passes again (FITTING first): one idle call there
    assert len(wipe) == 5 and wipe[:4] == list(range(wipe[0], wipe[0] + 4)), first_pass
    script = (tmp_path / "tools/campaign.sh").read_text()
    after = script.split("sweep params/laser_space.yaml --only task=wipe\n")[1].split("\n  sweep ")[1].split("\n")[0]
    assert first_pass[wipe[3] + 1].startswith(after.split("  #")[0].strip()), (after, first_pass)  # the next line of `rest`


def test_campaign_finished_lists_done_runs_not_committed_and_flags_a_large_file_without_a_reason(tmp_path):
    """`tools/campaign.sh finished`: the done run folders git does not track yet, and under each a
    file above 2 MB that docs/large_files.md gives no reason for (the test above fails on it)."""
    campaign_copy(tmp_path)
    (tmp_path / "docs").mkdir()
    (tmp_path / "docs/large_files.md").write_text("| `results/experts/door-s0/model_final.zip` | reason |\n")
    for name in ("door-s0", "wipe-s0", "wipe-s1"):
        run = tmp_path / "results/experts" / name
        run.mkdir(parents=True)
        (run / "status.json").write_text('{"status": "done"}' if name != "wipe-s1" else '{"status": "failed"}')
        (run / "curve.csv").write_text("env_steps\n0\n")
        (run / "model_final.zip").write_bytes(b"0" * 2_000_001)
    subprocess.run(["git", "init", "-q"], cwd=tmp_path, check=True)
    out = subprocess.run(["bash", str(tmp_path / "tools/campaign.sh"), "finished"], capture_output=True, text=True,
                         check=True, cwd=tmp_path).stdout.splitlines()
    assert out == ["results/experts/door-s0", "results/experts/wipe-s0",
                   "  results/experts/wipe-s0/model_final.zip: above 2 MB, not in docs/large_files.md: add its reason "
                   "there before committing it"]


def test_campaign_commit_commits_each_finished_run_then_the_report_built_from_committed_files(tmp_path):
    """`tools/campaign.sh commit` (the watcher runs it every 5 min): each done run folder with
    uncommitted files gets a commit of its own, named with its curve; a run with a file above 2 MB
    that docs/large_files.md does not explain is left out; then the report is rebuilt (`make
    figures`, faked: it counts the run folders it sees, so a count of 1 shows it read committed
    files only) and committed. A report that fails to build stays pending and is built at the
    next call; a call with nothing new commits nothing."""
    git = ["git", "-c", "user.name=t", "-c", "user.email=t@t", "-C", str(tmp_path)]
    # tools/readme_results.py: the README's tables rewritten
    campaign_copy(tmp_path, '#!/bin/bash\n[ "$1" = tools/readme_results.py ] && echo "tables" >> README.md\ntrue\n')
    counting_figures = "figures:\n\tls results/offline | wc -l > results/REPORT.md\n"
    (tmp_path / "Makefile").write_text(counting_figures)
    (tmp_path / "docs").mkdir()
    (tmp_path / "docs/large_files.md").write_text("reasons\n")
    (tmp_path / "README.md").write_text("readme\n")
    (tmp_path / ".gitignore").write_text(".venv/\ncampaign-logs/\n")
    runs = {"a-s0": "done", "b-s0": "done", "c-s0": None}
    for name, status in runs.items():
        run = tmp_path / "results/offline" / name
        run.mkdir(parents=True)
        (run / "curve.csv").write_text("run_id,env_steps,return_mean\nx,0,137.65\nx,100000,205.99\n")
        if status:
            (run / "status.json").write_text('{"status": "done"}')
    (tmp_path / "results/offline/b-s0/policy.zip").write_bytes(b"0" * 2_000_001)
    subprocess.run([*git, "init", "-q"], check=True)
    subprocess.run([*git, "add", "Makefile", "docs", "README.md", ".gitignore"], check=True)
    subprocess.run([*git, "commit", "-qm", "start"], check=True)
    env = {**os.environ, "GIT_AUTHOR_NAME": "t", "GIT_AUTHOR_EMAIL": "t@t", "GIT_COMMITTER_NAME": "t",
           "GIT_COMMITTER_EMAIL": "t@t"}

    def commit() -> str:
        return subprocess.run(["bash", str(tmp_path / "tools/campaign.sh"), "commit"], cwd=tmp_path, env=env,
                              capture_output=True, text=True).stdout

    def log() -> list[str]:
        return subprocess.run([*git, "log", "--format=%s"], capture_output=True, text=True).stdout.splitlines()

    out = commit()
    assert "results/offline/b-s0: not committed" in out
    assert log() == ["report: rebuilt with offline/a-s0",
                     "results: offline/a-s0 (100k env steps; return 137.7 at 0, 206 at the end)", "start"]
    assert subprocess.run([*git, "show", "HEAD:results/REPORT.md"], capture_output=True, text=True).stdout.strip() == "1"
    assert subprocess.run([*git, "status", "--porcelain", "README.md"], capture_output=True, text=True).stdout == ""
    commit()
    assert len(log()) == 3  # nothing new

    (tmp_path / "Makefile").write_text("figures:\n\tfalse\n")
    subprocess.run([*git, "commit", "-qam", "a failing report"], check=True)
    (tmp_path / "results/offline/c-s0/status.json").write_text('{"status": "done"}')
    assert "pending" in commit()
    assert log()[0].startswith("results: offline/c-s0")
    (tmp_path / "Makefile").write_text(counting_figures)
    subprocess.run([*git, "commit", "-qam", "the report mended"], check=True)
    commit()
    assert log()[0] == "report: rebuilt with offline/c-s0"
    assert not (tmp_path / "campaign-logs/report_pending").exists()

    # the watcher's rebuilds wait REPORT_EVERY_S after the last one (figures committed anew each time)
    (tmp_path / "results/offline/b-s0/policy.zip").unlink()
    watched = subprocess.run(["bash", str(tmp_path / "tools/campaign.sh"), "commit"], cwd=tmp_path, capture_output=True,
                             text=True, env={**env, "REPORT_EVERY_S": "3600"}).stdout
    assert log()[0].startswith("results: offline/b-s0") and "the last rebuild is under 3600 s old" in watched
    assert (tmp_path / "campaign-logs/report_pending").read_text().split() == ["offline/b-s0"]
    commit()  # by hand: now
    assert log()[0] == "report: rebuilt with offline/b-s0"


def test_campaign_prune_deletes_only_the_checkpoints_of_done_committed_runs(tmp_path):
    """`tools/campaign.sh prune` (run by `start`): a done run whose files are committed loses its
    checkpoints; a done run not committed yet, and a run still training, keep theirs."""
    campaign_copy(tmp_path)
    runs = {"done-committed": '{"status": "done"}', "done-uncommitted": '{"status": "done"}', "training": None}
    for name, status in runs.items():
        run = tmp_path / "results/offline" / name
        (run / "checkpoints/step_0000000100").mkdir(parents=True)
        (run / "checkpoints/step_0000000100/model.zip").write_text("weights")
        (run / "curve.csv").write_text("env_steps\n0\n")
        if status:
            (run / "status.json").write_text(status)
    git = ["git", "-c", "user.name=t", "-c", "user.email=t@t", "-C", str(tmp_path)]
    subprocess.run([*git, "init", "-q"], check=True)
    subprocess.run([*git, "add", "results/offline/done-committed/curve.csv", "results/offline/done-committed/status.json"],
                   check=True)
    subprocess.run([*git, "commit", "-qm", "run"], check=True)
    out = subprocess.run(["bash", str(tmp_path / "tools/campaign.sh"), "prune"], capture_output=True, text=True,
                         check=True).stdout
    assert "pruned results/offline/done-committed/checkpoints" in out
    assert [name for name in runs if (tmp_path / "results/offline" / name / "checkpoints").is_dir()] == \
        ["done-uncommitted", "training"]


def test_a_field_at_its_legacy_value_stays_out_of_the_identity_so_recorded_runs_keep_theirs():
    """laser_refit_rows came after the first study's online runs (issue 38): at "newest", the rule
    those runs used, it stays out of the config a run's identity hashes, so each of their recorded
    configs, asked again with it, is the config and identity they recorded; the new default enters the
    identity. (The first study's runs are under results/literal/, not planned again: the study profile
    is the second study's now.)"""
    import json

    legacy = configs.OnlineConfig(task="wipe", laser_refit_rows="newest", laser_action_std_floor=0.0).request_config()
    new = configs.OnlineConfig(task="wipe").request_config()
    assert "laser_refit_rows" not in legacy and new.pop("laser_refit_rows") == "buffer"
    assert "laser_action_std_floor" not in legacy and new.pop("laser_action_std_floor") == 0.1
    assert legacy == new  # nothing else differs
    recorded = [json.loads(p.read_text()) for p in sorted((REPO / "results/literal/online").glob("*/request.json"))]
    assert recorded, "no committed run of the first study's online experiment found"
    for request in recorded:
        config = configs.OnlineConfig(**request["config"], laser_refit_rows="newest",
                                      laser_action_std_floor=0.0).request_config()
        assert config == request["config"], request["config"]["run_dir"]
        asked = {**{k: v for k, v in request.items() if k != "identity"}, "config": config}
        assert rr.identity(asked) == request["identity"], request["config"]["run_dir"]


def test_the_validation_profile_plans_the_committed_validation_runs_as_they_were_recorded():
    """Issue 38's validation runs began before laser_action_std_floor existed: the validation profile
    sets it to 0.0, so each committed run is planned with the config and identity it recorded (a
    mismatch would stop every sweep of the profile: sweep_plan.ChangedRunError)."""
    import json

    sweep = sweep_plan.load_sweep(REPO / "params/online.yaml", "validation", "results/validation")  # as the Makefile
    planned = {run.run_id: run for run in sweep.runs}
    recorded = [json.loads(p.read_text()) for p in sorted((REPO / "results/validation/online").glob("*/request.json"))]
    assert len(recorded) >= 5, "the committed validation runs are missing"
    for request in recorded:
        run = planned[Path(request["config"]["run_dir"]).name]
        assert run.config == request["config"], run.run_id
        assert rr.identity(run.request()) == request["identity"], run.run_id


@pytest.mark.parametrize("signame", ["SIGINT", "SIGTERM"])
def test_a_stop_signal_records_the_run_as_interrupted_starts_no_other_and_exits_non_zero(tmp_path, monkeypatch,
                                                                                        capsys, signame):
    """The signal arrives while a notebook executes (here papermill's stand-in signals its own
    process, as Ctrl-C does): that run is recorded as interrupted, no further run starts, the exit
    status is 128 + the signal; the same command then resumes it. The handler is the caller's again after."""
    import signal
    import time

    import papermill

    calls = []

    def execute_notebook(input_path, output_path, parameters, **_):
        calls.append(Path(parameters["run_dir"]).name)
        if len(calls) == 1:
            os.kill(os.getpid(), getattr(signal, signame))
            time.sleep(30)  # the handler raises here; never reached to the end
        cfg = configs.NOTEBOOK_CONFIGS[Path(input_path).name].from_params(parameters)
        for name in cfg.artefacts():
            (sweep_plan.repo_path(cfg.run_dir) / name).write_text(name)

    monkeypatch.setattr(papermill, "execute_notebook", execute_notebook)
    experts, results = write_params(tmp_path, "experts", seeds=[0, 1]), tmp_path / "results"
    before = signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM)
    assert main(experts, results=results) == 128 + getattr(signal, signame)
    assert (signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM)) == before
    assert calls == ["door-s0"] and not (results / "experts/door-s1").exists()
    status = sweep_plan.run_status(results / "experts/door-s0")
    assert status["status"] == "interrupted" and signame in status["error"]
    assert not (results / "experts/door-s0" / runlock.RUNNING).exists()
    assert sweep_status.describe_runs(results)["state"].tolist() == ["interrupted"]
    err = capsys.readouterr().err
    assert f"stopped by {signame}: 1 run(s) recorded as interrupted" in err and "1 not started" in err
    assert main(experts, results=results) == 0 and calls == ["door-s0", "door-s0", "door-s1"]


@pytest.mark.slow
def test_ctrl_c_stops_a_smoke_sweep_and_its_kernel_within_seconds(tmp_path):
    """A real smoke sweep (two expert runs, papermill and a kernel): SIGINT once, while the first run
    trains, stops it: exit 130, the run recorded as interrupted, no process of its kernel left, the
    second run never started."""
    import signal
    import time

    experts = write_params(tmp_path, "experts", seeds=[0, 1], total_steps=100_000, eval_every=50,
                           checkpoint_every=50)
    results, tag = tmp_path / "results", f"test-{os.getpid()}-{time.time()}"
    proc = subprocess.Popen([sys.executable, "-m", "laser_lib.sweep", str(experts), "--profile", "smoke",
                             "--results", str(results)], cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            text=True, env={**os.environ, "LASER_TEST_TAG": tag})
    run_dir = results / "experts/door-s0"
    try:
        deadline = time.monotonic() + 300
        while not (run_dir / "checkpoints").is_dir():  # training has begun in the kernel
            assert proc.poll() is None and time.monotonic() < deadline, proc.stdout.read()[-3000:]
            time.sleep(0.5)
        proc.send_signal(signal.SIGINT)
        out, _ = proc.communicate(timeout=120)  # a hang guard, not a timing assertion
    finally:
        proc.kill()
    assert proc.returncode == 130, out[-3000:]
    assert sweep_plan.run_status(run_dir)["status"] == "interrupted"
    assert not (results / "experts/door-s1").exists()
    left = [p.name for p in Path("/proc").glob("[0-9]*") if _environ_has(p, f"LASER_TEST_TAG={tag}")]
    assert left == [], f"processes of the stopped sweep still running: {left}"


def _environ_has(proc: Path, entry: str) -> bool:
    try:
        return entry.encode() in (proc / "environ").read_bytes().split(b"\0")
    except OSError:
        return False


def test_the_advice_for_missing_expert_data_is_a_command_that_makes_only_that_expert(tmp_path, fake_papermill):
    """A LASER run whose expert's episodes are missing names the sweep that makes them: the profile the
    expert folder was made with (another would be refused as a changed run), and only that run; the
    command works as written."""
    from laser_lib.configs import OfflineConfig
    from laser_lib.experiments import fit_offline_laser

    results = tmp_path / "results"
    assert main(REPO / "params/experts.yaml", results=results) == 0  # smoke: door-s0, wipe-s0
    (results / "experts/door-s0/expert.npz").unlink()  # as in a fresh clone: git-ignored
    cfg = OfflineConfig(task="door", variant="CDVAE", experts_root=str(results / "experts"), expert_seed=0,
                        run_dir=str(tmp_path / "manual"))
    with pytest.raises(FileNotFoundError, match="expert data .*door-s0/expert.npz not found; make it with `") as err:
        fit_offline_laser(cfg)
    command = str(err.value).split("`")[1]
    assert command == (f"python -m laser_lib.sweep params/experts.yaml --profile smoke --results {results} "
                       "--only task=door --only seed=0")
    assert sweep.main(command.split()[3:]) == 0 and fake_papermill == ["door-s0", "wipe-s0", "door-s0"]


def test_the_advice_names_the_study_profile_for_the_committed_experts():
    """On a fresh clone of the study, the committed expert folders were made with the study profile: the
    advised command selects that one run, which no check refuses (not a changed run)."""
    run_dir = REPO / "results/experts/door-s0"
    if not (run_dir / rr.REQUEST).is_file():
        pytest.skip("no committed study experts")
    command = sweep_plan.rebuild_command("results/experts/door-s0", "params/experts.yaml")
    assert command == ("python -m laser_lib.sweep params/experts.yaml --profile study --results results "
                       "--only task=door --only seed=0")
    selected = sweep_plan.only(sweep_plan.load_sweep(REPO / "params/experts.yaml", "study", "results"), ["task=door", "seed=0"])
    assert [r.run_id for r in selected.runs] == ["door-s0"]
    # the profile is the right one (another would be refused on its parameters); an expert made on an
    # earlier revision of the task is refused for that alone (the first study's door was revision 2,
    # issue 36: now door_literal; those experts are under results/literal/, not planned again)
    recorded = rr.read_json(run_dir / rr.REQUEST).get("task_revision")
    if recorded != selected.runs[0].request().get("task_revision"):
        with pytest.raises(sweep_plan.ChangedRunError, match=rf"request changed: task_revision: {recorded} -> "):
            sweep_checks.check_requests([selected])
    else:
        sweep_checks.check_requests([selected])


def test_a_stop_signal_reaches_the_runs_of_a_process_pool(tmp_path, monkeypatch):
    """--jobs 2: SIGINT to the sweep is passed on to its workers; both runs executing are recorded as
    interrupted and the third never finishes."""
    import signal
    import time

    import papermill

    def execute_notebook(input_path, output_path, parameters, **_):
        if parameters["seed"] == 0:
            time.sleep(2)  # both workers have begun
            os.kill(os.getppid(), signal.SIGINT)  # the sweep's process, as a Ctrl-C would
        time.sleep(60)  # stopped by the sweep's SIGTERM to this worker

    monkeypatch.setattr(papermill, "execute_notebook", execute_notebook)
    experts, results = write_params(tmp_path, "experts", seeds=[0, 1, 2]), tmp_path / "results"
    assert main(experts, results=results, extra=("--jobs", "2")) == 130
    states = {run_id: (sweep_plan.run_status(results / "experts" / run_id) or {}).get("status")
              for run_id in ("door-s0", "door-s1", "door-s2")}
    assert states["door-s0"] == states["door-s1"] == "interrupted" and states["door-s2"] in (None, "interrupted")


def test_strip_media_drops_embedded_images_and_keeps_the_rest(tmp_path):
    """An executed copy keeps its text, tables and errors; its images become a note (issue 42)."""
    import nbformat

    from laser_lib.sweep_execute import MEDIA_NOTE, strip_media

    nb = nbformat.v4.new_notebook()
    cell = nbformat.v4.new_code_cell("plot()")
    cell.outputs = [nbformat.v4.new_output("display_data", data={"image/png": "iVBORw0KGgo=" * 1000,
                                                                 "text/plain": "<Figure>"}),
                    nbformat.v4.new_output("execute_result", data={"text/html": "<table/>", "text/plain": "df"},
                                           execution_count=1),
                    nbformat.v4.new_output("stream", name="stdout", text="return 12.5\n")]
    nb.cells = [nbformat.v4.new_markdown_cell("# run"), cell]
    path = tmp_path / "run.ipynb"
    nbformat.write(nb, path)
    before = path.stat().st_size
    assert strip_media(path) == 1 and path.stat().st_size < before / 2
    out = nbformat.read(path, as_version=4).cells[1].outputs
    assert out[0]["data"] == {"text/plain": MEDIA_NOTE}
    assert out[1]["data"] == {"text/html": "<table/>", "text/plain": "df"} and out[2]["text"] == "return 12.5\n"
    assert strip_media(path) == 0  # nothing left to drop: the file is not rewritten
