"""The crowd rules (docs/behaviour.md, "Obstacles and crowds"): contacts that push, the base code's
rotation, obstacle handling during the drop-off, the centre ray after a pick-up, deployments that
fit the swarm, and the time budget."""

from __future__ import annotations

import math

import numpy as np
import pytest

from forage import Scenario, simulate
from forage.engine import codes, loop
from forage.errors import ConfigError
from forage.world.arena import start_poses
from support.worlds import drive_to, obstacle_step, placed_world, sonar_of, step_through, world_of


# ----------------------------------------------------------------------------------------- contacts
def test_a_robot_driving_into_a_standing_one_pushes_it_at_half_its_speed():
    world = placed_world([(0.0, 3.0, 0.0), (0.5, 3.0, math.pi)])
    drive_to(world, 1, -3.0, 3.0)  # robot 0 stands still in its way
    rob = world.robots
    for _ in range(40):
        loop.move(world)
    touching_at = rob.x[1]
    for _ in range(50):
        loop.move(world)
    assert rob.x[0] < -0.1  # pushed west, out of the way
    assert abs((rob.x[1] - rob.x[0]) - 0.34) < 1e-6  # touching, never overlapping
    # Equal masses: the pair moves at half the pusher's speed.
    assert abs((touching_at - rob.x[1]) / (50 * 0.1) - 0.3 / 2) < 0.01
    assert abs(rob.y[0] - 3.0) < 1e-9  # head-on: no sideways shove


def test_with_contacts_hold_a_standing_robot_is_not_pushed():
    world = placed_world([(0.0, 3.0, 0.0), (1.0, 3.0, math.pi)], **{"robots.contacts": "hold"})
    drive_to(world, 1, -2.0, 3.0)
    for _ in range(80):
        loop.move(world)
    assert (world.robots.x[0], world.robots.y[0]) == (0.0, 3.0)
    assert abs(world.robots.x[1] - 0.34) < 1e-6


# ------------------------------------------------------------------------------ obstacle responses
def _facing_an_obstacle(**overrides):
    """Robot 0 at (0, 3) facing east, driving to (4, 3); robot 1 stands 0.55 m ahead of it."""
    world = placed_world([(0.0, 3.0, 0.0), (0.55, 3.0, 0.0)], **overrides)
    rob = world.robots
    drive_to(world, 0, 4.0, 3.0)
    rob.v[0] = world.params[0].speed
    return world


def _decide_and_move(world, response, steps):
    """Obstacle handling and motion of robot 0 for ``steps`` steps; (avoiding?, w) each step."""
    rob = world.robots
    seen = []
    for _ in range(steps):
        busy = obstacle_step(world, 0, response)
        loop.move(world)
        seen.append((busy, float(rob.w[0]), float(rob.v[0])))
    return seen


def test_the_rotate_response_turns_clockwise_in_place_until_clear_then_drives_ahead():
    world = _facing_an_obstacle(**{"robots.turn_rate": 1.0})
    rob = world.robots
    trace = _decide_and_move(world, codes.AVOID_ROTATE, 8)
    assert all(busy for busy, _, _ in trace)
    assert all(v == 0.0 and w == pytest.approx(-1.0) for _, w, v in trace[:5])  # turning right
    assert rob.obstacle_events[0] == 1  # one episode
    # Keep going until the rays are clear for rotate_clear_time: then a waypoint 0.5 m ahead.
    for _ in range(200):
        obstacle_step(world, 0, codes.AVOID_ROTATE)
        if not rob.rotating[0]:
            break
        loop.move(world)
    assert not rob.rotating[0] and rob.avoiding[0]
    mask, _ = sonar_of(world)
    assert mask == 0
    ahead = math.hypot(rob.goal_x[0] - rob.est_x[0], rob.goal_y[0] - rob.est_y[0])
    assert ahead == pytest.approx(0.5)
    # Reaching it ends the episode: the saved goal is resumed.
    for _ in range(100):
        if not obstacle_step(world, 0, codes.AVOID_ROTATE):
            break
        loop.move(world)
    assert not rob.avoiding[0] and (rob.goal_x[0], rob.goal_y[0]) == (4.0, 3.0)
    assert rob.obstacle_events[0] == 1


def test_the_rotate_response_with_no_forward_waypoint_resumes_once_clear():
    world = _facing_an_obstacle(
        **{"avoidance.rotate_forward": 0.0, "avoidance.rotate_clear_time": 0.0}
    )
    rob = world.robots
    for _ in range(200):
        if not obstacle_step(world, 0, codes.AVOID_ROTATE):
            break
        loop.move(world)
    assert not rob.avoiding[0] and (rob.goal_x[0], rob.goal_y[0]) == (4.0, 3.0)
    assert abs(rob.theta[0]) > 0.3  # it turned away first


