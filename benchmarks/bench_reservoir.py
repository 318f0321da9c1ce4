"""Speed and memory of the reservoir package, measured side by side in one run.

Run: ``.venv/bin/python benchmarks/bench_reservoir.py`` (about a minute; ``--quick`` for a
smoke run). Prints the BLAS in use, then

1. one closed-loop step of a 600-unit reservoir (34 inputs, 1 output, float32; goal <= 30 µs),
   interleaved round by round with reservoirpy 0.4.2 (if installed) in its fastest step
   configuration, the default 10 % sparse float64 W: the ``model(u)`` call and, faster still,
   the two nodes' ``step`` called directly; the ratio goal is >= 1.5x;
2. allocation during closed-loop steps (tracemalloc);
3. harvest + fit on 30,000 steps of that reservoir (goal <= 1.5 s) and the peak extra memory
   of fit (tracemalloc; goal <= 60 MB) at 30,000 and 300,000 steps.

The machine is noisy (10-40 % between reruns): compare the ratios, which are measured with
the two implementations alternating in the same run.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import sys
import time
import tracemalloc
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from reservoir import ESN  # noqa: E402

INPUT_DIM = 34
SIZE = 600


class NumpyOpenBLAS:
    """numpy's bundled OpenBLAS through ctypes (what threadpoolctl does), for reporting the
    thread count and core type and for the one-thread comparison; None if not found."""

    def __init__(self) -> None:
        import ctypes
        import glob

        self.lib = None
        folder = Path(np.__file__).resolve().parent.parent / "numpy.libs"
        for path in sorted(glob.glob(str(folder / "libscipy_openblas*.so"))):
            lib = ctypes.CDLL(path)
            for suffix in ("64_", ""):
                if hasattr(lib, f"scipy_openblas_get_num_threads{suffix}"):
                    self.lib, self.suffix = lib, suffix
                    getattr(lib, f"scipy_openblas_get_corename{suffix}").restype = ctypes.c_char_p
                    return

    def threads(self) -> int | None:
        return None if self.lib is None else getattr(self.lib, f"scipy_openblas_get_num_threads{self.suffix}")()

    def corename(self) -> str | None:
        return None if self.lib is None else getattr(self.lib, f"scipy_openblas_get_corename{self.suffix}")().decode()

    def set_threads(self, count: int) -> None:
        if self.lib is not None:
            getattr(self.lib, f"scipy_openblas_set_num_threads{self.suffix}")(count)


def blas_description() -> str:
    try:
        from threadpoolctl import threadpool_info
    except ImportError:
        info = np.show_config(mode="dicts")["Build Dependencies"]["blas"]
        text = f"{info.get('name')} {info.get('version')} (numpy.show_config; threadpoolctl not installed)"
    else:
        pools = [f"{p['internal_api']} {p.get('version')} {p['num_threads']} threads ({p.get('architecture')})"
                 for p in threadpool_info()]
        text = "; ".join(pools) or "no BLAS pool found"
    extras = {key: os.environ[key] for key in ("OPENBLAS_CORETYPE", "OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS")
              if key in os.environ}
    blas = NumpyOpenBLAS()
    if blas.lib is not None:
        text += f"; numpy's OpenBLAS: {blas.threads()} threads, core {blas.corename()}"
    return f"{text}; env {extras or '{}'}; {os.cpu_count()} CPUs; numpy {np.__version__}; Python {platform.python_version()}"


def per_call_us(function, argument, calls: int) -> float:
    start = time.perf_counter()
    for _ in range(calls):
        function(argument)
    return (time.perf_counter() - start) / calls * 1e6


def trained_esn(dtype: str = "float32") -> tuple[ESN, np.ndarray]:
    rng = np.random.default_rng(0)
    U = rng.random((3000, INPUT_DIM)).astype(np.float32)
    Y = 15 * np.tanh(3 * (U[:, 8] - U[:, 9]))
    esn = ESN.preset("RECNA3", input_dim=INPUT_DIM, seed=0, pools=((1.0, 1.0),), dtype=dtype)
    esn.fit(U, Y, washout=100)
    return esn, U


def reservoirpy_steppers(U: np.ndarray):
    """reservoirpy's fastest step: default sparse (10 %) float64 W, lr 1, sr 0.9, + Ridge."""
    try:
        import reservoirpy
        from reservoirpy.nodes import Reservoir, Ridge
    except ImportError:
        return None, "reservoirpy not installed (pip install reservoirpy==0.4.2): comparison skipped"
    if hasattr(reservoirpy, "verbosity"):
        reservoirpy.verbosity(0)
    reservoir = Reservoir(SIZE, sr=0.9, lr=1.0, input_dim=INPUT_DIM, seed=0)
    readout = Ridge(ridge=1e-6)
    model = reservoir >> readout
    U64 = U.astype(np.float64)
    model.fit(U64, 15 * np.tanh(3 * (U64[:, 8:9] - U64[:, 9:10])), warmup=100)
    steppers = {
        "reservoirpy model(u)": model,
        "reservoirpy nodes step": lambda u: readout.step(reservoir.step(u)),
    }
    return steppers, f"reservoirpy {reservoirpy.__version__}, W {type(reservoir.W).__name__} {reservoir.W.dtype}"


