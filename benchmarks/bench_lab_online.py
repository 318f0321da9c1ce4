"""The lab's simulation thread with the live readout learning: steps per second, side by side.

Run: ``.venv/bin/python benchmarks/bench_lab_online.py`` (about a minute; ``--quick`` for a
smoke run). A headless :class:`app.lab.core.LabCore` in E1 runs ``core.step(n)`` (paused, so
the thread does nothing but step) in rounds, the variants alternating round by round:

* a frozen 400-unit RECNA1 readout drives ("RECNA", what the lab ran before live learning);
* INASY drives and the live readout learns (400 units, one RLS step a step);
* "RECNA (live)" drives and goes on learning, INASY labelling as the shadow.

Prints each variant's median steps per second and its ratio to the frozen driver's. The goal is
at least 3,000 steps per second while learning live; the dashboard's own cost (one frame at
30 Hz, ``benchmarks/bench_lab.py``) comes on top.
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from app.lab.core import INASY, LabCore  # noqa: E402
from app.lab.online import LIVE  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="3 rounds of 1,000 steps")
    args = parser.parse_args()
    rounds, steps = (3, 1_000) if args.quick else (7, 3_000)
    core = LabCore("E1", seed=0, speed=math.inf, playing=False).start()
    try:
        core.set_live_learning(True).result(120)
        core.step(3_000).result(600)                      # a readout worth driving with
        frozen = core.freeze_live("frozen")
        variants = {"RECNA (frozen) drives": (frozen, False), "INASY drives, live readout learns": (INASY, True),
                    "RECNA (live) drives and learns": (LIVE, True)}
        rates: dict[str, list[float]] = {name: [] for name in variants}
        for _ in range(rounds):
            for name, (driver, learn) in variants.items():
                core.drive_with(driver).result(60)
                core.set_live_learning(learn).result(60)
                core.step(200).result(600)                # past the driver's washout
                started = time.perf_counter()
                core.step(steps).result(600)
                rates[name].append(steps / (time.perf_counter() - started))
    finally:
        core.stop()
    base = statistics.median(rates["RECNA (frozen) drives"])
    print(f"lab simulation thread in E1, 400 units, medians of {rounds} rounds x {steps:,} steps:")
    for name, values in rates.items():
        rate = statistics.median(values)
        print(f"  {name:<36} {rate:8,.0f} steps/s  ({rate / base:.2f}x the frozen driver's; goal while "
              f"learning: >= 3,000)")


if __name__ == "__main__":
    main()
