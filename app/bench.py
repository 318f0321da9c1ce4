"""The project's headline speeds, measured side by side in one run (``recna bench``).

Each figure is the median over repeats of the per-step time of a loop. When reservoirpy is
installed, the same closed loop also runs with a reservoirpy 0.4 model (``Reservoir >> Ridge``,
one ``model(u)`` call a step, float64) twice: in its default and fastest configuration (a sparse
W with 10 % of the connections, a cheaper model than the paper's), and with a dense W like the
paper's (and ours). Both ratios are printed.
"""

from __future__ import annotations

import statistics
import tempfile
import time
from pathlib import Path
from typing import Any, Callable

import numpy as np

from app.demo import load_demo, record_demo
from app.episode import run_episode, run_generators
from app.recna import RecnaController
from reservoir import ESN
from sim import NO_EVENTS, Simulator
from teacher import Inasy
from worlds import load_world


def _median_per_step(loop: Callable[[int], None], steps: int, repeats: int) -> float:
    loop(min(steps, 500))  # warm-up: numba caches, BLAS buffers
    times = []
    for _ in range(repeats):
        started = time.perf_counter()
        loop(steps)
        times.append((time.perf_counter() - started) / steps)
    return statistics.median(times)


def _closed_loop(sim: Simulator, act: Callable, rng: np.random.Generator) -> Callable[[int], None]:
    state, obs = sim.reset(rng)
    holder = {"state": state, "obs": obs, "events": NO_EVENTS}

    def loop(n: int) -> None:
        state, obs, events = holder["state"], holder["obs"], holder["events"]
        for _ in range(n):
            turn = act(obs, events)
            state, obs, events = sim.step(state, turn, rng)
        holder.update(state=state, obs=obs, events=events)

    return loop


def _trained_esn(size: int, preset: str, demo_inputs: np.ndarray, demo_turns: np.ndarray) -> ESN:
    esn = ESN.preset(preset, input_dim=34, seed=0, size=size)
    esn.fit(demo_inputs, demo_turns, washout=100)
    return esn


def _frozen_turns(sim: Simulator, steps: int, seed: int) -> np.ndarray:
    """The turns a frozen INASY commands over ``steps`` steps (simulator seed ``seed``)."""
    teacher = Inasy(rng=np.random.default_rng(seed + 1), learning=False)
    return run_episode(sim, teacher, steps, np.random.default_rng(seed), record=True).turns


