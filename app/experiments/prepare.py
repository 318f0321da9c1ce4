"""Stage one of an experiment: a teacher learns in a world, then a frozen copy is recorded."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import numpy as np

from app.recording.demo import record_demo
from app.seeds import label_generator
from app.seeds import run_generators
from app.recording.learn import learn
from sim import RobotParams, Simulator
from teacher import Inasy, InasyParams, save_teacher
from worlds import load_world


def teach_and_record(world: str, *, learn_steps: int, demo_steps: int, seed: int, demo_seed: int,
                     out_dir: str, label_samples: int = 0, teacher_params: dict[str, Any] | None = None,
                     second_demo_seed: int | None = None, robot: dict[str, Any] | None = None) -> dict[str, Any]:
    """Learn from scratch for ``learn_steps``, save the teacher, record ``demo_steps``.

    With ``label_samples`` > 0 the demonstration also holds noise-averaged labels
    (``app.recording.demo.record_demo``). Seeds (each a role of ``app.seeds``): learning uses
    ``seed``, the recording ``demo_seed`` (its labels ``label_generator(demo_seed)``), and with
    ``second_demo_seed`` a second demonstration of the same length by the same frozen teacher is
    recorded (``second_demo_<world>.npz``, for held-out errors; with the same ``label_samples``,
    so a network is also scored against held-out targets of the kind it was fitted to). ``teacher_params`` overrides
    ``InasyParams``' defaults, ``robot`` ``RobotParams``' (``RobotParams.from_overrides``: the
    simulator of learning and both recordings; written into the teacher's meta, the
    recordings keep every field of it). Returns the file paths, the learning curve (collisions and captures
    per 1000 steps) and the time taken.
    """
    out = Path(out_dir)
    sim = Simulator(load_world(world), RobotParams.from_overrides(robot))
    started = time.perf_counter()
    sim_rng, ctrl_rng = run_generators(seed)
    inasy = Inasy(InasyParams.from_dict(dict(teacher_params or {})), rng=ctrl_rng)
    curve = learn(sim, inasy, learn_steps, sim_rng)
    learn_seconds = time.perf_counter() - started
    teacher_path = out / f"teacher_{world}.npz"
    save_teacher(inasy, teacher_path, seed=seed, world_name=world, steps_learned=learn_steps,
                 extra={"robot": sim.params.to_dict()})
    started = time.perf_counter()
    demo_path = _record(sim, teacher_path, demo_steps, demo_seed, out / f"demo_{world}.npz", label_samples)
    second = None if second_demo_seed is None else str(
        _record(sim, teacher_path, demo_steps, second_demo_seed, out / f"second_demo_{world}.npz", label_samples))
    from app.recording.demo import load_demo

    demo = load_demo(demo_path)
    return {"world": world, "teacher": str(teacher_path), "demo": str(demo_path), "second_demo": second,
            "learn_steps": learn_steps, "demo_steps": demo_steps, "seed": seed,
            "learning_curve": curve.summary(), "learn_seconds": learn_seconds,
            "record_seconds": time.perf_counter() - started,
            "demo_collisions": int(np.sum(demo.collision)), "demo_captures": int(np.sum(demo.capture))}



def _record(sim: Simulator, teacher_path: Path, steps: int, seed: int, path: Path, label_samples: int) -> Path:
    from teacher import load_teacher

    sim_rng, ctrl_rng = run_generators(seed)
    frozen = load_teacher(teacher_path, rng=ctrl_rng)
    return record_demo(sim, frozen, steps, sim_rng, path, meta_extra={"experiment": "reproduce", "seed": seed},
                       label_samples=label_samples, label_rng=label_generator(seed) if label_samples else None)
