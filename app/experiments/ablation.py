"""``recna study ablation``: what each of the lab's changes buys, with intervals over root seeds.

Variants (``VARIANTS``): the paper's method and the lab's; each of the lab's changes
(``app.experiments.methods.CHANGES``) added alone to the paper's and removed alone from the
lab's; and the controls for the reservoir's memory (``CONTROLS``), each fitted and tested exactly
as RECNA1 under the paper's method (``memoryless``, ...) and the lab's (``memoryless-lab``, ...):
``memoryless`` (a ridge readout on the current 34 inputs, no reservoir), ``features-only``
(RECNA1's reservoir with W = 0 and leak 1: the same W_in, tanh and 400 units as RECNA1's network
k, no memory), ``delay-line-10`` and ``delay-line-30`` (a ridge readout on the last 10 or 30
inputs: linear memory, no nonlinearity). Per root seed the teachers and
demonstrations are made once and shared by every variant that uses them: one E1 teacher (E1 has
no targets, so the escape rule never acts), the E3 teacher with and without the escape rule (the
same learning stream), each demonstration recorded with noise-averaged labels (the recording is
otherwise the same, so the commanded-label variants fit the same run), a second E1 demonstration
for held-out NMSE, and INASY's tests. A variant then costs only its fits and tests, and a job
two variants share (the same fit and tests) runs once.

Each root seed gives one value per metric and variant (the mean over its networks or runs).
Intervals: a 95 % percentile bootstrap over root seeds (``scipy.stats.bootstrap``, 10,000
resamples of the seeds, each interval on its own child of the ``bootstrap`` role), and for a
variant against its base method (``paper+X`` against ``paper``, ``lab-X`` against ``lab``) the
same bootstrap of the per-seed differences, paired by root seed. Finished jobs and the launches
that ran them are kept under ``DIR/runs`` (``app.experiments.jobcache``).
"""

from __future__ import annotations

import json
import time
from concurrent.futures import Executor, Future, as_completed
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np

from app.experiments.methods import CHANGES, change, method_plan
from app.experiments.plan import FULL, Plan
from app.experiments.overrides import reservoir_fields, robot_kwargs
from app.experiments.prepare import teach_and_record
from app.seeds import role_seed
from app.experiments.jobcache import JobCache, record_launch
from app.experiments.trials import drive_trial, fit_and_test
from app.experiments.verdicts import bootstrap_interval, resampler
from app.loop.diagnosis import per_run_metrics

CONFIGS = ("RECNA1", "RECNA2", "RECNA3")
#: The memory controls: what each is, as (reservoir config or None, delays of a readout without one).
CONTROLS: dict[str, tuple[str | None, int]] = {"features-only": ("FEATURES-ONLY", 0), "memoryless": (None, 1),
                                               "delay-line-10": (None, 10), "delay-line-30": (None, 30)}
VARIANTS: tuple[str, ...] = ("paper", "lab", *(f"paper+{c.name}" for c in CHANGES),
                             *(f"lab-{c.name}" for c in CHANGES),
                             *(name for control in CONTROLS for name in (control, f"{control}-lab")))
Progress = Callable[[str, int, int, str], None]


@dataclass(frozen=True)
class AblationPlan:
    """Sizes of one root seed's share of the study (the paper's step counts by default).

    Attributes:
        networks: random reservoirs per configuration fitted on the E1 demonstration, each
            tested for ``short_test_steps`` in E2 (and RECNA1 also in E1); INASY gets as many runs.
        e3_networks: RECNA1 reservoirs fitted on the E3 demonstration, each tested for
            ``e3_test_steps`` in E3; INASY gets as many runs.
        label_samples: re-sensings of each demonstration step for the noise-averaged labels.
        bootstrap: resamples of the root seeds for every interval.
        size_scale: multiplies every preset's reservoir size (1: the paper's 400 / 400 / 600; the
            quick plan's smaller reservoirs only check the pipeline).
        timescales: fit RECNA2 and RECNA3 beside RECNA1 (the paired timescale metrics); False fits
            RECNA1 alone (``recna study ablation --no-timescales``: a third of the E1 fits; the same
            jobs for RECNA1).
        robot: ``RobotParams`` overrides, ``(name, value)`` pairs, for every simulator of the study
            (teachers, demonstrations, tests; ``recna study sensitivity``); () the defaults. They
            join the teachers' and jobs' cache keys only when given, so a default plan's keys stay.
        reservoir: ``ESNConfig`` overrides (``bias_scaling``, ``radius_of``, ``spectral_radius``)
            for every fitted reservoir (:func:`reservoir_fields`), the same way.
    """

    learn_e1_steps: int = FULL.learn_e1_steps
    learn_e3_steps: int = FULL.learn_e3_steps
    demo_steps: int = FULL.demo_steps
    short_test_steps: int = FULL.short_test_steps
    e3_test_steps: int = FULL.long_test_steps
    networks: int = 4
    e3_networks: int = 4
    label_samples: int = FULL.label_samples
    ridge: float = FULL.ridge
    bootstrap: int = 10_000
    size_scale: float = 1.0
    timescales: bool = True
    robot: tuple[tuple[str, Any], ...] = ()
    reservoir: tuple[tuple[str, Any], ...] = ()


