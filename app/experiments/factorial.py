"""``recna study ablation --factors F1,F2,...``: a full factorial of the lab's changes in E3.

A **factor** (:data:`FACTORS`) is a named group of the lab's changes (``app.experiments.methods.CHANGES``),
off (the paper's fields) or on (the lab's): ``escape-side`` (the teacher's fixed escape side after a
capture), ``drift`` (the student's 1-degree exploration drift in E3), ``learner`` (the three changes to
the learner: noise-averaged labels, input scaling 5, hard turns extended) or one of those three alone.
A **cell** is one level of every chosen factor: the paper's method with the changes of the factors
that are on (changes no factor names stay the paper's). ``k`` factors give ``2 ** k`` cells.

Each cell is fitted and tested in E3 only (escape side and drift act only there) with the ablation's
jobs: the same teachers and demonstrations (``DIR/runs/teachers``), the same RECNA1 fits and E3 tests
(``app.experiments.ablation.e3_student_jobs``, ``DIR/runs/jobs``), so a cell that is an ablation
variant (``paper``, ``lab``, ``paper+escape-side``, ``paper+drift``, ``lab-drift``,
``lab-escape-side``, ...) has that variant's E3 job keys, and a factorial and an ablation in one
folder share their work. Per root seed ``r`` and cell ``c`` a metric's value ``y[r, c]`` is the mean
over the cell's networks (and INASY's runs of the cell's teacher, on the same test streams).

Effects, per root seed, with ``l_i`` in {0, 1} the level of factor ``i`` and ``s_i = 2 l_i - 1``:

- **main effect** of ``i``: the mean of ``y`` over the cells with ``i`` on minus the mean over those
  with it off, ``M_i = sum_c s_i(c) y[c] / 2 ** (k - 1)``;
- **two-way interaction** of ``i`` and ``j``: half the difference of ``i``'s simple effects with
  ``j`` on and with ``j`` off (each averaged over the other factors),
  ``I_ij = ((ybar[i1 j1] - ybar[i0 j1]) - (ybar[i1 j0] - ybar[i0 j0])) / 2 = sum_c s_i s_j y[c] / 2 ** (k - 1)``;
  for ``y = a l_i + b l_j + g l_i l_j`` it is ``g / 2`` (and ``M_i = a + g / 2``);
- **simple effect** of ``i`` at a setting of the other factors: the cell with ``i`` on minus the
  cell with it off, the others at that setting.

Each is bootstrapped over root seeds (its per-seed values; ``app.experiments.verdicts``, 95 %
percentile, paired by construction: one value per seed). Label: "> 0" or "< 0" where the interval
excludes 0 on that side, "includes 0" where it does not. The target (issue 29) for every cell: its
E3 captures at least 0.9 x its teachers' and its collisions at most 2 x theirs, pooled over root
seeds (``verdicts.against_reference``: the ratio of the means where the teachers' interval excludes
0, else the difference); met where both are held.
"""

from __future__ import annotations

import itertools
import time
from concurrent.futures import Executor
from dataclasses import asdict, replace
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from app.experiments import verdicts as v
from app.experiments.ablation import (VARIANTS, AblationPlan, JobSubmitter, Progress, e3_metrics, e3_student_jobs,
                                      inasy_e3_jobs, plan_fields, submit_teachers)
from app.experiments.jobcache import record_launch
from app.experiments.methods import change, method_plan, with_changes
from app.experiments.plan import FULL

LEARNER = ("labels", "input-scaling", "hard-turns")
#: Factor name -> the lab's changes it turns on together.
FACTORS: dict[str, tuple[str, ...]] = {"escape-side": ("escape-side",), "drift": ("drift",), "learner": LEARNER,
                                       **{name: (name,) for name in LEARNER}}
#: Changes that act on the teacher (the rest act on the student only).
TEACHER_CHANGES = ("escape-side",)
TARGET_CAPTURES, TARGET_COLLISIONS = 0.9, 2.0


def parse_factors(text: str) -> tuple[str, ...]:
    """``"escape-side,drift,learner"`` -> the factors in that order. Raises ValueError naming an
    unknown factor, a repeated one, or two that share a change (``learner`` and ``labels``)."""
    names = [name.strip() for name in text.split(",") if name.strip()]
    if not names:
        raise ValueError("name at least one factor")
    seen: set[str] = set()
    for name in names:
        if name not in FACTORS:
            raise ValueError(f"unknown factor {name!r}; known: {', '.join(FACTORS)}")
        shared = seen & set(FACTORS[name])
        if shared:
            raise ValueError(f"factor {name!r} repeats the change {sorted(shared)[0]!r} of another factor")
        seen |= set(FACTORS[name])
    return tuple(names)


