"""Worlds that scale: the coverage raster, and the spatial index of the ray cast and clearance."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import shapely

from sim import RobotParams
from sim.coverage import CoverageGrid
from tests.test_limits import squares_world
from worlds import BUILTIN_NAMES, load_world, loads_world


def buffered_free_cells(world, grid: CoverageGrid, radius: float) -> np.ndarray:
    """The former definition: cell centres inside the free space shrunk by the radius."""
    gx, gy = np.meshgrid(world.bounds[0] + (np.arange(grid.nx) + 0.5) * grid.cell,
                         world.bounds[1] + (np.arange(grid.ny) + 0.5) * grid.cell, indexing="ij")
    return shapely.contains_xy(world.free_space().buffer(-radius), gx, gy)


@pytest.mark.parametrize("name", BUILTIN_NAMES)
def test_the_coverage_raster_marks_the_same_cells_as_the_polygon_buffer(name):
    world = load_world(name)
    grid = CoverageGrid(world)
    np.testing.assert_array_equal(grid.free, buffered_free_cells(world, grid, RobotParams().radius))


def test_the_coverage_raster_of_many_obstacles_and_a_hole():
    doc = squares_world(150, side=25, pitch=50)
    x0, y0, x1, y1 = doc["bounds"]
    doc["entities"].append({"kind": "wall", "geometry": {"type": "Polygon", "coordinates": [
        [[x1 - 300, y1 - 300], [x1 - 20, y1 - 300], [x1 - 20, y1 - 20], [x1 - 300, y1 - 20], [x1 - 300, y1 - 300]],
        [[x1 - 250, y1 - 250], [x1 - 70, y1 - 250], [x1 - 70, y1 - 70], [x1 - 250, y1 - 70], [x1 - 250, y1 - 250]]]}})
    world = loads_world(json.dumps(doc), "squares.json")
    grid = CoverageGrid(world)
    old = buffered_free_cells(world, grid, RobotParams().radius)
    assert grid.n_free > 0
    # the buffer approximates rounded corners by chords: at most a cell or two may differ there
    assert (grid.free != old).sum() <= 2


# ---------------------------------------------------------------- the segment grid
from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from sim import Simulator  # noqa: E402
from sim.arena import Arena, build_walls  # noqa: E402
from sim.kernels import cast_rays, cast_rays_indexed, nearest_segment_point, nearest_wall  # noqa: E402
from teacher import Inasy, InasyParams  # noqa: E402
from tests.test_sim_raycast_property import MAX_T, worlds_and_poses  # noqa: E402


def run(sim: Simulator, steps: int, seed: int):
    """(observations, events) of a learning INASY driving ``steps`` steps from the start."""
    rng = np.random.default_rng(np.random.SeedSequence(seed).spawn(2)[0])
    teacher = Inasy(InasyParams(), rng=np.random.default_rng(np.random.SeedSequence(seed).spawn(2)[1]), learning=True)
    state, obs = sim.reset(rng)
    from sim import NO_EVENTS

    events = NO_EVENTS
    trace = []
    for _ in range(steps):
        state, obs, events = sim.step(state, teacher.act(obs, events), rng)
        trace.append((obs.distance.copy(), obs.colour.copy(), events, state.pose))
    return trace


@pytest.mark.parametrize("name", BUILTIN_NAMES)
def test_a_seeded_run_is_identical_with_and_without_the_index(name):
    world = load_world(name)
    indexed, plain = Simulator(world, cell=40.0), Simulator(world, cell=math.inf)
    assert plain.arena.walls[2][:2].tolist() == [1, 1]
    a, b = run(indexed, 4000, seed=7), run(plain, 4000, seed=7)
    for step, ((da, ca, ea, pa), (db, cb, eb, pb)) in enumerate(zip(a, b)):
        assert np.array_equal(da, db) and np.array_equal(ca, cb) and ea == eb and pa == pb, step
    assert any(e.collision for _, _, e, _ in a) or name == "E3"   # the runs do meet walls


def dense_world():
    return loads_world(json.dumps(squares_world(600, side=18, pitch=40)), "dense.json")


@pytest.mark.parametrize("cell", [None, 7.0, 20.0, 45.0, 400.0])   # 20: every edge on a cell boundary
def test_the_indexed_kernels_equal_the_plain_loops_in_a_dense_world(cell):
    world = dense_world()
    arena = Arena.build(world)
    walls = build_walls(arena.segments, world.bounds, cell)
    assert (walls[2][:2] > 1).all() or cell == 400.0
    rng = np.random.default_rng(3)
    x0, y0, x1, y1 = world.bounds
    present = np.zeros(0, bool)
    for _ in range(3000):
        ox, oy = rng.uniform(x0 - 5, x1 + 5), rng.uniform(y0 - 5, y1 + 5)   # also just outside
        if rng.random() < 0.2:                                               # on a cell corner
            ox, oy = 20.0 * rng.integers(0, x1 // 20), 20.0 * rng.integers(0, y1 // 20)
        angles = rng.uniform(-np.pi, np.pi, 17)
        angles[:4] = [0.0, np.pi / 2, np.pi, -np.pi / 2]                     # axis-parallel rays
        t1, k1, t2, k2 = np.empty(17), np.empty(17, np.int64), np.empty(17), np.empty(17, np.int64)
        cast_rays(ox, oy, angles, MAX_T, arena.segments, arena.discs, present, t1, k1)
        cast_rays_indexed(ox, oy, angles, MAX_T, *walls, arena.discs, present, t2, k2)
        np.testing.assert_array_equal(t1, t2)
        np.testing.assert_array_equal(k1, k2)
        assert nearest_wall(ox, oy, *walls, np.inf) == nearest_segment_point(ox, oy, arena.segments)


def test_the_nearest_wall_beyond_max_distance_is_reported_beyond_it():
    world = dense_world()
    arena = Arena.build(world)
    rng = np.random.default_rng(4)
    x0, y0, x1, y1 = world.bounds
    for _ in range(3000):
        px, py = rng.uniform(x0, x1), rng.uniform(y0, y1)
        exact = nearest_segment_point(px, py, arena.segments)
        capped = nearest_wall(px, py, *arena.walls, 18.0)
        if exact[0] <= 18.0:
            assert capped == exact
        else:
            assert capped[0] > 18.0


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.filter_too_much, HealthCheck.too_slow])
@given(case=worlds_and_poses(), cell=st.floats(3.0, 900.0))
def test_the_indexed_kernels_equal_the_plain_loops_on_random_worlds(case, cell):
    world, _, _, present, angles = case
    arena = Arena.build(world)
    walls = build_walls(arena.segments, world.bounds, cell)
    ox, oy, _ = world.start_pose
    n = len(angles)
    t1, k1, t2, k2 = np.empty(n), np.empty(n, np.int64), np.empty(n), np.empty(n, np.int64)
    cast_rays(ox, oy, angles, MAX_T, arena.segments, arena.discs, present, t1, k1)
    cast_rays_indexed(ox, oy, angles, MAX_T, *walls, arena.discs, present, t2, k2)
    np.testing.assert_array_equal(t1, t2)
    np.testing.assert_array_equal(k1, k2)
    for px, py in [(ox, oy), (ox + 0.37 * cell, oy - 0.61 * cell)]:
        assert nearest_wall(px, py, *walls, np.inf) == nearest_segment_point(px, py, arena.segments)