QUICK_ABLATION = AblationPlan(learn_e1_steps=3000, learn_e3_steps=4000, demo_steps=1000, short_test_steps=400,
                              e3_test_steps=1000, networks=1, e3_networks=1, label_samples=2, bootstrap=500,
                              size_scale=0.1)


def control_of(name: str) -> tuple[str, str] | None:
    """``(control, method)`` of a memory control's variant ("delay-line-10-lab" -> ("delay-line-10",
    "lab")), None for any other variant."""
    for control in CONTROLS:
        if name in (control, f"{control}-lab"):
            return control, "lab" if name.endswith("-lab") else "paper"
    return None


def variant_fields(name: str) -> dict[str, Any]:
    """What a variant fits and runs: labels, input scaling, extension, drift, E3 teacher, and for a
    memory control its reservoir (``config``: RECNA1's, FEATURES-ONLY) or readout without one
    (``memoryless`` with ``delays``)."""
    control = control_of(name)
    config, delays = CONTROLS[control[0]] if control else ("RECNA1", 0)
    return plan_fields(method_plan(FULL, control[1] if control else name), config, delays)


def plan_fields(p: Plan, config: str | None = "RECNA1", delays: int = 0) -> dict[str, Any]:
    """The fields of :func:`variant_fields` from a method's plan (``app.experiments.methods``)."""
    return {"labels": "mean" if p.label_samples else "commanded", "input_scaling": p.input_scaling,
            "extend_saturated": p.extend_saturated, "extend_from": p.extend_from, "drift": p.student_drift_deg,
            "escape_side": p.escape_side_after_capture, "memoryless": config is None, "delays": delays,
            "config": config}


def base_of(name: str) -> str | None:
    """The method a variant is compared with, paired by root seed (None for paper and lab); a
    memory control against RECNA1 of its method."""
    control = control_of(name)
    if control:
        return control[1]
    if name.startswith("paper+"):
        return "paper"
    if name.startswith("lab-"):
        return "lab"
    return None


def describe_variant(name: str) -> str:
    if name in ("paper", "lab"):
        return "the paper's method" if name == "paper" else "the lab's method (all five changes)"
    control = control_of(name)
    if control:
        how = f"fitted and tested as RECNA1 under the {control[1]}'s method"
        return {"memoryless": "no reservoir: a ridge readout on the 34 current inputs",
                "features-only": "RECNA1's reservoir with W = 0 and leak 1 (the same W_in, tanh, 400 units): "
                                 "nonlinear features of the current input, no memory",
                "delay-line-10": "no reservoir: a ridge readout on the last 10 inputs (linear memory)",
                "delay-line-30": "no reservoir: a ridge readout on the last 30 inputs (linear memory)"}[control[0]] + ", " + how
    what = change(name.split("+", 1)[-1] if "+" in name else name.split("-", 1)[1]).what
    return ("paper + " if name.startswith("paper+") else "lab without ") + what


