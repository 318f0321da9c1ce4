"""E1 students: reservoir settings x teachers x networks -> E1 and E2 collisions.

For each learning seed, INASY learns E1 and records a demonstration; each setting is fitted as
``--nets`` random networks (index 0..nets-1) on it, and each network is tested twice for
``--test-steps`` in E1 (seeds s*1000+100+k, s*1000+200+k) and once in E2 (s*1000+300+k).
Prints one line per setting: E1 collisions in total and per teacher, networks with any, E2 mean.

    .venv/bin/python docs/studies/e1_students.py --seeds 1,2,3,4 --nets 5 \\
        --settings '[{}, {"state_noise": 0.1}, {"config": "RECNA3"}]'

A setting is a ``recna sweep``-style dict on top of ``{"config": "RECNA1", "input_scaling": 3}``
(``docs/reservoir.md``, "E1: the student's collision floor", gives its numbers with the defaults:
30,000 learning and demonstration steps, 10,000-step tests).
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))
from app.experiments.executors import exit_with_parent  # noqa: E402
from docs.studies.common import add_run_arguments, one_blas_thread, teacher_and_demo  # noqa: E402

BASE = {"config": "RECNA1", "input_scaling": 3.0}


def trial(job):
    setting, seed, k, demo, test_steps = job
    from app.experiments.trials import drive_trial, fit_model

    model = str(Path(tempfile.mkdtemp()) / "m.npz")
    fit_model(demo, {**BASE, **setting}, seed=0, index=k, out_path=model)
    e1 = sum(drive_trial("E1", model, steps=test_steps, seed=seed * 1000 + q + k)["collisions"] for q in (100, 200))
    e2 = drive_trial("E2", model, steps=test_steps, seed=seed * 1000 + 300 + k)["collisions"]
    return seed, e1, e2


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_run_arguments(ap, seeds="1,2,3,4", learn_steps=30_000)
    ap.add_argument("--nets", type=int, default=5)
    ap.add_argument("--first-net", type=int, default=0, help="index of the first network (default 0)")
    ap.add_argument("--settings", default="[{}]", help="a JSON list of setting dicts")
    ap.add_argument("--test-steps", type=int, default=10_000)
    args = ap.parse_args(argv)
    one_blas_thread()
    seeds = [int(s) for s in args.seeds.split(",")]
    settings = json.loads(args.settings)
    demos = {s: str(teacher_and_demo("E1", s, args.learn_steps, args.demo_steps, args.cache, args.label_samples)[1]) for s in seeds}
    with ProcessPoolExecutor(args.workers, initializer=exit_with_parent) as pool:
        for setting in settings:
            rows = list(pool.map(trial, [(setting, s, k, demos[s], args.test_steps)
                                         for s in seeds for k in range(args.first_net, args.first_net + args.nets)]))
            per_teacher = {s: sum(e1 for ss, e1, _ in rows if ss == s) for s in seeds}
            print(json.dumps(setting), "E1 collisions", sum(per_teacher.values()), per_teacher,
                  "networks with any", sum(1 for _, e1, _ in rows if e1), "/", len(rows),
                  "E2 mean %.2f" % (sum(e2 for *_, e2 in rows) / len(rows)), flush=True)


if __name__ == "__main__":
    main()
