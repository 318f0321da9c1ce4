"""What the study scripts share: a teacher and its demonstration per learning seed, cached."""

from __future__ import annotations

import argparse
import os
import tempfile
from pathlib import Path


def teacher_and_demo(world: str, seed: int, learn_steps: int, demo_steps: int, cache: Path,
                     label_samples: int = 0) -> tuple[Path, Path]:
    """INASY learns ``learn_steps`` in ``world`` from generators of ``seed``; its demonstration
    (``demo_steps``, seed + 5, with noise-averaged labels over ``label_samples`` sensings if > 0)
    is recorded (``teach_and_record``). Both files are cached in a folder of ``cache`` named by
    these settings."""
    from app.experiments.prepare import teach_and_record

    folder = cache / (f"{world}_s{seed}_l{learn_steps}_d{demo_steps}" + (f"_k{label_samples}" if label_samples else ""))
    teacher, demo = folder / f"teacher_{world}.npz", folder / f"demo_{world}.npz"
    if not (teacher.exists() and demo.exists()):
        folder.mkdir(parents=True, exist_ok=True)
        teach_and_record(world, learn_steps=learn_steps, demo_steps=demo_steps, seed=seed,
                         out_dir=str(folder), demo_seed=seed + 5, label_samples=label_samples)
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
    parser.add_argument("--label-samples", type=int, default=16,
                        help="noise-averaged labels over K sensings in each demonstration (default 16; "
                             "a setting fits them with {\"labels\": \"mean\"})")
    parser.add_argument("--cache", type=Path, default=Path(tempfile.gettempdir()) / "recna-studies")
    parser.add_argument("--workers", type=int, default=2)
