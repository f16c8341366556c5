"""Motion and contacts (SPEC section 1): kinematics limits, hard symmetric contacts, walls."""

from __future__ import annotations

import math

import numpy as np

from conftest import drive_to, placed_world, step_through, world_of
from forage import Scenario
from forage.engine import loop


def _pairwise_min(world):
    xy = np.stack([world.robots.x, world.robots.y], axis=1)
    d = np.hypot(*(xy[:, None] - xy[None]).transpose(2, 0, 1))
    d[np.diag_indices(len(xy))] = np.inf
    return d.min()


def test_head_on_robots_stop_touching_and_count_one_contact():
    world = placed_world([(-1.0, 0.0, 0.0), (1.0, 0.0, math.pi)])
    drive_to(world, 0, 2.0, 0.0)
    drive_to(world, 1, -2.0, 0.0)
    for _ in range(100):
        loop.move(world)
    rob = world.robots
    gap = rob.x[1] - rob.x[0]
    assert abs(gap - 2 * 0.17) < 1e-6  # touching, not overlapping
    assert abs(rob.x[0] + rob.x[1]) < 1e-9  # symmetric: they met in the middle
    assert list(rob.robot_contacts) == [1, 1]
    assert world.counters[0].contact_tally[0] == 1  # one pair contact, counted once
    assert world.counters[0].contact_tally[1] == 1  # at the nest centre


def test_a_robot_standing_still_is_not_pushed():
    world = placed_world([(0.0, 3.0, 0.0), (1.0, 3.0, math.pi)])
    drive_to(world, 1, -2.0, 3.0)  # robot 0 stands still
    for _ in range(80):
        loop.move(world)
    rob = world.robots
    assert (rob.x[0], rob.y[0]) == (0.0, 3.0)
    assert abs(rob.x[1] - 0.34) < 1e-6
    assert world.counters[0].contact_tally[1] == 0  # the pair midpoint is 3 m from the nest


def test_a_blocked_robot_slides_along_the_obstacle():
    world = placed_world([(0.0, 3.0, 0.0), (-1.0, 3.1, 0.0)])
    drive_to(world, 1, 2.0, 3.1)  # grazes robot 0
    ys = []
    for _ in range(120):
        loop.move(world)
        ys.append(world.robots.y[1])
        assert _pairwise_min(world) >= 0.34 - 1e-9
    assert world.robots.x[1] > 1.0  # it got past, sliding round the disc
    assert world.robots.robot_contacts[1] == 1


def test_walls_stop_and_count_contacts():
    world = placed_world([(6.5, 0.0, 0.0), (5.5, 5.4, 0.25 * math.pi)])
    drive_to(world, 0, 9.0, 0.0)  # straight into the east wall
    drive_to(world, 1, 9.0, 9.0)  # diagonally into the north-east corner
    for _ in range(200):
        loop.move(world)
    reach = 7.5 - 0.17
    rob = world.robots
    assert abs(rob.x[0] - reach) < 1e-9 and abs(rob.y[0]) < 1e-9
    assert abs(rob.x[1] - reach) < 1e-9 and abs(rob.y[1] - reach) < 1e-9
    assert rob.wall_contacts[0] == 1 and rob.wall_contacts[1] == 2


def test_speed_and_turn_limits_and_unicycle_motion():
    world = placed_world([(0.0, 2.0, 0.0)])
    drive_to(world, 0, -3.0, 2.5)  # behind: turns in place first
    headings, positions = [], []
    for _ in range(300):
        loop.move(world)
        headings.append(world.robots.theta[0])
        positions.append((world.robots.x[0], world.robots.y[0]))
        assert abs(world.robots.v[0]) <= 0.3 + 1e-12
        assert abs(world.robots.w[0]) <= 1.0 + 1e-12
    turn = np.abs((np.diff(headings) + math.pi) % (2 * math.pi) - math.pi)
    assert turn.max() <= 0.1 + 1e-12  # at most turn_rate * dt per step
    step = np.hypot(*np.diff(np.asarray(positions), axis=0).T)
    assert step.max() <= 0.03 + 1e-12
    assert np.hypot(world.robots.x[0] + 3.0, world.robots.y[0] - 2.5) < 0.2


def test_crowded_swarm_never_overlaps_nor_leaves_the_arena():
    scenario = Scenario().replace(
        {"robots.count": 40, "arena.size": 8.0, "targets.count": 60, "duration": 200}
    )
    world = world_of(scenario)
    reach = 4.0 - 0.17

    def check(w, step):
        assert _pairwise_min(w) >= 0.34 - 1e-9, f"overlap at step {step}"
        assert np.all(np.abs(w.robots.x) <= reach + 1e-12) and np.all(
            np.abs(w.robots.y) <= reach + 1e-12
        )
        assert np.all(np.abs(w.robots.v) <= 0.3 + 1e-12) and np.all(
            np.abs(w.robots.w) <= 1.0 + 1e-12
        )

    step_through(world, 2000, check)
    assert world.counters[0].contact_tally[0] > 0  # the test did crowd them
