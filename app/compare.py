"""How closely a student follows its teacher, and how smooth each one's output is."""

from __future__ import annotations

from typing import Any

import numpy as np

from reservoir import nmse
from sim import NO_EVENTS


def roughness(turns: np.ndarray) -> float:
    """Mean absolute change of the turn per step, in degrees."""
    turns = np.asarray(turns, dtype=np.float64)
    return float(np.mean(np.abs(np.diff(turns)))) if turns.size > 1 else 0.0


class TeacherShadow:
    """A watcher that asks a frozen teacher what it would command on the driver's inputs.

    The teacher sees exactly the observation the driving controller acted on, and the events
    of the step before (as it would if it were driving), but never moves the robot.
    """

    def __init__(self, teacher, steps: int):
        self.teacher = teacher
        self.teacher.reset()
        self.turns = np.empty(steps)
        self._events = NO_EVENTS

    def __call__(self, t, state, observation, turn, events, new_state) -> None:
        self.turns[t] = self.teacher.act(observation, self._events)
        self._events = events

    def report(self, student_turns: np.ndarray) -> dict:
        n = len(student_turns)
        teacher = self.turns[:n]
        return {"nmse_vs_teacher": float(nmse(teacher, student_turns)),
                "roughness_student": roughness(student_turns),
                "roughness_teacher_shadow": roughness(teacher)}


def reappearance_delays(respawn_steps: list[int], capture_steps: list[int]) -> dict[str, Any]:
    """Steps from each reappearance of the target to its next capture (E4)."""
    captures = np.sort(np.asarray(capture_steps, dtype=np.int64))
    delays, missed = [], 0
    for r in respawn_steps:
        i = int(np.searchsorted(captures, r, side="right"))
        if i < len(captures):
            delays.append(int(captures[i] - r))
        else:
            missed += 1
    return {"reappearances": len(respawn_steps), "captured_after": len(delays), "not_yet_captured": missed,
            "mean_steps_to_capture": float(np.mean(delays)) if delays else None, "delays": delays}


def collisions_after_captures(collision_steps: list[int], capture_steps: list[int], window: int = 20) -> int:
    """How many collisions came within ``window`` steps after a capture (E3's corner targets:
    the turn away from the walls behind a target once it is gone)."""
    captures = np.sort(np.asarray(capture_steps, dtype=np.int64))
    count = 0
    for c in collision_steps:
        i = int(np.searchsorted(captures, c, side="right"))
        if i > 0 and c - captures[i - 1] <= window:
            count += 1
    return count
