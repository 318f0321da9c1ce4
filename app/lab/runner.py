"""The lab's one simulation thread: it runs commands between steps and steps at a chosen pace.

Callers never touch the simulation: :meth:`SimRunner.call` queues a function that the thread
runs between two steps (its result or exception comes back in a Future). The thread owns
:attr:`playing` and :attr:`speed`; they change only inside commands.

Pacing: at a finite speed the thread runs the steps that are due by the clock (never more
than 50 ms worth at once, so a slow step does not make it race to catch up); at full speed it
steps in batches of about ``BATCH_SECONDS`` and yields the GIL in between, so the view and
the web server keep running.
"""

from __future__ import annotations

import math
import queue
import threading
import time
from concurrent.futures import Future
from typing import Any, Callable

BATCH_SECONDS = 0.002      # at full speed, steps run in batches of about this long


class SimRunner:
    """The simulation thread.

    Args:
        advance: ``advance(n)`` runs up to ``n`` steps (called with ``lock`` held, on the
            thread) and returns how many it ran; fewer ends the batch (a pause, a failure).
        lock: held while commands run and while steps run (readers take it for snapshots).
        speed: steps per second (``math.inf``: as fast as the machine goes).
    """

    def __init__(self, advance: Callable[[int], int], lock: threading.RLock, *, speed: float,
                 playing: bool = True, name: str = "lab-sim"):
        self._advance = advance
        self.lock = lock
        self.speed = float(speed)
        self.playing = bool(playing)
        self._name = name
        self._commands: queue.SimpleQueue = queue.SimpleQueue()
        self._thread: threading.Thread | None = None
        self._stop = threading.Event()
        self._wake = threading.Event()
        self.steps_per_second = 0.0
        self._stepped = 0
        self._sps_mark = (time.perf_counter(), 0)

    # ---------------------------------------------------------------- lifecycle
    def start(self) -> None:
        """Start the thread (idempotent)."""
        if self._thread is None or not self._thread.is_alive():
            self._stop.clear()
            self._thread = threading.Thread(target=self._loop, name=self._name, daemon=True)
            self._thread.start()

    def stop(self, timeout: float = 10.0) -> None:
        """Stop the thread; commands still queued fail with RuntimeError (no caller waits forever)."""
        self._stop.set()
        self._wake.set()
        if self._thread is not None:
            self._thread.join(timeout)
            self._thread = None
        while True:
            try:
                _, fut = self._commands.get_nowait()
            except queue.Empty:
                break
            if fut.set_running_or_notify_cancel():
                fut.set_exception(RuntimeError("the lab has stopped"))

    @property
    def running(self) -> bool:
        return self._thread is not None and self._thread.is_alive()

    def call(self, fn: Callable[[], Any]) -> Future:
        """Run ``fn()`` on the simulation thread between two steps; its result in the Future."""
        fut: Future = Future()
        if self._stop.is_set():
            fut.set_exception(RuntimeError("the lab has stopped"))
            return fut
        self._commands.put((fn, fut))
        self._wake.set()
        return fut

    # ---------------------------------------------------------------- the thread
    def _drain(self) -> None:
        while True:
            try:
                fn, fut = self._commands.get_nowait()
            except queue.Empty:
                return
            if not fut.set_running_or_notify_cancel():
                continue
            try:
                with self.lock:
                    result = fn()
            except BaseException as exc:  # handed to the caller, never raised in this thread
                fut.set_exception(exc)
            else:
                fut.set_result(result)

    def _run(self, n: int) -> None:
        with self.lock:
            done = self._advance(n)
        self._stepped += done

    def _loop(self) -> None:
        pace_t0, pace_done, pace_speed = time.perf_counter(), 0, None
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
                with self.lock:
                    while self.playing and time.perf_counter() < budget_end:
                        done = self._advance(16)
                        self._stepped += done
                        if done < 16:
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
                pace_t0 = now - pace_done / self.speed
                due = limit
            self._run(due)
            pace_done += due
            self._measure()

    def _measure(self) -> None:
        t0, n0 = self._sps_mark
        now = time.perf_counter()
        if now - t0 >= 0.5:
            self.steps_per_second = (self._stepped - n0) / (now - t0)
            self._sps_mark = (now, self._stepped)
