"""Issue 41's head-start table (laser_lib.head_start) on small synthetic run folders: which LASER-space
runs end below their step-0 return by each study's rule, their settings, the report's lines, the figure."""

import json

import pandas as pd
import pytest

from laser_lib import head_start as hs
from laser_lib.report_rules import STUDY


def _run(root, experiment, name, returns, variant="CDVAE", action_space="laser", params=None, status="done"):
    """A run folder with a curve (evaluations every 100 env steps from 0) and a status.json."""
    run = root / experiment / name
    run.mkdir(parents=True)
    task, seed = name.split("-")[0], int(name.rsplit("-s", 1)[1])
    pd.DataFrame({"run_id": name, "task": task, "action_space": action_space, "variant": variant, "seed": seed,
                  "env_steps": [100 * i for i in range(len(returns))], "return_mean": list(returns),
                  "eval_latent_edge_frac": [0.0] * (len(returns) - 1) + [0.25]}).to_csv(run / "curve.csv", index=False)
    (run / "params.json").write_text(json.dumps(params or {}))
    (run / "status.json").write_text(json.dumps({"status": status}))
    return run


def test_a_run_ends_below_step_0_by_its_studys_window_and_only_laser_space_runs_count(tmp_path):
    second, literal = tmp_path / "results", tmp_path / "results" / "literal"
    _run(second, "offline", "door-CDVAE-s0", [100, 120, 90, 80, 95])  # last 3: 88.3 < 100, peak at 200
    _run(second, "offline", "door-CDVAE-s1", [100, 50, 60, 150, 160, 170], params={"latent_box_sds": 2.0,
                                                                                 "sac_warmup": "prior"})
    _run(second, "offline", "wipe-CAE-s0", [80, 70, 60, 50], variant="CAE")  # peaks at 0
    _run(second, "offline", "door-original-s0", [0, 10, 20], variant="original", action_space="original")
    _run(second, "offline", "door-CDVAE-s2", [100, 10, 10], status="running")  # not finished: left out
    _run(second, "online", "door-online-s0", [0, 10, 20], variant="online")  # not a fixed LASER space
    _run(literal, "offline", "door-CDVAE-s0", [100, 50, 101])  # the literal reading: its last evaluation alone
    rows = hs.both_rows(second, literal).set_index(["study", "experiment", "task", "variant", "seed"])
    assert sorted(rows.index) == [("literal", "offline", "door", "CDVAE", 0), ("second", "offline", "door", "CDVAE", 0),
                                  ("second", "offline", "door", "CDVAE", 1), ("second", "offline", "wipe", "CAE", 0)]
    s0, s1 = rows.loc[("second", "offline", "door", "CDVAE", 0)], rows.loc[("second", "offline", "door", "CDVAE", 1)]
    assert s0.return_end == pytest.approx((90 + 80 + 95) / 3) and s0.ends_below and not s0.best_at_0
    assert s0.setting == "quantile box, uniform warm-up" and s0.edge_frac_end == 0.25 and pd.isna(s0.absz_end)
    assert not s1.ends_below and s1.lowest == 50 and s1.setting == "+-2 sd box, prior warm-up"
    cae = rows.loc[("second", "offline", "wipe", "CAE", 0)]
    assert cae.group == "ablations" and cae.ends_below and cae.best_at_0
    lit = rows.loc[("literal", "offline", "door", "CDVAE", 0)]
    assert lit.return_end == 101 and not lit.ends_below  # by 3 evaluations it would: (100 + 50 + 101) / 3 < 100
    counts = hs.counts(rows.reset_index().query("study == 'second'"))
    door = counts[(counts.task == "door") & (counts.setting == "quantile box, uniform warm-up")].iloc[0]
    assert (door.runs, door.ends_below, door.best_at_0, door.env_steps) == (1, 1, 0, 400)


def test_the_reports_section_and_figure_come_from_the_table_the_build_writes(tmp_path):
    root = tmp_path / "results"
    _run(root, "offline", "door-CDVAE-s0", [100, 120, 90, 80, 95])
    _run(root, "offline", "door-CDVAE-s1", [100, 130, 140, 150])
    assert hs.section_lines(root, STUDY) == []  # no table yet
    rows = hs.both_rows(root, root / "literal")  # no literal reading here: the second study's alone
    rows.to_csv(root / hs.TABLE, index=False)
    lines = hs.section_lines(root, STUDY)
    assert "| second | offline | door | CDVAE | quantile box, uniform warm-up | 2 | 1 of 2 | 0 of 2 | 400 |" in "\n".join(lines)
    assert "last 3 evaluations" in lines[3]
    hs.plot_head_start(rows, root / "literal", root, root / "figures" / hs.FIGURE)
    assert (root / "figures" / hs.FIGURE).stat().st_size > 0


def test_a_curve_without_a_step_0_evaluation_is_refused_naming_its_run(tmp_path):
    run = _run(tmp_path, "offline", "door-CDVAE-s0", [100, 120, 90])
    curve = pd.read_csv(run / "curve.csv")
    curve.assign(env_steps=curve.env_steps + 100).to_csv(run / "curve.csv", index=False)
    with pytest.raises(ValueError, match="door-CDVAE-s0: its curve has no step-0 evaluation"):
        hs.run_rows(tmp_path)
