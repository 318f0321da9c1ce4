"""``recna study behaviours``: how many behaviours can one reservoir learn?

For every root seed each behaviour is demonstrated once (its supervisor driving, noise-averaged
labels). For every reservoir size two networks are made: one with a context column per behaviour
and one with the 34 sensor inputs alone. The context network harvests each demonstration once
(with its behaviour's context); since ridge statistics add up, the readouts of the first 1, 2,
..., K behaviours (shared) and of each behaviour alone (separate, switched by the context) cost
one solve each. The sensor-only network learns each behaviour alone (solo). Every readout drives
each of its behaviours in closed loop twice: in the behaviour's own world and in one it was not
trained in (``StudyPlan.unseen_worlds``), each run's seed named by the behaviour and the world,
so shared, separate and solo drive from the same start with the same sensor noise; the
supervisor itself drives the same test streams (the floor). Every job (a demonstration, a
supervisor's tests, one network's fits and tests) is kept in a job cache (``DIR/runs``,
:mod:`app.experiments.jobcache`), so a rerun into the same folder runs only what is new.
"""

from __future__ import annotations

import json
import time
import zlib
from concurrent.futures import as_completed
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, Callable

import numpy as np

from app.behaviours import parse_behaviour, supervisor
from app.behaviours.context import context_vector, with_context
from app.behaviours.measures import WallProbe, task_measures
from app.experiments.jobcache import JobCache, record_launch
from app.loop.compare import TeacherShadow
from app import seeds
from app.loop.chunked import run_chunked
from app.seeds import run_generators
from app.controllers.fitting import LAB_FIT
from app.controllers.recna import RecnaController, training_targets
from reservoir import ESN, ESNConfig, RidgeAccumulator
from sim import Simulator
from worlds import load_world

#: The behaviours in the order the study adds them (the first two are the issue's pair).
BEHAVIOURS = ("explore", "follow-left:60", "seek", "follow-right:60", "follow-left:120", "follow-right:120",
              "avoid-only")
#: The two reservoirs of one size, as a role key.
KINDS = ("context", "solo")


