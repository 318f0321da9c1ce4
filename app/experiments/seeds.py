"""``recna reproduce --seeds``: the whole run under several root seeds, and which claims held.

One root seed is one draw of teachers, demonstrations, networks and tests. Each seed's run goes
to ``DIR/seed_S`` (its own ``report.md``, ``results.json`` and figures); ``DIR/seeds.md`` has a
row per claim and a column per seed (did the requirement hold), ``DIR/seeds.json`` every seed's
claims.
"""

from __future__ import annotations

import json
import functools
import threading
from concurrent.futures import Executor, ThreadPoolExecutor
from dataclasses import replace
from pathlib import Path
from typing import Any, Sequence

from app.experiments.plan import Plan
from app.experiments.reproduce import Progress
from recna_files.fileio import atomic_write_bytes


def parse_seeds(text: str) -> list[int]:
    """``"2009,1,2"`` -> ``[2009, 1, 2]``: non-negative integers, each once. Raises ValueError."""
    seeds = []
    for part in text.split(","):
        part = part.strip()
        if not part.isdigit():
            raise ValueError(f"expected comma-separated non-negative integers, got {part!r} in {text!r}")
        seeds.append(int(part))
    if len(set(seeds)) != len(seeds):
        raise ValueError(f"each seed once, got {text!r}")
    return seeds


def run_seeds(out_dir: str | Path, plan: Plan, seeds: Sequence[int], executor: Executor, *,
              methods: Sequence[str] = ("paper", "lab"), plans: dict[str, Plan] | None = None,
              progress: Progress | None = None, at_once: int = 1) -> dict[int, dict[str, Any]]:
    """``run_methods`` once per root seed (``plan`` with that seed) into ``out_dir/seed_S``;
    writes the claims tables. Returns ``{seed: {"methods": {method: {"claims": [...], "seconds":
    s}}, "seconds": s}}`` in the order of ``seeds``.

    ``at_once`` > 1 runs that many seeds' pipelines at the same time, all submitting to
    ``executor`` (for a cluster with more workers than one seed's stages keep busy); each run's
    numbers are the same either way. ``progress`` is ``run_methods``': one after another its
    stages are named ``"seed S: <method>: teachers"`` and so on; at once, a single stage
    ``"seeds"`` counts the jobs of every run together."""
    from app.experiments.side_by_side import run_methods

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    tell = progress or (lambda _stage, _done, _total, _item: None)

    def run(seed: int, tell_seed: Progress) -> dict[str, Any]:
        combined = run_methods(out / f"seed_{seed}", replace(plan, seed=seed), methods, executor,
                               plans=plans, progress=tell_seed)
        return {"methods": {m: {"claims": r["claims"], "seconds": r["seconds"]} for m, r in combined["methods"].items()},
                "seconds": combined["seconds"]}

    if at_once <= 1:
        by_seed = {seed: run(seed, lambda stage, *rest, s=seed: tell(f"seed {s}: {stage}", *rest)) for seed in seeds}
    else:
        counts: dict[tuple[int, str], tuple[int, int]] = {}
        lock = threading.Lock()

        def tell_all(seed: int, stage: str, done: int, total: int, item: str) -> None:
            with lock:
                counts[seed, stage] = done, total
                tell("seeds", sum(d for d, _ in counts.values()), sum(t for _, t in counts.values()),
                     f"seed {seed}: {item}" if item else f"seed {seed}")

        with ThreadPoolExecutor(at_once) as runner:
            futures = {seed: runner.submit(run, seed, functools.partial(tell_all, seed)) for seed in seeds}
            by_seed = {seed: futures[seed].result() for seed in seeds}
    write_seeds_reports(out, {seed: json.loads((out / f"seed_{seed}" / "results.json").read_text()) for seed in seeds}, plan)
    return by_seed


def write_seeds_reports(out: Path, runs: dict[int, dict[str, Any]], plan: Plan) -> None:
    """``seeds.md``, ``seeds.json`` (each seed's claims per method) and ``verdicts.json`` (the
    claims over the seeds per method) from each seed's side-by-side results."""
    atomic_write_bytes(out / "seeds.md", (seeds_report(runs, plan) + "\n").encode())
    table = {str(s): {m: r["claims"] for m, r in run["methods"].items()} for s, run in runs.items()}
    atomic_write_bytes(out / "seeds.json", (json.dumps(table, indent=2) + "\n").encode())
    over = {"seeds": list(runs), "methods": over_seeds(runs)}
    atomic_write_bytes(out / "verdicts.json", (json.dumps(over, indent=2) + "\n").encode())


