"""The headless lab core: the lab's state, one simulation thread, a command queue, background jobs.

Who does what:

* the **simulation thread** (:meth:`LabCore.start`) owns the robot: the simulator state, the
  active controller, the trail and plot buffers. It runs the loop (sense, act, step) at the
  chosen pace and executes commands between steps, so no step ever sees a half-applied change;
  switching the controller is one reference assignment in this thread.
* callers (the dashboard's callbacks, tests, the CLI) never touch that state: they send
  commands (:meth:`LabCore.call` and the named helpers such as :meth:`drive_with`) and read
  copies (:meth:`LabCore.snapshot`).
* long work (recording, fitting, fast learning) runs in :class:`app.lab.jobs.JobRunner`
  workers; results come back as whole objects (a fitted model is registered with one dict
  assignment and driven only when asked).

Nothing here imports viser.
"""

from __future__ import annotations

import math
import queue
import threading
import time
from concurrent.futures import Future
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np

from app.demo import check_labels
from app.episode import run_generators
from app.errors import check_option
from app.experiments.plan import FULL
from app.lab.jobs import Job, JobRunner
from app.lab.store import LabStore, Recording, safe_name
from sim import NO_EVENTS, Controller, Events, RobotParams, Simulator
from worlds import BUILTIN_NAMES, MAX_FILE_BYTES, World, WorldError, dumps_world, load_world, loads_world

INPUT_DIM = 34
REAL_TIME = 30.0           # steps per second of "real time"
MAX_SPEED = math.inf
TRAIL_CAP = 20_000         # the longest trail the lab keeps
PLOT_STEPS = 400           # steps shown in the live plots
N_UNITS = 7                # reservoir units plotted (the paper's Fig. 6b)
MARK_CAP = 400             # collision / capture marks kept
WINDOW = 1000              # learning curve: events per this many steps
BATCH_SECONDS = 0.002      # at full speed, steps run in batches of about this long
INASY, REFLEX = "INASY", "reflex-only"
PRESETS = ("RECNA1", "RECNA2", "RECNA3")


class LabError(ValueError):
    """A command the lab refuses (bad argument, unknown name); the message says why."""


@dataclass
class ModelEntry:
    """A fitted readout the lab can drive with."""

    name: str
    esn: Any
    notes: dict[str, Any]
    units: np.ndarray          # the N_UNITS reservoir units the plot shows

    def describe(self) -> dict[str, Any]:
        nmse = self.esn.training_nmse
        return {"name": self.name, "size": int(self.esn.size), "nmse": None if nmse is None else float(nmse),
                "recording": self.notes.get("recording"), "preset": self.notes.get("preset")}


@dataclass
class FitSpec:
    """What to fit: a Table 2 preset or a custom reservoir, and the ridge readout's settings.

    The defaults are those ``recna reproduce`` fits with (``app.experiments.plan.FULL``): input
    scaling, noise-averaged labels and the extended full-limit labels.
    """

    preset: str = "RECNA1"            # RECNA1, RECNA2, RECNA3 or "custom"
    size: int = 400
    pools: tuple[tuple[float, float], ...] = ((1.0, 1.0),)
    spectral_radius: float = 0.9
    input_scaling: float = FULL.input_scaling   # x the paper's +-0.2 input weights, as recna reproduce fits
    ridge: float = FULL.ridge                  # per sample, as recna reproduce fits
    washout: int = 100
    seed: int = 0
    extend_saturated: float = FULL.extend_saturated   # 0: off; else hard-turn labels are fitted as +-this
    extend_from: float = FULL.extend_from             # the smallest turn fitted as +-extend_saturated
    labels: str = "mean" if FULL.label_samples else "commanded"   # "mean": noise-averaged labels (app.demo)

    def build(self):
        from reservoir import ESN

        scaling = float(self.input_scaling)
        if self.preset.upper() in PRESETS:
            return ESN.preset(self.preset.upper(), input_dim=INPUT_DIM, seed=int(self.seed), input_scaling=scaling)
        if self.preset != "custom":
            raise LabError(f"unknown model {self.preset!r}: choose RECNA1, RECNA2, RECNA3 or custom")
        return ESN(input_dim=INPUT_DIM, size=int(self.size), pools=self.pools,
                   spectral_radius=float(self.spectral_radius), input_scaling=scaling, seed=int(self.seed))


