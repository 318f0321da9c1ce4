"""Printing results: human text, or one JSON object as the last line of stdout."""

from __future__ import annotations

import json
import sys
from typing import Any

import numpy as np


def _default(obj: Any) -> Any:
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    raise TypeError(f"not JSON serialisable: {type(obj).__name__}")


def emit(summary: dict[str, Any], human: str, *, as_json: bool) -> None:
    """Print ``human`` (unless ``as_json``), then, with ``as_json``, ``summary`` as one JSON line."""
    if as_json:
        sys.stdout.write(json.dumps(summary, default=_default, sort_keys=True) + "\n")
    else:
        sys.stdout.write(human.rstrip("\n") + "\n")
    sys.stdout.flush()


def progress(total: int, desc: str, *, enabled: bool | None = None):
    """A tqdm progress bar on stderr, shown only when stderr is a terminal (or ``enabled``)."""
    from tqdm import tqdm

    return tqdm(total=total, desc=desc, disable=not _shown(enabled), unit="step", unit_scale=True,
                file=sys.stderr, leave=False)


def _shown(enabled: bool | None) -> bool:
    return sys.stderr.isatty() if enabled is None else enabled


class StageBars:
    """One tqdm bar per stage of a run, on stderr and only when it is a terminal (or
    ``enabled``): call it as ``bars(stage, done, total, item)``; a new stage closes the last
    stage's bar and opens its own. ``close()``, or leaving a ``with`` block, ends the last one."""

    def __init__(self, *, enabled: bool | None = None):
        self._show = _shown(enabled)
        self._stage: str | None = None
        self._bar = None

    def __call__(self, stage: str, done: int, total: int, item: str) -> None:
        if not self._show:
            return
        if stage != self._stage:
            self.close()
            from tqdm import tqdm

            self._stage = stage
            self._bar = tqdm(total=total, desc=stage, unit="job", file=sys.stderr, leave=True)
        self._bar.total = total
        self._bar.n = done
        if item:
            self._bar.set_postfix_str(item, refresh=False)
        self._bar.refresh()

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()
        self._bar, self._stage = None, None

    def __enter__(self) -> "StageBars":
        return self

    def __exit__(self, *_exc) -> None:
        self.close()

