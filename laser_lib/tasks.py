"""robosuite 1.5 stock-task subclasses for the transfer tasks ``door_damped_rs`` and ``wipe_circles_rs``.

The paper's own tasks are in ``laser_lib.paper_tasks``; ``place_markers_on_circles`` serves both.

- ``DampedDoor``: robosuite's Door whose hinge damping is multiplied by ``hinge_damping_scale``
  (the paper's Door transfer uses 5). With scale 1 it is robosuite's Door unchanged, so all Door
  tasks are built from this class.
- ``CirclesWipe``: robosuite's Wipe whose dirt markers lie evenly spaced on ``n_circles``
  randomly placed circles instead of robosuite's random line (the paper's Wipe transfer).

Both keep robosuite's models, controllers and rewards; they only change the door's MuJoCo
damping and where the markers are placed at each reset.
"""

from __future__ import annotations

import numpy as np
from robosuite.environments.manipulation.door import Door
from robosuite.environments.manipulation.wipe import Wipe


class DampedDoor(Door):
    """Door with hinge damping ``hinge_damping_scale`` times robosuite's (0.1 N m s/rad)."""

    def __init__(self, *args, hinge_damping_scale: float = 1.0, **kwargs):
        if hinge_damping_scale <= 0:
            raise ValueError(f"hinge_damping_scale must be positive, got {hinge_damping_scale}")
        self.hinge_damping_scale = float(hinge_damping_scale)
        super().__init__(*args, **kwargs)

    def _reset_internal(self):
        super()._reset_internal()
        # Set on the compiled model at every reset, so it holds after hard resets (model rebuilt)
        # and soft resets alike; computed from the door object's own damping, never accumulated.
        self.sim.model.dof_damping[self.hinge_dof] = self.door.damping * self.hinge_damping_scale

    @property
    def hinge_dof(self) -> int:
        """Index of the door hinge in MuJoCo's dof arrays."""
        joint_id = self.sim.model.joint_name2id(self.door.hinge_joint)
        return int(self.sim.model.jnt_dofadr[joint_id])


class CirclesWipe(Wipe):
    """Wipe with markers on ``n_circles`` circles of radius drawn from ``radius_range`` (m)."""

    def __init__(self, *args, n_circles: int = 1, radius_range: tuple[float, float] = (0.04, 0.08), **kwargs):
        self.n_circles = int(n_circles)
        self.radius_range = (float(radius_range[0]), float(radius_range[1]))
        super().__init__(*args, **kwargs)

    def _reset_internal(self):
        super()._reset_internal()  # places robosuite's line; replaced below
        if not self.deterministic_reset:
            self.circle_params = place_markers_on_circles(self, self.n_circles, self.radius_range)


def circle_assignment(num_markers: int, n_circles: int) -> np.ndarray:
    """Circle index of each marker: markers split into ``n_circles`` contiguous, near-equal groups."""
    groups = np.array_split(np.arange(num_markers), n_circles)
    return np.concatenate([np.full(len(g), i) for i, g in enumerate(groups)])


def place_markers_on_circles(env: Wipe, n_circles: int, radius_range: tuple[float, float]) -> np.ndarray:
    """Move ``env``'s markers onto random circles inside the dirt-coverage area of the table.

    Each circle gets a radius ~ U(radius_range), a centre uniform over positions that keep the
    whole circle (plus half a marker width) inside robosuite's coverage area, and evenly spaced
    markers starting at a random phase. Positions are in the table body's frame, like robosuite's.

    Returns:
        (n_circles, 3) array of (centre_x, centre_y, radius), m.
    """
    arena, sim, rng = env.model.mujoco_arena, env.sim, env.rng
    half = np.asarray(arena.table_half_size[:2]) * arena.coverage_factor - arena.line_width / 2
    assignment = circle_assignment(len(arena.markers), n_circles)
    params = np.zeros((n_circles, 3))
    for c in range(n_circles):
        radius = rng.uniform(*radius_range)
        reach = np.maximum(half - radius, 0.0)  # keep the circle on the covered table
        centre = rng.uniform(-reach, reach)
        params[c] = (*centre, radius)
        members = np.flatnonzero(assignment == c)
        phase = rng.uniform(0, 2 * np.pi)
        for k, i in enumerate(members):
            angle = phase + 2 * np.pi * k / len(members)
            body_id = sim.model.body_name2id(arena.markers[i].root_body)
            sim.model.body_pos[body_id] = [centre[0] + radius * np.cos(angle),
                                           centre[1] + radius * np.sin(angle), arena.table_half_size[2]]
    sim.forward()  # update body_xpos so observations at reset see the new markers
    return params