@dataclass
class Snapshot:
    """A copy of what the view shows, taken between steps."""

    world: World
    world_version: int
    t: int                      # steps since the robot was last reset
    total: int                  # steps since the lab started (indexes the trail)
    pose: tuple[float, float, float]
    ray_angles: np.ndarray      # radians, relative to the heading
    ray_length: np.ndarray      # d.u. from the body's surface, as measured (noise included)
    ray_colour: np.ndarray      # -1 blue, 0 nothing, +1 yellow
    present: tuple[bool, ...]
    driver: str
    learning: bool
    playing: bool
    speed: float
    steps_per_second: float
    collisions: int
    captures: int
    trail_start: int            # global step index of trail[0]
    trail: np.ndarray           # (n, 2) robot positions
    trail_epoch: int            # bumps when the trail is cleared
    marks_version: int
    collision_marks: np.ndarray  # (k, 2)
    capture_marks: np.ndarray    # (k, 2)
    plot_t: np.ndarray
    plot_turn: np.ndarray
    plot_shadow: np.ndarray     # the turn INASY would command (NaN when INASY drives)
    plot_units: np.ndarray      # (N_UNITS, P) (zeros when no reservoir drives)
    plot_appear: np.ndarray     # 1 for a few steps after a target appears
    curve: np.ndarray           # (m, 3): thousands of steps learned, collisions, captures per WINDOW
    steps_learned: int
    drivers: tuple[str, ...]
    catalogue_version: int


@dataclass
class Notice:
    seq: int
    title: str
    body: str
    level: str = "info"        # info | error


