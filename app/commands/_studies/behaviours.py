"""``recna study behaviours [--quick] --out DIR [--sizes ...] [--max-behaviours K] [--seeds ...]``."""

from __future__ import annotations

import argparse
from dataclasses import replace

from app.errors import UsageError, check_option

NAME = "behaviours"
HELP = ("How many behaviours can one reservoir learn: fit readouts on 1..K behaviours per reservoir size, "
        "drive each in closed loop against the behaviour learned alone; write behaviours.md, .json, .png.")


def _int_list(text: str) -> tuple[int, ...]:
    try:
        values = tuple(int(item) for item in text.split(",") if item.strip())
    except ValueError:
        raise ValueError(f"expected comma-separated integers, got {text!r}") from None
    if not values:
        raise ValueError("expected at least one integer")
    if len(set(values)) != len(values):
        raise ValueError(f"values repeat: {text}")
    return values


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from app.experiments.behaviours_study import FULL

    parser.add_argument("--out", required=True, metavar="DIR", help="folder for the report and the run's files")
    parser.add_argument("--quick", action="store_true", help="tiny sizes and runs, the same pipeline (seconds)")
    parser.add_argument("--sizes", metavar="N1,N2,...",
                        help=f"reservoir sizes (default {','.join(map(str, FULL.sizes))})")
    parser.add_argument("--max-behaviours", type=int, metavar="K",
                        help=f"study the first K of {', '.join(FULL.behaviours)} (default {FULL.max_behaviours})")
    parser.add_argument("--seeds", metavar="S1,S2,...",
                        help=f"root seeds (default {','.join(map(str, FULL.seeds))})")
    parser.add_argument("--focus-size", type=int, metavar="N",
                        help=f"the size that runs every root seed (default {FULL.focus_size})")
    parser.add_argument("--other-seeds", type=int, metavar="N",
                        help=f"the other sizes run the first N root seeds, 0 all (default {FULL.other_seeds})")
    for flag, field, what in (("--demo-steps", "demo_steps", "each demonstration's steps"),
                              ("--label-samples", "label_samples", "sensings each demonstration label averages"),
                              ("--test-steps", "test_steps", "each closed-loop test's steps"),
                              ("--shadow-samples", "shadow_samples",
                               "sensings the supervisor's mean command on a test's path averages"),
                              ("--switch-seeds", "switch_seeds", "root seeds the switching test runs, 0 none")):
        parser.add_argument(flag, type=int, metavar="N", dest=field, help=f"{what} (default {getattr(FULL, field)})")
    parser.add_argument("--hold-ratio", type=float, metavar="R",
                        help=f"a behaviour is kept above this fraction of solo (default {FULL.hold_ratio:g})")
    parser.add_argument("--workers", type=int, help="local worker processes (default: one per core)")
    parser.add_argument("--scheduler", metavar="ADDRESS", help="run the jobs on this Dask scheduler")
    parser.add_argument("--json", action="store_true", help="print one JSON object as the last line")


def run(args: argparse.Namespace) -> int:
    from app.experiments.behaviours_study import FULL, QUICK, StudyPlan, run_study
    from app.experiments.executors import open_executor
    from app.output import StageBars, emit

    plan: StudyPlan = QUICK if args.quick else FULL
    changes = {}
    if args.sizes:
        changes["sizes"] = check_option("--sizes", _int_list, args.sizes)
    if args.seeds:
        changes["seeds"] = check_option("--seeds", _int_list, args.seeds)
    for field in ("max_behaviours", "focus_size", "other_seeds", "demo_steps", "label_samples", "test_steps",
                  "shadow_samples", "switch_seeds", "hold_ratio"):
        if getattr(args, field) is not None:
            changes[field] = getattr(args, field)
    sizes = changes.get("sizes", plan.sizes)
    if "focus_size" not in changes and plan.focus_size not in sizes:
        changes["focus_size"] = sizes[len(sizes) // 2]
    if plan.switch_size not in sizes or "focus_size" in changes:
        changes["switch_size"] = changes.get("focus_size", plan.focus_size)
    try:
        plan = replace(plan, **changes)
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    if args.workers is not None and args.workers < 1:
        raise UsageError(f"--workers must be at least 1, got {args.workers}")
    if args.workers is not None and args.scheduler:
        raise UsageError("give --workers or --scheduler, not both")
    command = _command(args)
    with StageBars(enabled=False if args.json else None) as bars, \
            open_executor(args.scheduler, args.workers) as executor:
        study = run_study(args.out, plan, executor, progress=bars, command=command)
    lines = [f"wrote {args.out}/behaviours.md, behaviours.json" + (f", {study['figure']}" if study["figure"] else "")
             + f" in {study['seconds']} s ({study['new_jobs']} new jobs)"]
    for size, c in study["capacity"]["trained"].items():
        u = study["capacity"]["unseen"][size]
        lines.append(f"  {size} units hold {c['holds']} of {c['tested']} behaviours in their own worlds (first fail: "
                     f"{c['first_fail'] or '-'}), {u['holds']} in an unseen world (first fail: {u['first_fail'] or '-'})")
    summary = {"out": args.out, "seconds": study["seconds"], "new_jobs": study["new_jobs"],
               "capacity": study["capacity"], "behaviours": plan.studied, "sizes": list(plan.sizes),
               "seeds": list(plan.seeds), "quick": args.quick}
    emit(summary, "\n".join(lines), as_json=args.json)
    return 0


def _command(args: argparse.Namespace) -> str:
    """The command line that makes this report (recorded in it)."""
    parts = ["recna study behaviours", f"--out {args.out}"] + (["--quick"] if args.quick else [])
    for option in ("sizes", "seeds", "max_behaviours", "focus_size", "other_seeds", "demo_steps", "label_samples",
                   "test_steps", "shadow_samples", "switch_seeds", "hold_ratio", "workers", "scheduler"):
        if getattr(args, option) is not None:
            parts.append(f"--{option.replace('_', '-')} {getattr(args, option)}")
    return " ".join(parts)
