"""Shared helpers for the lab tests (not a conftest: imported explicitly)."""

from __future__ import annotations

import threading
import time

LAB_THREAD_PREFIXES = ("lab-",)


def wait_for(predicate, timeout: float = 20.0, interval: float = 0.02, what: str = "condition"):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = predicate()
        if value:
            return value
        time.sleep(interval)
    raise AssertionError(f"timed out after {timeout:.0f} s waiting for {what}")


def lab_threads() -> list[str]:
    return [t.name for t in threading.enumerate() if t.name.startswith(LAB_THREAD_PREFIXES)]
