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


def test_study2_alternates_lean_and_paired_and_its_ratios_and_hours_come_from_the_rows(tmp_path):
    bench.main(["--tasks", "door", "--parts", "study2", "--n-envs", "2", "--study-steps", "16",
                "--study-rounds", "2", "--study-gradient-steps", "2", "--update-blocks", "2",
                "--update-calls", "1", "--out", str(tmp_path)])
    table = pd.read_csv(tmp_path / "study2_throughput.csv")
    assert table["path"].tolist() == ["lean", "paired", "paired", "lean"]  # reversed in the second round
    assert (table["env_steps_per_s"] > 0).all()
    updates = pd.read_csv(tmp_path / "study2_updates.csv")
    assert set(updates["path"]) == {"lean", "paired", "gemm_only"} and (updates["cpu_ms_per_update"] > 0).all()
    assert updates.groupby("path")["block"].nunique().eq(2).all()  # warm-up block not recorded
    summary = bench.study2_ratios(table, updates).set_index("task").loc["door"]
    sums = table.groupby("path")[["env_steps", "wall_s"]].sum()
    rate = sums["env_steps"] / sums["wall_s"]
    assert np.isclose(summary["paired/lean"], rate["paired"] / rate["lean"], atol=0.001)
    assert np.isclose(summary["lean h per 38M"], 38e6 / rate["lean"] / 3600, rtol=0.01)
    assert len(summary["paired/lean per round"].split()) == 2
    cpu = updates.groupby("path")["cpu_s"].sum()
    assert np.isclose(summary["update lean/paired CPU"], cpu["lean"] / cpu["paired"], atol=0.001)
    text = (tmp_path / "study2_throughput.md").read_text()
    assert "python -m laser_lib.bench --tasks door --parts study2" in text and "gemm_only" in text


def test_gemm_only_runs_the_products_of_an_update_at_its_shapes(monkeypatch):
    import torch

    gemm = bench.GemmOnly(obs_dim=46, action_dim=8, hidden=(32, 16), batch=4)
    assert [tuple(w.shape) for w in gemm.critic] == [(2, 32, 54), (2, 16, 32), (2, 1, 16)]
    assert [tuple(w.shape) for w in gemm.actor] == [(32, 46), (16, 32)]
    calls = []
    for name in ("mm", "bmm"):
        real = getattr(torch, name)
        monkeypatch.setattr(torch, name, lambda *a, _real=real, _name=name: calls.append(_name) or _real(*a))
    gemm.train(2, 4)
    # per update: actor forwards 2 x (2 trunk + 2 heads); critics 3 forwards x 3 layers, the critic
    # loss's 3 weight + 2 input gradients, the actor loss's 3 input gradients through them; the
    # actor's 2 x 2 head and 2 + 1 trunk gradients
    assert calls.count("mm") == 2 * (8 + 4 + 3) and calls.count("bmm") == 2 * (9 + 5 + 3)


def test_lockstep_probe_keeps_each_seeds_update_its_own():
    """Seed 0 of a 2-seed LockstepProbe moves the same whatever seed 1's replay data is: the stacked
    products, the losses summed over seeds and the elementwise Adam keep the seeds apart."""
    import torch

    probes = []
    for other in (0.0, 5.0):
        torch.manual_seed(0)
        probe = bench.LockstepProbe(2, obs_dim=6, action_dim=2, hidden=(16, 16), batch=8, buffer_rows=64)
        for array in probe.buffer.values():
            array[1] += other  # seed 1's transitions differ between the two probes
        np.random.seed(1), torch.manual_seed(1)
        probe.train(3, 8)
        probes.append(probe)
    def seed0(probe):  # seed 0's actor (index 0), its two critics (indices 0, 1), its coefficient
        parts = [p[:1] for p in probe.actor] + [p[:2] for p in probe.critic] + [probe.log_ent_coef[:1]]
        return torch.cat([t.detach().flatten() for t in parts])

    assert torch.equal(seed0(probes[0]), seed0(probes[1]))
    assert not torch.equal(probes[0].actor[0].detach()[1], probes[1].actor[0].detach()[1])  # seed 1 did differ


def test_lockstep_part_counts_seed_updates_and_its_ratios_come_from_the_rows(tmp_path):
    bench.main(["--tasks", "door", "--parts", "lockstep", "--update-blocks", "2", "--update-calls", "1",
                "--study-gradient-steps", "2", "--lockstep-seeds", "2", "--out", str(tmp_path)])
    updates = pd.read_csv(tmp_path / "lockstep_probe.csv")
    assert set(updates["path"]) == {"lean", "paired", "lockstep_2"}
    per_block = updates.groupby("path")["updates"].first()
    assert per_block["lockstep_2"] == 2 * per_block["lean"] == 4
    sums = updates.groupby("path")[["cpu_s", "updates"]].sum()
    ms = sums["cpu_s"] / sums["updates"]
    text = (tmp_path / "lockstep_probe.md").read_text()
    assert f"| door | lockstep_2 |" in text and f"{round(ms['lean'] / ms['lockstep_2'], 3)}" in text
