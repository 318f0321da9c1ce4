"""A place field: the mean of one value per cell of a grid laid over the arena.

With a reservoir unit's activation as the value, it is the unit's "where am I" picture
(Antonelo and Schrauwen's place cells, learned from this robot's 17 noisy distance sensors);
with the readout's turn, it maps where the readout turns which way.

For cell (i, j) with visits k = 1..n_ij at which the value was v_k:  mean_ij = (1/n_ij) sum v_k.
"""

from __future__ import annotations

import math

import numpy as np

CELLS_ALONG = 64            # cells along the arena's longer side
TURN = "turn"               # the source that maps the readout's turn instead of a unit


def cell_size(bounds: tuple[float, float, float, float], min_cell: float) -> float:
    """The side of one cell: the longer side over ``CELLS_ALONG``, at least ``min_cell`` d.u."""
    x0, y0, x1, y1 = bounds
    return max(float(min_cell), max(x1 - x0, y1 - y0) / CELLS_ALONG)


class PlaceField:
    """Sums and counts per cell; :meth:`add` is called once a step on the simulation thread.

    Args:
        bounds: the arena (xmin, ymin, xmax, ymax).
        cell: the side of one square cell, d.u.
        source: a reservoir unit's index, :data:`TURN`, or None (nothing is gathered).
    """

    def __init__(self, bounds: tuple[float, float, float, float], cell: float, source: int | str | None = None):
        self.bounds = tuple(float(b) for b in bounds)
        self.cell = float(cell)
        x0, y0, x1, y1 = self.bounds
        self.shape = (max(1, math.ceil((y1 - y0) / self.cell)), max(1, math.ceil((x1 - x0) / self.cell)))
        self.source = source
        self._sum = np.zeros(self.shape)
        self._count = np.zeros(self.shape, dtype=np.int64)
        self.samples = 0

    def add(self, x: float, y: float, value: float) -> None:
        """Count ``value`` in the cell that holds (x, y) (points outside the grid are clamped in)."""
        x0, y0 = self.bounds[0], self.bounds[1]
        ny, nx = self.shape
        i = min(max(int((y - y0) / self.cell), 0), ny - 1)
        j = min(max(int((x - x0) / self.cell), 0), nx - 1)
        self._sum[i, j] += value
        self._count[i, j] += 1
        self.samples += 1

    def mean(self) -> np.ndarray:
        """(rows, columns) means; NaN where the robot has not been."""
        out = np.full(self.shape, np.nan)
        seen = self._count > 0
        out[seen] = self._sum[seen] / self._count[seen]
        return out

    def centres(self) -> tuple[np.ndarray, np.ndarray]:
        """Cell centres: x (columns,), y (rows,)."""
        x0, y0 = self.bounds[0], self.bounds[1]
        ny, nx = self.shape
        return x0 + (np.arange(nx) + 0.5) * self.cell, y0 + (np.arange(ny) + 0.5) * self.cell

    def clear(self) -> None:
        self._sum[:] = 0.0
        self._count[:] = 0
        self.samples = 0
