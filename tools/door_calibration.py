"""Door's torque scale by the rule fixed before any learning run on it (``laser_lib.envs.DOOR_TORQUE_LIMIT``).

The rule (PAPER_SUITE.md, "What the suite leaves open"): the smallest scale of
``DOOR_TORQUE_CANDIDATES`` (Nm per unit action) at which the scripted opener (``tools/scripted.py``,
``door_opener``) reaches and holds the goal band on ``door``: the episode ends with the hinge within
0.05 rad of 1.04 rad and still (the task's success), having been there for at least ``HOLD_STEPS``
steps. Door has no initialisation noise and the opener is deterministic, so one episode per scale
measures it. Also written, for docs/tasks.md and the report:

- the damped door (``door_damped``, damping 50) under the same opener at each scale;
- the gripper: the opener at the chosen scale with robosuite 1.5's gripper (``suite_gripper=False``:
  kp 1000, a command that moves 0.2 a step from half open), the suite's (kp 1e6, the command applied
  directly; the calibrated tasks' default), and the suite's with its finger joints as the suite has
  them (no armature, no frictionloss), which ``laser_lib.paper_tasks`` does not carry over.

Writes ``results/measurements/door_calibration.csv`` and ``.md``.

    .venv/bin/python tools/door_calibration.py
"""

from __future__ import annotations

import sys
from pathlib import Path

import pandas as pd

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tools"))
from laser_lib.envs import DOOR_TORQUE_CANDIDATES, DOOR_TORQUE_LIMIT, make_env  # noqa: E402
from scripted import door_opener  # noqa: E402

HOLD_STEPS = 25  # steps (1 s at 25 Hz) in the goal band before the episode's end, for "holds"


def opener_episode(task: str, torque_limit: float, suite_gripper: bool = True,
                   suite_finger_joints: bool = False) -> dict:
    """One episode of the opener on ``task`` (reset seed 0): return, hinge angles (rad), success steps."""
    env = make_env(task, seed=0, torque_limit=torque_limit, suite_gripper=suite_gripper)
    obs, _ = env.reset(seed=0)
    if suite_finger_joints:  # the suite's finger joints: no armature, no frictionloss (robosuite 1.5: 1.0)
        model, gripper = env.sim_env.sim.model, env.sim_env.robots[0].gripper["right"]
        dofs = [model.jnt_dofadr[model.joint_name2id(j)] for j in gripper.joints]
        model.dof_armature[dofs], model.dof_frictionloss[dofs] = 0.0, 0.0
    policy, total, angles, success = door_opener(env), 0.0, [], []
    while True:
        obs, reward, terminated, truncated, info = env.step(policy(obs))
        total += reward
        angles.append(env.sim_env.hinge_state()[0])
        success.append(info["is_success"])
        if terminated or truncated:
            break
    env.close()
    return {"task": task, "torque_limit": torque_limit, "return": total, "steps": len(angles),
            "ended_early": bool(terminated), "max_hinge": max(angles), "final_hinge": angles[-1],
            "success_steps": int(sum(success)),
            "holds_goal": bool(success[-1] and sum(success[-HOLD_STEPS:]) == HOLD_STEPS)}


def main() -> None:
    rows = [dict(opener_episode(task, k), gripper="suite (calibrated)")
            for task in ("door", "door_damped") for k in DOOR_TORQUE_CANDIDATES]
    chosen = min(r["torque_limit"] for r in rows if r["task"] == "door" and r["holds_goal"])
    rows += [dict(opener_episode("door", chosen, suite_gripper=False), gripper="robosuite 1.5 (literal)"),
             dict(opener_episode("door", chosen, suite_finger_joints=True), gripper="suite, finger joints too")]
    table = pd.DataFrame(rows)
    out = ROOT / "results" / "measurements" / "door_calibration"
    table.to_csv(out.with_suffix(".csv"), index=False)
    cols = ["task", "gripper", "torque_limit", "return", "max_hinge", "final_hinge", "success_steps", "holds_goal",
            "steps", "ended_early"]
    lines = ["# Door's torque scale (`tools/door_calibration.py`)", "",
             f"The rule: the smallest of {list(DOOR_TORQUE_CANDIDATES)} Nm per unit action at which the scripted "
             f"opener (`tools/scripted.py`, `door_opener`) ends the episode holding the goal band on `door` (hinge "
             f"within 0.05 rad of 1.04 and still for the last {HOLD_STEPS} steps). One episode each (reset seed 0; "
             "Door has no initialisation noise). Hinge angles in rad.", "",
             f"**Chosen: {chosen:g} Nm** (`laser_lib.envs.DOOR_TORQUE_LIMIT` = {DOOR_TORQUE_LIMIT:g}).", "",
             "| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    lines += ["| " + " | ".join(f"{v:.4g}" if isinstance(v, float) else str(v) for v in row) + " |"
              for row in table[cols].itertuples(index=False)]
    out.with_suffix(".md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    if chosen != DOOR_TORQUE_LIMIT:
        raise SystemExit(f"the rule gives {chosen:g} Nm but laser_lib.envs.DOOR_TORQUE_LIMIT is {DOOR_TORQUE_LIMIT:g}")


if __name__ == "__main__":
    main()