def run_ablation(out_dir: str | Path, plan: AblationPlan, seeds: Sequence[int], executor: Executor, *,
                 variants: Sequence[str] = VARIANTS, variant_seeds: int | None = None,
                 progress: Progress | None = None, command: str | None = None,
                 runs: str | Path | None = None) -> dict[str, Any]:
    """Run every variant under ``seeds`` (``paper`` and ``lab`` under all of them, the others under
    the first ``variant_seeds``); write ``ablation.md`` and ``ablation.json``; return the latter.
    ``command``: the command line, recorded in both. ``runs``: the folder of the teachers and the
    job cache (default ``out_dir/runs``; studies that share jobs share one; the launch ledger
    stays in ``out_dir/runs``)."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    tell = progress or (lambda _stage, _done, _total, _item: None)
    started = time.perf_counter()
    limit = len(seeds) if variant_seeds is None else max(1, min(variant_seeds, len(seeds)))
    runs_of = {v: list(seeds) if v in ("paper", "lab") else list(seeds[:limit]) for v in variants}
    prep, prep_cache = submit_teachers(out, plan, seeds, executor, tell, runs=runs)
    submit = JobSubmitter(out, executor, runs=runs)
    keys: dict[tuple, Any] = {}
    for root in seeds:
        keys[root, "INASY"] = _inasy_jobs(submit, plan, root, prep)
    for v in variants:
        for root in runs_of[v]:
            keys[root, v] = _variant_jobs(submit, plan, root, prep, v)
    done = submit.collect(tell)
    jobs, cache = submit.jobs, submit.cache
    per_seed = {(root, v): _seed_metrics(plan, done, keys[root, v], keys[root, "INASY"], v)
                for v in variants for root in runs_of[v]}
    table = summarise(plan, variants, runs_of, per_seed, seeds)
    table["seconds"] = round(time.perf_counter() - started, 1)
    table["jobs"] = len(jobs)
    table["new_jobs"] = cache.stored
    table["new_teachers"] = prep_cache.stored
    table["command"] = command
    table["launches"] = record_launch(out / "runs" / "launches.json", command=command, seconds=table["seconds"],
                                      jobs=len(jobs), new_jobs=cache.stored + prep_cache.stored)
    table["total_seconds"] = round(sum(launch["seconds"] for launch in table["launches"]), 1)
    from app.experiments.ablation_report import write_ablation

    write_ablation(out, table)
    return table


#: The teachers and demonstrations of a root seed: (key, world, the teacher's escape side after a capture).
TEACHERS = (("E1", "E1", 0.0), ("E3 paper", "E3", 0.0), ("E3 lab", "E3", 1.0))


def submit_teachers(out: Path, plan: AblationPlan, seeds: Sequence[int], executor: Executor, tell: Progress,
                    kinds: Sequence[str] = ("E1", "E3 paper", "E3 lab"),
                    runs: str | Path | None = None) -> tuple[dict, JobCache]:
    """Each root seed's teachers of ``kinds`` (keys of :data:`TEACHERS`) and their demonstrations,
    from ``DIR/runs/teachers`` (or ``runs/teachers``) where a launch made them (cache key: root
    seed, kind, the plan's teaching sizes and its robot overrides if any), else taught and recorded
    now. Returns ``{(root, kind): result}`` and the cache."""
    prep_jobs = {}
    runs_dir = Path(runs) if runs is not None else out / "runs"
    prep_cache = JobCache(runs_dir / "teachers")
    # what a teacher and its demonstrations depend on: more networks or longer tests reuse them
    teaching = {name: getattr(plan, name) for name in ("learn_e1_steps", "learn_e3_steps", "demo_steps", "label_samples")}
    robot = dict(plan.robot)
    if robot:
        teaching["robot"] = robot

    def prep_key(job: tuple) -> str:
        return f"{job[0]} {job[1]} {teaching}"

    for root in seeds:
        folder = runs_dir / f"seed_{root}"
        for key, world, escape in (t for t in TEACHERS if t[0] in kinds):
            sub = folder / (key.replace(" ", "_") + "".join(f"_{k}={v}" for k, v in plan.robot))
            sub.mkdir(parents=True, exist_ok=True)
            prep_jobs[root, key] = prep_cache.get(prep_key((root, key))) or executor.submit(
                teach_and_record, world, learn_steps=getattr(plan, f"learn_{world.lower()}_steps"),
                demo_steps=plan.demo_steps, seed=role_seed(root, f"learn {world}", 0),
                demo_seed=role_seed(root, f"demo {world}", 0), out_dir=str(sub), label_samples=plan.label_samples,
                teacher_params={"escape_side_after_capture": escape},
                second_demo_seed=role_seed(root, "second demo E1", 0) if world == "E1" else None,
                **({"robot": robot} if robot else {}))
    return collect(prep_jobs, "teachers", tell, prep_cache, name=prep_key), prep_cache


class JobSubmitter:
    """Submits each distinct trial once (key: its function's name and every argument, as JSON),
    from ``DIR/runs/jobs`` (or ``runs/jobs``) where a launch ran it; calling it returns the job's key."""

    def __init__(self, out: Path, executor: Executor, runs: str | Path | None = None):
        self.jobs: dict[str, Future] = {}
        self.cache = JobCache((Path(runs) if runs is not None else out / "runs") / "jobs")
        self.executor = executor

    def __call__(self, fn, *args, **kwargs) -> str:
        key = json.dumps([fn.__name__, args, kwargs], sort_keys=True, default=str)
        if key not in self.jobs:
            self.jobs[key] = self.cache.get(key) or self.executor.submit(_plain, fn, *args, **kwargs)
        return key

    def collect(self, tell: Progress) -> dict:
        return collect(self.jobs, "trials", tell, self.cache)


def collect(futures: dict, stage: str, tell: Progress, cache: JobCache, name=lambda key: key) -> dict:
    """Wait for every job (a cached one is a finished future), store each new result in ``cache``."""
    names = {fut: key for key, fut in futures.items()}
    results: dict = {}
    tell(stage, 0, len(names), "")
    for fut in as_completed(names):
        key = names[fut]
        results[key] = fut.result()
        cache.put(name(key), results[key])
        tell(stage, len(results), len(names), str(key)[:40])
    return results


def _plain(fn, *args, **kwargs) -> dict:
    """``fn``'s result without its arrays (poses, turns): what the metrics read, small and JSON."""
    return _strip_arrays(fn(*args, **kwargs))


def _strip_arrays(value):
    if isinstance(value, dict):
        return {k: _strip_arrays(v) for k, v in value.items() if not isinstance(v, np.ndarray)}
    if isinstance(value, list):
        return [_strip_arrays(v) for v in value]
    return value.item() if isinstance(value, np.generic) else value


def _inasy_jobs(submit, plan: AblationPlan, root: int, prep: dict) -> dict[str, list[str]]:
    short, robot = plan.short_test_steps, robot_kwargs(plan)
    t1 = prep[root, "E1"]["teacher"]
    return {"E1": [submit(drive_trial, "E1", t1, steps=short, seed=role_seed(root, "test E1", k), record=True, **robot)
                   for k in range(plan.networks)],
            "E2": [submit(drive_trial, "E2", t1, steps=short, seed=role_seed(root, "test E2", k), **robot)
                   for k in range(plan.networks)],
            **inasy_e3_jobs(submit, plan, root, prep)}


def inasy_e3_jobs(submit, plan: AblationPlan, root: int, prep: dict,
                  sides: Sequence[str] = ("paper", "lab")) -> dict[str, list[str]]:
    """INASY's E3 runs of root seed ``root`` (teacher "E3 paper" or "E3 lab"), run ``k`` on network k's test stream."""
    return {f"E3 {side}": [submit(drive_trial, "E3", prep[root, f"E3 {side}"]["teacher"], steps=plan.e3_test_steps,
                                  seed=role_seed(root, "test E3", k), diagnose=True, **robot_kwargs(plan))
                           for k in range(plan.e3_networks)]
            for side in sides}


def sized_spec(plan: AblationPlan, spec: dict, config: str) -> dict:
    """``spec`` with its reservoir ``config``, the plan's reservoir overrides that apply to it, and
    the size ``plan.size_scale`` makes of its preset."""
    fields = {**spec, "config": config, **reservoir_fields(config, plan.reservoir)}
    if plan.size_scale == 1:
        return fields
    from reservoir.config import PRESETS

    return {**fields, "size": max(4, round(PRESETS[config]["size"] * plan.size_scale))}


def fit_spec(plan: AblationPlan, f: dict[str, Any]) -> dict[str, Any]:
    """What a fit of fields ``f`` (:func:`plan_fields`) is given: labels, input scaling, ridge, extension."""
    spec = {"labels": f["labels"], "input_scaling": f["input_scaling"], "ridge": plan.ridge}
    if f["extend_saturated"]:
        spec.update(extend_saturated=f["extend_saturated"], extend_from=f["extend_from"])
    return spec


def e3_tests(plan: AblationPlan, root: int, f: dict[str, Any]) -> list[dict[str, Any]]:
    """The E3 tests of fields ``f``: network k on test stream k, with the student's drift, diagnosed."""
    return [{"label": f"E3 {k}", "world": "E3", "steps": plan.e3_test_steps, "seed": role_seed(root, "test E3", k),
             "drift_std": f["drift"], "diagnose": True, **robot_kwargs(plan)} for k in range(plan.e3_networks)]


def e3_demo(prep: dict, root: int, f: dict[str, Any]) -> str:
    """The E3 demonstration fields ``f`` fit: the teacher with the fixed escape side or without."""
    return prep[root, "E3 lab" if f["escape_side"] else "E3 paper"]["demo"]


def e3_student_jobs(submit, plan: AblationPlan, root: int, prep: dict, f: dict[str, Any]) -> list[str]:
    """The E3 fits and tests of a RECNA1 variant with fields ``f``: the ablation's jobs, key for key."""
    spec, tests = sized_spec(plan, fit_spec(plan, f), f["config"]), e3_tests(plan, root, f)
    return [submit(fit_and_test, e3_demo(prep, root, f), spec, seed=role_seed(root, "networks E3", 0), index=k,
                   tests=[tests[k]]) for k in range(plan.e3_networks)]


def _variant_jobs(submit, plan: AblationPlan, root: int, prep: dict, variant: str) -> dict[str, Any]:
    f = variant_fields(variant)
    spec = fit_spec(plan, f)
    d1, heldout = prep[root, "E1"]["demo"], prep[root, "E1"]["second_demo"]
    short, n = plan.short_test_steps, plan.networks
    robot = robot_kwargs(plan)
    e1_tests = [{"label": f"E1 {k}", "world": "E1", "steps": short, "seed": role_seed(root, "test E1", k), "record": True,
                 "teacher": prep[root, "E1"]["teacher"], **robot} for k in range(n)]   # the shadow: smoothness on one path
    e2_tests = [{"label": f"E2 {k}", "world": "E2", "steps": short, "seed": role_seed(root, "test E2", k), **robot}
                for k in range(n)]
    if f["memoryless"]:           # deterministic: one fit, every test stream
        mem = {**spec, "memoryless": True, **({"delays": f["delays"]} if f["delays"] > 1 else {})}
        mem.pop("input_scaling")
        return {"E1": [submit(fit_and_test, d1, {**mem, "heldout_demo": heldout}, seed=0, index=0,
                              tests=e1_tests + e2_tests)],
                "E3": [submit(fit_and_test, e3_demo(prep, root, f), mem, seed=0, index=0, tests=e3_tests(plan, root, f))],
                "memoryless": True}
    configs = ((CONFIGS if plan.timescales else CONFIGS[:1]) if f["config"] == "RECNA1"
               else (f["config"],))      # a control: in RECNA1's place, network k's draws
    e1_seed = role_seed(root, "networks E1", 0)
    return {"E1": {config: [submit(fit_and_test, d1, {**sized_spec(plan, spec, config), "heldout_demo": heldout},
                                   seed=e1_seed, index=k, tests=([e1_tests[k]] if config == configs[0] else []) + [e2_tests[k]])
                            for k in range(n)] for config in configs},
            "E3": e3_student_jobs(submit, plan, root, prep, f), "memoryless": False}


def _tests(fitted: list[dict], prefix: str) -> list[dict]:
    return [t for fit in fitted for t in fit["tests"] if t["label"].startswith(prefix)]


def _seed_metrics(plan: AblationPlan, done: dict, keys: dict, inasy: dict, variant: str) -> dict[str, float]:
    """One root seed's value of every metric for ``variant`` (means over its networks or runs)."""
    per10k = 10_000 / plan.short_test_steps
    f = variant_fields(variant)
    if keys["memoryless"]:
        e1_fits = [done[k] for k in keys["E1"]]
        student_e1, student_e2 = _tests(e1_fits, "E1"), _tests(e1_fits, "E2")
        by_config = {}
    else:
        by_config = {c: [done[k] for k in fits] for c, fits in keys["E1"].items()}
        e1_fits = by_config[next(iter(by_config))]      # RECNA1, or the control in its place
        student_e1, student_e2 = _tests(e1_fits, "E1"), _tests(e1_fits, "E2")
        if len(by_config) == 1:
            by_config = {}
    e3 = _tests([done[k] for k in keys["E3"]], "E3")
    side = "lab" if f["escape_side"] else "paper"
    teacher_e1, teacher_e2 = [done[k] for k in inasy["E1"]], [done[k] for k in inasy["E2"]]
    teacher_e3 = [done[k] for k in inasy[f"E3 {side}"]]

    def mean(rows, key, scale=1.0):
        return float(np.mean([r[key] for r in rows])) * scale

    m = {"E1 collisions per 10k": mean(student_e1, "collisions", per10k),
         "E1 INASY collisions per 10k": mean(teacher_e1, "collisions", per10k),
         "E2 collisions per 10k": mean(student_e2, "collisions", per10k),
         "E2 INASY collisions per 10k": mean(teacher_e2, "collisions", per10k),
         **e3_metrics(plan, e3, teacher_e3),
         "E1 roughness (deg/step)": mean(student_e1, "roughness"),
         "E1 shadow teacher's roughness on the student's path (deg/step)": mean(student_e1, "roughness_teacher_shadow"),
         "E1 INASY roughness (deg/step)": mean(teacher_e1, "roughness"),
         "E1 coverage": mean(student_e1, "coverage"), "E2 coverage": mean(student_e2, "coverage"),
         "NMSE in-sample (targets fitted)": mean(e1_fits, "nmse"),
         "NMSE held out (second demo's commands)": mean(e1_fits, "nmse_heldout")}
    if all(fit.get("nmse_heldout_targets") is not None for fit in e1_fits):
        m["NMSE held out (second demo's targets of the kind fitted)"] = mean(e1_fits, "nmse_heldout_targets")
    for c in CONFIGS[1:]:
        if by_config:
            m[f"E2 collisions per 10k, {c}"] = mean(_tests(by_config[c], "E2"), "collisions", per10k)
    if by_config:   # the paper's timescale claim, paired: network k of each configuration shares its draws
        e2 = {c: m["E2 collisions per 10k"] if c == "RECNA1" else m[f"E2 collisions per 10k, {c}"] for c in CONFIGS}
        nm = {c: mean(by_config[c], "nmse") for c in CONFIGS}
        held = {c: mean(by_config[c], "nmse_heldout") for c in CONFIGS}
        for a, b in (("RECNA1", "RECNA2"), ("RECNA2", "RECNA3"), ("RECNA1", "RECNA3")):
            m[f"timescales: E2 collisions {a} - {b}"] = e2[a] - e2[b]
            m[f"timescales: NMSE in-sample {a} - {b}"] = nm[a] - nm[b]
            m[f"timescales: NMSE held out {a} - {b}"] = held[a] - held[b]
    return m


def e3_metrics(plan: AblationPlan, students: list[dict], teachers: list[dict]) -> dict[str, float]:
    """E3 captures and collisions per 100k of the students' tests and of INASY's runs (means over
    them), and where every run has it the measures that say why (``app.loop.diagnosis``)."""
    per100k = 100_000 / plan.e3_test_steps
    m = {}
    for prefix, runs in (("E3", students), ("E3 INASY", teachers)):
        for what in ("captures", "collisions"):
            m[f"{prefix} {what} per 100k"] = float(np.mean([r[what] for r in runs])) * per100k
    if all("diagnosis" in r for r in students + teachers):   # jobs cached before it lack it
        m.update(per_run_metrics([r["diagnosis"] for r in students], "E3", per100k))
        m.update(per_run_metrics([r["diagnosis"] for r in teachers], "E3 INASY", per100k))
    return m


def summarise(plan: AblationPlan, variants: Sequence[str], runs_of: dict, per_seed: dict,
              seeds: Sequence[int]) -> dict[str, Any]:
    rows = []
    for v in variants:
        roots = runs_of[v]
        metrics = {name: bootstrap_interval([per_seed[r, v][name] for r in roots], resampler(roots, name, 0), plan.bootstrap)
                   for name in per_seed[roots[0], v]}
        row = {"name": v, "what": describe_variant(v), "root_seeds": roots, "seeds": len(roots), "metrics": metrics}
        base = base_of(v)
        if base in variants:
            shared = [r for r in roots if (r, base) in per_seed]
            row["against"] = base
            row["differences"] = {name: bootstrap_interval([per_seed[r, v][name] - per_seed[r, base][name] for r in shared],
                                                           resampler(shared, name, 1), plan.bootstrap)
                                  for name in metrics if name in per_seed[shared[0], base] and "INASY" not in name}
        rows.append(row)
    return {"plan": asdict(plan), "seeds": list(seeds),
            "interval": "95 % percentile bootstrap over root seeds (scipy.stats.bootstrap; per-seed means; differences "
                        f"paired by root seed), {plan.bootstrap} resamples", "variants": rows}

