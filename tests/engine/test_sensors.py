"""Sensors (SPEC section 1): the camera footprint, home tags, and the sonar's Obstacle Detection rule."""

from __future__ import annotations

import math

import numpy as np
import pytest

from forage.engine import sensors
from support.worlds import obstacle_step, placed_world, sonar_of


def _in_footprint(pose, points):
    """Independent reference: points (k, 2) inside the trapezoid of a robot at ``pose``."""
    x, y, theta = pose
    rel = points - (x, y)
    ahead = rel[:, 0] * math.cos(theta) + rel[:, 1] * math.sin(theta)
    left = -rel[:, 0] * math.sin(theta) + rel[:, 1] * math.cos(theta)
    half = 0.2 + (ahead - 0.25) / 0.6 * 0.2
    return (ahead >= 0.25) & (ahead <= 0.85) & (np.abs(left) <= half)


def _lattice(rng, spacing, count, centre, jitter):
    """``count`` points of a square lattice about ``centre``, each moved up to ``jitter`` m."""
    side = int(np.ceil(np.sqrt(count)))
    grid = np.stack(np.meshgrid(np.arange(side), np.arange(side)), -1).reshape(-1, 2)
    points = np.asarray(centre) + (grid[:count] - side / 2) * spacing
    return points + rng.uniform(-jitter, jitter, points.shape)


def _check_neighbour_lists(xy):
    """sensors.find_neighbours against a brute force for robots at ``xy`` (N, 2): robot r's list
    is every other robot within robot_cell of it, column by column (cx - 1 .. cx + 1), then cell
    by cell, then by id. Returns how many list entries came from a column's run of buckets that
    wraps round the table's end (sensors._bucket)."""
    world = placed_world(np.column_stack([xy, np.zeros(len(xy))]), **{"arena.size": 40.0})
    p = world.params[0]
    side = float(p.robot_cell)
    cells = np.floor(xy / side).astype(np.int64)
    wrapped = 0
    for r in range(len(xy)):
        d2 = ((xy - xy[r]) ** 2).sum(axis=1)
        near = [j for j in range(len(xy)) if j != r and d2[j] <= side * side]
        near.sort(key=lambda j: (cells[j, 0] - cells[r, 0], cells[j, 1], j))
        assert list(world.near[r, : world.n_near[r]]) == near, r
        for j in near:
            run = sensors._bucket(p, cells[j, 0], cells[r, 1] - 1)
            wrapped += sensors._bucket(p, cells[j, 0], cells[j, 1]) < run
    return wrapped


def test_neighbour_lists_hold_every_robot_within_the_cell_side_in_scan_order():
    rng = np.random.default_rng(4)
    crowd = _lattice(rng, 0.36, 200, (3.0, -2.0), 0.008)  # robots 0.34 m wide, nearly touching
    xy = rng.permutation(np.vstack([crowd, _lattice(rng, 1.2, 200, (-8.0, 6.0), 0.4)]))
    _check_neighbour_lists(xy)  # 1,024 buckets
    wrapped = 0
    for centre in rng.uniform(-10.0, 10.0, (12, 2)):  # seven robots: 16 buckets, runs that wrap
        wrapped += _check_neighbour_lists(_lattice(rng, 0.36, 7, centre, 0.008))
    assert wrapped > 0


def _sonar_by_brute_force(p, xy, theta, r):
    """Robot r's sonar reading (side bits, nearest range in m) traced ray by ray against the
    square's walls and the disc of every robot within robot_cell of it."""
    mask, nearest = 0, float(p.sonar_range)
    others = [j for j in range(len(xy)) if j != r]
    others = [j for j in others if np.hypot(*(xy[j] - xy[r])) <= p.robot_cell]
    for bit, angle in ((1, p.sonar_side), (2, 0.0), (4, -p.sonar_side)):
        d = np.array([math.cos(theta[r] + angle), math.sin(theta[r] + angle)])
        with np.errstate(divide="ignore"):
            walls = np.where(d > 0, (p.arena_half - xy[r]) / d, (-p.arena_half - xy[r]) / d)
        ray = min(float(p.sonar_range), float(walls[np.abs(d) > 1e-12].min()))
        for j in others:
            f = xy[j] - xy[r]
            along = f @ d
            perp2 = f @ f - along * along
            if along > 0 and perp2 <= p.radius**2:
                ray = min(ray, max(0.0, along - math.sqrt(p.radius**2 - perp2)))
        mask |= bit if ray < p.sonar_trigger else 0
        nearest = min(nearest, ray)
    return mask, nearest


def test_the_sonar_reads_a_crowd_as_rays_traced_through_every_neighbour():
    """sensors.sonar passes over neighbours too far to change its reading: in crowds, what it
    reads is what tracing each ray through every neighbour reads."""
    rng = np.random.default_rng(11)
    for centre in ((0.0, 0.0), (8.6, 8.7)):  # open ground; a crowd in a corner, by two walls
        xy = _lattice(rng, 0.37, 49, centre, 0.01)
        theta = rng.uniform(-math.pi, math.pi, len(xy))
        world = placed_world(np.column_stack([xy, theta]), **{"arena.size": 20.0})
        for r in range(len(xy)):
            mask, nearest = sonar_of(world, r)
            expected = _sonar_by_brute_force(world.params[0], xy, theta, r)
            assert mask == expected[0] and nearest == pytest.approx(expected[1], abs=1e-12), r


