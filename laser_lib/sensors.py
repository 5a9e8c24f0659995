"""Where a robosuite sensor's reading lies in MuJoCo's ``data.sensordata``.

The lean step (``fastsim``), Wipe's cached terms (``fastwipe``) and the paper's tasks
(``paper_tasks``) read the wrist force-torque sensors by slice instead of by name every step.
"""

from __future__ import annotations

from typing import Any

import numpy as np


def sensor_slice(model: Any, name: str) -> slice:
    """Where robosuite's ``robot.get_sensor_measurement(name)`` reads in ``data.sensordata``."""
    i = model.sensor_name2id(name)
    start = int(np.sum(model.sensor_dim[:i]))
    return slice(start, start + int(model.sensor_dim[i]))