@dataclass(frozen=True)
class StudyPlan:
    """What one run of the study does (the full run's values as defaults).

    Attributes:
        behaviours: the catalogue, in the order behaviours are added; the first ``max_behaviours``
            are studied.
        sizes: reservoir sizes (one pool, leak rate 1: RECNA1's form).
        seeds: root seeds; each gives its own teachers, demonstrations, networks and tests.
        focus_size, other_seeds: the size that runs every root seed; the others run the first
            ``other_seeds`` of them (0: all).
        learn_e1_steps, learn_e3_steps: INASY learning from scratch (the explore and seek teachers).
        demo_steps, label_samples: each demonstration's length, and the sensings its labels average.
        test_steps: each closed-loop test (chosen from a behaviour's run-to-run spread, docs/behaviours.md).
        input_scaling, extend_saturated, extend_from, ridge, washout: as ``recna reproduce`` fits
            (hard turns are not extended for the wall followers, ``Behaviour.extends_hard_turns``).
        context_scale: the chosen behaviour's context input.
        student_drift_deg: every student's exploration drift (``recna reproduce``'s second E3 run:
            without it a deterministic seeker's captures are a draw).
        unseen_worlds: (trained world, world not trained in) pairs: every behaviour is also tested
            in the second world of its own world's pair.
        shadow_samples: the fresh sensings of each state of a test whose mean is the supervisor's
            command the student is measured against (NMSE); its one-sensing command is measured too.
        hold_ratio: a behaviour is held when the 95 % interval of its task measure relative to
            solo lies above this (``behaviours_capacity``).
        switch_size, switch_seeds: the reservoir size whose K-behaviour readout is switched
            between every pair, under the first ``switch_seeds`` root seeds (0: no switching).
        switch_before, switch_after: steps driven before and after the switch.
        settle_window: consecutive steps that establish the new behaviour.
    """

    behaviours: tuple[str, ...] = BEHAVIOURS
    max_behaviours: int = 7
    sizes: tuple[int, ...] = (100, 200, 400, 1000, 2000)
    seeds: tuple[int, ...] = tuple(range(1, 13))
    focus_size: int = 400
    other_seeds: int = 6
    learn_e1_steps: int = 30_000
    learn_e3_steps: int = 60_000
    demo_steps: int = 10_000
    label_samples: int = LAB_FIT.label_samples
    test_steps: int = 4_000
    input_scaling: float = LAB_FIT.input_scaling
    extend_saturated: float = LAB_FIT.extend_saturated
    extend_from: float = LAB_FIT.extend_from
    ridge: float = LAB_FIT.ridge
    washout: int = LAB_FIT.washout
    context_scale: float = 3.0
    student_drift_deg: float = LAB_FIT.student_drift_deg
    unseen_worlds: tuple[tuple[str, str], ...] = (("E1", "E2"), ("E3", "E4"))
    shadow_samples: int = 8
    hold_ratio: float = 0.8
    switch_size: int = 400
    switch_seeds: int = 3
    switch_before: int = 1000
    switch_after: int = 1000
    settle_window: int = 20

    def __post_init__(self) -> None:
        names = [parse_behaviour(b).name for b in self.behaviours]
        if len(set(names)) != len(names):
            raise ValueError(f"behaviours repeat: {', '.join(names)}")
        if not 1 <= self.max_behaviours <= len(names):
            raise ValueError(f"--max-behaviours must be in 1..{len(names)}, got {self.max_behaviours}")
        if not self.sizes or any(not isinstance(s, int) or s < 2 for s in self.sizes):
            raise ValueError(f"sizes must be integers >= 2, got {self.sizes}")
        if not self.seeds:
            raise ValueError("at least one seed is needed")
        if self.focus_size not in self.sizes:
            raise ValueError(f"--focus-size {self.focus_size} is not one of the sizes {self.sizes}")
        for flag, value, low in (("--other-seeds", self.other_seeds, 0), ("--switch-seeds", self.switch_seeds, 0),
                                 ("--test-steps", self.test_steps, 100), ("--demo-steps", self.demo_steps, 200),
                                 ("--shadow-samples", self.shadow_samples, 1), ("--label-samples", self.label_samples, 0)):
            if not isinstance(value, int) or value < low:
                raise ValueError(f"{flag} must be an integer >= {low}, got {value!r}")
        if not 0 < self.hold_ratio < 10:
            raise ValueError(f"--hold-ratio must be in (0, 10), got {self.hold_ratio!r}")
        trained = dict(self.unseen_worlds)
        missing = sorted({parse_behaviour(b).world for b in self.behaviours[:self.max_behaviours]} - set(trained))
        if missing:
            raise ValueError(f"no unseen world is given for behaviours trained in {', '.join(missing)}")

    @property
    def studied(self) -> list[str]:
        return [parse_behaviour(b).name for b in self.behaviours[:self.max_behaviours]]

    def seeds_of(self, size: int) -> tuple[int, ...]:
        """The root seeds that ``size`` runs."""
        return self.seeds if size == self.focus_size or not self.other_seeds else self.seeds[:self.other_seeds]

    def unseen_world(self, behaviour: str) -> str:
        return dict(self.unseen_worlds)[parse_behaviour(behaviour).world]

    def teaching(self) -> dict[str, Any]:
        """What a demonstration depends on (its cache key): more sizes or longer tests reuse it."""
        return {k: getattr(self, k) for k in ("learn_e1_steps", "learn_e3_steps", "demo_steps", "label_samples")}

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


FULL = StudyPlan()
QUICK = StudyPlan(max_behaviours=3, sizes=(40, 80), seeds=(1, 2), focus_size=80, other_seeds=1, learn_e1_steps=8_000,
                  learn_e3_steps=12_000, demo_steps=2_500, label_samples=2, test_steps=1_000, shadow_samples=2,
                  switch_size=80, switch_seeds=1, switch_before=300, switch_after=300, settle_window=10)


def role_seed(root: int, role: str, *names: str | int) -> int:
    """The integer seed of study role ``behaviours <role>`` of root seed ``root``
    (``app.seeds``): keyed by sizes as they are, a reservoir kind by its index in
    :data:`KINDS`, a behaviour by the crc32 of its name."""
    return seeds.role_seed(root, f"behaviours {role}", *(_key(n) for n in names))


def _key(name: str | int) -> int:
    if isinstance(name, int):
        return name
    return KINDS.index(name) if name in KINDS else zlib.crc32(name.encode())


