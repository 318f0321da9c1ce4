"""Benchmark the lab: the server-side cost of one dashboard frame, and the simulation speed
while the view refreshes at 30 Hz with a 600-unit RECNA (RECNA3) driving. Prints medians.

    .venv/bin/python benchmarks/bench_lab.py
"""

from __future__ import annotations

import math
import statistics
import tempfile
import time

import viser

from app.lab.core import FitSpec, LabCore
from app.lab.dashboard import Dashboard


def main() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        core = LabCore("E1", seed=0, data=tmp, speed=math.inf).start()
        job = core.record(3000)                       # a short demonstration of the (untrained) teacher
        assert job.wait(60) and job.status == "done", job.message
        (rec,) = core.recordings
        fit = core.fit(rec, FitSpec(preset="RECNA3", seed=0))
        assert fit.wait(120) and fit.status == "done", fit.message
        (model,) = core.models
        core.drive_with(model).result(5)
        server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
        dash = Dashboard(core, server, fps=30.0)
        try:
            frames, cpu, rates = [], [], []
            for _ in range(5):                         # 5 windows of 1 s with the view at 30 Hz
                n0, t0 = core.total, time.perf_counter()
                next_t = t0
                while time.perf_counter() - t0 < 1.0:
                    f0, c0 = time.perf_counter(), time.thread_time()
                    dash.frame()
                    frames.append(time.perf_counter() - f0)
                    cpu.append(time.thread_time() - c0)
                    next_t += 1 / 30
                    time.sleep(max(0.0, next_t - time.perf_counter()))
                rates.append((core.total - n0) / (time.perf_counter() - t0))
            print(f"driver: {core.driver_name} ({core.models[model].esn.size} units), "
                  f"training NMSE {core.models[model].esn.training_nmse:.4f}")
            print(f"frame (server side): median CPU {statistics.median(cpu) * 1e3:.3f} ms (goal <= 3 ms); "
                  f"wall {statistics.median(frames) * 1e3:.3f} ms median, "
                  f"p95 {sorted(frames)[int(0.95 * len(frames))] * 1e3:.3f} ms over {len(frames)} frames "
                  f"(wall includes waiting for the GIL and the step lock while the simulation runs flat out)")
            print(f"simulation with the view at 30 Hz: median {statistics.median(rates):,.0f} steps/s "
                  f"(goal >= 5,000)")
        finally:
            dash.stop()
            core.stop()
            server.stop()


if __name__ == "__main__":
    main()
