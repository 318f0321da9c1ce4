"""``recna teach``: let the INASY teacher learn online in a world and save it."""

from __future__ import annotations

import argparse
from typing import Callable

from app.seeds import run_generators
from app.errors import UsageError
from app.recording.learn import learn
from app.output import emit, progress
from sim import RobotParams, Simulator
from teacher import Inasy, InasyParams, TeacherFileError, load_teacher, save_teacher
from worlds import WorldError, load_world

NAME = "teach"
HELP = "Let the INASY teacher learn online (from scratch or from --from) and save it."
ERRORS = (WorldError, TeacherFileError)


def int_at_least(minimum: int, what: str) -> Callable[[str], int]:
    """An argparse type: an integer >= ``minimum``, else "expected <what>, got '<text>'"."""
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            value = minimum - 1
        if value < minimum:
            raise argparse.ArgumentTypeError(f"expected {what}, got {text!r}")
        return value
    return parse


positive_int = int_at_least(1, "a positive integer")


def steps_int(text: str) -> int:
    """An argparse type for ``--steps``: 1 to ``app.loop.chunked.MAX_STEPS``."""
    from app.loop.chunked import MAX_STEPS

    value = positive_int(text)
    if value > MAX_STEPS:
        raise argparse.ArgumentTypeError(f"at most {MAX_STEPS:,} steps (the documented maximum), got {text!r}")
    return value

seed_int = int_at_least(0, "a non-negative integer seed")
non_negative_int = int_at_least(0, "a whole number >= 0")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--world", required=True, metavar="W", help="E1..E4 or a world file")
    parser.add_argument("--steps", required=True, type=steps_int, metavar="N", help="learning steps")
    parser.add_argument("--seed", required=True, type=seed_int, metavar="S", help="seed of the run")
    parser.add_argument("--out", required=True, metavar="TEACHER.npz", help="where to save the teacher")
    parser.add_argument("--from", dest="start", metavar="TEACHER.npz", help="go on learning from this teacher")
    add_teacher_arguments(parser)
    add_robot_arguments(parser)
    parser.add_argument("--json", action="store_true", help="print one JSON object as the last line")


#: The robot's unstated parameters a run can change: option -> ``RobotParams`` field.
ROBOT_OPTIONS = {"--noise-std": "noise_std", "--speed": "speed"}


def add_robot_arguments(parser: argparse.ArgumentParser) -> None:
    """``--noise-std SD``, ``--noise-on-miss`` and ``--speed V`` (``sim.RobotParams``; default: its defaults)."""
    parser.add_argument("--noise-std", default=None, metavar="SD",
                        help=f"SD of the distance sensors' noise in d.u. (default {RobotParams().noise_std:g})")
    parser.add_argument("--noise-on-miss", action="store_true",
                        help="also add the noise to rays that hit nothing within range (default: off)")
    parser.add_argument("--speed", default=None, metavar="V",
                        help=f"d.u. moved per step, below the radius (default {RobotParams().speed:g})")


def robot_overrides(args: argparse.Namespace) -> dict[str, float | bool]:
    """The ``RobotParams`` fields the robot options set, checked by building ``RobotParams``
    (UsageError naming the option otherwise); {} for the defaults."""
    out: dict[str, float | bool] = {}
    for option, field in ROBOT_OPTIONS.items():
        text = getattr(args, field)
        if text is None:
            continue
        try:
            out[field] = float(text)
            RobotParams.from_overrides({field: out[field]})
        except ValueError as exc:
            raise UsageError(f"{option}: {exc if 'could not convert' not in str(exc) else f'expected a number, got {text!r}'}") from None
    if args.noise_on_miss:
        out["noise_on_miss"] = True
    return out


ESCAPE_SIDES = {"left": 1.0, "right": -1.0, "none": 0.0}


