"""Demonstrations: a run of a frozen teacher, recorded for imitation learning.

File format ``recna-demo`` version 1 (an ``.npz``, no pickle; see ``docs/teacher.md``):

* ``inputs`` (T, 34) float32: the 17 distances then the 17 colours the teacher acted on at step t
  (``Observation.as_input()``, sensor noise included);
* ``turn`` (T,) float32: the teacher's command at step t, degrees (positive left);
* ``pose`` (T, 3) float64: x, y, heading where ``inputs[t]`` was sensed (before step t);
* ``collision``, ``capture`` (T,) bool: step t produced a collision / at least one capture;
* ``meta``: a JSON string (format, format_version, world, world_sha256, seed, teacher,
  teacher_sha256, teacher_steps_learned, driver, driver_sha256, robot, steps, requested_steps,
  chunk, complete).

A demonstration normally records the teacher driving. With a ``driver`` (data aggregation, as in
DAgger) another controller, e.g. a fitted reservoir, moves the robot while the frozen teacher is
asked at every step what it would command on the same observation (seeing the events of the step
before, as if it drove); ``turn`` holds those commands and ``pose`` the driver's path, so fitting on
it teaches the teacher's answer in the states the student itself reaches. ``driver`` is null when
the teacher drove.

Writing: every ``chunk`` steps the whole recording so far is rewritten atomically (temporary
file, fsync, rename) with ``complete: false``; the last write has ``complete: true``. A killed
recording therefore leaves a valid file holding a whole number of chunks, and a reader never
sees a half-written file.
"""

from __future__ import annotations

import hashlib
import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

import numpy as np

from app.episode import run_episode
from sim import NO_EVENTS, Controller, Simulator
from teacher.npzfile import read_npz, write_npz
from worlds import World, dumps_world

DEMO_FORMAT = "recna-demo"
DEMO_VERSION = 1
DEMO_KEYS = ("inputs", "turn", "pose", "collision", "capture")


class DemoFileError(ValueError):
    """A demonstration file is missing, corrupt, truncated, foreign or inconsistent (one line)."""


