"""``recna study learners``: is the reservoir worth it? RECNA against the field's imitation learners.

Per root seed one E1 teacher and one E3 teacher (the paper's, without the fixed escape side)
learn and record a demonstration each (``demo_steps``, with noise-averaged labels beside the
commands), and a second E1 and E3 demonstration by the same teachers is held out; the roles are
the ablation's (``learn E1``, ``demo E1``, ``second demo E1``, ...), so these are the ablation's
paper-method teachers. Every row (:data:`ROWS`) fits the same demonstrations (the commanded
labels; the row ``RECNA1 lab labels`` the noise-averaged ones, as a reference), ``instances``
instances each (an ESN's network k of the ``networks E1``/``networks E3`` role; another learner's
initial weights from the ``learners init`` role), and instance k of every row meets the same test
streams: ``test E1`` (k) and ``test E2`` (k) with the E1 model, ``test E3`` (k) and ``learners
test E4`` (k) with the E3 model (E4: a world no demonstration was recorded in). A ``... DAgger``
row adds ``dagger_rounds`` rounds of data aggregation in the demonstration's world
(``app.recording.dagger``: the student drives ``dagger_steps`` steps under the ``learners
dagger`` role, the teacher labels). Per root seed a metric is the mean over instances; intervals
are 95 % percentile bootstraps over root seeds (``app.experiments.ablation.bootstrap_interval``),
and every row's difference from RECNA1 is paired by root seed. Finished jobs are kept under
``DIR/runs`` (``app.experiments.jobcache``), so an interrupted or extended run resumes.
"""

from __future__ import annotations

import json
import time
import zlib
from concurrent.futures import Executor
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np

from app.experiments.ablation import collect, bootstrap_interval, resampler
from app.experiments.jobcache import JobCache, record_launch
from app.experiments.learner_trials import learner_trial
from app.experiments.learners_grid import TUNING_SEEDS, tuned_params
from app.experiments.prepare import teach_and_record
from app.seeds import role_seed
from recna_files.fileio import atomic_write_bytes

Progress = Callable[[str, int, int, str], None]
BASE_ROW = "RECNA1"


@dataclass(frozen=True)
class Row:
    name: str
    tuned: str          # the tuned name in app.experiments.learners_grid
    labels: str = "commanded"
    dagger: bool = False
    what: str = ""


_PLAIN = {"RECNA1": "the paper's reservoir, 400 units, leak 1 (ridge readout)",
          "RECNA3": "the paper's reservoir, 600 units, leaks 0.1 / 0.5 / 1",
          "mlp": "behaviour cloning: an MLP on the 34 current inputs (scikit-learn)",
          "mlp-window": "behaviour cloning: an MLP on the last k inputs (scikit-learn)",
          "gru": "a GRU trained by truncated BPTT (PyTorch)"}
ROWS: dict[str, Row] = {r.name: r for r in (
    Row("RECNA1", "RECNA1", what=_PLAIN["RECNA1"]),
    Row("RECNA1 lab labels", "RECNA1", labels="mean",
        what="RECNA1 fitted on the lab's noise-averaged labels (a reference: the simulator as an oracle)"),
    Row("RECNA3", "RECNA3", what=_PLAIN["RECNA3"]),
    Row("mlp", "mlp", what=_PLAIN["mlp"]), Row("mlp-window", "mlp-window", what=_PLAIN["mlp-window"]),
    Row("gru", "gru", what=_PLAIN["gru"]),
    Row("features-only", "features-only",
        what="memory control: RECNA1's reservoir with W = 0 (nonlinear features of the current inputs, no memory)"),
    Row("delay-line-10", "delay-line-10", what="memory control: a ridge readout on the last 10 inputs, no reservoir"),
    Row("delay-line-30", "delay-line-30", what="memory control: a ridge readout on the last 30 inputs, no reservoir"),
    *(Row(f"{n} DAgger", n, dagger=True, what=f"{n} with 2 DAgger rounds (the student drives, the teacher labels)")
      for n in ("RECNA1", "RECNA3", "mlp", "mlp-window", "gru")))}


@dataclass(frozen=True)
class LearnersPlan:
    """Sizes of one root seed's share (the issue's by default; the committed run states its cuts).

    Attributes:
        instances: fitted instances per row and world; instance k of every row meets test stream k.
        short_test_steps: each E1, E2 and E4 test; e3_test_steps: each E3 test.
        dagger_rounds / dagger_steps: DAgger rounds of a ``... DAgger`` row and the steps the student
            drives in each.
        dagger_worlds: the worlds whose model a ``... DAgger`` row aggregates data for; in the
            others it is its base row's model (the same job, run once).
    """

    learn_e1_steps: int = 30_000
    learn_e3_steps: int = 60_000
    demo_steps: int = 30_000
    label_samples: int = 16
    short_test_steps: int = 10_000
    e3_test_steps: int = 50_000
    instances: int = 4
    dagger_rounds: int = 2
    dagger_steps: int = 10_000
    dagger_worlds: tuple[str, ...] = ("E1", "E3")
    washout: int = 100
    bootstrap: int = 10_000


