"""Issue 41's selection rule (laser_lib.laser_space) on small synthetic curves: the area, the score,
the choice, its ties, and no choice while a candidate is missing a seed."""

import json

import numpy as np
import pandas as pd
import pytest

from laser_lib import laser_space as ls


def test_the_area_is_the_mean_return_under_the_curve_over_the_budget():
    assert ls.curve_area([0, 50_000, 100_000], [0.0, 100.0, 100.0]) == pytest.approx(75.0)
    # an evaluation past the budget: the return at the budget is interpolated (16 envs overshoot a step)
    assert ls.curve_area([0, 100_016], [0.0, 100.016], budget=100_000) == pytest.approx(50.0)
    for steps, returns in [([10, 100_000], [1, 1]), ([0, 50_000], [1, 1]), ([0, 100_000], [1, np.nan])]:
        with pytest.raises(ValueError):
            ls.curve_area(steps, returns)


def _runs(scores: dict) -> pd.DataFrame:
    """Run rows whose area is the given value per (box, warmup, task), both seeds alike."""
    rows = []
    for (box, warmup, task), area in scores.items():
        for seed in ls.SEEDS:
            rows.append({"task": task, "latent_box_sds": box, "sac_warmup": warmup, "seed": seed,
                         "return_0": 1.0, "return_lowest": 0.5, "return_at_budget": 1.0, "area": area})
    return pd.DataFrame(rows)


ALL = [(b, w) for b in (0.0, 2.0, 1.5) for w in ("uniform", "prior")]


def test_the_highest_sum_of_expert_normalised_areas_wins():
    areas = {(b, w, t): 100.0 for b, w in ALL for t in ls.TASKS}
    areas[(1.5, "prior", "door")] = 500.0  # door's expert is 4x wipe's: +400/400 = +1 on door ...
    areas[(2.0, "uniform", "wipe")] = 190.0  # ... beats +90/100 = +0.9 on wipe
    choice, totals = ls.choose(ls.candidates(_runs(areas), {"door": 400.0, "wipe": 100.0}))
    assert choice == (1.5, "prior")
    assert totals.iloc[0].total == pytest.approx(500 / 400 + 100 / 100)
    assert totals.iloc[1][["latent_box_sds", "sac_warmup"]].tolist() == [2.0, "uniform"]


def test_ties_go_to_the_first_studys_setting_then_the_wider_box():
    areas = {(b, w, t): 100.0 for b, w in ALL for t in ls.TASKS}
    assert ls.choose(ls.candidates(_runs(areas), {"door": 100.0, "wipe": 100.0}))[0] == (0.0, "uniform")
    areas[(0.0, "uniform", "door")] = 99.0  # the first study's setting loses; 2 ties 1.5, the wider wins
    assert ls.choose(ls.candidates(_runs(areas), {"door": 100.0, "wipe": 100.0}))[0] == (0.0, "prior")
    areas[(0.0, "prior", "door")] = 99.0
    assert ls.choose(ls.candidates(_runs(areas), {"door": 100.0, "wipe": 100.0}))[0] == (2.0, "uniform")


def test_no_choice_while_a_seed_or_an_expert_is_missing():
    areas = {(b, w, t): 100.0 for b, w in ALL for t in ls.TASKS}
    runs = _runs(areas)
    choice, _ = ls.choose(ls.candidates(runs.iloc[1:], {"door": 100.0, "wipe": 100.0}))
    assert choice is None
    assert ls.choose(ls.candidates(runs, {"door": 100.0}))[0] is None
    with pytest.raises(ValueError, match="flip its sign"):
        ls.candidates(runs, {"door": -1.0, "wipe": 100.0})


