"""Behaviours: named supervisors that drive and label demonstrations.

A behaviour is a name (``explore``, ``seek``, ``follow-left:80``, ``follow-right:80``,
``avoid-only``) for a :class:`sim.Controller` that drives the robot while a demonstration is
recorded and labels every step with its command:

* ``explore``: an INASY teacher learned in E1 (obstacle avoidance and exploration; ``--teacher``);
* ``seek``: an INASY teacher learned in E3 (target seeking; ``--teacher``);
* ``follow-left:D`` / ``follow-right:D``: the innate wall follower (:mod:`app.behaviours.wall`)
  keeping the wall on that side D d.u. from the body (``follow-left`` alone means D = 80);
* ``avoid-only``: INASY's reflexes alone (no learned weights).

One reservoir learns several of them when each demonstration's inputs carry a context, one
channel per behaviour (:mod:`app.behaviours.context`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from sim import Controller, RobotParams

KINDS = ("explore", "seek", "follow-left", "follow-right", "avoid-only")
DEFAULT_WALL_DISTANCE = 80.0
#: Where each kind of behaviour is recorded and measured unless told otherwise.
DEFAULT_WORLDS = {"explore": "E1", "seek": "E3", "follow-left": "E1", "follow-right": "E1", "avoid-only": "E1"}
#: The one higher-is-better number that says how well a behaviour does its task.
TASK_MEASURES = {"explore": "coverage", "seek": "captures_per_10k", "follow-left": "wall_held",
                 "follow-right": "wall_held", "avoid-only": "coverage"}


@dataclass(frozen=True)
class Behaviour:
    """A parsed behaviour name. ``name`` is canonical (``follow-left:80``, never ``follow-left``)."""

    kind: str
    distance: float | None = None

    @property
    def name(self) -> str:
        return self.kind if self.distance is None else f"{self.kind}:{self.distance:g}"

    @property
    def follows(self) -> bool:
        """A wall follower (its measures include the wall distance)."""
        return self.kind.startswith("follow-")

    @property
    def side(self) -> str | None:
        return self.kind.removeprefix("follow-") if self.follows else None

    @property
    def needs_teacher(self) -> bool:
        """Its supervisor is a learned INASY teacher (a file), not an innate controller."""
        return self.kind in ("explore", "seek")

    @property
    def extends_hard_turns(self) -> bool:
        """Whether a fit's ``--extend-saturated`` applies to its labels: to INASY's threshold
        decisions yes, not to the wall follower's proportional turns (fitted past the limit they
        made the student hug the wall: docs/behaviours.md)."""
        return not self.follows

    @property
    def world(self) -> str:
        return DEFAULT_WORLDS[self.kind]

    @property
    def task_measure(self) -> str:
        return TASK_MEASURES[self.kind]


def parse_behaviour(text: str) -> Behaviour:
    """``"follow-left:60"`` -> Behaviour("follow-left", 60.0); ValueError naming what is wrong."""
    kind, colon, value = str(text).strip().partition(":")
    if kind not in KINDS:
        raise ValueError(f"unknown behaviour {text!r}; behaviours are {', '.join(KINDS)} "
                         f"(follow-left and follow-right take a wall distance, e.g. follow-left:80)")
    if not kind.startswith("follow-"):
        if colon:
            raise ValueError(f"behaviour {kind} takes no parameter, got {text!r}")
        return Behaviour(kind)
    if not colon:
        return Behaviour(kind, DEFAULT_WALL_DISTANCE)
    try:
        distance = float(value)
    except ValueError:
        distance = math.nan
    if not (math.isfinite(distance) and 0 < distance <= 250):
        raise ValueError(f"{text!r}: the wall distance must be a number of d.u. in (0, 250], got {value!r}")
    return Behaviour(kind, distance)


def parse_behaviours(text: str) -> list[Behaviour]:
    """A comma-separated list of distinct behaviours, in order."""
    behaviours = [parse_behaviour(item) for item in str(text).split(",") if item.strip()]
    names = [b.name for b in behaviours]
    if not behaviours:
        raise ValueError("no behaviours given")
    if len(set(names)) != len(names):
        raise ValueError(f"behaviours repeat: {', '.join(names)}")
    return behaviours


def supervisor(behaviour: Behaviour, *, rng: np.random.Generator, teacher: str | None = None,
               robot: RobotParams = RobotParams()) -> Controller:
    """The frozen controller that demonstrates ``behaviour``.

    ``teacher`` (a teacher file) is required by ``explore`` and ``seek`` and refused by the others.
    Raises ValueError for a wrong combination (:func:`check_teacher`); the teacher file's own
    error for a bad file.
    """
    check_teacher(behaviour, teacher)
    if behaviour.needs_teacher:
        from teacher import load_teacher

        controller = load_teacher(teacher, rng=rng)
        controller.learning = False
        return controller
    if behaviour.kind == "avoid-only":
        from teacher import reflex_only

        return reflex_only(rng)
    from app.behaviours.wall import WallFollower, WallFollowParams

    return WallFollower(WallFollowParams(side=behaviour.side, distance=behaviour.distance), robot)


def check_teacher(behaviour: Behaviour, teacher: str | None) -> None:
    """Raise ValueError unless a teacher file is given exactly when ``behaviour`` needs one."""
    if behaviour.needs_teacher and not teacher:
        raise ValueError(f"behaviour {behaviour.name} needs an INASY teacher file (--teacher FILE, learned "
                         f"in {behaviour.world} by recna teach)")
    if not behaviour.needs_teacher and teacher:
        raise ValueError(f"behaviour {behaviour.name} is innate and takes no teacher (got {teacher})")


__all__ = ["Behaviour", "DEFAULT_WALL_DISTANCE", "KINDS", "check_teacher", "parse_behaviour", "parse_behaviours",
           "supervisor"]