QUICK_LEARNERS = LearnersPlan(learn_e1_steps=3000, learn_e3_steps=4000, demo_steps=1500, label_samples=2,
                              short_test_steps=300, e3_test_steps=600, instances=1, dagger_steps=400, bootstrap=500)

#: The default rows: every learner, the lab-labels reference, DAgger for RECNA1 and the learner
#: with the lowest tuning score among the others (docs/learners.md).
DEFAULT_ROWS = ("RECNA1", "RECNA1 lab labels", "RECNA3", "mlp", "mlp-window", "gru", "RECNA1 DAgger", "mlp DAgger")


def check_rows(names: Sequence[str], seeds: Sequence[int]) -> list[str]:
    """The rows to run (ValueError for an unknown one or a tuning seed among ``seeds``)."""
    unknown = [n for n in names if n not in ROWS]
    if unknown:
        raise ValueError(f"unknown learner row(s) {', '.join(unknown)}; known: {', '.join(ROWS)}")
    tuning = sorted(set(seeds) & set(TUNING_SEEDS))
    if tuning:
        raise ValueError(f"root seed(s) {', '.join(map(str, tuning))} tuned the hyperparameters; test on others")
    rows = list(dict.fromkeys(names))
    return rows if BASE_ROW in rows else [BASE_ROW, *rows]


def prepare(out: Path, plan: LearnersPlan, seeds: Sequence[int], executor: Executor, tell: Progress) -> dict:
    """Every root seed's teachers and demonstrations (cached under ``out/runs/teachers``)."""
    cache = JobCache(out / "runs" / "teachers")
    teaching = {k: getattr(plan, k) for k in ("learn_e1_steps", "learn_e3_steps", "demo_steps", "label_samples")}
    jobs = {}
    for root in seeds:
        for world in ("E1", "E3"):
            sub = out / "runs" / f"seed_{root}" / world
            sub.mkdir(parents=True, exist_ok=True)
            key = f"{root} {world} {teaching}"
            jobs[key] = cache.get(key) or executor.submit(
                teach_and_record, world, learn_steps=getattr(plan, f"learn_{world.lower()}_steps"),
                demo_steps=plan.demo_steps, seed=role_seed(root, f"learn {world}", 0),
                demo_seed=role_seed(root, f"demo {world}", 0), out_dir=str(sub), label_samples=plan.label_samples,
                teacher_params={"escape_side_after_capture": 0.0},
                second_demo_seed=role_seed(root, f"second demo {world}", 0))
    done = collect(jobs, "teachers", tell, cache)
    return {(root, world): done[f"{root} {world} {teaching}"] for root in seeds for world in ("E1", "E3")}


def row_jobs(submit, plan: LearnersPlan, root: int, prep: dict, row: Row) -> dict[str, list[str]]:
    """Submit one row's instances in both worlds under ``root``; their job keys by world."""
    learner, params = tuned_params(row.tuned)
    spec = {"learner": learner, "params": params}
    tag = zlib.crc32(row.name.encode())
    keys: dict[str, list[str]] = {}
    for world, w in (("E1", 1), ("E3", 3)):
        p = prep[root, world]
        keys[world] = []
        for k in range(plan.instances):
            if learner == "esn":
                seed, index = role_seed(root, f"networks {world}", 0), k
            else:
                seed, index = role_seed(root, "learners init", zlib.crc32(learner.encode()), w, k), 0
            if world == "E1":
                tests = [{"label": "E1", "world": "E1", "steps": plan.short_test_steps, "seed": role_seed(root, "test E1", k),
                          "record": True},
                         {"label": "E2", "world": "E2", "steps": plan.short_test_steps, "seed": role_seed(root, "test E2", k)}]
            else:
                tests = [{"label": "E3", "world": "E3", "steps": plan.e3_test_steps, "seed": role_seed(root, "test E3", k)},
                         {"label": "E4", "world": "E4", "steps": plan.short_test_steps,
                          "seed": role_seed(root, "learners test E4", k)}]
            dagger = None
            if row.dagger and world in plan.dagger_worlds:
                dagger = {"world": world, "teacher": p["teacher"], "rounds": plan.dagger_rounds, "steps": plan.dagger_steps,
                          "seeds": [role_seed(root, "learners dagger", tag, w, k, r) for r in range(plan.dagger_rounds)]}
            keys[world].append(submit(learner_trial, spec, demo=p["demo"], labels=row.labels, seed=seed, index=index,
                                      washout=plan.washout, tests=tests, heldout=p["second_demo"], dagger=dagger))
    return keys


METRICS = ("E1 collisions per 10k", "E2 collisions per 10k", "E3 captures per 100k", "E3 collisions per 100k",
           "E4 captures per 100k", "E4 collisions per 10k", "E1 coverage", "E2 coverage", "E1 roughness (deg/step)",
           "roughness on the held-out path (deg/step)", "NMSE held out, E1", "NMSE held out, E3",
           "fit seconds", "closed-loop us per step")


