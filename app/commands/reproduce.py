"""``recna reproduce [--quick] --out DIR``: every experiment of the paper's section 4."""

from __future__ import annotations

import argparse
import sys
from dataclasses import replace

from app.commands.teach import non_negative_int
from app.errors import UsageError
from app.experiments.executors import local_pool
from app.experiments.plan import FULL, QUICK
from app.output import emit
from app.recna import check_extend_from, check_extended_target

NAME = "reproduce"
HELP = "Run the paper's section-4 experiments from scratch; write report.md, results.json and figures."


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--out", required=True, metavar="DIR", help="folder for report.md, results.json, figures, files")
    parser.add_argument("--quick", action="store_true", help="fewer steps and networks, the same pipeline (about 5 s)")
    parser.add_argument("--seed", type=int, default=None, help="root seed (default: the plan's, 2009)")
    parser.add_argument("--label-samples", type=non_negative_int, default=None, metavar="K",
                        help=f"noise-averaged labels over K sensings a step (default: the plan's, "
                             f"{FULL.label_samples}); 0 fits the teacher's recorded commands, as the paper does")
    parser.add_argument("--extend-saturated", type=float, default=None, metavar="DEG",
                        help=f"fit the teacher's hard turns as +-DEG (> 15; default: the plan's, "
                             f"{FULL.extend_saturated:g}); 0 fits them as recorded, as the paper does")
    parser.add_argument("--extend-from", type=float, default=None, metavar="DEG",
                        help=f"the smallest turn fitted as +-DEG (in (0, 15]; default: the plan's, "
                             f"{FULL.extend_from:g})")
    parser.add_argument("--workers", type=int, default=None, help="worker processes (default: one per core)")
    parser.add_argument("--json", action="store_true", help="print one JSON object as the last line")


def run(args: argparse.Namespace) -> int:
    plan = QUICK if args.quick else FULL
    if args.seed is not None:
        plan = replace(plan, seed=args.seed)
    if args.label_samples is not None:
        plan = replace(plan, label_samples=args.label_samples)
    if args.extend_saturated is not None:
        if args.extend_saturated != 0:
            try:
                check_extended_target(args.extend_saturated)
            except ValueError as exc:
                raise UsageError(f"--extend-saturated: {exc} (0: off)") from None
        plan = replace(plan, extend_saturated=args.extend_saturated)
    if args.extend_from is not None:
        try:
            check_extend_from(args.extend_from)
        except ValueError as exc:
            raise UsageError(f"--extend-from: {exc}") from None
        plan = replace(plan, extend_from=args.extend_from)
    if args.workers is not None and args.workers < 1:
        raise UsageError(f"--workers must be at least 1, got {args.workers}")
    from app.experiments.reproduce import run_reproduce

    def tell(message: str) -> None:
        if sys.stderr.isatty() and not args.json:
            print(f"  {message}", file=sys.stderr)

    with local_pool(args.workers) as pool:
        results = run_reproduce(args.out, plan, pool, progress=tell)
    held = sum(c["required_held"] for c in results["claims"])
    lines = [f"wrote {args.out}/report.md, results.json and {len(results.get('figures', []))} figures "
             f"in {results['seconds']} s", f"claims meeting the requirement: {held}/{len(results['claims'])}"]
    for c in results["claims"]:
        lines.append(f"  [{'ok' if c['required_held'] else 'NO'}] {c['claim']}: {c['measured']} (required {c['required']})")
    summary = {"out": args.out, "seconds": results["seconds"], "claims": results["claims"], "quick": args.quick}
    emit(summary, "\n".join(lines), as_json=args.json)
    return 0
