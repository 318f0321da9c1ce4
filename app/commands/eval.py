"""``recna eval``: run a frozen controller and report collisions, captures, coverage, speed."""

from __future__ import annotations

import argparse

import numpy as np

from app.commands.teach import positive_int, seed_int
from app.controllers import ControllerFileError, load_controller
from app.episode import RunResult, run_episode, run_generators
from app.output import emit, progress
from sim import RobotParams, Simulator
from teacher import TeacherFileError
from teacher.npzfile import write_npz
from worlds import WorldError, load_world

NAME = "eval"
HELP = "Run a frozen controller (a controller file or 'reflex') and report how it does."
ERRORS = (WorldError, TeacherFileError, ControllerFileError)
TRAJECTORY_FORMAT = "recna-trajectory"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--world", required=True, metavar="W", help="E1..E4 or a world file")
    parser.add_argument("--controller", required=True, metavar="FILE.npz|reflex", help="what drives the robot")
    parser.add_argument("--steps", required=True, type=positive_int, metavar="N", help="steps to run")
    parser.add_argument("--seed", required=True, type=seed_int, metavar="S", help="seed of the run")
    parser.add_argument("--trajectory", metavar="FILE.npz", help="save poses and turns here (atomically)")
    parser.add_argument("--json", action="store_true", help="print one JSON object as the last line")


def reappearance_latency(result: RunResult) -> tuple[list[int], int]:
    """Steps from each target reappearance to the next capture, and how many went uncaptured."""
    captures = np.asarray(result.capture_steps, dtype=np.int64)
    latencies, missed = [], 0
    for r in result.respawn_steps:
        i = int(np.searchsorted(captures, r, side="right"))
        if i < len(captures):
            latencies.append(int(captures[i] - r))
        else:
            missed += 1
    return latencies, missed


def run(args: argparse.Namespace) -> int:
    world = load_world(args.world)
    sim = Simulator(world, RobotParams())
    sim_rng, ctrl_rng = run_generators(args.seed)
    controller = load_controller(args.controller, rng=ctrl_rng)
    if getattr(controller, "learning", False):
        controller.learning = False
    with progress(args.steps, f"eval {world.name}") as bar:
        result = run_episode(sim, controller, args.steps, sim_rng, record=bool(args.trajectory),
                             progress=lambda done: bar.update(done - bar.n))
    summary = {"world": world.name, "controller": args.controller, "seed": args.seed, **result.summary()}
    lines = [f"{args.controller} in {world.name}, seed {args.seed}: {result.steps:,} steps",
             f"  collisions {result.collisions}", f"  captures   {result.captures}",
             f"  coverage   {result.coverage:.3f}",
             f"  speed      {result.steps_per_second:,.0f} steps/s ({result.seconds:.2f} s)"]
    if result.respawn_steps:
        latencies, missed = reappearance_latency(result)
        summary["reappearances"] = len(result.respawn_steps)
        summary["reappearances_missed"] = missed
        summary["steps_to_capture_mean"] = round(float(np.mean(latencies)), 1) if latencies else None
        lines.append(f"  reappearances {len(result.respawn_steps)}, captured after "
                     + (f"{np.mean(latencies):.0f} steps on average" if latencies else "(never)")
                     + (f", {missed} not captured" if missed else ""))
    if args.trajectory:
        write_npz(args.trajectory, {"format": TRAJECTORY_FORMAT, "format_version": 1, "world": world.name,
                                    "controller": args.controller, "seed": args.seed, "steps": result.steps},
                  pose=result.poses, turn=result.turns)
        summary["trajectory"] = str(args.trajectory)
        lines.append(f"  trajectory -> {args.trajectory}")
    emit(summary, "\n".join(lines), as_json=args.json)
    return 0