def seed_metrics(plan: LearnersPlan, done: dict, keys: dict[str, list[str]]) -> dict[str, float]:
    """One root seed's value of every metric (means over instances) for one row."""
    e1, e3 = [done[k] for k in keys["E1"]], [done[k] for k in keys["E3"]]

    def tests(fits, label):
        return [t for f in fits for t in f["tests"] if t["label"] == label]

    def mean(rows, key, scale=1.0):
        return float(np.mean([r[key] for r in rows])) * scale

    short, long = 10_000 / plan.short_test_steps, 100_000 / plan.e3_test_steps
    return {"E1 collisions per 10k": mean(tests(e1, "E1"), "collisions", short),
            "E2 collisions per 10k": mean(tests(e1, "E2"), "collisions", short),
            "E3 captures per 100k": mean(tests(e3, "E3"), "captures", long),
            "E3 collisions per 100k": mean(tests(e3, "E3"), "collisions", long),
            "E4 captures per 100k": mean(tests(e3, "E4"), "captures", 100_000 / plan.short_test_steps),
            "E4 collisions per 10k": mean(tests(e3, "E4"), "collisions", short),
            "E1 coverage": mean(tests(e1, "E1"), "coverage"), "E2 coverage": mean(tests(e1, "E2"), "coverage"),
            "E1 roughness (deg/step)": mean(tests(e1, "E1"), "roughness"),
            "roughness on the held-out path (deg/step)": mean(e1, "roughness_heldout"),
            "teacher roughness on the held-out path (deg/step)": mean(e1, "teacher_roughness_heldout"),
            "NMSE held out, E1": mean(e1, "nmse_heldout"), "NMSE held out, E3": mean(e3, "nmse_heldout"),
            "fit seconds": mean(e1, "fit_seconds"),
            "closed-loop us per step": mean(tests(e1, "E2"), "us_per_step")}


def run_learners(out_dir: str | Path, plan: LearnersPlan, seeds: Sequence[int], executor: Executor, *,
                 rows: Sequence[str] = DEFAULT_ROWS, progress: Progress | None = None,
                 command: str | None = None) -> dict[str, Any]:
    """Run every row under ``seeds``; write ``learners.json``, ``learners.md`` and the figure."""
    names = check_rows(rows, seeds)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    tell = progress or (lambda _stage, _done, _total, _item: None)
    started = time.perf_counter()
    prep = prepare(out, plan, seeds, executor, tell)
    cache, jobs = JobCache(out / "runs" / "jobs"), {}

    def submit(fn, *args, **kwargs) -> str:
        key = json.dumps([fn.__name__, args, kwargs], sort_keys=True, default=str)
        if key not in jobs:
            jobs[key] = cache.get(key) or executor.submit(fn, *args, **kwargs)
        return key

    keys = {(root, n): row_jobs(submit, plan, root, prep, ROWS[n]) for root in seeds for n in names}   # seed by seed
    done = collect(jobs, "trials", tell, cache)
    per_seed = {(root, n): seed_metrics(plan, done, keys[root, n]) for n in names for root in seeds}
    table = summarise(plan, names, per_seed, seeds)
    table.update(seconds=round(time.perf_counter() - started, 1), jobs=len(jobs), new_jobs=cache.stored, command=command)
    table["launches"] = record_launch(out / "runs" / "launches.json", command=command, seconds=table["seconds"],
                                      jobs=len(jobs), new_jobs=cache.stored)
    table["total_seconds"] = round(sum(launch["seconds"] for launch in table["launches"]), 1)
    atomic_write_bytes(out / "learners.json", (json.dumps(table, indent=2) + "\n").encode())
    from app.experiments.learners_report import figure, render

    atomic_write_bytes(out / "learners.md", (render(table) + "\n").encode())
    table["figure"] = figure(table, out / "learners.png")
    return table


def summarise(plan: LearnersPlan, names: Sequence[str], per_seed: dict, seeds: Sequence[int]) -> dict[str, Any]:
    """Every row's per-metric interval over root seeds and its paired difference from RECNA1."""
    rows = []
    for n in names:
        metrics = {m: bootstrap_interval([per_seed[r, n][m] for r in seeds], resampler(seeds, m, 0), plan.bootstrap)
                   for m in per_seed[seeds[0], n]}
        row: dict[str, Any] = {"name": n, "what": ROWS[n].what, "learner": tuned_params(ROWS[n].tuned)[0],
                               "params": tuned_params(ROWS[n].tuned)[1], "labels": ROWS[n].labels,
                               "dagger": ROWS[n].dagger, "seeds": len(seeds), "metrics": metrics}
        if n != BASE_ROW:
            row["against"] = BASE_ROW
            row["differences"] = {m: bootstrap_interval([per_seed[r, n][m] - per_seed[r, BASE_ROW][m] for r in seeds],
                                                        resampler(seeds, m, 1), plan.bootstrap) for m in metrics}
        rows.append(row)
    return {"plan": asdict(plan), "seeds": list(seeds),
            "interval": f"95 % percentile bootstrap over root seeds (scipy.stats.bootstrap), {plan.bootstrap} resamples; "
                        "differences from RECNA1 paired by root seed", "rows": rows}