def bench_step(rounds: int, calls: int) -> None:
    print(f"\n1. closed-loop step, {SIZE} units, {INPUT_DIM} inputs, 1 output "
          f"(median over {rounds} rounds of {calls} steps, implementations alternating)")
    esn32, U = trained_esn("float32")
    esn64, _ = trained_esn("float64")
    steppers = {"reservoir float32 step": esn32.step, "reservoir float64 step": esn64.step}
    others, note = reservoirpy_steppers(U)
    print(f"   {note}")
    if others:
        steppers.update(others)
    inputs = {name: (U[5].astype(np.float64) if name.startswith("reservoirpy") else U[5]) for name in steppers}
    for name, step in steppers.items():  # warm up
        per_call_us(step, inputs[name], 500)
    times: dict[str, list[float]] = {name: [] for name in steppers}
    for _ in range(rounds):
        for name, step in steppers.items():
            times[name].append(per_call_us(step, inputs[name], calls))
    medians = {name: statistics.median(values) for name, values in times.items()}
    for name, value in medians.items():
        spread = f"{min(times[name]):.1f}-{max(times[name]):.1f}"
        print(f"   {name:28s} {value:7.2f} µs   (range {spread})")
    ours = medians["reservoir float32 step"]
    print(f"   goal <= 30 µs: {'met' if ours <= 30 else 'NOT met'} ({ours:.2f} µs)")
    if others:
        for name in others:
            ratios = [theirs / mine for theirs, mine in zip(times[name], times["reservoir float32 step"])]
            print(f"   speed-up vs {name:24s} {medians[name] / ours:5.2f}x "
                  f"(per-round ratios median {statistics.median(ratios):.2f}x, min {min(ratios):.2f}x)")
        fastest = min(others, key=medians.get)
        print(f"   against reservoirpy's fastest ({fastest}): {medians[fastest] / ours:.2f}x (goal >= 1.5x)")


def bench_step_allocation() -> None:
    esn, U = trained_esn("float32")
    u = U[5]
    for _ in range(100):
        esn.step(u)
    tracemalloc.start()
    before = tracemalloc.get_traced_memory()[0]
    tracemalloc.reset_peak()
    for _ in range(10_000):
        esn.step(u)
    current, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    print(f"\n2. allocation in 10,000 float32 steps: peak {peak - before} bytes above the start, "
          f"{current - before} bytes retained (the returned Python float is the only object made)")


def fit_once(steps: int, U: np.ndarray, Y: np.ndarray) -> tuple[float, float]:
    esn = ESN.preset("RECNA3", input_dim=INPUT_DIM, seed=0)
    start = time.perf_counter()
    error = esn.fit(U[:steps], Y[:steps], washout=100)
    return time.perf_counter() - start, error


def fit_peak_mb(steps: int, U: np.ndarray, Y: np.ndarray) -> float:
    esn = ESN.preset("RECNA3", input_dim=INPUT_DIM, seed=0)
    tracemalloc.start()
    base = tracemalloc.get_traced_memory()[0]
    tracemalloc.reset_peak()
    esn.fit(U[:steps], Y[:steps], washout=100)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    return (peak - base) / 1e6


def bench_fit(repeats: int, long_steps: int) -> None:
    rng = np.random.default_rng(1)
    U = rng.random((long_steps, INPUT_DIM)).astype(np.float32)
    Y = (15 * np.tanh(3 * (U[:, 8] - U[:, 9]))).astype(np.float32)
    print(f"\n3. harvest + ridge fit, RECNA3 ({SIZE} units, pools 0.5:0.1,0.5:1), float32, state noise on")
    blas = NumpyOpenBLAS()
    default_threads = blas.threads()
    settings = [(default_threads, "default BLAS threads")]
    if blas.lib is not None and default_threads and default_threads > 1:
        settings.append((1, "1 BLAS thread"))
    times: dict[int, list[float]] = {threads: [] for threads, _ in settings}
    for _ in range(repeats):  # alternate the settings so that machine noise hits both
        for threads, _ in settings:
            blas.set_threads(threads)
            seconds, error = fit_once(30_000, U, Y)
            times[threads].append(seconds)
    blas.set_threads(default_threads or 1)
    for threads, label in settings:
        seconds = statistics.median(times[threads])
        print(f"   30,000 steps, {label} ({threads}): median {seconds:.3f} s over {repeats} runs "
              f"(range {min(times[threads]):.3f}-{max(times[threads]):.3f}); goal <= 1.5 s: "
              f"{'met' if seconds <= 1.5 else 'NOT met'}")
    print(f"   training NMSE on the synthetic task: {error:.4g}")
    for steps in (30_000, long_steps):
        peak = fit_peak_mb(steps, U, Y)
        print(f"   peak extra memory of fit, {steps:,} steps: {peak:.1f} MB (goal <= 60 MB)")
    print("   (inputs and targets are allocated before measuring; memory is per chunk of 2048 steps,"
          " so it does not grow with the number of steps)")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer rounds, 60,000 long steps")
    args = parser.parse_args()
    print("reservoir benchmark")
    print(f"BLAS: {blas_description()}")
    bench_step(rounds=5 if args.quick else 15, calls=1000 if args.quick else 3000)
    bench_step_allocation()
    bench_fit(repeats=1 if args.quick else 3, long_steps=60_000 if args.quick else 300_000)


if __name__ == "__main__":
    main()
