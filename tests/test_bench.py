"""Smoke run of the throughput benchmark: every path and workload measured, ratios from the rows."""

from __future__ import annotations

import numpy as np
import pandas as pd

from laser_lib import bench


def test_benchmark_writes_every_row_and_ratios_computed_from_them(tmp_path):
    bench.main(["--tasks", "door", "--parts", "paths", "--n-envs", "2", "--random-steps", "32",
                "--sac-steps", "32", "--out", str(tmp_path)])
    table = pd.read_csv(tmp_path / "throughput.csv")
    rows = set(zip(table["path"], table["workload"]))
    assert rows == {("raw", "physics"), ("single_stock", "random"), ("single_project", "random"),
                    ("physics_only", "random"), ("physics_only", "sac"),
                    ("stock", "random"), ("stock", "sac"), ("stock_soft", "random"), ("stock_soft", "sac"),
                    ("project", "random"), ("project_sequential", "sac"), ("project", "sac")}
    assert (table["env_steps_per_s"] > 0).all() and (table["cpu_count"] >= 1).all()
    counts = table.groupby("path")["round"].nunique()
    assert counts["stock"] == counts["project"] == 2 and counts["stock_soft"] == 1  # alternating rounds
    summary = bench.ratios(table)
    sums = table.groupby(["path", "workload"])[["env_steps", "wall_s"]].sum()
    rate = sums["env_steps"] / sums["wall_s"]  # pooled over rounds
    sac = summary[summary["project path"] == "project"].set_index("workload")
    assert np.isclose(sac.loc["sac", "(c)/(b)"], rate[("project", "sac")] / rate[("stock", "sac")], atol=0.01)
    assert np.isclose(sac.loc["sac", "(c)/(a')"], rate[("project", "sac")] / rate[("physics_only", "sac")],
                      atol=0.01)
    assert len(sac.loc["sac", "(c)/(b) per round"].split()) == 2
    assert "(c)/(b)" in (tmp_path / "throughput.md").read_text()


def test_physics_only_env_keeps_the_task_spaces_and_horizon():
    env = bench.PhysicsOnlyEnv("door", seed=0)
    obs, _ = env.reset(seed=0)
    assert obs.shape == env.observation_space.shape and env.substeps == 20
    qpos = env.data.qpos.copy()
    truncated, steps = False, 0
    while not truncated:
        obs, reward, terminated, truncated, _ = env.step(env.action_space.sample())
        steps += 1
    assert steps == env.horizon and reward == 0.0 and not terminated
    assert not np.array_equal(env.data.qpos, qpos), "mj_step did not move the model"
    env.reset()
    np.testing.assert_array_equal(env.data.qpos, qpos)


def test_study_workload_rows_alternate_and_ratios_and_hours_come_from_them(tmp_path):
    bench.main(["--tasks", "door", "--parts", "study", "--n-envs", "2", "--study-steps", "16",
                "--study-rounds", "2", "--study-gradient-steps", "2", "--update-blocks", "2",
                "--update-calls", "1", "--out", str(tmp_path)])
    table = pd.read_csv(tmp_path / "study_throughput.csv")
    assert set(table["path"]) == set(bench.STUDY_RUNS) and (table["env_steps_per_s"] > 0).all()
    assert table.groupby("path")["round"].nunique().eq(2).all()
    # the order of the runs is reversed in the second round
    assert table["path"].tolist() == [*bench.STUDY_RUNS, *reversed(bench.STUDY_RUNS)]
    updates = pd.read_csv(tmp_path / "sac_updates.csv")
    assert set(updates["path"]) == set(bench.STUDY_RUNS) and (updates["ms_per_update"] > 0).all()
    assert updates.groupby("path")["block"].nunique().eq(2).all()  # warm-up block not recorded
    summary = bench.study_ratios(table, updates).set_index("task").loc["door"]
    sums = table.groupby("path")[["env_steps", "wall_s"]].sum()
    rate = sums["env_steps"] / sums["wall_s"]
    assert np.isclose(summary["project_lean/project_sb3_train"], rate["project_lean"] / rate["project_sb3_train"],
                      atol=0.01)
    assert np.isclose(summary["stock h per 20M"], 20e6 / rate["stock"] / 3600, rtol=0.01)
    assert len(summary["project_lean/stock per round"].split()) == 2
    ms = updates.groupby("path")["wall_s"].sum() / updates.groupby("path")["updates"].sum() * 1e3
    assert np.isclose(summary["update sb3_train/lean"], ms["project_sb3_train"] / ms["project_lean"], atol=0.01)
    assert "project_lean/project_sb3_train" in (tmp_path / "study_throughput.md").read_text()
