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

    show = sys.stderr.isatty() if enabled is None else enabled
    return tqdm(total=total, desc=desc, disable=not show, unit="step", unit_scale=True,
                file=sys.stderr, leave=False)