def test_the_side_step_goes_to_the_right_and_is_the_default_response():
    world = _facing_an_obstacle()
    rob = world.robots
    assert obstacle_step(world) is True
    assert rob.goal_y[0] < 3.0 and rob.motion[0] == codes.DRIVE  # a side step, not a spin
    for algorithm in ("ddsa", "mmdf", "cpfa"):
        assert (
            Scenario().replace({"algorithm": algorithm}).to_dict()[algorithm]["obstacle_response"]
            == "sidestep"
        )


@pytest.mark.parametrize("during_dropoff", [True, False])
def test_obstacle_handling_during_the_drop_off_is_a_parameter(during_dropoff):
    world = _facing_an_obstacle(**{"avoidance.during_dropoff": during_dropoff})
    rob = world.robots
    rob.n_carried[0] = 1
    rob.home_phase[0] = codes.HOME_DRIVE_IN  # home tags seen: the drop-off has begun
    fires = obstacle_step(world)
    assert fires is during_dropoff
    # Before the tags are in view (driving home) the obstacle counts either way.
    rob.home_phase[0] = codes.HOME_DRIVE
    assert obstacle_step(world) is True


def test_after_a_pick_up_the_centre_ray_is_ignored_until_it_reads_clear():
    world = _facing_an_obstacle()
    rob = world.robots
    rob.ignore_centre[0] = True  # as take_target leaves it
    assert obstacle_step(world) is False
    assert rob.ignore_centre[0]  # still blocked: still ignored
    rob.x[1] = rob.start_x[1] = 3.0  # the robot ahead moves off
    loop.prepare_hash(world)
    assert obstacle_step(world) is False
    assert not rob.ignore_centre[0]  # it read clear: in use again
    rob.x[1] = rob.start_x[1] = 0.55
    loop.prepare_hash(world)
    assert obstacle_step(world) is True


def test_a_pick_up_sets_the_centre_ray_aside_only_when_the_rule_is_on():
    for rule in (True, False):
        s = Scenario().replace(
            {"avoidance.ignore_centre_after_pickup": rule, "seed": 2, "duration": 300}
        )
        world = world_of(s)
        flags: list[bool] = []

        def watch(w, step, flags=flags):
            flags.append(bool(w.robots.ignore_centre.any()))

        step_through(world, 3000, watch)
        assert world.robots.pickups.sum() > 0
        assert any(flags) is rule


# ----------------------------------------------------------------------------------- deployments
def test_the_papers_robots_start_on_the_first_ring():
    poses = start_poses(Scenario())
    assert np.allclose(np.hypot(poses[:, 0], poses[:, 1]), 1.308)
    assert np.allclose(np.degrees(np.arctan2(poses[:, 1], poses[:, 0])) % 360, [0, 90, 180])


@pytest.mark.parametrize("count", [9, 100, 1000])
def test_a_large_swarm_starts_spread_with_room_to_move(count):
    s = Scenario().replace({"robots.count": count, "arena.size": 80.0})
    poses = start_poses(s)
    xy = poses[:, :2]
    d = np.hypot(*(xy[:, None] - xy[None]).transpose(2, 0, 1))
    d[np.diag_indices(count)] = np.inf
    assert d.min() >= 1.0 - 1e-9  # robots.start_spacing apart, centre to centre
    # With room to move: no robot starts within another's sonar trigger distance.
    assert d.min() - s.robots.radius > s.sonar.trigger_distance
    radius = np.hypot(xy[:, 0], xy[:, 1])
    assert radius.min() >= 1.308 - 1e-9
    # The layout grows with the count: about the disc a square lattice of the spacing needs.
    assert radius.max() <= 1.308 + 1.2 * math.sqrt(count / math.pi) + 1.0


def test_a_swarm_too_large_for_its_arena_at_the_spacing_is_refused():
    with pytest.raises(ConfigError, match="do not fit"):
        start_poses(Scenario().replace({"robots.count": 400, "arena.size": 15.0}))
    poses = start_poses(
        Scenario().replace({"robots.count": 400, "arena.size": 15.0, "robots.start_spacing": 0.5})
    )
    assert len(poses) == 400