def _teacher_demo(sim: Simulator, steps: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """A demonstration of a frozen INASY (weights zero: its reflexes) to fit benchmark readouts on."""
    sim_rng, ctrl_rng = run_generators(seed)
    with tempfile.TemporaryDirectory() as tmp:
        demo = load_demo(record_demo(sim, Inasy(rng=ctrl_rng, learning=False), steps, sim_rng,
                                     Path(tmp) / "demo.npz"))
    return demo.inputs, demo.turn


def _reservoirpy_act(U, Y, size, *, rc_connectivity: float = 0.1) -> Callable | None:
    """A controller's act() backed by a reservoirpy 0.4 model, or None without reservoirpy."""
    try:
        from reservoirpy.nodes import Reservoir, Ridge
    except ImportError:
        return None
    reservoir = Reservoir(units=size, sr=0.9, lr=1.0, input_dim=34, seed=0, rc_connectivity=rc_connectivity)
    readout = Ridge(ridge=1e-6)
    model = reservoir >> readout
    model.fit(U.astype(np.float64), Y.astype(np.float64).reshape(-1, 1), warmup=100)
    u = np.zeros(34)

    def act(obs, events):
        u[:17] = obs.distance
        u[17:] = obs.colour
        y = model(u)
        return min(max(float(np.asarray(y).ravel()[0]), -15.0), 15.0)

    return act


def _paired(loops: dict[str, Callable[[int], None]], steps: int, repeats: int) -> dict[str, list[float]]:
    """Per-step times of several loops, interleaved repeat by repeat so they share the machine's
    moods (the ratios of one repeat are measured side by side)."""
    for loop in loops.values():
        loop(min(steps, 500))
    times: dict[str, list[float]] = {name: [] for name in loops}
    for _ in range(repeats):
        for name, loop in loops.items():
            started = time.perf_counter()
            loop(steps)
            times[name].append((time.perf_counter() - started) / steps)
    return times


def _replay(sim: Simulator, turns: np.ndarray, seed: int) -> Callable[[int], None]:
    """The simulator alone, replaying recorded turns (the same trajectory as the recording)."""

    def loop(n: int) -> None:
        rng = np.random.default_rng(seed)
        state, _ = sim.reset(rng)
        for t in range(n):
            state, _, _ = sim.step(state, turns[t % len(turns)], rng)

    return loop


def _teacher_run(sim: Simulator, seed: int, *, learning: bool) -> Callable[[int], None]:
    def loop(n: int) -> None:
        rng = np.random.default_rng(seed)
        teacher = Inasy(rng=np.random.default_rng(seed + 1), learning=learning)
        state, obs = sim.reset(rng)
        events = NO_EVENTS
        for _ in range(n):
            state, obs, events = sim.step(state, teacher.act(obs, events), rng)

    return loop


def measure(*, steps: int = 3000, repeats: int = 7, fit_steps: int = 30_000) -> dict[str, Any]:
    """Run every headline measurement; per-step figures in microseconds, the fit in seconds.

    The simulator step is timed by replaying the turns a frozen INASY commanded (same seed, so
    the same trajectory); the teacher's own cost is its closed-loop tick minus that replay.
    """
    sim = Simulator(load_world("E1"))
    rng = np.random.default_rng(0)  # noise for the RECNA loops
    out: dict[str, Any] = {"steps_per_repeat": steps, "repeats": repeats}
    U, Y = _teacher_demo(sim, max(steps, 3000), seed=2)
    turns = _frozen_turns(sim, steps, seed=3)
    out["sim_step_us"] = 1e6 * _median_per_step(_replay(sim, turns, 3), steps, repeats)
    out["teacher_tick_us"] = 1e6 * _median_per_step(_teacher_run(sim, 3, learning=False), steps, repeats)
    out["teacher_step_us"] = out["teacher_tick_us"] - out["sim_step_us"]
    out["teacher_learning_tick_us"] = 1e6 * _median_per_step(_teacher_run(sim, 3, learning=True), steps, repeats)

    loops = {f"recna{size}": _closed_loop(sim, RecnaController(_trained_esn(size, preset, U, Y)).act, rng)
             for size, preset in ((400, "RECNA1"), (600, "RECNA3"))}
    for name, connectivity in (("reservoirpy600", 0.1), ("reservoirpy600_dense", 1.0)):
        act = _reservoirpy_act(U, Y, 600, rc_connectivity=connectivity)
        if act is not None:
            loops[name] = _closed_loop(sim, act, rng)
    times = _paired(loops, steps, repeats)
    for name, values in times.items():
        out[f"{name}_tick_us"] = 1e6 * statistics.median(values)
    for name, key in (("reservoirpy600", "speedup_vs_reservoirpy"),
                      ("reservoirpy600_dense", "speedup_vs_reservoirpy_dense")):
        if name in times:
            out[key] = statistics.median(r / o for r, o in zip(times[name], times["recna600"]))

    reps = np.tile(U, (fit_steps // len(U) + 1, 1))[:fit_steps]
    targets = np.tile(Y, fit_steps // len(Y) + 1)[:fit_steps]
    fit_times = []
    for _ in range(3):
        esn = ESN.preset("RECNA3", input_dim=34, seed=0)
        started = time.perf_counter()
        esn.fit(reps, targets, washout=100)
        fit_times.append(time.perf_counter() - started)
    out["fit_600_30k_s"] = statistics.median(fit_times)
    return out


GOALS = {"sim_step_us": 30.0, "teacher_step_us": 20.0, "recna600_tick_us": 40.0, "fit_600_30k_s": 1.5,
         "speedup_vs_reservoirpy": 1.5}


def format_report(m: dict[str, Any]) -> str:
    def row(label, key, unit, goal_word="<="):
        if key not in m:
            return f"  {label:44s} (not measured: reservoirpy not installed)"
        goal = GOALS.get(key)
        met = "" if goal is None else (
            f"  goal {goal_word} {goal:g}: {'met' if (m[key] >= goal if goal_word == '>=' else m[key] <= goal) else 'NOT met'}")
        return f"  {label:44s} {m[key]:8.2f} {unit}{met}"

    return "\n".join([
        f"medians over {m['repeats']} repeats of {m['steps_per_repeat']} closed-loop steps in E1",
        row("simulator step (sense + move + collide)", "sim_step_us", "us"),
        row("INASY (frozen) step beyond the simulator", "teacher_step_us", "us"),
        row("INASY tick while learning (sim + teacher)", "teacher_learning_tick_us", "us"),
        row("RECNA tick, 400 units (sense+reservoir+move)", "recna400_tick_us", "us", "<="),
        row("RECNA tick, 600 units", "recna600_tick_us", "us"),
        row("reservoirpy 0.4 tick, 600 units, same loop", "reservoirpy600_tick_us", "us"),
        row("speed-up over reservoirpy (median ratio)", "speedup_vs_reservoirpy", "x", ">="),
        row("reservoirpy 0.4 tick, dense W (our model)", "reservoirpy600_dense_tick_us", "us"),
        row("speed-up over dense reservoirpy (median ratio)", "speedup_vs_reservoirpy_dense", "x"),
        row("fit: harvest + ridge, 600 units, 30k steps", "fit_600_30k_s", "s"),
    ])