def describe_factor(name: str) -> str:
    return "; ".join(change(c).what for c in FACTORS[name])


def cells(factors: Sequence[str]) -> list[tuple[int, ...]]:
    """Every cell's levels (0 off, 1 on; one per factor), the all-off cell first."""
    return list(itertools.product((0, 1), repeat=len(factors)))


def cell_name(factors: Sequence[str], levels: Sequence[int]) -> str:
    on = [f for f, level in zip(factors, levels) if level]
    return "paper" + "".join(f"+{f}" for f in on)


def cell_changes(factors: Sequence[str], levels: Sequence[int]) -> list[str]:
    return [c for f, level in zip(factors, levels) if level for c in FACTORS[f]]


def coinciding_variant(factors: Sequence[str], levels: Sequence[int]) -> str | None:
    """The ablation variant (paper, lab, paper+X, lab-X) whose method is this cell's, or None."""
    plan = with_changes(FULL, cell_changes(factors, levels), "cell")
    for name in VARIANTS:
        try:
            other = method_plan(FULL, name)
        except ValueError:
            continue        # a memory control: not a method
        if other == replace(plan, method=name):
            return name
    return None


def cell_fields(factors: Sequence[str], levels: Sequence[int]) -> dict[str, Any]:
    """What a cell fits and runs (``app.experiments.ablation.plan_fields``)."""
    return plan_fields(with_changes(FULL, cell_changes(factors, levels), cell_name(factors, levels)))


def effect_values(y: dict[tuple[int, ...], float], k: int) -> dict[str, float]:
    """Main effects and two-way interactions (the module's conventions) of one seed's cell values
    ``y`` (levels -> value, all ``2 ** k`` cells); keys ``"0"``, ``"1"``, ... and ``"0x1"``, ..."""
    levels = np.array(sorted(y), dtype=float)
    values = np.array([y[c] for c in sorted(y)], dtype=float)
    signs = 2 * levels - 1
    scale = 2 ** (k - 1)
    out = {str(i): float(signs[:, i] @ values / scale) for i in range(k)}
    for i, j in itertools.combinations(range(k), 2):
        out[f"{i}x{j}"] = float((signs[:, i] * signs[:, j]) @ values / scale)
    return out


def simple_effect_values(y: dict[tuple[int, ...], float], k: int) -> dict[tuple[int, tuple[int, ...]], float]:
    """``(i, the others' levels) -> y[i on] - y[i off]`` at that setting of the other factors."""
    out = {}
    for i in range(k):
        for others in itertools.product((0, 1), repeat=k - 1):
            on, off = (tuple([*others[:i], level, *others[i:]]) for level in (1, 0))
            out[i, others] = y[on] - y[off]
    return out


def label_of(stat: dict[str, Any]) -> str:
    """"> 0" / "< 0" where the interval excludes 0 on that side, "includes 0" where it does not."""
    if stat.get("low") is None:
        return "no interval (one seed)"
    return {"held": "> 0", "not held": "< 0", "unresolved": "includes 0"}[v.side_of(stat["low"], stat["high"], 0.0, "above")]


