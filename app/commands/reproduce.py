"""``recna reproduce [--quick] --out DIR``: every experiment of the paper's section 4."""

from __future__ import annotations

import argparse
from dataclasses import replace

from app.commands.teach import non_negative_int, seed_int
from app.errors import UsageError, check_option
from app.experiments.executors import open_executor
from app.experiments.plan import FULL, QUICK
from app.output import StageBars, emit
from app.experiments.seeds import parse_seeds
from app.recna import check_extend_from, check_extended_target

NAME = "reproduce"
HELP = "Run the paper's section-4 experiments from scratch; write report.md, results.json and figures."


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--out", required=True, metavar="DIR", help="folder for report.md, results.json, figures, files")
    parser.add_argument("--quick", action="store_true", help="fewer steps and networks, the same pipeline (about 5 s)")
    parser.add_argument("--seed", type=seed_int, default=None, help=f"root seed (default: the plan's, {FULL.seed})")
    parser.add_argument("--seeds", default=None, metavar="S1,S2,...",
                        help="run everything once per root seed, into DIR/seed_S, and tabulate which claims "
                             "held under each in DIR/seeds.md (and seeds.json)")
    parser.add_argument("--label-samples", type=non_negative_int, default=None, metavar="K",
                        help=f"noise-averaged labels over K sensings a step (default: the plan's, "
                             f"{FULL.label_samples}); 0 fits the teacher's recorded commands, as the paper does")
    parser.add_argument("--extend-saturated", type=float, default=None, metavar="DEG",
                        help=f"fit the teacher's hard turns as +-DEG (> 15; default: the plan's, "
                             f"{FULL.extend_saturated:g}); 0 fits them as recorded, as the paper does")
    parser.add_argument("--extend-from", type=float, default=None, metavar="DEG",
                        help=f"the smallest turn fitted as +-DEG (in (0, 15]; default: the plan's, "
                             f"{FULL.extend_from:g})")
    parser.add_argument("--ridge", type=float, default=None, metavar="L",
                        help=f"per-sample ridge of every fitted readout (default: the plan's, {FULL.ridge:g})")
    parser.add_argument("--workers", type=int, default=None,
                        help="local worker processes (default: one per core)")
    parser.add_argument("--scheduler", metavar="ADDRESS",
                        help="run the trials on this Dask scheduler (tcp://host:port; the 'dask' extra), "
                             "with --seeds every seed's run at once; its workers must see DIR at the same path")
    parser.add_argument("--json", action="store_true", help="print one JSON object as the last line")


def run(args: argparse.Namespace) -> int:
    plan = QUICK if args.quick else FULL
    seeds = None
    if args.seeds is not None:
        if args.seed is not None:
            raise UsageError("give --seed or --seeds, not both")
        seeds = check_option("--seeds", parse_seeds, args.seeds)
    if args.seed is not None:
        plan = replace(plan, seed=args.seed)
    if args.label_samples is not None:
        plan = replace(plan, label_samples=args.label_samples)
    if args.extend_saturated is not None:
        if args.extend_saturated != 0:
            check_option("--extend-saturated", check_extended_target, args.extend_saturated, note=" (0: off)")
        plan = replace(plan, extend_saturated=args.extend_saturated)
    if args.extend_from is not None:
        check_option("--extend-from", check_extend_from, args.extend_from)
        plan = replace(plan, extend_from=args.extend_from)
    if args.ridge is not None:
        if not args.ridge >= 0:       # also refuses nan
            raise UsageError(f"--ridge must be a non-negative number, got {args.ridge!r}")
        plan = replace(plan, ridge=args.ridge)
    if args.workers is not None and args.workers < 1:
        raise UsageError(f"--workers must be at least 1, got {args.workers}")
    if args.workers is not None and args.scheduler:
        raise UsageError("give --workers or --scheduler, not both (the cluster has its own workers)")
    from app.experiments.reproduce import run_reproduce

    if seeds is not None:
        return _run_seeds(args, plan, seeds)
    with _bars(args) as bars, open_executor(args.scheduler, args.workers) as executor:
        results = run_reproduce(args.out, plan, executor, progress=bars)
    held = sum(c["required_held"] for c in results["claims"])
    lines = [f"wrote {args.out}/report.md, results.json and {len(results.get('figures', []))} figures "
             f"in {results['seconds']} s", f"claims meeting the requirement: {held}/{len(results['claims'])}"]
    for c in results["claims"]:
        lines.append(f"  [{'ok' if c['required_held'] else 'NO'}] {c['claim']}: {c['measured']} (required {c['required']})")
    summary = {"out": args.out, "seconds": results["seconds"], "claims": results["claims"], "quick": args.quick}
    emit(summary, "\n".join(lines), as_json=args.json)
    return 0


def _run_seeds(args: argparse.Namespace, plan, seeds: list[int]) -> int:
    from app.experiments.seeds import against_no_collisions, pooled_counts, run_seeds

    with _bars(args) as bars, open_executor(args.scheduler, args.workers) as executor:
        by_seed = run_seeds(args.out, plan, seeds, executor, progress=bars,
                            at_once=len(seeds) if args.scheduler else 1)
    lines = [f"wrote {args.out}/seed_S for root seeds {', '.join(map(str, seeds))}, and {args.out}/seeds.md"]
    for seed, run in by_seed.items():
        held = sum(c["required_held"] for c in run["claims"])
        failed = [c["claim"] + (" (INASY 0)" if against_no_collisions(c) else "")
                  for c in run["claims"] if not c["required_held"]]
        lines.append(f"  seed {seed}: {held}/{len(run['claims'])} claims meeting the requirement in {run['seconds']} s"
                     + (f"; not: {'; '.join(failed)}" if failed else ""))
    pooled = pooled_counts({seed: run["claims"] for seed, run in by_seed.items()})
    if pooled:
        lines.append("collision claims pooled over the seeds:")
    for row in pooled:
        lines.append(f"  [{'ok' if row['held'] else 'NO'}] {row['claim']}: RECNA {row['RECNA']} vs INASY {row['INASY']} "
                     f"(required RECNA <= {row['bar']:g} x INASY; p at the bar {row['p_value_at_bar']:.2g})")
    summary = {"out": args.out, "quick": args.quick, "pooled": pooled,
               "seeds": {str(s): run for s, run in by_seed.items()}}
    emit(summary, "\n".join(lines), as_json=args.json)
    return 0


def _bars(args: argparse.Namespace) -> StageBars:
    """Progress bars on stderr, only when it is a terminal and the output is not JSON."""
    return StageBars(enabled=False if args.json else None)
