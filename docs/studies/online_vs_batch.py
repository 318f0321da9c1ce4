"""Batch fit vs online learning vs online learning with hand-over: E1 and E2 collisions.

For each root seed, INASY learns E1 (``--learn-steps``) and then, on the same teacher and the
same run (one seed: the same path, inputs and labels), three students are made:

* batch: the recorded demonstration of ``--demo-steps`` fitted by ridge regression (``recna
  fit`` with ``recna reproduce``'s settings: RECNA1, input scaling 5, noise-averaged labels over
  16 sensings, turns of at least 10 degrees fitted as +-35);
* online: ``recna learn-online`` for the same steps with the same settings (the teacher drives);
* hand-over: ``recna learn-online`` for twice the steps, handing over to the student half way
  (the teacher labels as a shadow while the student drives and the readout goes on learning).

Every student is the same random network (seed 0, index 0) and is tested, frozen, in
``--tests`` runs of ``--test-steps`` in E1 and in E2 (the same test runs for the three). Every
seed of a role is a named child of the root seed (:func:`role_seed`). Prints one line per root
seed, then a Markdown table of collisions per 10,000 steps: mean over root seeds with a 95 %
t-interval, and each online variant's paired difference from batch with its interval.

    .venv/bin/python docs/studies/online_vs_batch.py --seeds 1,2,3,4,5,6
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import sys
import tempfile
import zlib
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))
from docs.studies.common import one_blas_thread  # noqa: E402

SETTINGS = {"config": "RECNA1", "input_scaling": 5.0, "labels": "mean", "extend_saturated": 35.0,
            "extend_from": 10.0}
VARIANTS = ("batch", "online", "hand-over")
WORLDS = ("E1", "E2")


def role_seed(root: int, role: str) -> int:
    """The seed of one role of a root seed: a SeedSequence child keyed by the role's name."""
    child = np.random.SeedSequence(root, spawn_key=(zlib.crc32(role.encode()),))
    return int(child.generate_state(1)[0])


def learn_online_cli(teacher: str, steps: int, seed: int, out: str, label_samples: int,
                     hand_over_at: int | None) -> dict:
    from app.cli import main

    argv = ["learn-online", "--world", "E1", "--teacher", teacher, "--steps", str(steps), "--seed", str(seed),
            "--out", out, "--label-samples", str(label_samples), "--input-scaling", str(SETTINGS["input_scaling"]),
            "--extend-saturated", str(SETTINGS["extend_saturated"]), "--extend-from", str(SETTINGS["extend_from"]),
            "--json"]
    if hand_over_at is not None:
        argv += ["--hand-over-at", str(hand_over_at)]
    buffer = io.StringIO()
    with contextlib.redirect_stdout(buffer):
        code = main(argv)
    if code != 0:
        raise RuntimeError(f"recna learn-online failed ({code})")
    return json.loads(buffer.getvalue().strip().splitlines()[-1])


def one_root_seed(job) -> dict:
    root, learn_steps, demo_steps, label_samples, tests, test_steps, cache = job
    from app.experiments.prepare import teach_and_record
    from app.experiments.trials import drive_trial, fit_model

    folder = Path(cache) / f"online_vs_batch_root{root}_l{learn_steps}_d{demo_steps}_k{label_samples}"
    folder.mkdir(parents=True, exist_ok=True)
    run_seed = role_seed(root, "demonstration")
    made = teach_and_record("E1", learn_steps=learn_steps, demo_steps=demo_steps, seed=role_seed(root, "teach"),
                            out_dir=str(folder), demo_seed=run_seed, label_samples=label_samples)
    models = {name: str(folder / f"{name}.npz") for name in VARIANTS}
    fitted = fit_model(made["demo"], SETTINGS, seed=0, index=0, out_path=models["batch"])
    online = learn_online_cli(made["teacher"], demo_steps, run_seed, models["online"], label_samples, None)
    hand_over = learn_online_cli(made["teacher"], 2 * demo_steps, run_seed, models["hand-over"], label_samples,
                                 demo_steps)
    collisions = {name: {world: [drive_trial(world, path, steps=test_steps, seed=role_seed(root, f"test {world} {k}"))
                                 ["collisions"] for k in range(tests)] for world in WORLDS}
                  for name, path in models.items()}
    return {"root": root, "collisions": collisions, "batch_nmse": fitted["nmse"],
            "demo_collisions": made["demo_collisions"],
            "online_final_rolling_nmse": online["final_rolling_nmse"],
            "online_teacher_collisions": online["collisions_teacher_driving"],
            "hand_over_final_rolling_nmse": hand_over["final_rolling_nmse"],
            "hand_over_student_collisions": hand_over["collisions_student_driving"],
            "hand_over_student_steps": hand_over["steps_student_driving"],
            "online_steps_per_second": online["steps_per_second"]}


