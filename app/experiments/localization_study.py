"""``recna study localization``: where the reservoir knows the robot is, over root seeds.

Per root seed and world in which a driver is trained (``E2@E1``: E2 driven by the E1 driver),
an INASY teacher learns there (``localization learn``), records a demonstration (``localization
demo``) and a RECNA reservoir (``localization network``) is fitted on it: the driver, cheap (a
few seconds a world on one core) and a reservoir controller like the papers'. Then per root seed
and world one job (``app.experiments.localization.decode_world``) records the runs and scores the
decoders and place cells. Each root seed gives one value per metric; intervals are 95 % percentile
bootstraps over root seeds (``app.experiments.ablation.bootstrap_interval``), and the reservoir
against each control is the bootstrap of the per-seed differences, paired by root seed.
"Memory matters" for a metric when the reservoir is better than both the ``inputs`` and the
``features-only`` control with both intervals of the differences excluding 0; "no" when a
control is better with its interval excluding 0; "unresolved" otherwise. Finished jobs are kept
under ``DIR/runs`` (``app.experiments.jobcache``).
"""

from __future__ import annotations

import json
import time
from concurrent.futures import Executor
from dataclasses import asdict
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np

from app.experiments.ablation import collect, bootstrap_interval, resampler
from app.experiments.jobcache import JobCache, record_launch
from app.experiments.localization import LocalizationPlan, REPRESENTATIONS, decode_world, world_key
from app.seeds import role_seed
from recna_files.fileio import atomic_write_bytes

Progress = Callable[[str, int, int, str], None]
DEFAULT_WORLDS = "E1,E3,E2@E1"
#: metric -> (where in a job's decoders, True when lower is better)
DECODER_METRICS: dict[str, tuple[tuple[str, ...], bool]] = {
    "position median error (d.u.)": (("position", "median"), True),
    "position 90th pct error (d.u.)": (("position", "p90"), True),
    "region balanced accuracy": (("region_accuracy",), False),
    "event precision": (("events", "precision"), False),
    "event recall": (("events", "recall"), False),
}
CELL_METRICS: dict[str, tuple[str, ...]] = {
    "bits per sample (median unit)": ("bits_per_sample", "median"),
    "bits per sample (90th pct unit)": ("bits_per_sample", "p90"),
    "sparsity (median unit)": ("sparsity", "median"),
    "heading consistency (median unit)": ("heading_consistency", "median"),
    "linear decoding error (median, d.u.)": ("linear_error", "median"),
    "most-active-unit decoding error (median, d.u.)": ("winner_error", "median"),
}


def parse_worlds(text: str) -> list[tuple[str, str]]:
    """``"E1,E3,E2@E1"`` -> [(world, the world its driver is trained in), ...]."""
    out = []
    for item in (part.strip() for part in text.split(",")):
        if not item:
            continue
        world, _, trained = item.partition("@")
        if not world or (item.count("@") > 1) or ("@" in item and not trained):
            raise ValueError(f"expected WORLD or WORLD@TRAINED_IN, got {item!r}")
        out.append((world, trained or world))
    if not out:
        raise ValueError("name at least one world")
    if len({w for w, _ in out}) != len(out):
        raise ValueError(f"a world is named twice: {text}")
    return out


def prepare_driver(world: str, plan_fields: dict[str, Any], *, root: int, out_dir: str) -> dict[str, Any]:
    """Teach INASY in ``world``, record its demonstration, fit the RECNA driver on it."""
    from app.experiments.prepare import teach_and_record
    from app.experiments.trials import fit_model

    plan = LocalizationPlan(**plan_fields)
    key = world_key(world)
    Path(out_dir).mkdir(parents=True, exist_ok=True)
    taught = teach_and_record(world, learn_steps=plan.learn_steps, demo_steps=plan.demo_steps,
                              seed=role_seed(root, "localization learn", key),
                              demo_seed=role_seed(root, "localization demo", key), out_dir=out_dir)
    path = str(Path(out_dir) / f"driver_{Path(world).stem}.npz")
    fitted = fit_model(taught["demo"], {"config": plan.config, "size": plan.size},
                       seed=role_seed(root, "localization network", key), index=0, out_path=path)
    return {"world": world, "driver": path, "nmse": fitted["nmse"], "teacher": taught["teacher"],
            "demo_collisions": taught["demo_collisions"]}


