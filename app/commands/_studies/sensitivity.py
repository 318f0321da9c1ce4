"""``recna study sensitivity --seeds S1,S2,... --out DIR``: the unstated choices, one at a time."""

from __future__ import annotations

import argparse
import sys
from dataclasses import replace

from app.commands.teach import positive_int
from app.errors import UsageError, check_option
from app.experiments.executors import open_executor
from app.experiments.seeds import parse_seeds
from app.output import emit

NAME = "sensitivity"
HELP = ("One-at-a-time sweeps of the choices the paper never states (sensor noise SD, noise on missed rays, speed, "
        "reservoir bias, spectral radius on W or on the leaky Jacobian) for the teachers and both methods' students, "
        "over root seeds; writes DIR/sensitivity.md and DIR/sensitivity.json with each setting's verdicts and the "
        "verdicts that flip.")

#: Step and network counts of every setting's ablation: option -> AblationPlan field.
SIZES = {"networks": "networks", "e3_networks": "e3_networks", "e3_steps": "e3_test_steps",
         "short_steps": "short_test_steps", "learn_e1_steps": "learn_e1_steps", "learn_e3_steps": "learn_e3_steps",
         "demo_steps": "demo_steps", "bootstrap": "bootstrap"}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--seeds", required=True, metavar="S1,S2,...", help="root seeds (each once)")
    parser.add_argument("--out", required=True, metavar="DIR", help="folder for sensitivity.md, .json, settings/, runs/")
    parser.add_argument("--quick", action="store_true", help="the quick ablation's tiny sizes (seconds a setting)")
    parser.add_argument("--sweeps", default=None, metavar="S1,S2,...",
                        help="which sweeps: noise, miss, speed, bias, radius (default: all; the default setting always)")
    parser.add_argument("--noise-sds", default=None, metavar="SD1,SD2,...",
                        help="sensor noise SDs in d.u. (default 0,7.75,30,60,120; 60 is the default setting)")
    parser.add_argument("--speeds", default=None, metavar="V1,V2,...",
                        help="speeds in d.u. per step, each below the radius 15 (default 3,6,12; 6 is the default)")
    parser.add_argument("--bias", default=None, metavar="B", help="the nonzero reservoir bias scaling (default 0.2)")
    parser.add_argument("--jacobian-radii", default=None, metavar="R1,R2,...",
                        help="spectral radii set on the leaky Jacobian of RECNA2 and RECNA3, each >= 0.9 (default 0.9, "
                             "the paper's value: their W = 0)")
    for option, field in SIZES.items():
        parser.add_argument(f"--{option.replace('_', '-')}", type=positive_int, default=None, metavar="N",
                            help=f"every setting's {field.replace('_', ' ')} (default: the ablation's)")
    parser.add_argument("--no-timescales", action="store_true",
                        help="fit RECNA1 alone (no timescale order, and the radius sweep then changes nothing)")
    parser.add_argument("--workers", type=positive_int, default=None, help="local worker processes (default: one per core)")
    parser.add_argument("--scheduler", metavar="ADDRESS", help="run the trials on this Dask scheduler (tcp://host:port)")
    parser.add_argument("--json", action="store_true", help="print one JSON object as the last line")


def _numbers(text: str) -> tuple[float, ...]:
    """``"0,7.75,30"`` -> (0.0, 7.75, 30.0), each once. Raises ValueError."""
    values = []
    for part in text.split(","):
        try:
            values.append(float(part))
        except ValueError:
            raise ValueError(f"expected numbers separated by commas, got {part.strip()!r}") from None
    if len(set(values)) != len(values):
        raise ValueError(f"each value once, got {text!r}")
    return tuple(values)


def _number(text: str) -> float:
    values = _numbers(text)
    if len(values) != 1:
        raise ValueError(f"expected one number, got {text!r}")
    return values[0]


def _names(text: str) -> tuple[str, ...]:
    return tuple(name.strip() for name in text.split(",") if name.strip())


def plan_of(args: argparse.Namespace):
    """The :class:`SensitivityPlan` of the options; a bad value is a UsageError naming its flag."""
    from app.experiments.ablation import QUICK_ABLATION, AblationPlan
    from app.experiments.sensitivity import SensitivityPlan

    base = QUICK_ABLATION if args.quick else AblationPlan()
    for option, field in SIZES.items():
        if getattr(args, option) is not None:
            base = replace(base, **{field: getattr(args, option)})
    if args.no_timescales:
        base = replace(base, timescales=False)
    plan = SensitivityPlan(base=base)
    for flag, option, field, parse in (("--sweeps", "sweeps", "sweeps", _names),
                                       ("--noise-sds", "noise_sds", "noise_sds", _numbers),
                                       ("--speeds", "speeds", "speeds", _numbers), ("--bias", "bias", "bias", _number),
                                       ("--jacobian-radii", "jacobian_radii", "jacobian_radii", _numbers)):
        text = getattr(args, option)
        if text is not None:
            plan = check_option(flag, lambda t: replace(plan, **{field: parse(t)}), text)
    return plan


def run(args: argparse.Namespace) -> int:
    from app.experiments.sensitivity import run_sensitivity

    seeds = check_option("--seeds", parse_seeds, args.seeds)
    if args.workers is not None and args.scheduler:
        raise UsageError("give --workers or --scheduler, not both (the cluster has its own workers)")
    plan = plan_of(args)

    def tell(setting: str, stage: str, done: int, total: int) -> None:
        if not args.json and (done == total or done % 10 == 0):
            print(f"{setting}: {stage} {done}/{total}", file=sys.stderr, flush=True)

    with open_executor(args.scheduler, args.workers) as executor:
        table = run_sensitivity(args.out, plan, seeds, executor, progress=tell, command=_command(args))
    lines = [f"wrote {args.out}/sensitivity.md and sensitivity.json: {len(table['results'])} settings, root seeds "
             f"{', '.join(map(str, seeds))}, {table['seconds']} s; {len(table['flips'])} verdicts differ from the "
             "default setting's"]
    lines += [f"  {f['setting']}: {f['method']} {f['claim']}: {f['default']} -> {f['now']}" for f in table["flips"]]
    emit({"out": args.out, "quick": args.quick, **table}, "\n".join(lines), as_json=args.json)
    return 0


def _command(args: argparse.Namespace) -> str:
    """The command line that makes this table (recorded in it)."""
    parts = ["recna study sensitivity", f"--seeds {args.seeds}", f"--out {args.out}"]
    parts += ["--quick"] if args.quick else []
    for option in ("sweeps", "noise_sds", "speeds", "bias", "jacobian_radii", *SIZES, "workers", "scheduler"):
        if getattr(args, option) is not None:
            parts.append(f"--{option.replace('_', '-')} {getattr(args, option)}")
    parts += ["--no-timescales"] if args.no_timescales else []
    return " ".join(parts)
