"""Property tests: the numba kernels agree with shapely's exact geometry on random worlds.

Random worlds hold non-overlapping boxes, random star-shaped polygons and target discs inside
fixed bounds; the robot stands anywhere in free space (at least one radius from every solid
and outside every disc). Each ray is the segment from the robot's centre to radius + range.
"""

from __future__ import annotations

import math

import numpy as np
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st
from shapely.geometry import LineString, MultiLineString, Point, Polygon, box
from shapely.ops import unary_union

from sim import RobotParams
from sim.arena import Arena
from sim.kernels import KIND_NONE, KIND_SOLID, KIND_TARGET, cast_rays, nearest_segment_point
from worlds import Entity, World, point_geometry

P = RobotParams()
BOUNDS = (0.0, 0.0, 800.0, 600.0)
MAX_T = P.radius + P.sensor_range
TOL = 1e-6
SETTINGS = settings(max_examples=200, deadline=None,
                    suppress_health_check=[HealthCheck.filter_too_much, HealthCheck.too_slow])

coord = st.floats(min_value=0.0, max_value=1.0, allow_nan=False)


@st.composite
def boxes(draw):
    x0 = draw(st.floats(BOUNDS[0] + 1, BOUNDS[2] - 30))
    y0 = draw(st.floats(BOUNDS[1] + 1, BOUNDS[3] - 30))
    w = draw(st.floats(1.0, 250.0))
    h = draw(st.floats(1.0, 250.0))
    return box(x0, y0, min(x0 + w, BOUNDS[2]), min(y0 + h, BOUNDS[3]))


@st.composite
def stars(draw):
    """A simple polygon: vertices at increasing angles around a centre (always star-shaped)."""
    cx = draw(st.floats(60, BOUNDS[2] - 60))
    cy = draw(st.floats(60, BOUNDS[3] - 60))
    n = draw(st.integers(3, 9))
    gaps = draw(st.lists(st.floats(0.2, 1.0), min_size=n, max_size=n))
    radii = draw(st.lists(st.floats(5.0, 55.0), min_size=n, max_size=n))
    total = sum(gaps)
    phase = draw(st.floats(0, 2 * math.pi))
    angles = phase + np.cumsum(gaps) / total * 2 * math.pi
    return Polygon([(cx + r * math.cos(a), cy + r * math.sin(a)) for a, r in zip(angles, radii)])


@st.composite
def worlds_and_poses(draw):
    candidates = draw(st.lists(st.one_of(boxes(), stars()), min_size=0, max_size=6))
    solids = []
    for poly in candidates:
        if poly.is_valid and poly.area > 0 and not any(poly.intersects(s) for s in solids):
            solids.append(poly)
    discs = []
    for _ in range(draw(st.integers(0, 4))):
        x = draw(st.floats(30, BOUNDS[2] - 30))
        y = draw(st.floats(30, BOUNDS[3] - 30))
        r = draw(st.floats(2.0, 30.0))
        d = Point(x, y).buffer(r)
        if not any(d.intersects(s) for s in solids):
            discs.append((x, y, r))
    # the robot: anywhere at least one radius from every solid and outside every disc
    ox = draw(st.floats(BOUNDS[0] + P.radius, BOUNDS[2] - P.radius))
    oy = draw(st.floats(BOUNDS[1] + P.radius, BOUNDS[3] - P.radius))
    o = Point(ox, oy)
    boundary = unary_union([box(*BOUNDS).exterior] + [s.boundary for s in solids])
    if boundary.distance(o) < P.radius or any(s.contains(o) for s in solids):
        # move on deterministically instead of rejecting: put the robot in the emptiest corner cell
        ox, oy = BOUNDS[0] + P.radius + 0.5, BOUNDS[1] + P.radius + 0.5
        o = Point(ox, oy)
        solids = [s for s in solids if s.distance(o) >= P.radius]
    discs = [(x, y, r) for x, y, r in discs if math.hypot(x - ox, y - oy) > r]
    entities = tuple(Entity("obstacle", s.__geo_interface__) for s in solids) + tuple(
        Entity("target", point_geometry(x, y), radius=r) for x, y, r in discs)
    world = World(name="random", bounds=BOUNDS, start_pose=(ox, oy, 0.0), respawn="never", entities=entities)
    angles = draw(st.lists(st.floats(-math.pi, math.pi), min_size=1, max_size=17))
    for x, y, r in discs:   # also aim at each disc, from its centre out to (and past) its rim
        spread = math.asin(min(1.0, r / math.hypot(x - ox, y - oy)))
        angles.append(math.atan2(y - oy, x - ox) + spread * draw(st.floats(-1.2, 1.2)))
    for poly in solids[:2]:  # and at some vertices of the solids
        vx, vy = poly.exterior.coords[draw(st.integers(0, len(poly.exterior.coords) - 2))]
        angles.append(math.atan2(vy - oy, vx - ox))
    angles = np.array(angles)
    present = np.array(draw(st.lists(st.booleans(), min_size=len(discs), max_size=len(discs))), dtype=np.bool_)
    return world, solids, discs, present, angles