def mean_interval(values: list[float]) -> tuple[float, float, float]:
    """Mean and its 95 % t-interval over the root seeds."""
    from scipy import stats

    values = np.asarray(values, dtype=np.float64)
    mean = float(values.mean())
    if len(values) < 2:
        return mean, float("nan"), float("nan")
    half = float(stats.t.ppf(0.975, len(values) - 1) * values.std(ddof=1) / np.sqrt(len(values)))
    return mean, mean - half, mean + half


def table(rows: list[dict], test_steps: int) -> str:
    """The table of docs/online.md, "Batch vs online vs online with hand-over", from the per-seed rows."""
    per_10k = 10_000 / test_steps

    def rate(row, name, world):
        return float(np.mean(row["collisions"][name][world])) * per_10k

    lines = ["| collisions per 10,000 steps | batch fit | online | online + hand-over |", "|---|---|---|---|"]
    for world in WORLDS:
        cells = []
        for name in VARIANTS:
            mean, low, high = mean_interval([rate(r, name, world) for r in rows])
            cells.append(f"{mean:.2f} [{low:.2f}, {high:.2f}]")
        lines.append(f"| {world}: mean over {len(rows)} seeds [95 % t-interval] | " + " | ".join(cells) + " |")
        diffs = ["-"]
        for name in VARIANTS[1:]:
            mean, low, high = mean_interval([rate(r, name, world) - rate(r, "batch", world) for r in rows])
            diffs.append(f"{mean:+.2f} [{low:+.2f}, {high:+.2f}]")
        lines.append(f"| {world}: paired difference from batch | " + " | ".join(diffs) + " |")
    runs = sum(len(rows[0]["collisions"]["batch"][w]) for w in WORLDS) // len(WORLDS) * len(rows)
    totals = [" / ".join(str(sum(sum(r["collisions"][name][w]) for r in rows)) for w in WORLDS) for name in VARIANTS]
    lines.append(f"| collisions in all {runs} test runs ({runs * test_steps:,} steps), {' / '.join(WORLDS)} | "
                 + " | ".join(totals) + " |")
    return "\n".join(lines)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", default="1,2,3,4,5,6", help="root seeds, comma-separated (default 1-6)")
    ap.add_argument("--learn-steps", type=int, default=30_000)
    ap.add_argument("--demo-steps", type=int, default=30_000)
    ap.add_argument("--label-samples", type=int, default=16)
    ap.add_argument("--tests", type=int, default=3, help="test runs per student and world (default 3)")
    ap.add_argument("--test-steps", type=int, default=10_000)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--cache", type=Path, default=Path(tempfile.gettempdir()) / "recna-studies",
                    help="folder for the teachers, demonstrations and students (rewritten)")
    args = ap.parse_args(argv)
    one_blas_thread()
    seeds = [int(s) for s in args.seeds.split(",")]
    jobs = [(s, args.learn_steps, args.demo_steps, args.label_samples, args.tests, args.test_steps, str(args.cache)) for s in seeds]
    with ProcessPoolExecutor(args.workers) as pool:
        rows = list(pool.map(one_root_seed, jobs))
    for row in rows:
        print(json.dumps(row, sort_keys=True), flush=True)
    print(table(rows, args.test_steps))


if __name__ == "__main__":
    main()
