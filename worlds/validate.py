"""Checks of a world's geometry, shared by the file loader and the world editor.

Geometry rules (each violation raises :class:`WorldError` naming the entity):

* polygons are valid (not self-intersecting) and not degenerate (positive area);
* every entity lies inside ``bounds`` (touching the outer wall is allowed);
* a target's disc does not overlap any solid entity;
* the start position is at least :data:`START_CLEARANCE` from every solid and from the outer wall.
"""

from __future__ import annotations

import numpy as np
from shapely.geometry import Point
from shapely.validation import explain_validity

from worlds.errors import WorldError
from worlds.model import TARGET_KIND, World

#: Minimum distance (d.u.) from the start position to anything solid. It is larger than the
#: default robot radius (15 d.u.) so that a valid world always has room for the robot.
START_CLEARANCE = 20.0


def check_entity(world: World, index: int) -> None:
    """Check one entity against the bounds and, for targets, against the solids."""
    source = world.source
    entity = world.entities[index]
    place = f"entities[{index}]"
    bounds = world.bounds_box()
    if entity.kind == TARGET_KIND:
        disc = entity.footprint()
        if not bounds.covers(disc):
            x, y = entity.geometry["coordinates"]
            raise WorldError(source, f"{place}.geometry",
                             f"target at ({x:g}, {y:g}) with radius {entity.radius:g} is outside the bounds {list(world.bounds)}")
        for j, other in enumerate(world.entities):
            if other.is_solid and other.shape().intersects(disc):
                raise WorldError(source, place, f"target overlaps the {other.kind} entities[{j}]")
        return
    geom = entity.shape()
    if _collinear(geom):
        raise WorldError(source, f"{place}.geometry", "degenerate polygon (zero area: its points lie on one line)")
    if not geom.is_valid:
        raise WorldError(source, f"{place}.geometry", f"invalid polygon: {explain_validity(geom).lower()}")
    if geom.area <= 0:
        raise WorldError(source, f"{place}.geometry", "degenerate polygon (zero area)")
    if not bounds.covers(geom):
        raise WorldError(source, f"{place}.geometry", f"{entity.kind} extends outside the bounds {list(world.bounds)}")


def _collinear(geom) -> bool:
    """All vertices on one line (or one point): a polygon with no area at all."""
    parts = getattr(geom, "geoms", [geom])
    for poly in parts:
        xy = np.asarray(poly.exterior.coords)
        if np.linalg.matrix_rank(xy - xy.mean(axis=0), tol=1e-9) >= 2:
            return False
    return True


def check_start(world: World) -> None:
    x, y, _ = world.start_pose
    start = Point(x, y)
    bounds = world.bounds_box()
    if not bounds.contains(start) or bounds.exterior.distance(start) < START_CLEARANCE:
        raise WorldError(world.source, "start.pose",
                         f"start ({x:g}, {y:g}) is outside the bounds or closer than {START_CLEARANCE:g} to the outer wall")
    for j, entity in enumerate(world.entities):
        if entity.is_solid and entity.shape().distance(start) < START_CLEARANCE:
            raise WorldError(world.source, "start.pose",
                             f"start ({x:g}, {y:g}) is inside or touching the {entity.kind} entities[{j}] "
                             f"(needs {START_CLEARANCE:g} d.u. clearance)")


def check_world(world: World) -> World:
    """Check every geometric rule; return the world unchanged if it passes."""
    for index in range(len(world.entities)):
        check_entity(world, index)
    check_start(world)
    if world.free_space().area <= 0:
        raise WorldError(world.source, "entities", "no free space is left inside the bounds")
    return world


def free_area(world: World) -> float:
    return float(world.free_space().area)


__all__ = ["START_CLEARANCE", "check_entity", "check_start", "check_world", "free_area"]
