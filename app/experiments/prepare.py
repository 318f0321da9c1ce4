"""Stage one of an experiment: a teacher learns in a world, then a frozen copy is recorded."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import numpy as np

from app.demo import label_generator, record_demo
from app.episode import run_generators
from app.learn import learn
from sim import Simulator
from teacher import Inasy, save_teacher
from worlds import load_world


def teach_and_record(world: str, *, learn_steps: int, demo_steps: int, seed: int,
                     out_dir: str, demo_seed: int | None = None, label_samples: int = 0) -> dict[str, Any]:
    """Learn from scratch for ``learn_steps``, save the teacher, record ``demo_steps``.

    With ``label_samples`` > 0 the demonstration also holds noise-averaged labels
    (``app.demo.record_demo``). Seeds: learning uses ``seed``, the recording ``demo_seed``
    (default ``seed + 1``, its labels ``label_generator(demo_seed)``). Returns the
    file paths, the learning curve (collisions and captures per 1000 steps) and the time taken.
    """
    out = Path(out_dir)
    sim = Simulator(load_world(world))
    started = time.perf_counter()
    sim_rng, ctrl_rng = run_generators(seed)
    inasy = Inasy(rng=ctrl_rng)
    curve = learn(sim, inasy, learn_steps, sim_rng)
    learn_seconds = time.perf_counter() - started
    teacher_path = out / f"teacher_{world}.npz"
    save_teacher(inasy, teacher_path, seed=seed, world_name=world, steps_learned=learn_steps)
    started = time.perf_counter()
    demo_seed = seed + 1 if demo_seed is None else demo_seed
    sim_rng, ctrl_rng = run_generators(demo_seed)
    from teacher import load_teacher

    frozen = load_teacher(teacher_path, rng=ctrl_rng)
    demo_path = out / f"demo_{world}.npz"
    record_demo(sim, frozen, demo_steps, sim_rng, demo_path,
                meta_extra={"experiment": "reproduce", "world": world},
                label_samples=label_samples, label_rng=label_generator(demo_seed) if label_samples else None)
    from app.demo import load_demo

    demo = load_demo(demo_path)
    return {"world": world, "teacher": str(teacher_path), "demo": str(demo_path),
            "learn_steps": learn_steps, "demo_steps": demo_steps, "seed": seed,
            "learning_curve": curve.summary(), "learn_seconds": learn_seconds,
            "record_seconds": time.perf_counter() - started,
            "demo_collisions": int(np.sum(demo.collision)), "demo_captures": int(np.sum(demo.capture))}