class LabCore:
    """The lab: one world, one robot, controllers, recordings, models, jobs.

    Args:
        world: a built-in name (``"E1"``), a path, or a :class:`worlds.World`.
        seed: root seed; the simulator and each controller get their own generators.
        data: the lab folder (:class:`LabStore` or a path); None keeps nothing on disk
            (a temporary folder is NOT made: saving then fails with a clear message).
        speed: steps per second (``math.inf``: as fast as the machine goes).
    """

    def __init__(self, world: str | Path | World = "E1", *, seed: int = 0,
                 data: LabStore | str | Path | None = None, params: RobotParams | None = None,
                 speed: float = REAL_TIME, trail_steps: int = 2000, plot_steps: int = PLOT_STEPS,
                 playing: bool = True):
        self.seed = int(seed)
        self.params = params or RobotParams()
        self.store = data if isinstance(data, LabStore) or data is None else LabStore(data)
        self._seeds = np.random.SeedSequence(self.seed)
        self._lock = threading.RLock()
        self._seed_lock = threading.Lock()
        self.recna_drift_deg = 0.0
        self._commands: queue.SimpleQueue = queue.SimpleQueue()
        self._thread: threading.Thread | None = None
        self._stop = threading.Event()
        self._wake = threading.Event()
        self._notices: list[Notice] = []
        self._notice_seq = 0
        self.jobs = JobRunner(on_finish=self._job_finished)
        self.catalogue_version = 0

        # catalogue (recordings, models, worlds, teachers) — reloaded from the lab folder
        self.recordings: dict[str, Recording] = {}
        self.models: dict[str, ModelEntry] = {}
        self.worlds: dict[str, World] = {}
        for name in BUILTIN_NAMES:
            self.worlds[name] = load_world(name)
        if self.store is not None:
            self._reload()

        if isinstance(world, World):
            first = world
            self.worlds.setdefault(world.name, world)
        elif str(world) in self.worlds:
            first = self.worlds[str(world)]
        else:
            first = load_world(world)
            self.worlds[first.name] = first
        self.sim = Simulator(first, self.params)
        self.world_version = 0

        # the run
        self.sim_rng, ctrl_rng = run_generators(self.seed)
        from teacher import Inasy, InasyParams, reflex_only

        self.teacher = Inasy(InasyParams(), rng=ctrl_rng, learning=False)
        self.teacher_world = first.name
        self.reflex = reflex_only(self._rng())
        self._driver_name = INASY
        self._driver: Controller = self.teacher
        self._shadow: Controller | None = None
        self._units: np.ndarray | None = None
        self._learning = False
        self.playing = bool(playing)
        self.speed = float(speed)
        self.trail_steps = int(trail_steps)
        self._stop_at: int | None = None
        self._measured_sps = 0.0
        self._sps_mark = (time.perf_counter(), 0)

        # buffers (written only by the simulation thread, under the lock)
        self.total = 0
        self._trail = np.zeros((TRAIL_CAP, 2))
        self._trail_epoch = 0
        self._trail_start = 0
        self.plot_steps = int(plot_steps)
        P = self.plot_steps
        self._p_t = np.zeros(P)
        self._p_turn = np.zeros(P)
        self._p_shadow = np.full(P, np.nan)
        self._p_units = np.zeros((N_UNITS, P))
        self._p_appear = np.zeros(P)
        self._p_n = 0
        self._appear_left = 0
        self._marks_version = 0
        self._coll_marks: list[tuple[float, float]] = []
        self._capt_marks: list[tuple[float, float]] = []
        self._curve: list[tuple[float, int, int]] = []
        self._win = [0, 0, 0]   # steps, collisions, captures in the current learning window
        self._reset_run()

    # ================================================================ catalogue
    def _reload(self) -> None:
        store = self.store
        for rec in store.load_recordings():
            self.recordings[rec.name] = rec
        for name, esn, notes in store.load_models():
            self.models[name] = self._model_entry(name, esn, notes)
        for name, world in store.load_worlds():
            self.worlds[self._world_key(name)] = world
        for problem in store.problems:
            self.notify("Skipped a file in the lab folder", problem, level="error")

    def _world_key(self, name: str) -> str:
        return f"file:{name}" if name in BUILTIN_NAMES else name

    def _model_entry(self, name: str, esn, notes: dict) -> ModelEntry:
        rng = np.random.default_rng(int(getattr(esn, "seed", 0)) % (2**32))
        units = np.sort(rng.choice(esn.size, size=min(N_UNITS, esn.size), replace=False))
        return ModelEntry(name=name, esn=esn, notes=notes, units=units)

    def _bump_catalogue(self) -> None:
        self.catalogue_version += 1

    def teacher_names(self) -> list[str]:
        return self.store.teacher_names() if self.store is not None else []

    def drivers(self) -> tuple[str, ...]:
        return (INASY, REFLEX, *self.models)

    # ================================================================ notices
    def notify(self, title: str, body: str = "", *, level: str = "info") -> None:
        with self._lock:
            self._notice_seq += 1
            self._notices.append(Notice(self._notice_seq, title, body, level))
            del self._notices[:-50]

    def notices_since(self, seq: int) -> list[Notice]:
        with self._lock:
            return [n for n in self._notices if n.seq > seq]

    # ================================================================ thread
    def start(self) -> "LabCore":
        """Start the simulation thread (idempotent)."""
        if self._thread is None or not self._thread.is_alive():
            self._stop.clear()
            self._thread = threading.Thread(target=self._loop, name="lab-sim", daemon=True)
            self._thread.start()
        return self

    def stop(self, timeout: float = 10.0) -> None:
        """Stop the simulation thread and every job, and wait for them."""
        self._stop.set()
        self._wake.set()
        self.jobs.shutdown(timeout)
        if self._thread is not None:
            self._thread.join(timeout)
            self._thread = None
        # fail whatever commands were left so no caller waits forever
        while True:
            try:
                fn, fut = self._commands.get_nowait()
            except queue.Empty:
                break
            fut.set_exception(RuntimeError("the lab has stopped"))

    @property
    def running(self) -> bool:
        return self._thread is not None and self._thread.is_alive()

    def call(self, fn: Callable[[], Any]) -> Future:
        """Run ``fn()`` on the simulation thread between two steps; its result in the Future."""
        fut: Future = Future()
        self._commands.put((fn, fut))
        self._wake.set()
        return fut

    def _drain(self) -> None:
        while True:
            try:
                fn, fut = self._commands.get_nowait()
            except queue.Empty:
                return
            if not fut.set_running_or_notify_cancel():
                continue
            try:
                with self._lock:
                    fut.set_result(fn())
            except BaseException as exc:
                fut.set_exception(exc)

    def _loop(self) -> None:
        pace_t0, pace_done = time.perf_counter(), 0
        pace_speed = None
        while not self._stop.is_set():
            self._drain()
            if not self.playing:
                self._wake.wait(0.05)
                self._wake.clear()
                pace_speed = None
                continue
            now = time.perf_counter()
            if math.isinf(self.speed):
                budget_end = now + BATCH_SECONDS
                with self._lock:
                    while self.playing and time.perf_counter() < budget_end:
                        for _ in range(16):
                            if not self._step_guarded():
                                break
                self._measure()
                time.sleep(0.0002)   # let other threads (the view, the web server) have the GIL
                continue
            if pace_speed != self.speed:
                pace_t0, pace_done, pace_speed = now, 0, self.speed
            due = int((now - pace_t0) * self.speed) - pace_done
            if due <= 0:
                wait = (pace_done + 1) / self.speed - (now - pace_t0)
                self._wake.wait(min(max(wait, 0.0005), 0.02))
                self._wake.clear()
                continue
            limit = max(1, int(self.speed * 0.05))
            if due > limit:             # fell behind (a slow step): do not try to catch up forever
                pace_t0, pace_done = now - pace_done / self.speed, pace_done
                due = limit
            with self._lock:
                for _ in range(due):
                    if not self._step_guarded():
                        break
            pace_done += due
            self._measure()

    def _measure(self) -> None:
        t0, n0 = self._sps_mark
        now = time.perf_counter()
        if now - t0 >= 0.5:
            self._measured_sps = (self.total - n0) / (now - t0)
            self._sps_mark = (now, self.total)

    # ================================================================ the loop body
    def _reset_run(self) -> None:
        self.state, self.obs = self.sim.reset(self.sim_rng)
        self.events: Events = NO_EVENTS
        for ctrl in (self._driver, self._shadow):
            if ctrl is not None:
                ctrl.reset()
        self.collisions = 0
        self.captures = 0
        self._trail_epoch += 1
        self._trail_start = self.total
        self._coll_marks.clear()
        self._capt_marks.clear()
        self._marks_version += 1
        self._p_n = 0

    def _step_guarded(self) -> bool:
        """One step; a controller that raises is replaced by the reflexes (with a notice)."""
        if self._stop_at is not None and self.total >= self._stop_at:
            self.playing = False
            self._stop_at = None
            return False
        try:
            self._step_once()
            return True
        except Exception as exc:
            name = self._driver_name
            self._set_driver(REFLEX)
            self.notify(f"{name} failed; the reflexes drive now", " ".join(str(exc).split()), level="error")
            return False

    def _step_once(self) -> None:
        obs, events = self.obs, self.events
        driver = self._driver
        turn = driver.act(obs, events)
        shadow = self._shadow.act(obs, events) if self._shadow is not None else math.nan
        new_state, new_obs, new_events = self.sim.step(self.state, turn, self.sim_rng)
        self.state, self.obs, self.events = new_state, new_obs, new_events
        i = self.total % TRAIL_CAP
        self._trail[i, 0] = new_state.x
        self._trail[i, 1] = new_state.y
        self.total += 1
        j = self._p_n % self.plot_steps
        self._p_n += 1
        self._p_t[j] = new_state.t
        self._p_turn[j] = turn
        self._p_shadow[j] = shadow
        if self._units is not None:
            self._p_units[:, j] = driver.reservoir_state[self._units]
        else:
            self._p_units[:, j] = 0.0
        if self._learning:
            self._win[0] += 1
        if new_events is not NO_EVENTS:
            if new_events.collision:
                self.collisions += 1
                self._coll_marks.append((self.total, self.state.x, self.state.y))
                self._marks_version += 1
                if self._learning:
                    self._win[1] += 1
            if new_events.captures:
                self.captures += len(new_events.captures)
                discs = self.sim.arena.discs
                for c in new_events.captures:
                    self._capt_marks.append((self.total, float(discs[c.index, 0]), float(discs[c.index, 1])))
                self._marks_version += 1
                if self._learning:
                    self._win[2] += len(new_events.captures)
            if new_events.respawned:
                self._appear_left = 8
            if len(self._coll_marks) > MARK_CAP:
                del self._coll_marks[:-MARK_CAP]
            if len(self._capt_marks) > MARK_CAP:
                del self._capt_marks[:-MARK_CAP]
        if self._appear_left > 0:
            self._p_appear[j] = 1.0
            self._appear_left -= 1
        else:
            self._p_appear[j] = 0.0
        if self._win[0] >= WINDOW:
            self._curve.append((self.steps_learned / 1000.0, self._win[1], self._win[2]))
            self._win = [0, 0, 0]

    def _set_driver(self, name: str) -> None:
        if name == INASY:
            driver, shadow, units = self.teacher, None, None
        elif name == REFLEX:
            driver, shadow, units = self.reflex, None, None
        elif name in self.models:
            entry = self.models[name]
            from app.recna import RecnaController

            driver = RecnaController(entry.esn, name=name, drift_std_deg=self.recna_drift_deg, rng=self._rng())
            driver.reset()
            shadow = self._frozen_teacher()
            shadow.reset()
            units = entry.units
        else:
            raise LabError(f"no controller called {name!r} (have: {', '.join(self.drivers())})")
        if name != INASY and self._learning:
            self._learning = False
            self.teacher.learning = False
        if name == REFLEX:
            shadow = self._frozen_teacher()
            shadow.reset()
        # the swap: plain reference assignments between two steps on this thread
        self._driver, self._shadow, self._units, self._driver_name = driver, shadow, units, name
        if shadow is None:
            self._p_shadow[:] = np.nan

    def _frozen_teacher(self) -> Controller:
        """A frozen copy of the teacher with its own generator (it must not draw from the live one)."""
        return self.teacher.frozen(rng=self._rng())

    def _rng(self) -> np.random.Generator:
        with self._seed_lock:
            return np.random.default_rng(self._seeds.spawn(1)[0])

    @property
    def steps_learned(self) -> int:
        return int(self.teacher.steps_learned)

    # ================================================================ commands (any thread)
    def play(self) -> Future:
        def do():
            self.playing = True
        return self.call(do)

    def pause(self) -> Future:
        def do():
            self.playing = False
        return self.call(do)

    def step(self, n: int = 1) -> Future:
        """Pause and run exactly ``n`` steps."""
        def do():
            self.playing = False
            for _ in range(int(n)):
                self._step_guarded()
            return self.total
        return self.call(do)

    def run_until(self, total_steps: int) -> Future:
        """Play until ``total`` reaches ``total_steps``, then pause."""
        def do():
            self._stop_at = int(total_steps)
            self.playing = True
        return self.call(do)

    def reset_robot(self) -> Future:
        return self.call(self._reset_run)

    def set_speed(self, steps_per_second: float) -> Future:
        speed = float(steps_per_second)
        if not speed > 0:
            raise LabError(f"speed must be positive, got {steps_per_second}")
        def do():
            self.speed = speed
        return self.call(do)

    def set_trail(self, steps: int) -> Future:
        steps = int(steps)
        if not 1 <= steps <= TRAIL_CAP:
            raise LabError(f"the trail keeps 1 to {TRAIL_CAP} steps, got {steps}")
        def do():
            self.trail_steps = steps
        return self.call(do)

    def set_recna_drift(self, std_deg: float) -> Future:
        """RECNA's exploration drift (std of its Ornstein-Uhlenbeck wander, degrees; 0: none).

        Applies to the RECNA driver now and to every RECNA driver chosen later.
        """
        std_deg = float(std_deg)
        if not 0.0 <= std_deg <= 15.0:
            raise LabError(f"RECNA's drift is 0 to 15 degrees, got {std_deg:g}")
        def do():
            self.recna_drift_deg = std_deg
            if hasattr(self._driver, "drift_std_deg"):
                self._driver.drift_std_deg = std_deg
        return self.call(do)

    def drive_with(self, name: str) -> Future:
        """Switch the robot's controller between two steps (the run goes on)."""
        if name not in self.drivers():
            raise LabError(f"no controller called {name!r} (have: {', '.join(self.drivers())})")
        return self.call(lambda: self._set_driver(name))

    def start_learning(self, *, from_scratch: bool = False) -> Future:
        """INASY drives and learns live in the current world (from scratch or continuing)."""
        def do():
            if from_scratch:
                from teacher import Inasy

                self.teacher = Inasy(self.teacher.params, rng=self._rng(), learning=True)
                self._curve.clear()
            self._win = [0, 0, 0]
            self.teacher.learning = True
            self.teacher_world = self.sim.world.name
            self._set_driver(INASY)
            self._learning = True
            self.playing = True
        return self.call(do)

    def stop_learning(self) -> Future:
        def do():
            self._learning = False
            self.teacher.learning = False
        return self.call(do)

    def set_world(self, key: str) -> Future:
        """Switch to a world of the catalogue; the robot starts over at its start pose."""
        if key not in self.worlds:
            raise LabError(f"no world called {key!r} (have: {', '.join(self.worlds)})")
        sim = Simulator(self.worlds[key], self.params)   # may raise WorldError: nothing changes
        def do():
            self.sim = sim
            self.world_version += 1
            self._reset_run()
        return self.call(do)

    def add_world_bytes(self, data: bytes, filename: str) -> str:
        """Validate an uploaded world file and add it to the catalogue (kept in the lab folder).

        Raises WorldError (with the reason) for a bad file; the running lab is untouched.
        Returns the world's key.
        """
        if len(data) > MAX_FILE_BYTES:
            raise WorldError(filename, "", f"file is {len(data)} bytes, over the {MAX_FILE_BYTES} byte (2 MB) limit")
        world = loads_world(data, filename)
        return self.add_world(world, Path(filename).stem or world.name)

    def add_world(self, world: World, name: str | None = None) -> str:
        """Add a checked world (an upload, or one drawn in the world editor) to the catalogue.

        It is kept in the lab folder as ``worlds/<name>.json`` (written atomically; the same name
        replaces the file). Raises WorldError if the robot does not fit at the start; the catalogue
        is then untouched. Returns the world's key (``name``, or ``file:<name>`` for E1..E4).
        """
        Simulator(world, self.params)                    # the robot must fit at the start
        stem = safe_name(name or world.name, fallback="world")
        key = self._world_key(stem)
        if self.store is not None:
            self.store.save_world_text(stem, dumps_world(world))
        self.worlds[key] = world
        self._bump_catalogue()
        return key

    # ================================================================ teacher files
    def save_teacher(self, name: str) -> Path:
        if self.store is None:
            raise LabError("this lab has no data folder to save into")
        from teacher import save_teacher

        frozen, world, steps = self.call(lambda: (self._frozen_teacher(), self.teacher_world,
                                                  self.steps_learned)).result(10)
        path = self.store.teacher_path(name)
        save_teacher(frozen, path, seed=self.seed, world_name=world, steps_learned=steps)
        self._bump_catalogue()
        return path

    def load_teacher(self, name: str) -> Future:
        if self.store is None:
            raise LabError("this lab has no data folder")
        from teacher import load_teacher

        path = self.store.teacher_path(name)
        if not path.exists():
            raise LabError(f"no saved teacher called {name!r}")
        loaded = load_teacher(path, rng=self._rng())
        def do():
            loaded.learning = False
            self._learning = False
            self.teacher = loaded
            self.teacher_world = str(loaded.meta.get("world") or self.teacher_world)
            self._curve.clear()
            if self._driver_name in (INASY,):
                self._set_driver(INASY)
            elif self._shadow is not None:
                self._set_driver(self._driver_name)
        return self.call(do)

    # ================================================================ jobs
    def record(self, steps: int, *, name: str | None = None, driver: str | None = None,
               label_samples: int = FULL.label_samples) -> Job:
        """Record ``steps`` steps of the frozen teacher in the current world (a background job).

        With ``driver``, the name of a fitted model, that model drives and the teacher labels every
        step with what it would command (data aggregation, ``app.demo.record_demo``). With
        ``label_samples`` K > 0 (by default as ``recna reproduce``) each step is also labelled with
        the teacher's mean command over K fresh sensings (noise-averaged labels, fitted with
        ``FitSpec(labels="mean")``, the default).
        """
        steps = int(steps)
        if steps < 2:
            raise LabError(f"a recording needs at least 2 steps, got {steps}")
        if self.store is None:
            raise LabError("this lab has no data folder to record into")
        if driver is not None and driver not in self.models:
            raise LabError(f"no fitted model called {driver!r} to drive the recording")
        label_samples = int(label_samples)
        if label_samples < 0:
            raise LabError(f"noise-averaged labels need 0 or more sensings a step, got {label_samples}")
        rng = self._rng()
        label_rng = self._rng() if label_samples else None

        def work(job: Job) -> Recording:
            from app.demo import record_demo

            frozen, sim, world, steps_learned = self.call(
                lambda: (self._frozen_teacher(), self.sim, self.sim.world.name, self.steps_learned)).result(10)
            driving = None
            if driver is not None:
                from app.recna import RecnaController
                from reservoir import ESN

                # its own copy: the model may be driving the live robot at the same time
                driving = RecnaController(ESN.load(self.store.model_path(driver)), name=driver)
            stem = f"{world}-{steps}" + ("-aggregated" if driver else "")   # the driver is in its meta
            path = self.store.unique_path("recordings", name or f"{stem}-{self.store.stamp()}", ".npz")
            record_demo(sim, frozen, steps, rng, path,
                        meta_extra={"seed": self.seed, "source": "recna lab"}, driver=driving,
                        label_samples=label_samples, label_rng=label_rng,
                        progress=lambda done: job.set_progress(done / steps), should_stop=job.should_stop)
            job.check()
            rec = self.store.recording_info(path)
            self.recordings[rec.name] = rec
            self._bump_catalogue()
            job.message = f"{rec.name}: {rec.steps} steps, {rec.size / 1e6:.1f} MB"
            return rec

        label = f"record {steps} steps" + (f" driven by {driver}" if driver else "")
        return self.jobs.submit("record", label, work)

    def fit(self, recording: str | Sequence[str], spec: FitSpec | None = None, *,
            name: str | None = None) -> Job:
        """Fit a reservoir readout on one recording or several (each its own sequence with its own
        washout); a background job, the model is listed when done."""
        spec = spec or FitSpec()
        names = [recording] if isinstance(recording, str) else list(dict.fromkeys(recording))
        if not names:
            raise LabError("no recording to fit on")
        for r in names:
            if r not in self.recordings:
                raise LabError(f"no recording called {r!r}")
        if self.store is None:
            raise LabError("this lab has no data folder")
        spec.build  # noqa: B018 - validated inside the job (building can take a moment)
        if spec.extend_saturated:
            from app.recna import check_extend_from, check_extended_target

            check_option("hard turns fitted as", check_extended_target, float(spec.extend_saturated),
                         note=" (0: off)", error=LabError)
            check_option("hard turns from", check_extend_from, float(spec.extend_from), error=LabError)
        recs = [self.recordings[r] for r in names]
        check_option("fit to", check_labels, spec.labels, error=LabError)
        unlabelled = [r.name for r in recs if spec.labels == "mean" and not r.meta.get("label_samples")]
        if unlabelled:
            raise LabError(f"{', '.join(unlabelled)}: recorded without noise-averaged labels "
                           f"(fit to the commanded turns, or record with 'Noise-averaged labels' above 0)")

        def work(job: Job) -> ModelEntry:
            from app.demo import load_demo

            esn = spec.build()
            job.check()
            demos = [load_demo(rec.path) for rec in recs]
            washout = min(int(spec.washout), max(0, min(d.steps for d in demos) - 2))
            from app.recna import training_targets

            extend_to = spec.extend_saturated or None          # 0: off
            esn.fit([(np.asarray(d.inputs, dtype=np.float32),
                      np.asarray(training_targets(d, labels=spec.labels, extend_to=extend_to,
                                                  extend_from=float(spec.extend_from)), dtype=np.float64))
                     for d in demos],
                    washout=washout, ridge=float(spec.ridge), progress=job.set_progress)
            job.check()
            label = spec.preset if spec.preset != "custom" else f"N{esn.size}"
            more = f"-x{len(recs)}" if len(recs) > 1 else ""        # fitted on this many recordings
            model_name = safe_name(name or f"{label}-{recs[0].name}{more}")
            if model_name in self.models:
                n = 2
                while f"{model_name}-{n}" in self.models:
                    n += 1
                model_name = f"{model_name}-{n}"
            notes = {"recording": " + ".join(r.name for r in recs), "recordings": [r.name for r in recs],
                     "world": recs[0].world, "preset": spec.preset,
                     "ridge": spec.ridge, "washout": washout, "seed": spec.seed,
                     "extend_saturated": spec.extend_saturated, "extend_from": spec.extend_from,
                     "labels": spec.labels,
                     "training_nmse": esn.training_nmse}
            self.store.save_model(esn, model_name, notes)
            entry = self._model_entry(model_name, esn, notes)
            self.models[model_name] = entry          # one assignment: now listed
            self._bump_catalogue()
            job.message = f"{model_name}: training NMSE {esn.training_nmse:.4f}"
            return entry

        return self.jobs.submit("fit", f"fit {spec.preset} on {' + '.join(names)}", work)

    def _job_finished(self, job: Job) -> None:
        if job.status == "done":
            self.notify(f"{job.label}: done", job.message)
        elif job.status == "failed":
            self.notify(f"{job.label}: failed", job.message, level="error")
        self._bump_catalogue()

    # ================================================================ reading
    @property
    def driver_name(self) -> str:
        return self._driver_name

    @property
    def learning(self) -> bool:
        return self._learning

    def snapshot(self) -> Snapshot:
        """A consistent copy of what the view shows (taken between two steps)."""
        with self._lock:
            s, obs = self.state, self.obs
            n_trail = min(self.total - self._trail_start, self.trail_steps, TRAIL_CAP)
            start = self.total - n_trail
            idx = np.arange(start, self.total) % TRAIL_CAP
            P = self.plot_steps
            n = min(self._p_n, P)
            order = (np.arange(self._p_n - n, self._p_n)) % P
            curve = np.array(self._curve, dtype=float).reshape(-1, 3)
            return Snapshot(
                world=self.sim.world, world_version=self.world_version, t=s.t, total=self.total,
                pose=s.pose, ray_angles=self.sim._angles_rad,
                ray_length=obs.distance * self.params.sensor_range, ray_colour=obs.colour.copy(),
                present=s.present, driver=self._driver_name, learning=self._learning,
                playing=self.playing, speed=self.speed, steps_per_second=self._measured_sps,
                collisions=self.collisions, captures=self.captures,
                trail_start=start, trail=self._trail[idx].copy(), trail_epoch=self._trail_epoch,
                marks_version=self._marks_version,
                collision_marks=self._marks_after(self._coll_marks, start),
                capture_marks=self._marks_after(self._capt_marks, start),
                plot_t=self._p_t[order].copy(), plot_turn=self._p_turn[order].copy(),
                plot_shadow=self._p_shadow[order].copy(), plot_units=self._p_units[:, order].copy(),
                plot_appear=self._p_appear[order].copy(), curve=curve,
                steps_learned=self.steps_learned, drivers=self.drivers(),
                catalogue_version=self.catalogue_version + self.jobs.version)

    @staticmethod
    def _marks_after(marks: list, start: int) -> np.ndarray:
        """Marks (x, y) of events at global steps >= start (the trail's window)."""
        arr = np.array(marks, dtype=float).reshape(-1, 3)
        return arr[arr[:, 0] >= start, 1:]

    def summary(self) -> dict[str, Any]:
        with self._lock:
            return {"world": self.sim.world.name, "steps": int(self.state.t), "total_steps": int(self.total),
                    "collisions": int(self.collisions), "captures": int(self.captures),
                    "driver": self._driver_name, "learning": self._learning,
                    "steps_learned": int(self.steps_learned), "seed": self.seed,
                    "recordings": len(self.recordings), "models": len(self.models),
                    "data": None if self.store is None else str(self.store.root)}