def over_seeds(runs: dict[int, dict[str, Any]]) -> dict[str, list[dict[str, Any]]]:
    """Every claim judged over the root seeds, per method (``claims.judge_seeds``)."""
    from app.experiments.claims import judge_seeds

    methods = list(next(iter(runs.values()))["methods"]) if runs else []
    return {m: judge_seeds({s: run["methods"][m] for s, run in runs.items()}) for m in methods}


def seeds_report(runs: dict[int, dict[str, Any]], plan: Plan) -> str:
    """``seeds.md``: what was run, then per method the claims over the root seeds (each seed's mean
    one unit, paired by seed) and each claim's verdict under each seed alone. ``runs``: each
    seed's side-by-side results (``seed_S/results.json``)."""
    from app.experiments.report import claims_rows

    seeds = ", ".join(str(s) for s in runs)
    methods = list(next(iter(runs.values()))["methods"]) if runs else []
    pooled = over_seeds(runs)
    lines = [
        "# RECNA: the section-4 claims under several root seeds", "",
        f"Root seeds {seeds}; each run as `recna reproduce --seed S --method {'both' if len(methods) > 1 else methods[0]}` "
        f"with this plan otherwise ({plan.networks} networks per configuration, {plan.e3_networks} in E3, tests of "
        f"{plan.short_test_steps} and {plan.long_test_steps} steps). Each seed's own reports are in "
        "`seed_S/report.md` (side by side) and `seed_S/<method>/report.md`. Every random role (teachers, "
        "demonstrations, networks, tests) is a named child of the root seed's SeedSequence (`app/seeds.py`), so no "
        "two seeds share one. The claims and their tests: docs/claims.md.", ""]
    for m in methods:
        lines += [f"## The {m} method", "", f"### Over the {len(runs)} root seeds", "",
                  "Each seed's mean (its count for the long test; its mean delay for E4) is one unit; intervals are "
                  "over the root seeds, paired by seed. A claim without a value under some seed is judged on the seeds "
                  "that have one (the measured column says how many): in E4 a seed has none when a controller never "
                  "captured the first target in its test, so no target reappeared; leaving such seeds out favours "
                  "that controller.", ""] + claims_rows(pooled[m]) + [
                  "", "### Under each seed alone", "",
                  "Each seed's verdict over its own networks and runs (`seed_S/<method>/report.md`).", "",
                  claims_table({s: run["methods"][m]["claims"] for s, run in runs.items()}), ""]
    return "\n".join(lines).rstrip()


_MARK = {"held": "held", "not held": "**not**", "unresolved": "?"}


def claims_table(by_seed: dict[int, list[dict]]) -> str:
    """A markdown table: a row per claim (in the first seed's order, then any new ones; the rows
    shown beside the claims marked), a column per seed (held, **not** held, ? unresolved, ``-``
    where that seed's run has no such claim), and how many seeds held it; the last row, each
    seed's verdict counts over its claims."""
    seeds = list(by_seed)
    names: list[str] = []
    for claims in by_seed.values():
        names += [c["claim"] for c in claims if c["claim"] not in names]
    by_name = {s: {c["claim"]: c for c in claims} for s, claims in by_seed.items()}
    shown = {c["claim"] for claims in by_seed.values() for c in claims if not c.get("is_claim", True)}
    names.sort(key=lambda n: n in shown)
    lines = ["| claim | " + " | ".join(f"seed {s}" for s in seeds) + " | held |",
             "|---|" + "---|" * len(seeds) + "---|"]
    for name in names:
        marks = [by_name[s].get(name) for s in seeds]
        cells = ["-" if c is None else _MARK[c["verdict"]] for c in marks]
        present = sum(c is not None for c in marks)
        held = sum(c["verdict"] == "held" for c in marks if c is not None)
        lines.append(f"| {'*shown:* ' if name in shown else ''}{name} | " + " | ".join(cells) + f" | {held}/{present} |")
    counted = {s: [c for c in by_name[s].values() if c.get("is_claim", True)] for s in seeds}
    lines.append("| claims held / not / ? | " + " | ".join(
        "/".join(str(sum(c["verdict"] == v for c in counted[s])) for v in _MARK) for s in seeds) + " | |")
    return "\n".join(lines)