# ------------------------------------------------------------------------------------ stage 1
def demonstrate(out_dir: str, behaviour: str, root: int, plan: dict[str, Any]) -> dict[str, Any]:
    """Teach the behaviour's INASY teacher if it has one, then record its demonstration."""
    from app.recording.demo import record_demo
    from app.recording.learn import learn
    from teacher import Inasy, save_teacher

    plan_ = StudyPlan(**_tuples(plan))
    b = parse_behaviour(behaviour)
    folder = Path(out_dir) / f"seed_{root}"
    folder.mkdir(parents=True, exist_ok=True)
    started = time.perf_counter()
    sim = Simulator(load_world(b.world))
    teacher_path = None
    if b.needs_teacher:
        steps = plan_.learn_e1_steps if b.world == "E1" else plan_.learn_e3_steps
        sim_rng, ctrl_rng = run_generators(role_seed(root, "learn", b.name))
        inasy = Inasy(rng=ctrl_rng)
        learn(sim, inasy, steps, sim_rng)
        teacher_path = str(folder / f"teacher_{_slug(b.name)}.npz")
        save_teacher(inasy, teacher_path, seed=root, world_name=b.world, steps_learned=steps)
    sim_rng, ctrl_rng = run_generators(role_seed(root, "record", b.name))
    demo_path = folder / f"demo_{_slug(b.name)}.npz"
    record_demo(sim, supervisor(b, rng=ctrl_rng, teacher=teacher_path), plan_.demo_steps, sim_rng, demo_path,
                meta_extra={"experiment": "study behaviours", "seed": root}, behaviour=b.name,
                label_samples=plan_.label_samples,
                label_rng=np.random.default_rng(role_seed(root, "labels", b.name)))
    return {"behaviour": b.name, "seed": root, "demo": str(demo_path), "teacher": teacher_path,
            "seconds": time.perf_counter() - started}


# ------------------------------------------------------------------------------------ stage 2
def reservoir_trial(root: int, size: int, kind: str, demos: dict[str, str], teachers: dict[str, str | None],
                    plan: dict[str, Any]) -> dict[str, Any]:
    """Fit and test every readout of one network (``kind`` "context" or "solo"); plain rows."""
    from app.recording.demo import load_demo

    plan_ = StudyPlan(**_tuples(plan))
    names = plan_.studied
    started = time.perf_counter()
    context = kind == "context"
    k_all = len(names)
    config = ESNConfig(input_dim=34 + (k_all if context else 0), size=size, input_scaling=plan_.input_scaling)
    esn = ESN(config, seed=role_seed(root, "network", size, kind))
    if context:
        esn.annotations = {"behaviours": names, "context_scale": plan_.context_scale}
    statistics = []
    for i, name in enumerate(names):
        demo = load_demo(demos[name])
        b = parse_behaviour(name)
        targets = training_targets(demo, labels="mean" if plan_.label_samples else "commanded",
                                   **({"extend_to": plan_.extend_saturated, "extend_from": plan_.extend_from}
                                      if plan_.extend_saturated and b.extends_hard_turns else {}))
        inputs = demo.inputs
        if context:
            inputs = with_context(inputs, context_vector(names, name, plan_.context_scale))
            targets = np.column_stack([targets, np.eye(k_all)[np.full(len(targets), i)]])
        statistics.append(esn.statistics(inputs, targets, washout=plan_.washout, noise_rng=np.random.default_rng(
            role_seed(root, "harvest", size, kind, name))))
    harvest_seconds = time.perf_counter() - started

    def test(name: str, label: str, k: int) -> list[dict[str, Any]]:
        return [{"seed": root, "size": size, "readout": label, "k": k, "behaviour": name,
                 "training_nmse": esn.training_nmse, **row}
                for row in drive_both(name, root, plan_, teachers, lambda rng: RecnaController(
                    esn, behaviours=names if context else [], context_scale=plan_.context_scale,
                    drift_std_deg=plan_.student_drift_deg, rng=rng), shadowed=label == "solo" or k == k_all)]

    rows = []
    if context:
        for k in range(1, k_all + 1):
            esn.fit_statistics(RidgeAccumulator.merged(statistics[:k]).select([0]), ridge=plan_.ridge)
            rows += [row for name in names[:k] for row in test(name, "shared", k)]
        for i, name in enumerate(names):
            if i == 0:       # the one-behaviour readout is both
                rows += [{**row, "readout": "separate"} for row in rows if row["k"] == 1]
                continue
            esn.fit_statistics(statistics[i].select([0]), ridge=plan_.ridge)
            rows += test(name, "separate", 1)
    else:
        for i, name in enumerate(names):
            esn.fit_statistics(statistics[i], ridge=plan_.ridge)
            rows += test(name, "solo", 1)
    switches = []
    if context and size == plan_.switch_size and k_all > 1 and root in plan_.seeds[:plan_.switch_seeds]:
        from app.experiments.switching import measure_switches

        merged = RidgeAccumulator.merged(statistics)
        esn.fit_statistics(merged.select([0]), ridge=plan_.ridge)
        decoder = merged.select(list(range(1, k_all + 1))).solve(plan_.ridge)
        switches = measure_switches(esn, names, decoder, root=root, plan=plan_, role_seed=role_seed)
    return {"seed": root, "size": size, "kind": kind, "rows": rows, "switches": switches,
            "harvest_seconds": harvest_seconds, "seconds": time.perf_counter() - started}


