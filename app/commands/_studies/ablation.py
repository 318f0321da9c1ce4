"""``recna study ablation --seeds S1,S2,... --out DIR``: what each of the lab's changes buys.

With ``--factors F1,F2,...`` a full factorial of those factors in E3 instead
(``app.experiments.factorial``: DIR/factorial.md and factorial.json; the same job cache).
"""

from __future__ import annotations

import argparse
from dataclasses import replace

from app.commands.teach import positive_int
from app.errors import UsageError, check_option
from app.experiments.executors import open_executor
from app.experiments.seeds import parse_seeds
from app.output import StageBars, emit

NAME = "ablation"
HELP = ("The paper's method, the lab's, each change alone and the memory controls (memoryless, features-only, "
        "delay lines), over root seeds; "
        "writes DIR/ablation.md and DIR/ablation.json with 95 % intervals. With --factors: a full factorial "
        "of those factors in E3 (DIR/factorial.md, factorial.json; the same job cache).")

SHOWN = ("E1 collisions per 10k", "E2 collisions per 10k", "E3 captures per 100k", "E3 collisions per 100k")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--seeds", required=True, metavar="S1,S2,...", help="root seeds (each once)")
    parser.add_argument("--out", required=True, metavar="DIR", help="folder for ablation.md, ablation.json, runs/")
    parser.add_argument("--quick", action="store_true", help="tiny step and network counts (seconds a seed)")
    parser.add_argument("--variant-seeds", type=positive_int, default=None, metavar="N",
                        help="run every variant but paper and lab under the first N seeds only (default: all)")
    parser.add_argument("--networks", type=positive_int, default=None, metavar="N",
                        help="networks per configuration in E1/E2, and INASY runs (default 4)")
    parser.add_argument("--e3-networks", type=positive_int, default=None, metavar="N",
                        help="RECNA1 networks in E3, and INASY runs (default 4)")
    parser.add_argument("--e3-steps", type=positive_int, default=None, metavar="N",
                        help="steps of each E3 test (default 100000)")
    parser.add_argument("--variants", default=None, metavar="V1,V2,...",
                        help="run only these variants (default: every one; paper and lab always among them)")
    parser.add_argument("--factors", default=None, metavar="F1,F2,...",
                        help="a full factorial of these factors in E3 instead of the variants: escape-side, drift, "
                             "learner (labels + input-scaling + hard-turns) or one of those three; main effects and "
                             "two-way interactions paired by root seed (DIR/factorial.md, factorial.json)")
    parser.add_argument("--no-timescales", action="store_true",
                        help="fit RECNA1 alone, not RECNA2 and RECNA3 (no paired timescale metrics)")
    parser.add_argument("--workers", type=positive_int, default=None, help="local worker processes (default: one per core)")
    parser.add_argument("--scheduler", metavar="ADDRESS",
                        help="run the trials on this Dask scheduler (tcp://host:port; the 'dask' extra); its "
                             "workers must see DIR at the same path")
    parser.add_argument("--json", action="store_true", help="print one JSON object as the last line")


def run(args: argparse.Namespace) -> int:
    from app.experiments.ablation import QUICK_ABLATION, VARIANTS, AblationPlan, run_ablation

    seeds = check_option("--seeds", parse_seeds, args.seeds)
    if args.workers is not None and args.scheduler:
        raise UsageError("give --workers or --scheduler, not both (the cluster has its own workers)")
    plan = QUICK_ABLATION if args.quick else AblationPlan()
    for option, name in (("networks", "networks"), ("e3_networks", "e3_networks"), ("e3_steps", "e3_test_steps")):
        if getattr(args, option) is not None:
            plan = replace(plan, **{name: getattr(args, option)})
    if args.no_timescales:
        plan = replace(plan, timescales=False)
    if args.factors is not None:
        return _run_factorial(args, plan, seeds)
    variants = check_option("--variants", _variants, args.variants) if args.variants else VARIANTS
    with StageBars(enabled=False if args.json else None) as bars, open_executor(args.scheduler, args.workers) as executor:
        table = run_ablation(args.out, plan, seeds, executor, variants=variants, variant_seeds=args.variant_seeds,
                             progress=bars, command=_command(args))
    lines = [f"wrote {args.out}/ablation.md and ablation.json: {len(table['variants'])} variants, root seeds "
             f"{', '.join(map(str, seeds))}, {table['jobs']} jobs in {table['seconds']} s"]
    for row in table["variants"]:
        parts = [f"{name} {row['metrics'][name]['mean']:.2f}" for name in SHOWN]
        lines.append(f"  {row['name']} ({row['seeds']} seeds): " + ", ".join(parts))
    emit({"out": args.out, "quick": args.quick, **table}, "\n".join(lines), as_json=args.json)
    return 0


#: Options of the variants that a factorial (E3 only, every cell under every seed) has no use for.
NOT_WITH_FACTORS = ("variants", "variant_seeds", "networks", "no_timescales")


def _run_factorial(args: argparse.Namespace, plan, seeds: list[int]) -> int:
    from app.experiments.factorial import parse_factors, run_factorial

    factors = check_option("--factors", parse_factors, args.factors)
    for option in NOT_WITH_FACTORS:
        if getattr(args, option) not in (None, False):
            raise UsageError(f"--{option.replace('_', '-')} does not apply with --factors (E3 only, every cell "
                             "under every root seed)")
    with StageBars(enabled=False if args.json else None) as bars, open_executor(args.scheduler, args.workers) as executor:
        table = run_factorial(args.out, plan, seeds, executor, factors=factors, progress=bars, command=_command(args))
    lines = [f"wrote {args.out}/factorial.md and factorial.json: {len(table['cells'])} cells, root seeds "
             f"{', '.join(map(str, seeds))}, {table['jobs']} jobs in {table['seconds']} s"]
    for row in table["cells"]:
        parts = [f"{name} {row['metrics'][name]['mean']:.2f}" for name in SHOWN[2:]]
        lines.append(f"  {row['name']}: " + ", ".join(parts))
    met = table["target_met_by_paper_learner"]
    lines.append("  target (>= 0.9 x the teachers' captures, <= 2 x their collisions) met with the paper's learner by: "
                 + (", ".join(met) if met else "no cell"))
    emit({"out": args.out, "quick": args.quick, **table}, "\n".join(lines), as_json=args.json)
    return 0


def _command(args: argparse.Namespace) -> str:
    """The command line that makes this table (recorded in it)."""
    parts = ["recna study ablation", f"--seeds {args.seeds}", f"--out {args.out}"]
    parts += ["--quick"] if args.quick else []
    for option in ("factors", "variant_seeds", "networks", "e3_networks", "e3_steps", "variants", "workers", "scheduler"):
        if getattr(args, option) is not None:
            parts.append(f"--{option.replace('_', '-')} {getattr(args, option)}")
    parts += ["--no-timescales"] if args.no_timescales else []
    return " ".join(parts)


def _variants(text: str) -> tuple[str, ...]:
    """``"paper,lab,features-only"`` -> the variants in VARIANTS' order; paper and lab always
    (every other variant is compared with one of them). Raises ValueError naming an unknown one."""
    from app.experiments.ablation import VARIANTS

    names = {name.strip() for name in text.split(",") if name.strip()}
    unknown = sorted(names - set(VARIANTS))
    if unknown:
        raise ValueError(f"unknown variant {unknown[0]!r}; known: {', '.join(VARIANTS)}")
    return tuple(v for v in VARIANTS if v in names | {"paper", "lab"})
