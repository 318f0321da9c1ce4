"""Worlds that scale: the coverage raster, and the spatial index of the ray cast and clearance."""

from __future__ import annotations

import json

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