@dataclass(frozen=True)
class Demo:
    inputs: np.ndarray      # (T, 34) float32
    turn: np.ndarray        # (T,) float32
    pose: np.ndarray        # (T, 3) float64
    collision: np.ndarray   # (T,) bool
    capture: np.ndarray     # (T,) bool
    meta: dict

    @property
    def steps(self) -> int:
        return int(self.turn.shape[0])

    @property
    def complete(self) -> bool:
        return bool(self.meta.get("complete", False))

    @property
    def distances(self) -> np.ndarray:
        return self.inputs[:, : self.inputs.shape[1] // 2]

    @property
    def colours(self) -> np.ndarray:
        return self.inputs[:, self.inputs.shape[1] // 2:]


def world_sha256(world: World) -> str:
    """The checksum of the world's canonical JSON (what ``save_world`` would write)."""
    return hashlib.sha256(dumps_world(world).encode("utf-8")).hexdigest()


def record_demo(sim: Simulator, teacher: Controller, steps: int, rng: np.random.Generator,
                out_path: str | os.PathLike, *, meta_extra: dict[str, Any] | None = None,
                chunk: int = 5000, progress: Callable[[int], None] | None = None,
                should_stop: Callable[[], bool] | None = None,
                driver: Controller | None = None) -> Path:
    """Run the frozen ``teacher`` for ``steps`` steps and save the demonstration to ``out_path``.

    Args:
        rng: the simulator's generator (the teacher holds its own).
        driver: if given, this controller moves the robot and the teacher only labels: ``turn[t]``
            is what the teacher commands on observation t (module docstring).
        meta_extra: merged into the metadata (e.g. ``{"seed": 3}``); its keys win.
        chunk: rewrite the file (atomically) with everything so far every ``chunk`` steps.
        progress: called with the number of steps done.
        should_stop: polled now and then; True ends the recording early (the file is complete,
            with fewer steps).

    Returns:
        The path written.
    """
    if steps < 1 or chunk < 1:
        raise ValueError(f"steps and chunk must be positive, got {steps}, {chunk}")
    if getattr(teacher, "learning", False):
        raise ValueError("record_demo needs a frozen teacher (learning=False); use teacher.frozen()")
    n = sim.params.n_sensors
    inputs = np.empty((steps, 2 * n), dtype=np.float32)
    turns = np.empty(steps, dtype=np.float32)
    poses = np.empty((steps, 3), dtype=np.float64)
    collision = np.zeros(steps, dtype=bool)
    capture = np.zeros(steps, dtype=bool)

    label = None
    if driver is not None:
        from app.compare import TeacherShadow

        label = TeacherShadow(teacher, steps)

    def watch(t, state, observation, turn, events, new_state):
        inputs[t, :n] = observation.distance
        inputs[t, n:] = observation.colour
        if label is None:
            turns[t] = turn
        else:
            label(t, state, observation, turn, events, new_state)
            turns[t] = label.turns[t]
        poses[t, 0] = state.x
        poses[t, 1] = state.y
        poses[t, 2] = state.heading
        if events is not NO_EVENTS:
            collision[t] = events.collision
            capture[t] = bool(events.captures)

    meta = {"format": DEMO_FORMAT, "format_version": DEMO_VERSION, "world": sim.world.name,
            "world_sha256": world_sha256(sim.world), "seed": None,
            "teacher": getattr(teacher, "name", type(teacher).__name__),
            "teacher_sha256": getattr(teacher, "source_sha256", None),
            "teacher_steps_learned": getattr(teacher, "steps_learned", None),
            "driver": None if driver is None else getattr(driver, "name", type(driver).__name__),
            "driver_sha256": None if driver is None else getattr(driver, "source_sha256", None),
            "robot": sim.params.to_dict(), "requested_steps": int(steps), "chunk": int(chunk)}
    meta.update(meta_extra or {})
    out_path = Path(out_path)

    def write(done: int, complete: bool) -> None:
        write_npz(out_path, {**meta, "steps": done, "complete": complete},
                  inputs=inputs[:done], turn=turns[:done], pose=poses[:done],
                  collision=collision[:done], capture=capture[:done])

    def on_progress(done: int) -> None:
        if done % chunk == 0 and done < steps:
            write(done, False)
        if progress is not None:
            progress(done)

    result = run_episode(sim, driver or teacher, steps, rng, watchers=(watch,), progress=on_progress,
                         progress_every=math.gcd(chunk, 1000), should_stop=should_stop)
    write(result.steps, True)
    if progress is not None and result.steps % math.gcd(chunk, 1000):
        progress(result.steps)
    return out_path


def load_demo(path: str | os.PathLike) -> Demo:
    """Load and validate a demonstration file.

    Raises:
        DemoFileError: ``<path>: <problem>`` on one line (missing, corrupt, truncated, foreign,
            wrong keys, shapes or dtypes).
    """
    name = str(path)
    arrays, meta = read_npz(path, DemoFileError)
    if meta.get("format") != DEMO_FORMAT:
        raise DemoFileError(f"{name}: not a demonstration file (format {meta.get('format')!r}, expected {DEMO_FORMAT!r})")
    if meta.get("format_version") != DEMO_VERSION:
        raise DemoFileError(f"{name}: unsupported demonstration format version {meta.get('format_version')!r} "
                            f"(this program reads version {DEMO_VERSION})")
    missing = [k for k in DEMO_KEYS if k not in arrays]
    extra = sorted(set(arrays) - set(DEMO_KEYS))
    if missing or extra:
        raise DemoFileError(f"{name}: " + "; ".join(
            ([f"missing array(s) {', '.join(missing)}"] if missing else []) +
            ([f"unexpected array(s) {', '.join(extra)}"] if extra else [])))
    inputs = arrays["inputs"]
    if inputs.ndim != 2 or inputs.shape[1] % 2 or inputs.shape[1] == 0:
        raise DemoFileError(f"{name}: 'inputs' must have shape (T, 2n), got {inputs.shape}")
    t = inputs.shape[0]
    expect = {"inputs": ((t, inputs.shape[1]), np.float32), "turn": ((t,), np.float32),
              "pose": ((t, 3), np.float64), "collision": ((t,), np.bool_), "capture": ((t,), np.bool_)}
    for key, (shape, dtype) in expect.items():
        a = arrays[key]
        if a.shape != shape or a.dtype != dtype:
            raise DemoFileError(f"{name}: '{key}' must be {np.dtype(dtype).name} of shape {shape}, "
                                f"got {a.dtype.name} {a.shape}")
    for key in ("inputs", "turn", "pose"):
        if not np.all(np.isfinite(arrays[key])):
            raise DemoFileError(f"{name}: '{key}' holds non-finite values")
    steps = meta.get("steps")
    if steps != t:
        raise DemoFileError(f"{name}: meta says {steps!r} steps but the arrays hold {t}")
    robot = meta.get("robot") or {}
    n_sensors = robot.get("n_sensors", inputs.shape[1] // 2)
    if inputs.shape[1] != 2 * n_sensors:
        raise DemoFileError(f"{name}: 'inputs' has {inputs.shape[1]} columns, expected {2 * n_sensors}")
    return Demo(inputs=inputs, turn=arrays["turn"], pose=arrays["pose"], collision=arrays["collision"],
                capture=arrays["capture"], meta=meta)


def describe(demo: Demo) -> str:
    m = demo.meta
    return (f"{demo.steps:,} steps in {m.get('world')} (seed {m.get('seed')}), "
            f"{int(demo.collision.sum())} collisions, {int(demo.capture.sum())} capture steps, "
            f"{'complete' if demo.complete else 'incomplete'}"
            + (f", driven by {m['driver']} and labelled by the teacher" if m.get("driver") else ""))


__all__ = ["DEMO_FORMAT", "DEMO_KEYS", "DEMO_VERSION", "Demo", "DemoFileError", "describe",
           "load_demo", "record_demo", "world_sha256"]