def add_teacher_arguments(parser: argparse.ArgumentParser, *, default_note: str = "the teacher's default") -> None:
    """``--escape-side`` and ``--teacher-param NAME=VALUE`` (any ``teacher.InasyParams`` field)."""
    parser.add_argument("--escape-side", choices=tuple(ESCAPE_SIDES), default=None,
                        help=f"the teacher's escape side after a capture (left: the lab's rule; none: no rule, "
                             f"as conditioning gives it, the paper's teacher; default: {default_note})")
    parser.add_argument("--teacher-param", action="append", default=[], metavar="NAME=VALUE",
                        help="set one INASY parameter (teacher.InasyParams, e.g. eta_av=0.4); repeatable")


def teacher_overrides(args: argparse.Namespace) -> dict[str, float]:
    """The INASY parameters ``--escape-side`` and ``--teacher-param`` set, checked by building
    ``InasyParams`` from them (UsageError naming the option otherwise)."""
    out: dict[str, float] = {}
    for item in args.teacher_param:
        name, sep, text = item.partition("=")
        name = name.strip()
        if not sep or not name:
            raise UsageError(f"--teacher-param: expected NAME=VALUE, got {item!r}")
        try:
            value = float(text)
        except ValueError:
            raise UsageError(f"--teacher-param {name}: expected a number, got {text!r}") from None
        default = getattr(InasyParams(), name, None)
        if isinstance(default, int):          # bool and int fields take whole numbers (0 / 1 for a bool)
            if not value.is_integer() or (isinstance(default, bool) and value not in (0, 1)):
                raise UsageError(f"--teacher-param {name}: expected {'0 or 1' if isinstance(default, bool) else 'a whole number'}, "
                                 f"got {text!r}")
            value = bool(value) if isinstance(default, bool) else int(value)
        out[name] = value
    if args.escape_side is not None:
        out["escape_side_after_capture"] = ESCAPE_SIDES[args.escape_side]
    try:
        InasyParams.from_dict(out)
    except (TypeError, ValueError) as exc:
        raise UsageError(f"--teacher-param: {exc}") from None
    return out


def run(args: argparse.Namespace) -> int:
    overrides = teacher_overrides(args)
    robot = robot_overrides(args)
    world = load_world(args.world)
    sim = Simulator(world, RobotParams.from_overrides(robot))
    sim_rng, ctrl_rng = run_generators(args.seed)
    if args.start:
        if overrides:
            raise UsageError("--escape-side and --teacher-param set a new teacher's parameters; a teacher given "
                             "with --from keeps its own")
        inasy = load_teacher(args.start, rng=ctrl_rng)
        history = list(inasy.meta.get("history", []))
    else:
        inasy = Inasy(InasyParams.from_dict(overrides), rng=ctrl_rng)
        history = []
    before = inasy.steps_learned
    with progress(args.steps, f"teach {world.name}") as bar:
        curve = learn(sim, inasy, args.steps, sim_rng, progress=lambda done: bar.update(done - bar.n))
    history.append({"world": world.name, "seed": args.seed, "steps": curve.steps})
    save_teacher(inasy, args.out, seed=args.seed, world_name=world.name, steps_learned=inasy.steps_learned,
                 extra={"history": history, "robot": sim.params.to_dict()})
    summary = {"world": world.name, "seed": args.seed, "out": str(args.out), "from": args.start,
               "params": inasy.params.to_dict(), "robot": sim.params.to_dict(),
               "steps_learned_before": before, "steps_learned": inasy.steps_learned, **curve.summary()}
    human = (f"teacher learned {curve.steps:,} steps in {world.name} (seed {args.seed}; "
             f"{inasy.steps_learned:,} in all) in {curve.result.seconds:.2f} s -> {args.out}\n"
             f"  {summary['collisions']} collisions, {summary['captures']} captures, "
             f"coverage {curve.result.coverage:.3f}\n{curve.table()}")
    emit(summary, human, as_json=args.json)
    return 0
