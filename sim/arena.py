"""A world compiled for simulation: flat segment and disc arrays built once with shapely."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from shapely.geometry import MultiPolygon, Polygon

from sim.params import RobotParams
from worlds import World, WorldError


def _rings(geom):
    polys = geom.geoms if isinstance(geom, MultiPolygon) else [geom]
    for poly in polys:
        assert isinstance(poly, Polygon)
        yield poly.exterior
        yield from poly.interiors


def _ring_segments(ring) -> np.ndarray:
    xy = np.asarray(ring.coords, dtype=np.float64)
    return np.hstack([xy[:-1], xy[1:]])


def world_segments(world: World) -> np.ndarray:
    """(M, 4) rows ``x0, y0, x1, y1``: the outer wall's 4 edges, then every ring edge of every
    solid in entity order (exterior, then holes)."""
    parts = [_ring_segments(world.bounds_box().exterior)]
    for entity in world.solids:
        parts.extend(_ring_segments(r) for r in _rings(entity.shape()))
    return np.ascontiguousarray(np.vstack(parts))


#: Up to this many segments the grid is one cell: the plain loop over all of them is cheaper.
ONE_CELL_SEGMENTS = 64


def build_walls(segments: np.ndarray, bounds, cell: float | None = None) -> tuple:
    """The uniform grid of ``segments`` over ``bounds`` that :mod:`sim.kernels` searches.

    Cells are square, ``cell`` d.u. wide; by default one cell up to :data:`ONE_CELL_SEGMENTS`
    segments, else about one segment per cell over the bounds' area (``sqrt(area / M)``), at most
    1024 cells a side. A ``cell`` as large as the bounds gives one cell holding every segment:
    the plain loop over all of them. Returns ``(segments, frame, grid)`` (see :mod:`sim.kernels`).
    """
    from sim.kernels import fill_grid

    x0, y0, x1, y1 = (float(v) for v in bounds)
    width, height = x1 - x0, y1 - y0
    if cell is None:
        if len(segments) <= ONE_CELL_SEGMENTS:
            cell = 2.0 * max(width, height)
        else:
            cell = max(math.sqrt(width * height / len(segments)), max(width, height) / 1024)
    nx = max(1, int(math.ceil(width / cell)))
    ny = max(1, int(math.ceil(height / cell)))
    extent = max(1.0, float(np.abs(segments).max()) if len(segments) else 1.0, abs(x0), abs(y0), abs(x1), abs(y1))
    frame = np.array([x0, y0, float(cell), 1e-9 * extent])
    head = np.zeros(2 + nx * ny + 1, dtype=np.int64)
    head[0], head[1] = nx, ny
    fill_grid(segments, frame, head, True)
    head[2] = len(head)
    np.cumsum(head[2:], out=head[2:])
    grid = np.concatenate([head, np.empty(int(head[-1]) - len(head), dtype=np.int64)])
    fill_grid(segments, frame, grid, False)
    # frame and grid stay writeable: numba types a read-only array on a slower path, which would
    # cost every kernel call about a microsecond.
    return segments, frame, grid


@dataclass(frozen=True, eq=False)
class Arena:
    """Everything the step needs about the world, as read-only arrays.

    Attributes:
        world: the source world.
        segments: (M, 4) every edge of every solid and of the outer wall, ``x0, y0, x1, y1``.
        discs: (K, 3) target discs ``x, y, r`` in the world's entity order.
        walls: the segments' grid (:func:`build_walls`), what the kernels search.
    """

    world: World
    segments: np.ndarray
    discs: np.ndarray
    walls: tuple

    @classmethod
    def build(cls, world: World, params: RobotParams | None = None, *, cell: float | None = None) -> "Arena":
        """Compile ``world``, its segment grid with cells ``cell`` wide (default: see
        :func:`build_walls`; ``math.inf``: one cell, the plain loop over every segment)."""
        params = params or RobotParams()
        segments = world_segments(world)
        segments.setflags(write=False)
        discs = np.array([[*t.geometry["coordinates"], t.radius] for t in world.targets],
                         dtype=np.float64).reshape(-1, 3)
        discs.setflags(write=False)
        walls = build_walls(segments, world.bounds, cell)
        arena = cls(world=world, segments=segments, discs=discs, walls=walls)
        from sim.kernels import nearest_wall

        x, y, _ = world.start_pose
        clearance, _, _ = nearest_wall(x, y, *walls, params.radius)
        if clearance < params.radius:
            raise WorldError(world.source, "start.pose",
                             f"the robot (radius {params.radius:g}) does not fit at the start: clearance {clearance:.1f}")
        return arena

    @property
    def n_targets(self) -> int:
        return int(self.discs.shape[0])