@pytest.mark.parametrize(
    "pose", [(0.0, 3.0, 0.0), (2.3, -4.1, 1.1), (-5.0, -5.0, -2.7), (6.2, 6.0, math.pi)]
)
def test_camera_sees_exactly_its_footprint_nearest_first(pose):
    xs = np.arange(-1.2, 1.2, 0.037)
    grid = np.stack(np.meshgrid(xs, xs), -1).reshape(-1, 2) + pose[:2]
    grid = grid[(np.abs(grid) < 7.4).all(axis=1)]
    world = placed_world([pose], targets=grid, **{"camera.max_targets": 1024})
    p = world.params[0]
    n = sensors.camera(p, world.targets, world.target_grid, *pose, world.seen, world.seen_d2)
    expected = set(np.flatnonzero(_in_footprint(pose, grid)))
    assert len(expected) > 50
    assert set(world.seen[:n]) == expected
    d2 = world.seen_d2[:n]
    assert np.all(np.diff(d2) >= 0)


def test_camera_reports_at_most_max_targets_the_nearest():
    pose = (0.0, 3.0, 0.0)
    xs = np.arange(-1.0, 1.0, 0.05)
    grid = np.stack(np.meshgrid(xs, xs), -1).reshape(-1, 2) + pose[:2]
    world = placed_world([pose], targets=grid, **{"camera.max_targets": 10})
    n = sensors.camera(
        world.params[0], world.targets, world.target_grid, *pose, world.seen, world.seen_d2
    )
    inside = np.flatnonzero(_in_footprint(pose, grid))
    nearest = inside[np.argsort(np.hypot(*(grid[inside] - pose[:2]).T), kind="stable")][:10]
    assert n == 10 and set(world.seen[:n]) == set(nearest)


@pytest.mark.parametrize(
    ("pose", "seen"),
    [
        ((0.0, -1.2, math.pi / 2), True),  # the nest edge (y = -0.508) is 0.69 m ahead
        ((0.0, -1.5, math.pi / 2), False),  # 0.99 m ahead: beyond the far edge
        ((0.0, -1.2, -math.pi / 2), False),  # facing away
        ((0.0, 0.0, 0.3), True),  # in the nest, the border is in view whichever way
        ((1.0, 1.0, math.pi * 1.25), True),  # diagonal approach to the corner
        ((3.0, 0.0, math.pi / 2), False),
    ],
)
def test_home_tags_are_seen_when_the_nest_border_is_in_the_footprint(pose, seen):
    world = placed_world([pose])
    assert (sensors.home_in_view(world.params[0], *pose) >= 0) is seen


def test_sonar_rays_name_the_side_that_is_blocked():
    def mask(obstacle_bearing, distance):
        pose = (0.0, 3.0, 0.0)
        other = (
            distance * math.cos(obstacle_bearing),
            3.0 + distance * math.sin(obstacle_bearing),
            0.0,
        )
        world = placed_world([pose, other])
        return sonar_of(world)

    assert mask(0.0, 0.7)[0] == sensors.SONAR_CENTRE  # disc edge 0.53 m ahead
    assert mask(math.radians(25), 0.65)[0] & sensors.SONAR_LEFT
    assert mask(math.radians(-25), 0.65)[0] & sensors.SONAR_RIGHT
    assert mask(math.radians(70), 0.5)[0] == 0  # between the rays' reach: not seen
    assert mask(0.0, 0.9)[0] == 0  # 0.73 m away: farther than the trigger distance
    assert abs(mask(0.0, 0.7)[1] - (0.7 - 0.17)) < 1e-9


def test_an_obstacle_fires_an_event_only_if_nearer_than_the_goal():
    # A robot facing east, its centre 0.55 m from the east wall: a goal just short of the wall
    # does not make it flee the wall; a goal beyond the obstacle does.
    world = placed_world([(6.95, 0.0, 0.0)])
    rob = world.robots
    p = world.params[0]
    rob.v[0] = p.speed  # driving
    for goal, fires in (((7.3, 0.0), False), ((7.3, 3.0), True)):
        rob.goal_x[0], rob.goal_y[0], rob.motion[0], rob.avoiding[0] = *goal, 1, False
        events_before = int(rob.obstacle_events[0])
        assert obstacle_step(world) is fires
        assert rob.obstacle_events[0] - events_before == int(fires)
    # The side step goes right of the obstacle, and the goal it interrupted is kept to resume.
    assert (rob.resume_x[0], rob.resume_y[0]) == (7.3, 3.0) and rob.goal_y[0] < 0.0


def test_a_robot_ahead_is_an_obstacle_unless_the_goal_is_nearer():
    world = placed_world([(0.0, 3.0, 0.0), (0.7, 3.0, 0.0)])
    rob = world.robots
    p = world.params[0]
    rob.v[0] = p.speed  # driving
    for goal_x, fires in ((0.4, False), (2.0, True)):
        rob.goal_x[0], rob.goal_y[0], rob.motion[0], rob.avoiding[0] = goal_x, 3.0, 1, False
        assert obstacle_step(world) is fires


def test_a_standing_robot_has_no_obstacle_events():
    world = placed_world([(6.83, 0.0, 0.0)])
    assert obstacle_step(world) is False


def test_a_robot_turning_in_place_has_no_obstacle_events():
    """A robot pivoting at a corner next to a wall (v = 0: turning in place) drives into nothing;
    the same robot driving on toward a goal beyond the wall's reach has the event."""
    world = placed_world([(6.95, 0.0, 0.0)])
    rob = world.robots
    p = world.params[0]
    rob.goal_x[0], rob.goal_y[0], rob.motion[0] = 6.95, -3.0, 2  # pivoting to face south
    rob.v[0] = 0.0
    assert obstacle_step(world) is False
    rob.goal_x[0], rob.goal_y[0], rob.motion[0] = 7.3, 3.0, 1
    rob.v[0] = p.speed
    assert obstacle_step(world) is True