def run_factorial(out_dir: str | Path, plan: AblationPlan, seeds: Sequence[int], executor: Executor, *,
                  factors: Sequence[str], progress: Progress | None = None, command: str | None = None) -> dict[str, Any]:
    """Run every cell of ``factors`` under ``seeds`` (E3 fits and tests and INASY's E3 runs only);
    write ``factorial.md`` and ``factorial.json``; return the latter. Jobs are submitted seed by
    seed, so an interrupted launch leaves whole root seeds in the job cache."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    tell = progress or (lambda _stage, _done, _total, _item: None)
    started = time.perf_counter()
    grid = cells(factors)
    fields = {c: cell_fields(factors, c) for c in grid}
    side = {c: "lab" if fields[c]["escape_side"] else "paper" for c in grid}
    sides = sorted(set(side.values()), reverse=True)
    prep, prep_cache = submit_teachers(out, plan, seeds, executor, tell, kinds=[f"E3 {s}" for s in sides])
    submit = JobSubmitter(out, executor)
    keys: dict[tuple, Any] = {}
    for root in seeds:
        keys[root, "INASY"] = inasy_e3_jobs(submit, plan, root, prep, sides)
        for c in grid:
            keys[root, c] = e3_student_jobs(submit, plan, root, prep, fields[c])
    done = submit.collect(tell)
    per_seed = {(root, c): e3_metrics(plan, [t for key in keys[root, c] for t in done[key]["tests"]],
                                      [done[key] for key in keys[root, "INASY"][f"E3 {side[c]}"]])
                for root in seeds for c in grid}
    table = summarise_factorial(plan, factors, seeds, per_seed, side)
    table["seconds"] = round(time.perf_counter() - started, 1)
    table.update(jobs=len(submit.jobs), new_jobs=submit.cache.stored, new_teachers=prep_cache.stored, command=command)
    table["launches"] = record_launch(out / "runs" / "factorial_launches.json", command=command,
                                      seconds=table["seconds"], jobs=len(submit.jobs),
                                      new_jobs=submit.cache.stored + prep_cache.stored)
    table["total_seconds"] = round(sum(launch["seconds"] for launch in table["launches"]), 1)
    from app.experiments.factorial_report import write_factorial

    write_factorial(out, table)
    return table


def summarise_factorial(plan: AblationPlan, factors: Sequence[str], seeds: Sequence[int], per_seed: dict,
                        side: dict) -> dict[str, Any]:
    """The cells' metrics, the effects and the target, with intervals over ``seeds``;
    ``per_seed[(root, levels)]``: one seed's metrics of one cell; ``side[levels]``: its teacher."""
    roots, grid, k = list(seeds), cells(factors), len(factors)
    metrics = list(per_seed[roots[0], grid[0]])

    def interval(values: list[float], what: str, kind: int) -> dict[str, Any]:
        return v.bootstrap_interval(values, v.resampler(roots, what, kind), plan.bootstrap)

    rows = [{"name": cell_name(factors, c), "levels": dict(zip(factors, c)), "variant": coinciding_variant(factors, c),
             "paper_learner": not set(cell_changes(factors, c)) & set(LEARNER), "teacher": side[c], "seeds": len(roots),
             "metrics": {m: interval([per_seed[r, c][m] for r in roots], m, 0) for m in metrics}} for c in grid]
    per_effect = {r: {m: effect_values({c: per_seed[r, c][m] for c in grid}, k) for m in metrics} for r in roots}
    effects = []
    for key in per_effect[roots[0]][metrics[0]]:
        parts = [factors[int(i)] for i in key.split("x")]
        name = " x ".join(parts)
        stats = {m: interval([per_effect[r][m][key] for r in roots], f"factorial {name} {m}", 1) for m in metrics}
        for stat in stats.values():
            stat["label"] = label_of(stat)
        effects.append({"name": name, "kind": "main effect" if len(parts) == 1 else "interaction", "factors": parts,
                        "on_teacher": len(parts) == 1 and bool(set(FACTORS[parts[0]]) & set(TEACHER_CHANGES)),
                        "metrics": stats})
    per_simple = {r: {m: simple_effect_values({c: per_seed[r, c][m] for c in grid}, k) for m in metrics} for r in roots}
    simple = []
    for i, others in per_simple[roots[0]][metrics[0]]:
        at = {f: level for j, f in enumerate(factors) if j != i for level in [others[j - (j > i)]]}
        name = f"{factors[i]} at " + (", ".join(f"{f} {'on' if level else 'off'}" for f, level in at.items()) or "-")
        stats = {m: interval([per_simple[r][m][i, others] for r in roots], f"factorial simple {name} {m}", 1)
                 for m in metrics if "INASY" not in m}
        for stat in stats.values():
            stat["label"] = label_of(stat)
        simple.append({"name": name, "factor": factors[i], "at": at, "metrics": stats})
    target = [target_of(row, roots, plan.bootstrap) for row in rows]
    met = [t["cell"] for t in target if t["met"] and t["paper_learner"]]
    return {"plan": asdict(plan), "factors": [{"name": f, "changes": list(FACTORS[f]), "what": describe_factor(f)}
                                             for f in factors],
            "seeds": roots, "metrics": metrics, "cells": rows, "effects": effects, "simple_effects": simple,
            "target": target, "target_met_by_paper_learner": met,
            "interval": "95 % percentile bootstrap over root seeds (scipy.stats.bootstrap; one value per seed and "
                        f"cell: the mean over its networks; effects per seed, then bootstrapped), {plan.bootstrap} resamples"}


def target_of(row: dict[str, Any], roots: list[int], resamples: int) -> dict[str, Any]:
    """The issue's target for one cell: captures >= 0.9 x its teachers', collisions <= 2 x theirs."""
    m = row["metrics"]
    parts = {what: v.against_reference(m[f"E3 {what} per 100k"]["values"], m[f"E3 INASY {what} per 100k"]["values"],
                                       ratio, side, what=f"E3 {what} of RECNA1", of="INASY",
                                       rng=v.resampler(roots, f"factorial target {row['name']} {what}", 2),
                                       units=f"{len(roots)} root seeds", resamples=resamples)
             for what, ratio, side in (("captures", TARGET_CAPTURES, "above"), ("collisions", TARGET_COLLISIONS, "below"))}
    return {"cell": row["name"], "paper_learner": row["paper_learner"], **parts,
            "met": all(p["verdict"] == "held" for p in parts.values())}
