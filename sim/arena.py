"""A world compiled for simulation: flat segment and disc arrays built once with shapely."""

from __future__ import annotations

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


@dataclass(frozen=True, eq=False)
class Arena:
    """Everything the step needs about the world, as read-only arrays.

    Attributes:
        world: the source world.
        segments: (M, 4) every edge of every solid and of the outer wall, ``x0, y0, x1, y1``.
        discs: (K, 3) target discs ``x, y, r`` in the world's entity order.
    """

    world: World
    segments: np.ndarray
    discs: np.ndarray

    @classmethod
    def build(cls, world: World, params: RobotParams | None = None) -> "Arena":
        params = params or RobotParams()
        segments = world_segments(world)
        segments.setflags(write=False)
        discs = np.array([[*t.geometry["coordinates"], t.radius] for t in world.targets],
                         dtype=np.float64).reshape(-1, 3)
        discs.setflags(write=False)
        arena = cls(world=world, segments=segments, discs=discs)
        from sim.kernels import nearest_segment_point

        x, y, _ = world.start_pose
        clearance, _, _ = nearest_segment_point(x, y, segments)
        if clearance < params.radius:
            raise WorldError(world.source, "start.pose",
                             f"the robot (radius {params.radius:g}) does not fit at the start: clearance {clearance:.1f}")
        return arena

    @property
    def n_targets(self) -> int:
        return int(self.discs.shape[0])