def supervisor_trial(root: int, name: str, teacher: str | None, plan: dict[str, Any]) -> dict[str, Any]:
    """The floor: the supervisor of ``name`` itself driving the students' test streams, both worlds."""
    plan_ = StudyPlan(**_tuples(plan))
    b = parse_behaviour(name)
    rows = drive_both(name, root, plan_, {name: teacher},
                      lambda rng: supervisor(b, rng=rng, teacher=teacher), shadowed=True)
    return {"seed": root, "behaviour": name, "rows": [{"seed": root, "size": None, "readout": "supervisor", "k": 1,
                                                      "behaviour": name, **row} for row in rows]}


def drive_both(name: str, root: int, plan: StudyPlan, teachers: dict[str, str | None],
               make: Callable[[np.random.Generator], Any], *, shadowed: bool) -> list[dict[str, Any]]:
    """The closed-loop tests of behaviour ``name``: in its own world ("trained") and in the world of
    ``plan.unseen_worlds`` ("unseen"); ``make(rng)`` gives the controller (its generator from the
    test's stream, so every readout of ``name`` meets the same noise). The supervisor shadows
    (the NMSE, the slow part of a test) only a ``shadowed`` readout's test in its own world: the
    study reports the NMSE of the solo, the all-behaviour shared readouts and the supervisor."""
    b = parse_behaviour(name)
    return [{"setting": setting, "world": world,
             **drive(make, name, world, root, plan, teachers, test_role, shadow_role if shadowed and
                     setting == "trained" else None)}
            for setting, world, test_role, shadow_role in (("trained", b.world, "test", "shadow"),
                                                           ("unseen", plan.unseen_world(name), "test unseen",
                                                            "shadow unseen"))]


def drive(make: Callable[[np.random.Generator], Any], name: str, world: str, root: int, plan: StudyPlan,
          teachers: dict[str, str | None], test_role: str, shadow_role: str | None) -> dict[str, Any]:
    """One closed-loop test of behaviour ``name`` in ``world``: the task measures, and with a
    ``shadow_role`` the NMSE of the driven turn against the supervisor's command on the same
    path: its mean over ``plan.shadow_samples`` fresh sensings of each state
    (``nmse_vs_supervisor``, what the labels teach) and its command on the one sensing the driver
    acted on (``nmse_vs_supervisor_single``); without, both are None."""
    from app.loop.compare import MeanCommand

    b = parse_behaviour(name)
    sim = Simulator(load_world(world))
    sim_rng, ctrl_rng = run_generators(role_seed(root, test_role, name))
    controller = make(ctrl_rng)
    if getattr(controller, "behaviours", None):
        controller.set_behaviour(name)
    probe = WallProbe(sim, b.side, plan.test_steps) if b.follows else None
    watchers = [probe] if probe is not None else []
    if shadow_role is None:
        result = run_chunked(sim, controller, plan.test_steps, sim_rng, watchers=watchers)
        return {**task_measures(result, b, probe), "nmse_vs_supervisor": None, "nmse_vs_supervisor_single": None}
    shadowing = supervisor(b, rng=np.random.default_rng(role_seed(root, shadow_role, name)), teacher=teachers.get(name))
    mean = MeanCommand(shadowing, sim, plan.shadow_samples,
                       np.random.default_rng(role_seed(root, "sensings", name, world)))
    shadow = TeacherShadow(shadowing, plan.test_steps, mean=mean)
    result = run_chunked(sim, controller, plan.test_steps, sim_rng, record=True, shadow=shadow, watchers=watchers)
    report = shadow.report(result.turns)
    return {**task_measures(result, b, probe), "nmse_vs_supervisor": report["nmse_vs_teacher_mean"],
            "nmse_vs_supervisor_single": report["nmse_vs_teacher"]}


