"""The simulator: determinism, sensor golden values, collisions, captures, respawn, coverage."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from shapely.geometry import Point

from sim import (COLOUR_BLUE, COLOUR_NONE, COLOUR_YELLOW, NO_EVENTS, CoverageGrid, RobotParams,
                 Simulator)
from sim.kernels import nearest_segment_point
from worlds import BUILTIN_NAMES, load_world, parse_world

P = RobotParams()
MIDDLE = P.n_sensors // 2            # the sensor looking straight ahead (bearing 0)


# --------------------------------------------------------------------------- helpers

def square(x0, y0, x1, y1):
    return [[x0, y0], [x1, y0], [x1, y1], [x0, y1], [x0, y0]]


def make_world(*, bounds=(0, 0, 1000, 1000), start=(500, 500, 0), entities=(), respawn="all-captured"):
    return parse_world({
        "schema": "recna-world", "version": 1, "name": "t", "bounds": list(bounds),
        "start": {"pose": list(start)}, "targets": {"respawn": respawn}, "entities": list(entities),
    })


def obstacle(x0, y0, x1, y1):
    return {"kind": "obstacle", "geometry": {"type": "Polygon", "coordinates": [square(x0, y0, x1, y1)]}}


def target(x, y, r=20):
    return {"kind": "target", "geometry": {"type": "Point", "coordinates": [x, y]}, "radius": r}


def wander(observation) -> float:
    """A deterministic reflex: turn toward the side with more free space."""
    d = observation.distance
    half = len(d) // 2
    return 15.0 * float(np.sum(d[half + 1:]) - np.sum(d[:half])) / half * 3.0


def rollout(sim, seed, steps):
    rng = np.random.default_rng(seed)
    state, obs = sim.reset(rng)
    poses, readings, events = [state.pose], [obs.as_input()], []
    for _ in range(steps):
        state, obs, ev = sim.step(state, wander(obs), rng)
        poses.append(state.pose)
        readings.append(obs.as_input())
        events.append(ev)
    return np.array(poses), np.array(readings), events, state


# --------------------------------------------------------------------------- conventions

def test_sensor_bearings_and_input_vector():
    angles = P.sensor_angles_deg()
    assert angles.shape == (17,) and angles[0] == -90 and angles[-1] == 90 and angles[MIDDLE] == 0
    assert np.all(np.diff(angles) > 0)
    sim = Simulator(load_world("E1"))
    _, obs = sim.reset(np.random.default_rng(0))
    x = obs.as_input()
    assert x.dtype == np.float32 and x.shape == (34,)
    assert np.all((x[:17] >= 0) & (x[:17] <= 1))
    assert set(np.unique(x[17:])) <= {-1.0, 0.0, 1.0}


def test_positive_turn_is_left_and_heading_wraps():
    sim = Simulator(make_world(start=(500, 500, 170)))
    rng = np.random.default_rng(0)
    state = sim.initial_state()
    state, _, _ = sim.step(state, 15.0, rng)
    assert state.heading == pytest.approx(-175.0)
    state, _, _ = sim.step(state, 100.0, rng)          # clipped to max_turn_deg
    assert state.heading == pytest.approx(-160.0)
    s0 = replace(sim.initial_state(), heading=90.0)
    s1, _, _ = sim.step(s0, 0.0, rng)
    assert (s1.x, s1.y) == pytest.approx((500.0, 506.0))   # heading 90 = +y


# --------------------------------------------------------------------------- determinism

@pytest.mark.parametrize("name", ["E1", "E3"])
def test_same_seed_same_trajectory(name):
    sim = Simulator(load_world(name))
    a = rollout(sim, 7, 600)
    b = rollout(sim, 7, 600)
    np.testing.assert_array_equal(a[0], b[0])
    np.testing.assert_array_equal(a[1], b[1])
    assert a[2] == b[2]
    assert a[3] == b[3]


def test_different_seed_differs():
    sim = Simulator(load_world("E1"))
    a = rollout(sim, 1, 300)
    b = rollout(sim, 2, 300)
    assert not np.array_equal(a[1], b[1])
    assert not np.array_equal(a[0], b[0])


def test_step_is_pure():
    sim = Simulator(load_world("E3"))
    state = sim.initial_state()
    r1, r2 = np.random.default_rng(3), np.random.default_rng(3)
    out1 = sim.step(state, 5.0, r1)
    out2 = sim.step(state, 5.0, r2)
    assert out1[0] == out2[0] and out1[2] == out2[2]
    np.testing.assert_array_equal(out1[1].distance, out2[1].distance)
    assert state == sim.initial_state()


# --------------------------------------------------------------------------- sensors

def box_surface_distances(x, y, heading_deg, bounds=(0, 0, 1000, 1000)):
    """Exact distance from the body surface to the walls of an empty box, per sensor."""
    x0, y0, x1, y1 = bounds
    out = []
    for bearing in P.sensor_angles_deg():
        a = math.radians(heading_deg + bearing)
        dx, dy = math.cos(a), math.sin(a)
        ts = []
        if dx > 1e-12:
            ts.append((x1 - x) / dx)
        if dx < -1e-12:
            ts.append((x0 - x) / dx)
        if dy > 1e-12:
            ts.append((y1 - y) / dy)
        if dy < -1e-12:
            ts.append((y0 - y) / dy)
        out.append(min(ts) - P.radius)
    return np.array(out)


@pytest.mark.parametrize("d", [0.0, 0.5, 10.0, 73.25, 150.0, 299.0])
def test_facing_a_wall_reads_d_over_range(d):
    params = RobotParams(noise_std=0)
    sim = Simulator(make_world(), params)
    state = replace(sim.initial_state(), x=1000 - P.radius - d, y=500.0, heading=0.0)
    obs = sim.sense(state, np.random.default_rng(0))
    assert obs.distance[MIDDLE] == pytest.approx(d / 300, abs=1e-12)
    assert obs.colour[MIDDLE] == COLOUR_BLUE
    # every other sensor: golden values from the box geometry
    expected = box_surface_distances(state.x, state.y, 0.0)
    hit = expected < params.sensor_range
    np.testing.assert_allclose(obs.distance[hit], expected[hit] / 300, atol=1e-12)
    np.testing.assert_array_equal(obs.distance[~hit], 1.0)
    np.testing.assert_array_equal(obs.colour, np.where(hit, COLOUR_BLUE, COLOUR_NONE))


@pytest.mark.parametrize("heading", [0.0, 37.0, -123.5, 180.0])
def test_box_golden_values_any_heading(heading):
    sim = Simulator(make_world(), RobotParams(noise_std=0))
    state = replace(sim.initial_state(), x=240.0, y=830.0, heading=heading)
    surface, _ = sim.cast(state)
    np.testing.assert_allclose(surface, np.minimum(box_surface_distances(240.0, 830.0, heading), 300.0),
                               atol=1e-9)


def test_target_reads_yellow_wall_reads_blue():
    sim = Simulator(make_world(entities=[target(700, 500, 20)]), RobotParams(noise_std=0))
    state = replace(sim.initial_state(), x=500.0, y=500.0, heading=0.0)
    obs = sim.sense(state, np.random.default_rng(0))
    assert obs.colour[MIDDLE] == COLOUR_YELLOW
    assert obs.distance[MIDDLE] == pytest.approx((700 - 20 - 500 - 15) / 300, abs=1e-12)
    # turned to face the wall at y = 1000 (left), the same sensor reads blue at 485 d.u.: out of range
    up = replace(state, y=800.0, heading=90.0)
    obs = sim.sense(up, np.random.default_rng(0))
    assert obs.colour[MIDDLE] == COLOUR_BLUE
    assert obs.distance[MIDDLE] == pytest.approx((1000 - 800 - 15) / 300, abs=1e-12)


def test_obstacle_reads_blue():
    sim = Simulator(make_world(start=(100, 500, 0), entities=[obstacle(300, 400, 400, 600)]),
                    RobotParams(noise_std=0))
    obs = sim.sense(sim.initial_state(), np.random.default_rng(0))
    assert obs.colour[MIDDLE] == COLOUR_BLUE
    assert obs.distance[MIDDLE] == pytest.approx((300 - 100 - 15) / 300, abs=1e-12)


def test_captured_target_is_invisible():
    sim = Simulator(make_world(entities=[target(700, 500, 20)], respawn="never"), RobotParams(noise_std=0))
    state = replace(sim.initial_state(), x=500.0, present=(False,))
    obs = sim.sense(state, np.random.default_rng(0))
    assert obs.colour[MIDDLE] == COLOUR_NONE and obs.distance[MIDDLE] == 1.0


def test_nothing_in_range_reads_exactly_one_even_with_noise():
    sim = Simulator(make_world(bounds=(0, 0, 2000, 2000), start=(1000, 1000, 0)))   # default noise 60
    state = sim.initial_state()
    for seed in range(20):
        obs = sim.sense(state, np.random.default_rng(seed))
        assert np.all(obs.distance == 1.0)
        assert np.all(obs.colour == COLOUR_NONE)


def test_noise_on_miss_option_adds_noise_to_saturated_sensors():
    sim = Simulator(make_world(bounds=(0, 0, 2000, 2000), start=(1000, 1000, 0)), RobotParams(noise_on_miss=True))
    obs = sim.sense(sim.initial_state(), np.random.default_rng(0))
    assert np.any(obs.distance < 1.0)
    assert np.all(obs.colour == COLOUR_NONE)


def test_noise_std_is_about_60():
    sim = Simulator(make_world())
    d = 150.0
    state = replace(sim.initial_state(), x=1000 - P.radius - d, heading=0.0)
    rng = np.random.default_rng(12345)
    samples = np.array([sim.sense(state, rng).distance[MIDDLE] for _ in range(4000)]) * 300
    # clipping at 0 and 300 (2.5 sigma either side) shrinks the std by about 3 %
    assert 52 < samples.std() < 66
    assert abs(samples.mean() - d) < 6
    assert np.all((samples >= 0) & (samples <= 300))


def test_colour_noise_flips_some_colours():
    sim = Simulator(make_world(), RobotParams(colour_noise=0.5, noise_std=0))
    state = replace(sim.initial_state(), x=1000 - P.radius - 10)
    clean = sim.with_params(colour_noise=0.0).sense(state, np.random.default_rng(0)).colour
    noisy = np.array([sim.sense(state, np.random.default_rng(s)).colour for s in range(50)])
    assert np.any(noisy != clean)
    assert set(np.unique(noisy)) <= {-1.0, 0.0, 1.0}


# --------------------------------------------------------------------------- collisions

def drive(sim, state, turns, rng):
    events = []
    for turn in turns:
        state, _, ev = sim.step(state, turn, rng)
        events.append(ev)
        clearance, _, _ = nearest_segment_point(state.x, state.y, sim.arena.segments)
        assert clearance >= sim.params.radius - 1e-9
    return state, events


def test_drive_into_a_wall_stops_short_and_counts_once():
    sim = Simulator(make_world())
    rng = np.random.default_rng(0)
    state, events = drive(sim, sim.initial_state(), [0.0] * 200, rng)
    assert 1000 - P.radius - P.speed < state.x <= 1000 - P.radius
    assert sum(e.collision for e in events) == 1
    first = next(i for i, e in enumerate(events) if e.collision)
    assert all(e.blocked for e in events[first:])
    assert not any(e.blocked for e in events[:first])
    assert events[first].collision_bearing == pytest.approx(0.0, abs=1e-9)
    assert all(e.collision_bearing is None for e in events[first + 1:])
    assert state.in_contact

    # The turn is still applied on a blocked step; the position does not change.
    before = state
    state, _, ev = sim.step(state, 10.0, rng)
    assert ev.blocked and not ev.collision
    assert state.heading == pytest.approx(10.0)
    assert (state.x, state.y) == (before.x, before.y)

    # Turn around, leave, come back: a second, separate contact counts again.
    state, back = drive(sim, state, [15.0] * 11 + [0.0] * 20 + [15.0] * 12 + [0.0] * 40, rng)
    assert sum(e.collision for e in back) == 1
    assert sum(e.collision for e in events + back) == 2


def test_oblique_collision_bearing():
    sim = Simulator(make_world(start=(900, 500, 30)))
    state, events = drive(sim, sim.initial_state(), [0.0] * 40, np.random.default_rng(0))
    hit = next(e for e in events if e.collision)
    assert hit.collision_bearing == pytest.approx(-30.0, abs=1e-9)     # the wall is to the right


def test_collision_bearing_left_side():
    sim = Simulator(make_world(start=(500, 900, 60)))
    state, events = drive(sim, sim.initial_state(), [0.0] * 40, np.random.default_rng(0))
    hit = next(e for e in events if e.collision)
    assert hit.collision_bearing == pytest.approx(30.0, abs=1e-9)      # wall at y = 1000, bearing 90 - 60


def test_grazing_along_a_wall_does_not_count_every_step():
    sim = Simulator(make_world(start=(100, 500, 0), entities=[obstacle(300, 480, 700, 1000)]))
    rng = np.random.default_rng(0)
    state = replace(sim.initial_state(), x=100.0, y=480 - P.radius - 1.0, heading=0.0)
    state, events = drive(sim, state, [0.0] * 30 + [5.0] * 5 + [0.0] * 40, rng)
    assert sum(e.collision for e in events) <= 2


def test_thin_wall_is_not_tunnelled():
    thin = obstacle(700, 100, 700.5, 900)
    sim = Simulator(make_world(start=(500, 500, 0), entities=[thin]))
    state, events = drive(sim, sim.initial_state(), [0.0] * 100, np.random.default_rng(0))
    assert state.x < 700 - P.radius + 1e-9
    assert sum(e.collision for e in events) == 1


@pytest.mark.parametrize("name", BUILTIN_NAMES)
def test_never_inside_anything(name):
    world = load_world(name)
    sim = Simulator(world)
    rng = np.random.default_rng(11)
    solids = world.solid_union()
    state, obs = sim.reset(rng)
    free = world.bounds_box()
    for i in range(1500):
        turn = wander(obs) + rng.normal(0, 5)
        state, obs, ev = sim.step(state, turn, rng)
        if i % 10 == 0:
            p = Point(state.x, state.y)
            assert free.contains(p) and not solids.intersects(p)
            assert solids.distance(p) >= P.radius - 1e-9 if not solids.is_empty else True
            assert free.exterior.distance(p) >= P.radius - 1e-9


# --------------------------------------------------------------------------- captures and respawn

def approach(sim, state, index, rng):
    """Put the robot 40 d.u. left of target ``index``, facing it, and step once (a capture)."""
    x, y, _ = sim.arena.discs[index]
    state = replace(state, x=float(x - 40), y=float(y), heading=0.0)
    return sim.step(state, 0.0, rng)


def test_all_captured_respawns_every_target_together():
    world = make_world(entities=[target(300, 300), target(700, 300), target(500, 800)], respawn="all-captured")
    sim = Simulator(world)
    rng = np.random.default_rng(0)
    state = sim.initial_state()
    state, _, ev = approach(sim, state, 1, rng)
    assert [c.index for c in ev.captures] == [1] and ev.respawned == ()
    assert state.present == (True, False, True)
    state, _, ev = approach(sim, state, 0, rng)
    assert state.present == (False, False, True)
    state = replace(state, x=100.0, y=100.0)
    state, _, ev = sim.step(state, 0.0, rng)
    assert ev == NO_EVENTS                                       # nothing returns on its own
    state, _, ev = approach(sim, state, 2, rng)
    assert [c.index for c in ev.captures] == [2]
    assert ev.respawned == (0, 1)                                # 2 waits: the robot is on it
    assert state.present == (True, True, False) and state.respawn_at == (-1, -1, state.t + 1)


def test_the_last_target_returns_only_once_the_robot_has_left_its_zone():
    """All-captured: the other targets return at once; the one just taken, under the robot,
    returns in the first step the robot is out of its capture zone (one visit, one capture)."""
    world = make_world(entities=[target(300, 300), target(700, 300)], respawn="all-captured")
    sim = Simulator(world)
    rng = np.random.default_rng(0)
    state, _, _ = approach(sim, sim.initial_state(), 0, rng)
    state, _, ev = approach(sim, state, 1, rng)
    assert [c.index for c in ev.captures] == [1] and ev.respawned == (0,)
    assert state.present == (True, False)
    zone = P.radius + 20 + P.capture_margin
    returned = None
    for _ in range(30):                                          # drive on, out of the zone
        state, _, ev = sim.step(state, 0.0, rng)
        assert ev.captures == ()
        if ev.respawned:
            returned = math.hypot(state.x - 700, state.y - 300)
            break
    assert ev.respawned == (1,) and state.present == (True, True)
    assert zone < returned <= zone + P.speed
    state, _, ev = approach(sim, state, 1, rng)
    assert [c.index for c in ev.captures] == [1]


def test_a_timed_target_due_under_a_resting_robot_waits_until_it_leaves():
    sim = Simulator(make_world(start=(100, 100, 0), entities=[target(500, 500)], respawn={"after": [3, 3]}))
    rng = np.random.default_rng(0)
    state, _, ev = approach(sim, sim.initial_state(), 0, rng)
    assert len(ev.captures) == 1
    for _ in range(5):                                           # held on the target's spot
        state, _, ev = sim.step(replace(state, x=460.0, y=500.0), 0.0, rng)
        assert ev == NO_EVENTS and state.present == (False,)
    state, _, ev = sim.step(replace(state, x=400.0, y=500.0, heading=180.0), 0.0, rng)
    assert ev.respawned == (0,) and state.present == (True,)


def test_e3_all_captured_in_the_builtin_world():
    sim = Simulator(load_world("E3"))
    rng = np.random.default_rng(0)
    state = sim.initial_state()
    n = sim.arena.n_targets
    for i in range(n):
        state, _, ev = approach(sim, state, i, rng)
        assert any(c.index == i for c in ev.captures)
    assert ev.respawned == tuple(range(n - 1)) and state.present == (True,) * (n - 1) + (False,)


def test_capture_bearing():
    # moving up (+y); the target is exactly to the right after the move
    sim = Simulator(make_world(start=(500, 500, 90), entities=[target(530, 506, 5)]))
    state, _, ev = sim.step(sim.initial_state(), 0.0, np.random.default_rng(0))
    assert len(ev.captures) == 1
    assert ev.captures[0].index == 0
    assert ev.captures[0].bearing == pytest.approx(-90.0, abs=1e-9)
    # and straight ahead
    sim = Simulator(make_world(start=(500, 500, 0), entities=[target(545, 500, 20)]))
    _, _, ev = sim.step(sim.initial_state(), 0.0, np.random.default_rng(0))
    assert ev.captures[0].bearing == pytest.approx(0.0, abs=1e-9)


def test_capture_distance_threshold():
    r = 20
    limit = P.radius + r + P.capture_margin
    sim = Simulator(make_world(entities=[target(700, 500, r)], respawn="never"))
    rng = np.random.default_rng(0)
    # after one step of 6 d.u. the gap is just above / at the limit
    far = replace(sim.initial_state(), x=700 - limit - P.speed - 1e-6)
    assert sim.step(far, 0.0, rng)[2].captures == ()
    near = replace(sim.initial_state(), x=700 - limit - P.speed + 1e-6)
    assert len(sim.step(near, 0.0, rng)[2].captures) == 1


def respawn_delay(seed, low, high):
    sim = Simulator(make_world(entities=[target(500, 200)], respawn={"after": [low, high]}))
    rng = np.random.default_rng(seed)
    state, _, ev = approach(sim, sim.initial_state(), 0, rng)
    assert len(ev.captures) == 1
    captured_at = state.t
    state = replace(state, x=500.0, y=800.0, heading=180.0)      # far from the target
    for _ in range(high + 5):
        state, _, ev = sim.step(state, 15.0, rng)                 # circle in place, never near
        if ev.respawned:
            assert ev.respawned == (0,) and state.present == (True,)
            return state.t - captured_at
    raise AssertionError("the target did not return")


def test_respawn_after_range_and_seed_determinism():
    low, high = 5, 12
    delays = [respawn_delay(seed, low, high) for seed in range(40)]
    assert all(low <= d <= high for d in delays)
    assert len(set(delays)) >= 4
    assert respawn_delay(3, low, high) == delays[3]


def test_respawn_after_exact():
    assert {respawn_delay(s, 7, 7) for s in range(5)} == {7}


def test_respawn_never():
    sim = Simulator(make_world(entities=[target(500, 200), target(800, 800)], respawn="never"))
    rng = np.random.default_rng(0)
    state, _, _ = approach(sim, sim.initial_state(), 0, rng)
    state, _, ev = approach(sim, state, 1, rng)
    assert ev.respawned == () and state.present == (False, False)
    state = replace(state, x=500.0, y=500.0)
    for _ in range(300):
        state, _, ev = sim.step(state, 15.0, rng)
        assert ev.respawned == ()
    assert state.present == (False, False) and state.respawn_at == (-1, -1)


def test_builtin_respawn_rules_drive_the_simulator():
    e4 = Simulator(load_world("E4"))
    rng = np.random.default_rng(5)
    state, _, ev = approach(e4, e4.initial_state(), 0, rng)
    assert state.present == (False,)
    assert 3000 <= state.respawn_at[0] - state.t <= 4000


# --------------------------------------------------------------------------- coverage

def test_coverage_known_cells():
    world = make_world(bounds=(0, 0, 600, 600), start=(100, 300, 0))
    grid = CoverageGrid(world)
    assert grid.cell == 30 and (grid.nx, grid.ny) == (20, 20)
    assert grid.n_free == 18 * 18             # the outermost ring of cell centres is 15 d.u. from the wall
    assert grid.coverage == 0.0
    grid.visit(10, 10)                        # a cell that is not free space does not count
    assert grid.coverage == 0.0
    for i in range(1, 10):
        for j in range(1, 10):
            grid.visit(30 * i + 1, 30 * j + 29)
    assert grid.coverage == pytest.approx(81 / 324)
    grid.visit(45, 45)                        # already visited
    assert grid.coverage == pytest.approx(81 / 324)


def test_coverage_of_a_straight_run():
    world = make_world(bounds=(0, 0, 600, 600), start=(100, 300, 0))
    sim = Simulator(world)
    rng = np.random.default_rng(0)
    state = sim.initial_state()
    xy = [(state.x, state.y)]
    for _ in range(100):
        state, _, _ = sim.step(state, 0.0, rng)
        xy.append((state.x, state.y))
    grid = CoverageGrid(world)
    grid.visit_many(np.array(xy))
    # row j = 10; the centre passes x = 100 .. 585: cells i = 3 .. 19, of which 3 .. 18 are free
    assert grid.coverage == pytest.approx(16 / 324)
    single = CoverageGrid(world)
    for x, y in xy:
        single.visit(x, y)
    np.testing.assert_array_equal(single.visited, grid.visited)


@pytest.mark.parametrize("name", BUILTIN_NAMES)
def test_builtin_worlds_have_free_cells(name):
    world = load_world(name)
    grid = CoverageGrid(world)
    assert grid.n_free > 0
    x, y, _ = world.start_pose
    grid.visit(x, y)
    assert grid.coverage == pytest.approx(1 / grid.n_free)


# --------------------------------------------------------------------------- parameters

def test_params_validation():
    with pytest.raises(ValueError):
        RobotParams(speed=20.0)            # a step longer than the radius could tunnel
    with pytest.raises(ValueError):
        RobotParams(noise_std=-1)
    with pytest.raises(ValueError):
        RobotParams(n_sensors=0)
    assert RobotParams(n_sensors=1).sensor_angles_deg().tolist() == [0.0]


def test_robot_too_big_for_the_start_is_a_world_error():
    from worlds import WorldError

    with pytest.raises(WorldError, match="start.pose"):
        Simulator(make_world(start=(500, 500, 0)), RobotParams(radius=600.0, speed=1.0))
