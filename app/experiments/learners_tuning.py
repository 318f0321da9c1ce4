"""``recna study learners --tune``: choose each learner's hyperparameters from its grid
(``app.experiments.learners_grid``) on held-out demonstrations of the tuning root seeds.

Every grid point of every tuned name is fitted (instance 0) on the E1 and on the E3
demonstration of each tuning seed and scored by its held-out NMSE (the turns on the second
demonstration of the same teacher against its commands); the score of a point is the mean over
worlds and seeds, and the lowest score wins. No closed-loop test runs. Writes ``tuning.json`` and
``tuning.md``.
"""

from __future__ import annotations

import json
import time
import zlib
from concurrent.futures import Executor
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np

from app.experiments.ablation import collect
from app.experiments.jobcache import JobCache
from app.experiments.learner_trials import learner_trial
from app.experiments.learners_grid import BASE, GRID
from app.experiments.learners_study import LearnersPlan, prepare
from app.seeds import role_seed
from recna_files.fileio import atomic_write_bytes


def run_tuning(out_dir: str | Path, plan: LearnersPlan, seeds: Sequence[int], executor: Executor, *,
               names: Sequence[str] = tuple(GRID), progress: Callable | None = None) -> dict[str, Any]:
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    tell = progress or (lambda *_: None)
    started = time.perf_counter()
    prep = prepare(out, plan, seeds, executor, tell)
    cache, jobs, keys = JobCache(out / "runs" / "jobs"), {}, {}
    for name in names:
        learner, fixed = BASE[name]
        for g, point in enumerate(GRID[name]):
            for root in seeds:
                for world, w in (("E1", 1), ("E3", 3)):
                    if learner == "esn":
                        seed = role_seed(root, f"networks {world}", 0)
                    else:
                        seed = role_seed(root, "learners init", zlib.crc32(learner.encode()), w, 0)
                    p = prep[root, world]
                    kwargs = dict(demo=p["demo"], labels="commanded", seed=seed, index=0, washout=plan.washout, tests=[],
                                  heldout=p["second_demo"])
                    key = json.dumps(["learner_trial", {"learner": learner, "params": {**fixed, **point}}, kwargs],
                                     sort_keys=True, default=str)
                    keys[name, g, root, world] = key
                    if key not in jobs:
                        jobs[key] = cache.get(key) or executor.submit(
                            learner_trial, {"learner": learner, "params": {**fixed, **point}}, **kwargs)
    done = collect(jobs, "tuning", tell, cache)
    table: dict[str, Any] = {"seeds": list(seeds), "plan": {k: getattr(plan, k) for k in
                                                            ("learn_e1_steps", "learn_e3_steps", "demo_steps", "washout")},
                             "criterion": "mean held-out NMSE over E1 and E3 and the tuning seeds (lowest wins)",
                             "learners": {}}
    for name in names:
        points = []
        for g, point in enumerate(GRID[name]):
            scores = [done[keys[name, g, r, w]]["nmse_heldout"] for r in seeds for w in ("E1", "E3")]
            fits = [done[keys[name, g, r, w]]["fit_seconds"] for r in seeds for w in ("E1", "E3")]
            points.append({"params": point, "score": float(np.mean(scores)), "scores": scores,
                           "fit_seconds": float(np.mean(fits))})
        best = min(range(len(points)), key=lambda i: points[i]["score"])
        table["learners"][name] = {"points": points, "chosen": points[best]["params"]}
    table["seconds"] = round(time.perf_counter() - started, 1)
    atomic_write_bytes(out / "tuning.json", (json.dumps(table, indent=2, default=list) + "\n").encode())
    atomic_write_bytes(out / "tuning.md", (render_tuning(table) + "\n").encode())
    return table


def render_tuning(table: dict[str, Any]) -> str:
    lines = ["# The learners' hyperparameters, chosen on the tuning root seeds", "",
             f"Tuning root seeds {', '.join(map(str, table['seeds']))} (never test seeds); {table['seconds']} s. "
             f"Criterion: {table['criterion']}. Demonstrations of {table['plan']['demo_steps']} steps, washout "
             f"{table['plan']['washout']}; 4 grid points per learner.", "",
             "| learner | hyperparameters | score (held-out NMSE) | fit seconds | chosen |", "|---|---|---|---|---|"]
    for name, entry in table["learners"].items():
        for p in entry["points"]:
            chosen = "yes" if p["params"] == entry["chosen"] else ""
            text = ", ".join(f"{k} {v}" for k, v in p["params"].items())
            lines.append(f"| {name} | {text} | {p['score']:.4f} | {p['fit_seconds']:.2f} | {chosen} |")
    return "\n".join(lines)
