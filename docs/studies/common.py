"""What the study scripts share: a teacher and its demonstration per learning seed, cached."""

from __future__ import annotations

import argparse
import os
import tempfile
from pathlib import Path


def teacher_and_demo(world: str, seed: int, learn_steps: int, demo_steps: int, cache: Path) -> tuple[Path, Path]:
    """INASY learns ``learn_steps`` in ``world`` from generators of ``seed``; its demonstration
    (``demo_steps``, seed + 5) is recorded. Both files are cached in ``cache`` by their settings."""
    from app.demo import record_demo
    from app.episode import run_generators
    from app.learn import learn
    from sim import Simulator
    from teacher import Inasy, InasyParams, load_teacher, save_teacher
    from worlds import load_world

    cache.mkdir(parents=True, exist_ok=True)
    teacher = cache / f"teacher_{world}_s{seed}_l{learn_steps}.npz"
    demo = cache / f"demo_{world}_s{seed}_l{learn_steps}_d{demo_steps}.npz"
    sim = Simulator(load_world(world))
    if not teacher.exists():
        sim_rng, ctrl_rng = run_generators(seed)
        inasy = Inasy(InasyParams(), rng=ctrl_rng)
        learn(sim, inasy, learn_steps, sim_rng)
        save_teacher(inasy, teacher, seed=seed, world_name=world, steps_learned=learn_steps)
    if not demo.exists():
        sim_rng, ctrl_rng = run_generators(seed + 5)
        record_demo(sim, load_teacher(teacher, rng=ctrl_rng), demo_steps, sim_rng, demo)
    return teacher, demo


def one_blas_thread() -> None:
    """Worker processes share the two cores; one BLAS thread each."""
    for name in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(name, "1")


def add_run_arguments(parser: argparse.ArgumentParser, *, seeds: str, learn_steps: int) -> None:
    """The options every study has: learning seeds, step counts of teacher and demonstration, the
    cache folder and the number of worker processes."""
    parser.add_argument("--seeds", default=seeds, help=f"learning seeds, comma-separated (default {seeds})")
    parser.add_argument("--learn-steps", type=int, default=learn_steps)
    parser.add_argument("--demo-steps", type=int, default=30_000)
    parser.add_argument("--cache", type=Path, default=Path(tempfile.gettempdir()) / "recna-studies")
    parser.add_argument("--workers", type=int, default=2)