def shapely_ray(ox, oy, angle, solids, discs, present):
    """Nearest hit along one ray by shapely (solids) and exact quadratic geometry (discs)."""
    end = (ox + MAX_T * math.cos(angle), oy + MAX_T * math.sin(angle))
    ray = LineString([(ox, oy), end])
    o = Point(ox, oy)
    best, kind = MAX_T, KIND_NONE
    for boundary in [box(*BOUNDS).exterior] + [s.boundary for s in solids]:
        hit = ray.intersection(boundary)
        if not hit.is_empty:
            t = o.distance(hit)
            if t < best:
                best, kind = t, KIND_SOLID
    dx, dy = math.cos(angle), math.sin(angle)
    for (cx, cy, r), here in zip(discs, present):
        if not here or ray.distance(Point(cx, cy)) > r:
            continue
        along = (cx - ox) * dx + (cy - oy) * dy
        perp2 = max((cx - ox) ** 2 + (cy - oy) ** 2 - along ** 2, 0.0)
        t = along - math.sqrt(max(r * r - perp2, 0.0))
        if t < best:
            best, kind = t, KIND_TARGET
    return best, kind


def grazes(ox, oy, angle, t, solids, discs, eps=1e-9):
    """Does the ray only touch a solid's corner or a disc's rim, at distance ``t``?

    A ray that just touches a convex corner or is tangent to a disc hits or misses it
    depending on the last bit of rounding, in the kernel as in shapely; only there may the
    two disagree.
    """
    o = Point(ox, oy)
    ray = LineString([(ox, oy), (ox + MAX_T * math.cos(angle), oy + MAX_T * math.sin(angle))])
    for poly in [box(*BOUNDS)] + list(solids):
        for v in poly.exterior.coords:
            p = Point(v)
            if ray.distance(p) < eps and abs(o.distance(p) - t) < 1e-6:
                return True
    for cx, cy, r in discs:
        c = Point(cx, cy)
        if abs(ray.distance(c) - r) < eps and abs(math.sqrt(max(o.distance(c) ** 2 - r * r, 0)) - t) < 1e-3:
            return True
    return False


@SETTINGS
@given(worlds_and_poses())
def test_cast_rays_matches_shapely(case):
    world, solids, discs, present, angles = case
    arena = Arena.build(world)
    ox, oy, _ = world.start_pose
    out_t = np.empty(len(angles))
    out_kind = np.empty(len(angles), dtype=np.int64)
    cast_rays(ox, oy, angles, MAX_T, arena.segments, arena.discs, present, out_t, out_kind)
    for i, angle in enumerate(angles):
        t, kind = shapely_ray(ox, oy, float(angle), solids, discs, present)
        event(f"hit kind {kind}")
        if abs(out_t[i] - t) > TOL and grazes(ox, oy, float(angle), min(out_t[i], t), solids, discs):
            event("ray only touches a corner or a rim: hit or miss is a rounding decision")
            continue
        assert abs(out_t[i] - t) <= TOL, (i, angle, out_t[i], t)
        if abs(t - MAX_T) > TOL:          # not a near-tie with the end of the range
            assert out_kind[i] == kind, (i, angle, out_kind[i], kind, t)
        else:
            assert out_kind[i] in (kind, KIND_NONE)


@SETTINGS
@given(worlds_and_poses(), st.floats(BOUNDS[0] - 50, BOUNDS[2] + 50), st.floats(BOUNDS[1] - 50, BOUNDS[3] + 50))
def test_nearest_segment_point_matches_shapely(case, px, py):
    world, solids, _, _, _ = case
    arena = Arena.build(world)
    lines = MultiLineString([[(s[0], s[1]), (s[2], s[3])] for s in arena.segments])
    d, qx, qy = nearest_segment_point(px, py, arena.segments)
    assert abs(d - lines.distance(Point(px, py))) <= TOL
    assert abs(math.hypot(qx - px, qy - py) - d) <= TOL       # the point is at that distance
    assert lines.distance(Point(qx, qy)) <= TOL                # and lies on a segment


def test_segments_cover_every_solid_boundary():
    from worlds import load_world

    for name in ("E1", "E2", "E3", "E4"):
        world = load_world(name)
        arena = Arena.build(world)
        lines = MultiLineString([[(s[0], s[1]), (s[2], s[3])] for s in arena.segments])
        expected = unary_union([world.bounds_box().exterior] + [e.shape().boundary for e in world.solids])
        # solids may lie against the outer wall, so segments can overlap: compare the unions
        merged = unary_union(lines)
        assert abs(merged.length - expected.length) < 1e-6
        assert merged.symmetric_difference(expected).length < 1e-6
        assert arena.discs.shape == (world.counts()["target"], 3)