def test_write_choice_reads_finished_run_folders_and_the_expert_choice(tmp_path):
    (tmp_path / "experts").mkdir()
    pd.DataFrame({"task": ["door", "wipe"], "seed": [0, 0], "expert": [True, True],
                  "fresh_return_mean": [200.0, 100.0], "seeds_pending": ["", ""]}).to_csv(
        tmp_path / "experts/choice.csv", index=False)
    for (box, warmup), task, seed in [(c, t, s) for c in ALL for t in ls.TASKS for s in ls.SEEDS]:
        run = tmp_path / "laser_space" / f"{task}-CDVAE-{box}-{warmup}-s{seed}"
        run.mkdir(parents=True)
        (run / "params.json").write_text(json.dumps({"task": task, "latent_box_sds": box, "sac_warmup": warmup,
                                                     "seed": seed}))
        ret = 150.0 if (box, warmup) == (2.0, "prior") else 100.0
        fall = 40.0 if (box, warmup) == (0.0, "uniform") and seed == 1 else 0.0  # one run ends below step 0
        pd.DataFrame({"run_id": run.name, "task": task, "variant": "CDVAE", "seed": seed,
                      "env_steps": [0, 50_000, 100_000], "return_mean": [ret, ret, ret - fall]}).to_csv(
            run / "curve.csv", index=False)
    choice, md = ls.write_choice(tmp_path)
    assert choice == (2.0, "prior") and "**Choice: latent_box_sds 2, sac_warmup prior**" in md.read_text()
    table = pd.read_csv(tmp_path / "laser_space/choice.csv")
    below = table.set_index(["latent_box_sds", "sac_warmup", "task"])["below_start"]
    assert below[(0.0, "uniform", "door")] == 1 and below.sum() == 2  # seed 1 of the first study's, each task
    assert "| 1 of 2 |" in md.read_text() and "](candidates.png)" in md.read_text()
    # item 3: (0, uniform) ends at (100 + (100 + 100 + 60) / 3) / 2 = 93.3 on average, below its step-0 100
    stops = table.set_index(["latent_box_sds", "sac_warmup", "task"])["stops_fall"]
    assert not stops[(0.0, "uniform", "door")] and stops[(2.0, "prior", "wipe")] and stops.sum() == 10
    assert "| 1 of 2 | no |" in md.read_text() and "No candidate stops the fall" not in md.read_text()
    assert (tmp_path / "laser_space/candidates.png").stat().st_size > 0
    # the report's lines: the choice and its candidate on each task, from the files written
    lines = "\n".join(ls.report_lines(tmp_path))
    assert "latent_box_sds 2, sac_warmup prior" in lines and "No candidate stops the fall" not in lines
    assert "door 150 at 0, lowest 150, 150 at the budget (0 of 2 seeds below step 0; stops the fall)" in lines
    table.assign(stops_fall=table.stops_fall & (table.task != "wipe")).to_csv(tmp_path / "laser_space/choice.csv",
                                                                            index=False)
    assert "**No candidate stops the fall on wipe**" in "\n".join(ls.report_lines(tmp_path))  # read, not recomputed
    (tmp_path / "laser_space/door-CDVAE-2.0-prior-s1/status.json").write_text('{"status": "failed"}')
    assert ls.write_choice(tmp_path)[0] is None  # a seed not finished: no choice
    assert ls.report_lines(tmp_path) == []  # choice.json says pending


def _expert_run(root, task: str, seed: int, steps: list[int], returns: list[float], status: str = "done"):
    run = root / "experts" / f"{task}-s{seed}"
    run.mkdir(parents=True)
    (run / "status.json").write_text(json.dumps({"status": status}))
    pd.DataFrame({"run_id": run.name, "task": task, "seed": seed, "env_steps": steps,
                  "return_mean": returns}).to_csv(run / "curve.csv", index=False)


