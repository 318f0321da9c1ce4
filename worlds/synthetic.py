"""Generated worlds for stress tests and benchmarks (plain world documents, see SCHEMA.md)."""

from __future__ import annotations

import math
from typing import Any


def grid_of_squares(n: int, *, side: float = 20.0, pitch: float = 60.0, targets: int = 0) -> dict[str, Any]:
    """A world document with ``n`` square obstacles (4 vertices each) on a square grid.

    The squares' lower-left corners are ``pitch`` apart from (200, 100) on; the robot starts at
    (100, 50) heading +x, in the open strip left of and below the grid. ``targets`` discs of
    radius 5 stand in a column at x = 50. ``grid_of_squares(MAX_VERTICES // 4)`` is a world at
    the vertex limit.
    """
    columns = max(1, math.ceil(math.sqrt(n)))
    entities: list[dict[str, Any]] = []
    for k in range(n):
        x, y = 200 + (k % columns) * pitch, 100 + (k // columns) * pitch
        entities.append({"kind": "obstacle", "geometry": {"type": "Polygon", "coordinates": [
            [[x, y], [x + side, y], [x + side, y + side], [x, y + side], [x, y]]]}})
    for k in range(targets):
        entities.append({"kind": "target", "radius": 5, "geometry": {"type": "Point", "coordinates": [50, 60 + 12 * k]}})
    width = 300 + columns * pitch
    height = max(200 + (n // columns + 1) * pitch, 100 + 12 * targets)
    return {"schema": "recna-world", "version": 1, "name": f"{n} squares", "bounds": [0, 0, width, height],
            "start": {"pose": [100, 50 if targets == 0 else 100, 0]}, "entities": entities}
