"""Can the arm open the paper's Door with the suite's joint torques? (README, "Door cannot be opened").

Two measurements on ``door`` (the suite's door, hinge frictionloss 10 Nm and damping 10 Nm s/rad):

1. A quasi-static bound. Along the path that holds the start grasp while the door turns (0 to 1.04
   rad), the largest hinge torque the arm can hold with every joint torque within +-L Nm: a linear
   programme over the joint torques tau (7,), maximising tau . v with v (7,) the joint rates per unit
   hinge rate (v = J^+ xi, xi the grip site's twist when the door turns at 1 rad/s), subject to
   tau having no component in the null space of the grasp (else the arm moves instead of pushing).
   With a rigid grasp (6D) and with the hand free to turn about the vertical bar (5D). The hinge
   moves faster than MuJoCo's friction creep only where this bound exceeds the frictionloss.
2. A full-torque push (``tools/scripted.py``, ``door_push``): each step, tau = L * sign(J_grip^T t),
   t the handle's opening direction, gripper closed; the hinge angle after the 250-step episode,
   against zero actions.

Writes ``results/measurements/door_feasibility.md``.

    .venv/bin/python tools/door_feasibility.py
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
from scipy.linalg import null_space
from scipy.optimize import linprog

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tools"))
from laser_lib.envs import make_env  # noqa: E402
from scripted import arm_jacobian, door_push  # noqa: E402
from solve_start_poses import follow_handle  # noqa: E402

LIMITS = (1.0, 2.0)  # Nm: the suite's +-1 (PAPER_SUITE.md) and twice it


def hinge_torque_bound(s, free_about_bar: bool) -> float:
    """Largest quasi-static hinge torque (Nm) per 1 Nm joint-torque limit at the current state."""
    model, data = s.sim.model._model, s.sim.data._data
    hinge = model.joint(s.door.hinge_joint).id
    jac = np.vstack(arm_jacobian(s, s._grip_site))
    axis = data.xaxis[hinge]
    twist = np.r_[np.cross(axis, data.site_xpos[s._grip_site] - data.xanchor[hinge]), axis]
    if free_about_bar:  # the bar is vertical: rotation about world z is not transmitted
        jac, twist = jac[:5], twist[:5]
    v = np.linalg.lstsq(jac, twist, rcond=None)[0]
    null = null_space(jac)
    res = linprog(-v, A_eq=null.T, b_eq=np.zeros(null.shape[1]), bounds=[(-1.0, 1.0)] * len(v))
    if not res.success:
        raise RuntimeError(f"linear programme failed: {res.message}")
    return float(-res.fun)


def bound_along_path(angles: np.ndarray) -> list[tuple[float, float, float]]:
    """(hinge angle rad, rigid bound, bar-free bound) with the arm holding the grasp at each angle."""
    env = make_env("door", seed=0)
    env.reset(seed=0)
    s = env.sim_env
    rows = []
    for angle in follow_handle(s, angles):
        rows.append((angle, hinge_torque_bound(s, False), hinge_torque_bound(s, True)))
    return rows


def push(limit: float, full_torque: bool) -> tuple[float, int, bool]:
    """(hinge angle rad at the end, steps, terminated) of one episode of the push (or of zero actions)."""
    env = make_env("door", seed=0, **({} if limit == 1.0 else {"torque_limit": limit}))
    env.reset(seed=0)
    policy = door_push(env) if full_torque else (lambda obs: np.zeros(env.action_space.shape, np.float32))
    obs = None
    for step in range(1, 251):
        obs, _, terminated, truncated, _ = env.step(policy(obs))
        if terminated or truncated:
            break
    return env.sim_env.hinge_state()[0], step, bool(terminated)


def main() -> None:
    env = make_env("door", seed=0)
    frictionloss = float(env.sim_env.hinge_frictionloss)
    rows = bound_along_path(np.linspace(0.0, 1.04, 5))
    lines = ["# Can the arm open the paper's Door? (`tools/door_feasibility.py`)", "",
             f"Hinge frictionloss {frictionloss:g} Nm, damping {env.sim_env.hinge_damping:g} Nm s/rad. Quasi-static "
             "bound: the largest hinge torque the arm holds along the grasp-keeping path, per joint-torque limit.", "",
             "| hinge angle (rad) | rigid grasp, +-1 Nm | hand free about the bar, +-1 Nm | rigid, +-2 Nm |",
             "|---|---|---|---|"]
    lines += [f"| {a:.2f} | {r:.2f} Nm | {f:.2f} Nm | {2 * r:.2f} Nm |" for a, r, f in rows]
    lines += ["", "Full-torque Jacobian-transpose push, one 250-step episode (10 s), reset seed 0:", "",
              "| torque limit | policy | hinge angle at the end (rad) | steps | ended early |", "|---|---|---|---|---|"]
    for limit in LIMITS:
        for full in (False, True):
            angle, steps, early = push(limit, full)
            lines.append(f"| +-{limit:g} Nm | {'push' if full else 'zero actions'} | {angle:.3f} | {steps} | {early} |")
    out = ROOT / "results" / "measurements" / "door_feasibility.md"
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
