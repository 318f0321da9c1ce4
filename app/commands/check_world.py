"""``recna check-world PATH|E1..E4``: load and validate a world, print a summary."""

from __future__ import annotations

import argparse

from app.output import emit
from worlds import WorldError, free_area, load_world

NAME = "check-world"
HELP = "Load and validate a world (a file or E1..E4) and print a short summary."
ERRORS = (WorldError,)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("world", metavar="PATH|E1..E4", help="a world file or a built-in world name")
    parser.add_argument("--json", action="store_true", help="print one JSON object as the last line")


def run(args: argparse.Namespace) -> int:
    world = load_world(args.world)
    counts = world.counts()
    area = free_area(world)
    summary = {"name": world.name, "bounds": list(world.bounds), "counts": counts,
               "free_area": round(area, 1), "respawn": world.to_dict()["targets"]["respawn"],
               "source": world.source, "valid": True}
    human = (f"{world.name}: valid\n"
             f"  bounds     {list(world.bounds)}\n"
             f"  walls      {counts['wall']}\n"
             f"  obstacles  {counts['obstacle']}\n"
             f"  targets    {counts['target']} (respawn: {summary['respawn']})\n"
             f"  free area  {area:,.0f} d.u.^2")
    emit(summary, human, as_json=args.json)
    return 0
