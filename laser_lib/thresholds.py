"""The study's success thresholds: the paper's absolute ones and the relative one (a fraction of the
final return of the expert of the task's base task, ``BASE``). Returns are on each task's reward
scale (undiscounted episode return).
"""

from __future__ import annotations

# The paper's absolute thresholds (its reward scale, which the paper's tasks here have; Sec. V-B):
# Door 100, Wipe 300. Not for the stock *_rs tasks, whose rewards are on robosuite 1.5's scale.
PAPER_THRESHOLDS = {"door": 100.0, "door_damped": 100.0, "wipe": 300.0, "wipe_circles": 300.0,
                    "door_literal": 100.0, "door_damped_literal": 100.0, "wipe_literal": 300.0,
                    "wipe_circles_literal": 300.0}
EXPERT_FRACTION = 0.5  # relative threshold: half the expert's final return (survives reward changes)
# Task -> the base task whose expert's final return its relative threshold is a fraction of.
BASE = {"door": "door", "door_damped": "door", "wipe": "wipe", "wipe_circles": "wipe",
        "door_literal": "door_literal", "door_damped_literal": "door_literal", "wipe_literal": "wipe_literal",
        "wipe_circles_literal": "wipe_literal",
        "door_rs": "door_rs", "door_damped_rs": "door_rs", "wipe_rs": "wipe_rs", "wipe_circles_rs": "wipe_rs"}