# ----------------------------------------------------------------------------------- time budget
def test_the_time_budget_covers_every_living_step_once():
    s = Scenario().replace({"robots.count": 8, "duration": 400, "seed": 4})
    result = simulate(s)
    rb = result.robots
    budget = rb[[f"budget_{name}_s" for name in codes.BUDGET_NAMES]].sum(axis=1)
    lived = result.metrics["steps"] * s.dt - rb["dead_s"]
    assert np.allclose(budget, lived)
    totals = result.metrics["time_budget_s"]
    assert set(totals) == set(codes.BUDGET_NAMES)
    # Each grasp stands still for its whole duration (give or take the step it ends in).
    grasp_steps = math.ceil(s.handling.pickup_duration / s.dt)
    pickups = rb["pickups"].sum()
    assert pickups > 10
    assert (grasp_steps - 1) * pickups * s.dt - 1e-6 <= totals["picking_up"]
    assert totals["picking_up"] <= grasp_steps * pickups * s.dt + 1e-6
    assert totals["travelling"] > 0 and totals["dropping_off"] > 0


def test_held_travelling_and_waiting_are_told_apart():
    world = placed_world([(7.3, 0.0, 0.0), (0.0, 3.0, 0.0), (0.0, -3.0, 0.0)])
    rob = world.robots
    drive_to(world, 0, 9.0, 0.0)  # into the east wall: held there
    drive_to(world, 1, 4.0, 3.0)  # free to drive
    for _ in range(30):
        loop.move(world)
    held, travelling, waiting = (
        codes.BUDGET_HELD,
        codes.BUDGET_TRAVELLING,
        codes.BUDGET_WAITING,
    )
    assert rob.budget_steps[0, held] > 20 and rob.budget[0] == held
    assert rob.budget_steps[1, travelling] == 30
    assert rob.budget_steps[2, waiting] == 30  # robot 2 was told to stand still


def test_carrying_is_dropping_off_only_over_the_nest_and_avoiding_is_avoiding_whatever_is_carried():
    """The drive-in drop-off is dropping off once the gripper is over the nest; the way there,
    home tags seen or not, is travelling; an obstacle episode is avoiding, over the nest too."""
    world = placed_world(
        [(3.0, 0.0, math.pi), (0.55, 0.0, math.pi), (0.0, 3.0, -math.pi / 2), (0.0, -0.6, 0.0)]
    )
    rob = world.robots
    for r, (x, y) in enumerate([(0.0, 0.0), (-2.0, 0.0), (0.0, 0.0), (2.0, -0.6)]):
        drive_to(world, r, x, y)
    rob.n_carried = 1
    rob.home_phase = codes.HOME_DRIVE_IN  # every robot has seen home tags
    rob.home_nest = 0
    rob.avoiding[2] = rob.avoiding[3] = True
    loop.move(world)
    assert list(rob.budget) == [
        codes.BUDGET_TRAVELLING,  # on its way, its gripper 2.8 m from the nest
        codes.BUDGET_DROPPING_OFF,  # its gripper over the nest
        codes.BUDGET_AVOIDING,  # carrying, home tags seen, side-stepping
        codes.BUDGET_AVOIDING,  # side-stepping over the nest
    ]


def test_the_budget_reaches_the_campaign_tables_and_the_trajectory():
    from forage.campaign.tables import RUN_METRICS, metrics_row

    result = simulate(duration=200, seed=3)
    row = metrics_row(result)
    for name in codes.BUDGET_NAMES:
        assert f"budget_{name}_s" in RUN_METRICS
        assert row[f"budget_{name}_s"] == result.metrics["time_budget_s"][name]
    kinds = set(result.trajectory["budget"].unique())
    assert kinds <= set(range(codes.N_BUDGET)) and codes.BUDGET_TRAVELLING in kinds


def test_the_contact_fallback_is_counted_in_the_robot_table_the_metrics_and_the_campaign():
    """A crowd pushing at the nest (30 robots in a 10 m arena): tangles settle, none is frozen."""
    from forage.campaign.tables import RUN_METRICS, metrics_row

    result = simulate(
        Scenario().replace(
            {
                "robots.count": 30,
                "arena.size": 10.0,
                "targets.count": 300,
                "duration": 300,
                "seed": 2,
            }
        )
    )
    robots = result.robots["contact_fallbacks"]
    assert result.metrics["contact_fallbacks"] == robots.sum() == 0
    assert result.metrics["contacts"]["robot_robot"] > 100  # it was a crowd
    assert "contact_fallbacks" in RUN_METRICS
    assert metrics_row(result)["contact_fallbacks"] == 0