def test_the_original_space_reference_reads_the_experts_first_budget_steps_only(tmp_path):
    """Beside the candidates (not one of them): the experts' curves cut at the budget, finished runs
    that reach it only; a later rise past the budget does not count, nor a run still training."""
    steps = [0, 25_000, 50_000, 75_000, 100_000, 1_500_000]
    _expert_run(tmp_path, "wipe", 0, steps, [90.0, 30.0, 60.0, 60.0, 60.0, 900.0])  # falls, ends below 90
    _expert_run(tmp_path, "wipe", 1, steps, [90.0, 50.0, 80.0, 80.0, 80.0, 900.0])
    _expert_run(tmp_path, "wipe", 2, steps, [0.0] * 6, status="running")  # not finished: left out
    _expert_run(tmp_path, "door", 0, [0, 50_000], [10.0, 500.0])  # short of the budget: left out
    ref = ls.reference_rows(tmp_path, {"wipe": 200.0})
    assert ref.task.tolist() == ["wipe"] and ref.seeds.iloc[0] == "0, 1"
    r = ref.iloc[0]
    assert (r.return_0, r.return_lowest, r.return_at_budget) == (90.0, 40.0, 70.0)
    assert r.below_start == 2 and not r.stops_fall
    area = (ls.curve_area(steps, [90.0, 30.0, 60.0, 60.0, 60.0, 900.0]) + ls.curve_area(steps, [90.0, 50.0, 80.0, 80.0, 80.0, 900.0])) / 2
    assert r.area == pytest.approx(area) and r.score == pytest.approx(area / 200.0)
    lines = "\n".join(ls.reference_lines(ref, ls.STUDY, lambda x: f"{x:.4g}"))
    assert "| original (experts) | wipe | 0, 1 | 90 | 40 | 70 | 2 of 2 | no |" in lines
    assert ls.reference_lines(ls.reference_rows(tmp_path / "none", {}), ls.STUDY, str) == []


def test_the_study_profile_of_the_params_file_is_the_design_the_module_states():
    # the rule's constants and params/laser_space.yaml's study profile must not drift apart
    assert ls.design_of("study") == ls.STUDY
    smoke = ls.design_of("smoke")
    assert smoke.boxes == (0.0, 1.5) and smoke.warmups == ("prior",) and smoke.budget == 200


def test_the_table_says_when_no_candidate_stops_the_fall_on_a_task(tmp_path):
    """Issue 41 item 3: every candidate's mean return at the budget below its step-0 return on wipe."""
    runs = _runs({(b, w, t): 100.0 for b, w in ALL for t in ls.TASKS})
    runs.loc[runs.task == "wipe", "return_at_budget"] = 0.9  # below return_0 = 1.0 everywhere on wipe
    table = ls.candidates(runs, {"door": 100.0, "wipe": 100.0})
    assert table.loc[table.task == "wipe", "stops_fall"].eq(False).all()
    assert table.loc[table.task == "door", "stops_fall"].eq(True).all()
    assert ls.fall_lines(table)[-1] == "**No candidate stops the fall on wipe.**"
    assert "on door" not in "".join(ls.fall_lines(table))
    partial = ls.candidates(runs.iloc[1:], {})
    assert partial["stops_fall"].isna().sum() == 1  # a seed missing: that candidate is not judged
    runs.loc[runs.task == "door", "return_at_budget"] = 0.9
    partial = ls.candidates(runs.iloc[1:], {})  # door's first candidate lacks a seed: door is not judged yet
    assert ls.fall_lines(partial)[-1] == "**No candidate stops the fall on wipe.**"


def test_the_committed_choice_table_is_what_the_command_makes_from_the_committed_runs(tmp_path):
    """Issue 41: `python -m laser_lib.laser_space` reproduces the committed choice.{csv,md,json} from
    the committed candidate runs and expert choice alone (as on a fresh clone)."""
    from conftest import committed_names, export_committed

    tracked = committed_names("results/laser_space") + committed_names("results/experts/choice.csv")
    outputs = {f"results/laser_space/choice.{ext}" for ext in ("csv", "md", "json")}
    if not outputs <= set(tracked):
        pytest.skip("no committed choice table")
    # the candidates, the expert choice, and the experts' curves and status (the original-space reference)
    export_committed(["results/laser_space", "results/experts"], tmp_path / "clone",
                     keep=lambda name: name not in outputs and (name.startswith("results/laser_space") or name.endswith(
                         ("/choice.csv", "/curve.csv", "/status.json"))) and not name.endswith((".ipynb", ".png")))
    export_committed(sorted(outputs), tmp_path / "committed")
    ls.main(["--results", str(tmp_path / "clone" / "results")])
    for name in sorted(outputs):
        assert (tmp_path / "clone" / name).read_text() == (tmp_path / "committed" / name).read_text(), \
            f"{name} differs: rerun the command"
