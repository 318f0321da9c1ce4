"""Coverage: the fraction of free-space grid cells the robot's centre has visited."""

from __future__ import annotations

import numpy as np
import shapely

from sim.params import RobotParams
from worlds import World


class CoverageGrid:
    """A grid of square cells one robot diameter wide over the world's bounds.

    A cell counts as free space when the robot could stand at its centre (at least one
    radius from every solid and the outer wall). ``coverage`` is visited free cells over
    all free cells.
    """

    def __init__(self, world: World, params: RobotParams | None = None):
        params = params or RobotParams()
        self.cell = 2.0 * params.radius
        x0, y0, x1, y1 = world.bounds
        self.origin = (x0, y0)
        self.nx = max(1, int(np.ceil((x1 - x0) / self.cell)))
        self.ny = max(1, int(np.ceil((y1 - y0) / self.cell)))
        cx = x0 + (np.arange(self.nx) + 0.5) * self.cell
        cy = y0 + (np.arange(self.ny) + 0.5) * self.cell
        gx, gy = np.meshgrid(cx, cy, indexing="ij")
        standable = world.free_space().buffer(-params.radius)
        self.free = shapely.contains_xy(standable, gx, gy) if not standable.is_empty else np.zeros_like(gx, bool)
        self.visited = np.zeros_like(self.free)

    def cell_of(self, x: float, y: float) -> tuple[int, int]:
        i = int((x - self.origin[0]) // self.cell)
        j = int((y - self.origin[1]) // self.cell)
        return min(max(i, 0), self.nx - 1), min(max(j, 0), self.ny - 1)

    def visit(self, x: float, y: float) -> None:
        self.visited[self.cell_of(x, y)] = True

    def visit_many(self, xy: np.ndarray) -> None:
        ij = np.floor((np.asarray(xy)[:, :2] - self.origin) / self.cell).astype(int)
        ij[:, 0] = np.clip(ij[:, 0], 0, self.nx - 1)
        ij[:, 1] = np.clip(ij[:, 1], 0, self.ny - 1)
        self.visited[ij[:, 0], ij[:, 1]] = True

    @property
    def n_free(self) -> int:
        return int(self.free.sum())

    @property
    def coverage(self) -> float:
        n = self.n_free
        return float((self.visited & self.free).sum() / n) if n else 0.0