# ------------------------------------------------------------------------------------ the pipeline
Progress = Callable[[str, int, int, str], None]


def run_study(out_dir: str | Path, plan: StudyPlan, executor, *, progress: Progress | None = None,
              command: str | None = None) -> dict[str, Any]:
    """Every job on ``executor`` (a ``concurrent.futures.Executor``), each finished one kept in
    ``DIR/runs`` (a rerun into the same folder runs only what is new), then the report's files.
    ``command``: the command line, recorded with the launch's wall time in ``runs/launches.json``."""
    from app.experiments.behaviours_report import write_report

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    started = time.perf_counter()
    tell = progress or (lambda *a: None)
    plan_dict = plan.to_dict()
    cache = JobCache(out / "runs" / "jobs")
    teaching = plan.teaching()
    demo_jobs = {(r, n): (f"demonstrate {r} {n} {teaching}", demonstrate, (str(out / "runs"), n, r, plan_dict))
                 for r in plan.seeds for n in plan.studied}
    demos = _gather(executor, cache, "demonstrations", tell, demo_jobs)
    by_seed: dict[int, tuple[dict, dict]] = {r: ({}, {}) for r in plan.seeds}
    for (r, n), made in demos.items():
        by_seed[r][0][n], by_seed[r][1][n] = made["demo"], made["teacher"]
    testing = {k: v for k, v in plan_dict.items() if k not in ("sizes", "seeds", "focus_size", "other_seeds")}
    jobs = {("supervisor", r, n): (f"supervisor {r} {n} {_json(testing)}", supervisor_trial,
                                   (r, n, by_seed[r][1][n], plan_dict))
            for r in plan.seeds for n in plan.studied}
    # the largest first, so that no long job starts last
    for size in sorted(plan.sizes, reverse=True):
        for r in plan.seeds_of(size):
            for kind in KINDS:
                jobs[size, r, kind] = (f"network {r} {size} {kind} {_json(testing)}", reservoir_trial,
                                       (r, size, kind, *by_seed[r], plan_dict))
    results = _gather(executor, cache, "tests", tell, jobs)
    ordered = [results[key] for key in jobs]
    study = {"plan": plan_dict, "behaviours": plan.studied, "command": command,
             "rows": [row for r in ordered for row in r["rows"]],
             "switches": [s for r in ordered for s in r.get("switches", [])],
             "jobs": [{k: r[k] for k in ("seed", "size", "kind", "harvest_seconds", "seconds")}
                      for r in ordered if "kind" in r],
             "demonstration_seconds": [round(d["seconds"], 2) for d in demos.values()],
             "new_jobs": cache.stored}
    study["seconds"] = round(time.perf_counter() - started, 1)
    study["launches"] = record_launch(out / "runs" / "launches.json", command=command, seconds=study["seconds"],
                                      jobs=len(demo_jobs) + len(jobs), new_jobs=cache.stored)
    study["total_seconds"] = round(sum(launch["seconds"] for launch in study["launches"]), 1)
    study.update(write_report(out, study))
    return study


def _gather(executor, cache: JobCache, stage: str, tell: Progress,
            jobs: dict[Any, tuple[str, Callable, tuple]]) -> dict[Any, dict]:
    """Every job's result, from ``cache`` or run on ``executor`` (and then kept in the cache)."""
    futures = {}
    for name, (key, fn, args) in jobs.items():
        futures[name] = cache.get(key) or executor.submit(fn, *args)
    keys = {futures[name]: (name, jobs[name][0]) for name in jobs}
    done: dict[Any, dict] = {}
    tell(stage, 0, len(futures), "")
    for future in as_completed(keys):
        name, key = keys[future]
        done[name] = future.result()
        cache.put(key, done[name])
        tell(stage, len(done), len(futures), str(name))
    return done


def _json(value: Any) -> str:
    return json.dumps(value, sort_keys=True)


def _slug(name: str) -> str:
    return name.replace(":", "_")


def _tuples(plan: dict[str, Any]) -> dict[str, Any]:
    return {k: _tuple(v) for k, v in plan.items()}


def _tuple(value: Any) -> Any:
    return tuple(_tuple(v) for v in value) if isinstance(value, (list, tuple)) else value


__all__ = ["BEHAVIOURS", "FULL", "QUICK", "StudyPlan", "role_seed", "run_study", "supervisor_trial"]