def run_localization(out_dir: str | Path, plan: LocalizationPlan, seeds: Sequence[int], worlds: Sequence[tuple[str, str]],
                     executor: Executor, *, progress: Progress | None = None, command: str | None = None) -> dict[str, Any]:
    """Run the study; write ``localization.json``, ``localization.md`` and the figures; return the table."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    tell = progress or (lambda _stage, _done, _total, _item: None)
    started = time.perf_counter()
    fields = asdict(plan)
    driving = {k: fields[k] for k in ("learn_steps", "demo_steps", "config", "size")}
    prep_cache = JobCache(out / "runs" / "drivers")
    prep_jobs = {}
    for root in seeds:
        for trained in sorted({t for _, t in worlds}):
            key = json.dumps(["driver", root, trained, driving], sort_keys=True)
            prep_jobs[key] = prep_cache.get(key) or executor.submit(
                prepare_driver, trained, fields, root=root, out_dir=str(out / "runs" / f"seed_{root}"))
    drivers = {(r["world"], json.loads(k)[1]): r for k, r in collect(prep_jobs, "drivers", tell, prep_cache).items()}
    cache = JobCache(out / "runs" / "jobs")
    jobs = {}
    for i, root in enumerate(seeds):
        for world, trained in worlds:
            key = json.dumps(["decode", root, world, trained, fields], sort_keys=True)
            jobs[key] = cache.get(key) or executor.submit(decode_world, world, drivers[trained, root]["driver"], fields,
                                                          root=root, figure=i == 0)
    done = {tuple(json.loads(k)[1:3]): r for k, r in collect(jobs, "worlds", tell, cache).items()}
    table = summarise(plan, seeds, worlds, done)
    table["drivers"] = [{"root": root, "world": w, "nmse": r["nmse"], "demo_collisions": r["demo_collisions"]}
                        for (w, root), r in sorted(drivers.items(), key=lambda kv: (kv[0][1], kv[0][0]))]
    table["seconds"] = round(time.perf_counter() - started, 1)
    table["command"] = command
    table["launches"] = record_launch(out / "runs" / "launches.json", command=command, seconds=table["seconds"],
                                      jobs=len(jobs) + len(prep_jobs), new_jobs=cache.stored + prep_cache.stored)
    table["total_seconds"] = round(sum(launch["seconds"] for launch in table["launches"]), 1)
    from app.experiments.localization_report import render, write_figures

    table["figures"] = write_figures(out, {w: done[seeds[0], w].get("figure") for w, _ in worlds}, seeds[0])
    atomic_write_bytes(out / "localization.json", (json.dumps(table, indent=1, allow_nan=True) + "\n").encode())
    atomic_write_bytes(out / "localization.md", (render(table) + "\n").encode())
    return table


def _dig(value: dict, path: Sequence[str]) -> float:
    for key in path:
        value = value[key]
    return float(value)


def verdict(differences: list[dict[str, Any]], lower_better: bool) -> str:
    """"yes" when every difference (reservoir - control) is resolved in the reservoir's favour,
    "no" when one is resolved against it, "unresolved" otherwise."""
    def side(d):
        if d["low"] is None or not np.isfinite(d["low"]):
            return 0
        better = d["high"] < 0 if lower_better else d["low"] > 0
        worse = d["low"] > 0 if lower_better else d["high"] < 0
        return 1 if better else -1 if worse else 0
    sides = [side(d) for d in differences]
    return "no" if -1 in sides else "yes" if all(s == 1 for s in sides) else "unresolved"


def summarise(plan: LocalizationPlan, seeds: Sequence[int], worlds, done: dict) -> dict[str, Any]:
    """Intervals per world, metric and representation; paired differences and verdicts."""
    rows = []
    roots = list(seeds)
    for world, trained in worlds:
        jobs = [done[root, world] for root in roots]
        row: dict[str, Any] = {"world": world, "trained_in": trained, "regions": jobs[0]["regions"],
                               "region_kind": jobs[0]["region_kind"], "decoders": {}, "place_cells": {},
                               "collisions per run": bootstrap_interval([np.mean(j["collisions"]) for j in jobs],
                                                                        resampler(roots, f"loc {world} collisions", 0), plan.bootstrap),
                               "coverage": bootstrap_interval([np.mean(j["coverage"]) for j in jobs],
                                                              resampler(roots, f"loc {world} coverage", 0), plan.bootstrap)}
        for metric, (path, lower) in DECODER_METRICS.items():
            per = {rep: [_dig(j["decoders"][rep], path) for j in jobs] for rep in (*REPRESENTATIONS, "chance")}
            entry = {rep: bootstrap_interval(v, resampler(roots, f"loc {world} {metric} {rep}", 0), plan.bootstrap)
                     for rep, v in per.items()}
            diffs = {c: bootstrap_interval(np.subtract(per["reservoir"], per[c]),
                                           resampler(roots, f"loc {world} {metric} reservoir-{c}", 1), plan.bootstrap)
                     for c in ("inputs", "features-only", "chance")}
            entry["reservoir minus"] = diffs
            entry["memory matters"] = verdict([diffs["inputs"], diffs["features-only"]], lower)
            entry["beats chance"] = verdict([diffs["chance"]], lower)
            entry["lower is better"] = lower
            row["decoders"][metric] = entry
        for rep in ("reservoir", "features-only"):
            row["place_cells"][rep] = {
                kind: {metric: bootstrap_interval([_dig(j["place_cells"][rep][kind], path) for j in jobs],
                                                  resampler(roots, f"loc {world} {rep} {kind} {metric}", 0), plan.bootstrap)
                       for metric, path in CELL_METRICS.items()}
                for kind in ("raw", "SFA", "ICA")}
        rows.append(row)
    return {"plan": asdict(plan), "seeds": roots, "worlds": [f"{w}@{t}" if w != t else w for w, t in worlds],
            "interval": f"95 % percentile bootstrap over root seeds (scipy.stats.bootstrap), {plan.bootstrap} resamples; "
                        "differences paired by root seed", "rows": rows}
