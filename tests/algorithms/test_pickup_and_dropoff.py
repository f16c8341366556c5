"""Picking up and dropping off (SPEC section 1, and the Swarmathon base code's routines):
the slow final approach and the grasp, MMDF's drop at the nest edge from the first sight of home
tags, DDSA's drive-in, pass-over and reverse, the cube landing inside the nest, the nest as an
obstacle to robots not carrying; and the conformance checks on every registered algorithm."""

from __future__ import annotations

import math

import numpy as np
import pytest

from forage import Scenario, simulate
from forage.algorithms import contract, ddsa, mmdf
from forage.algorithms.registry import algorithm_names
from forage.engine import behaviours, codes, dispatch, intents, loop, rules, sensors
from forage.engine.state import grown
from forage.running.conformance import check_algorithm
from forage.world.layouts import Layout
from forage.world.records import make_params
from support.worlds import placed_world


def _params(scenario=None):
    return make_params(scenario or Scenario(), 0, np.zeros(3, dtype=np.uint64))[0]


def carrying_world(pose, algorithm, **overrides):
    """One robot at ``pose`` carrying target 0 (first placed far away, then taken off the ground),
    on its way home as ``algorithm`` sends it."""
    world = placed_world([pose], targets=[(6.0, 6.0)], algorithm=algorithm, **overrides)
    world = world._replace(messages=grown(world.messages, 500), events=grown(world.events, 500))
    p, c = world.params[0], world.counters[0]
    rob = world.robots[0]
    rules.take_target(
        p, c, rob, 0, world.cargo, world.targets, world.target_grid, world.events, 0, 0
    )
    rob.action = codes.NO_ACTION
    rob.role = contract.ROLE_FORAGER if algorithm == "ddsa" else contract.ROLE_COLLECTOR
    rob.wp_next = rob.wp_end
    rob.mode = ddsa.RETURN if algorithm == "ddsa" else mmdf.GO_TO_HOME
    behaviours.head_home(p, rob)
    # decide(o, i): its standing order is bringing the cargo home
    if algorithm == "ddsa":
        order(world, ddsa.RETURN, intents.HOME, target=codes.DROP_PASS_OVER)
    else:
        order(world, mmdf.GO_TO_HOME, intents.HOME, target=int(world.algorithm_params[0].dropoff))
    return world


def order(world, mode, motion, x=0.0, y=0.0, target=0, robot=0):
    """Give robot ``robot`` of a ``decide(o, i)`` algorithm's World the standing order ``motion``
    (``engine.intents``) in ``mode``, as if its decision had given it and the engine begun it."""
    i = world.intents
    i.mode[robot], i.motion[robot], i.x[robot], i.y[robot] = mode, motion, x, y
    i.target[robot], i.fresh[robot] = target, False
    i.role[robot] = world.robots.role[robot]


def trace(world, steps, robot=0):
    """Step the World one step at a time; per step the robot's (x, y, theta, v, action, sees home
    tags, targets delivered so far). A ``decide(o, i)`` algorithm's first decision (step 0) is its
    start, which a World set up by hand has had: its steps begin at 1."""
    p = world.params[0]
    message_room = 16 if len(world.messages) else 0  # DDSA runs have no message log
    first = 1 if intents.takes_intent(dispatch.algorithm_of(world)) else 0
    rows = []
    with np.errstate(over="ignore"):
        for step in range(first, first + steps):
            _, status = loop.run_steps(world, step, step + 1, message_room, 16)
            assert status != codes.NEEDS_SPACE
            rob = world.robots[robot]
            sees = sensors.sees_home(p, rob)
            rows.append(
                (rob.x, rob.y, rob.theta, rob.v, rob.action, sees, world.counters[0].delivered)
            )
    return np.array(rows, dtype=float)


def gripper(row, offset=0.2):
    return row[0] + offset * math.cos(row[2]), row[1] + offset * math.sin(row[2])


# ----------------------------------------------------------------------------------------- MMDF
def test_mmdf_drops_just_inside_the_nest_edge_from_the_first_sight_of_home_tags():
    """Algorithm 1, line 8: carrying, the collector sees home tags and takes the shortest way to
    put its gripper just inside the nest edge (not the centre), stops there and drops; the cube is
    delivered when the gripper opens, 1 s later, and the robot backs away."""
    p = _params()
    world = carrying_world((3.0, 0.3, math.pi), "mmdf")
    rows = trace(world, 400)
    first_sight = int(np.argmax(rows[:, 5] > 0))
    dropping = np.flatnonzero(rows[:, 4] == codes.DROPPING)
    start = int(dropping[0])
    assert first_sight < start
    gx, gy = gripper(rows[start])
    edge = p.nest_half - p.dropoff_inset
    # Stopped with the gripper at the point just inside the edge nearest to where it saw the tags.
    assert edge - p.speed * p.dt <= gx <= edge and abs(gy - rows[first_sight, 1]) < 0.02
    assert np.all(rows[start : start + p.release_steps, 3] == 0.0)  # standing while it drops
    # From first sight it drove straight to that point: no detour by the centre.
    assert (
        start - first_sight <= math.ceil((rows[first_sight, 0] - 0.2 - edge) / (p.speed * p.dt)) + 3
    )
    released = start + int(p.release_steps)
    assert rows[released - 1, 6] == 0 and rows[released, 6] == 1  # delivered as the gripper opens
    assert world.targets.state[0] == codes.DELIVERED
    backing = rows[released + 1 : start + int(p.dropoff_steps), 3]
    assert np.allclose(backing, -p.reverse_speed)


def test_the_on_sight_what_if_counts_the_drop_where_the_tags_are_first_seen():
    world = carrying_world((3.0, 0.3, math.pi), "mmdf", **{"mmdf.dropoff": "on_sight"})
    rows = trace(world, 200)
    first_sight = int(np.argmax(rows[:, 5] > 0))
    assert rows[first_sight + 1, 4] == codes.DROPPING
    gx, _ = gripper(rows[first_sight + 1])
    assert gx > 0.508  # outside the nest, and still counted
    assert world.counters[0].delivered == 1


# ----------------------------------------------------------------------------------------- DDSA
def test_ddsa_drives_in_slowly_passes_over_releases_inside_and_backs_away():
    """The base code's DropOffController: on first sight of home tags the robot aligns on the
    centre and drives in at the drive-in speed; passed over, it drives on 1 s, opens the gripper
    (the cube lands inside the nest) and reverses for the rest of the 4 s routine."""
    p = _params()
    world = carrying_world((3.0, 0.2, math.pi), "ddsa")
    rows = trace(world, 500)
    first_sight = int(np.argmax(rows[:, 5] > 0))
    start = int(np.flatnonzero(rows[:, 4] == codes.DROPPING)[0])
    assert np.all(rows[5:first_sight, 3] == p.speed)  # cruising home until the tags show
    drive_in = rows[first_sight + 2 : start + int(p.release_steps), 3]
    assert np.all((drive_in > 0) & (drive_in <= p.dropoff_drive_speed + 1e-12))
    released = start + int(p.release_steps)
    gx, gy = gripper(rows[released])
    assert max(abs(gx), abs(gy)) < p.nest_half  # the cube lands inside the nest
    assert rows[released - 1, 6] == 0 and rows[released, 6] == 1
    assert np.allclose(rows[released + 1 : start + int(p.dropoff_steps), 3], -p.reverse_speed)
    # The drive-in from first sight takes several seconds: this is what DDSA pays per delivery.
    assert (start - first_sight) * p.dt > 4.0


def test_a_cube_released_outside_the_nest_stays_on_the_ground():
    """Delivered means landed inside the nest: released with the gripper outside (only possible by
    moving the robot there), the cube is back on the ground, and not counted."""
    world = carrying_world((3.0, 0.0, math.pi), "ddsa")
    p, c = world.params[0], world.counters[0]
    rob = world.robots[0]
    args = (p, c, rob, 0, world.cargo, world.targets, world.target_grid, world.events, 7, False)
    assert rules.release_cargo(*args) == 0
    assert world.targets.state[0] == codes.ON_GROUND and c.delivered == 0
    assert world.targets.x[0] == pytest.approx(3.0 - 0.2)  # under the gripper
    rules.take_target(
        p, c, rob, 0, world.cargo, world.targets, world.target_grid, world.events, 0, 8
    )
    rob.x = 0.1
    assert rules.release_cargo(*args) == 1
    assert world.targets.state[0] == codes.DELIVERED and c.delivered == 1


@pytest.mark.parametrize(
    ("x", "backs_away", "told"),
    [(0.1, True, codes.DELIVERED_CARGO), (3.0, True, codes.DROPPED_CARGO), (0.1, False, None)],
)
def test_the_engine_ends_a_drop_off(x, backs_away, told):
    """A drop-off's end is the engine's: the gripper opens, the decision is told whether the cargo
    was delivered, the released target stays named in the cargo row, and the robot backs away (at
    reverse speed, for what is left of the drop-off's duration) if its drop-off said so."""
    world = carrying_world((x, 0.0, math.pi), "ddsa")
    p, c = world.params[0], world.counters[0]
    rob = world.robots[0]
    rules.begin_drop_off(p, rob, False, backs_away)
    args = (p, c, rob, 0, world.cargo, world.targets, world.target_grid, world.events, 9)
    for _ in range(max(1, int(p.release_steps)) - 1):
        assert rules.tick_action(rob) == (True, codes.NO_ACTION)
    busy, ended = rules.tick_action(rob)
    assert not busy
    outcome = rules.outcome_of(*args, ended)
    assert outcome == (told or codes.DELIVERED_CARGO)
    assert rob.n_carried == 0 and rob.n_released == 1 and world.cargo[0, 0] == 0
    assert c.delivered == (0 if outcome == codes.DROPPED_CARGO else 1)
    if backs_away:
        assert rules.backing_away(rob) and rob.motion == codes.BACK
        left = int(p.dropoff_steps) - max(1, int(p.release_steps))
        for _ in range(left - 1):
            assert rules.tick_action(rob) == (True, codes.NO_ACTION)
        assert rules.outcome_of(*args, rules.tick_action(rob)[1]) == codes.BACKED_AWAY
    else:
        assert not rules.backing_away(rob) and rob.action == codes.NO_ACTION


# -------------------------------------------------------------------------------------- pick-up
@pytest.mark.parametrize("algorithm", ["ddsa", "mmdf"])
def test_the_final_approach_is_slow_and_the_grasp_stands_still(algorithm):
    """The pick-up controller: a target in view is approached at 0.144 m/s per metre of distance,
    between 0.072 and 0.144 m/s; the grasp then stands still for the pick-up duration."""
    p = _params()
    world = placed_world([(2.0, 2.0, 0.0)], targets=[(2.8, 2.0)], algorithm=algorithm)
    world = world._replace(messages=grown(world.messages, 500), events=grown(world.events, 500))
    rob = world.robots
    if algorithm == "ddsa":
        rob.mode[0] = ddsa.SEARCH
    else:
        rob.role[0], rob.mode[0] = contract.ROLE_COLLECTOR, mmdf.NEED_TARGET
    rob.wp_next[0] = rob.wp_end[0]
    rob.goal_x[0], rob.goal_y[0], rob.motion[0] = 6.0, 2.0, codes.DRIVE
    order(world, int(rob.mode[0]), intents.GOAL, 6.0, 2.0)
    rows = trace(world, 200)
    grasp = np.flatnonzero(rows[:, 4] == codes.PICKING)
    assert len(grasp) == p.pickup_steps  # from the step it begins, standing
    approach = rows[2 : grasp[0], :]
    distance = 2.8 - approach[:, 0]
    moving = approach[:, 3] > 0
    assert moving.sum() > 20
    expected = np.clip(p.approach_speed * (distance + 0.0), p.approach_min_speed, p.approach_speed)
    assert np.all(approach[moving, 3] <= p.approach_speed + 1e-12)
    assert np.all(approach[moving, 3] >= p.approach_min_speed - 1e-12)
    assert np.allclose(approach[moving, 3], expected[moving], atol=p.approach_speed * 0.05)
    assert np.all(rows[grasp, 3] == 0.0)


# -------------------------------------------------------------------------- the nest, an obstacle
@pytest.mark.parametrize(("nest_is_obstacle", "enters"), [(True, False), (False, True)])
def test_a_robot_not_carrying_drives_around_the_nest(nest_is_obstacle, enters):
    world = placed_world(
        [(2.5, 0.1, math.pi)], algorithm="ddsa", **{"avoidance.nest_is_obstacle": nest_is_obstacle}
    )
    rob = world.robots
    rob.mode[0] = ddsa.SEARCH
    rob.wp_next[0] = rob.wp_end[0]  # no spiral: just this goal
    rob.goal_x[0], rob.goal_y[0], rob.motion[0] = -2.5, 0.1, codes.DRIVE
    order(world, ddsa.SEARCH, intents.GOAL, -2.5, 0.1)
    rows = trace(world, 600)
    inside = (np.abs(rows[:, 0]) < 0.508) & (np.abs(rows[:, 1]) < 0.508)
    assert bool(inside.any()) is enters
    assert bool(world.robots.obstacle_events[0] > 0) is not enters
    assert rows[:, 0].min() < -2.2  # it got past the nest either way, to its goal


def test_a_robot_carrying_drives_into_the_nest():
    world = carrying_world((2.5, 0.1, math.pi), "ddsa")
    rows = trace(world, 300)
    assert ((np.abs(rows[:, 0]) < 0.508) & (np.abs(rows[:, 1]) < 0.508)).any()
    assert world.robots.obstacle_events[0] == 0


# -------------------------------------------------------------------------------------- in a run
@pytest.fixture(scope="module", params=["ddsa", "mmdf"])
def fine_run(request):
    """A run recorded at every step (10 Hz), with contacts that hold: a robot standing still for
    its grasp is then moved by nothing (pushing contacts may shove it: test_crowd_rules.py)."""
    return simulate(
        Scenario().replace(
            {
                "algorithm": request.param,
                "seed": 2,
                "duration": 1500,
                "recording.rate": 10.0,
                "robots.contacts": "hold",
            }
        )
    )


def _track(result, robot):
    mine = result.trajectory[result.trajectory.robot == robot].sort_values("time")
    return mine.time.to_numpy(), mine[["x", "y", "theta"]].to_numpy()


def test_pick_up_stands_still_for_its_duration(fine_run):
    steps = math.ceil(fine_run.scenario.handling.pickup_duration / fine_run.scenario.dt - 1e-9)
    picked = fine_run.events[fine_run.events.event == "picked_up"]
    assert len(picked) >= 5
    for _, event in picked.iterrows():
        times, xy = _track(fine_run, int(event.robot))
        k = int(np.argmin(np.abs(times - event.time)))
        if k + steps + 1 >= len(times):
            continue
        still = xy[k : k + steps + 1]  # from the step it begins through the standing steps
        assert np.allclose(still, still[0], rtol=0, atol=1e-9), (
            f"moved while picking up at {event.time}"
        )


def test_every_delivery_lands_inside_the_nest(fine_run):
    delivered = fine_run.events[fine_run.events.event == "delivered"]
    assert len(delivered) >= 5
    for _, event in delivered.iterrows():
        times, xy = _track(fine_run, int(event.robot))
        k = int(np.argmin(np.abs(times - event.time)))
        # The sample is taken at the start of the step the gripper opened in.
        gx, gy = gripper((*xy[k], 0.0, 0.0, 0.0, 0.0))
        assert max(abs(gx), abs(gy)) < 0.508 + 0.02


def test_every_target_is_delivered_at_most_once_and_the_count_only_grows(fine_run):
    delivered = fine_run.events[fine_run.events.event == "delivered"]
    assert delivered.target.is_unique
    times = fine_run.targets.delivered_time.dropna().sort_values()
    assert len(times) == len(delivered) == fine_run.metrics["delivered"]
    assert fine_run.percent_collected(900) <= fine_run.percent_collected(1500)


def test_capacity_limits_what_a_robot_carries():
    result = simulate(Scenario().replace({"handling.capacity": 3, "duration": 1200, "seed": 1}))
    assert result.trajectory.carried.max() == 3
    one = simulate(Scenario().replace({"duration": 1200, "seed": 1}))
    assert one.trajectory.carried.max() == 1


def test_ddsa_is_unaffected_by_the_mmdf_only_readings():
    """MMDF's swath spacing, its drop at the edge and every other [mmdf] parameter change nothing
    in a DDSA run (same seed, same layout)."""
    base = Scenario().replace({"seed": 4, "duration": 1800})
    points = np.random.default_rng(4).uniform(-6.5, 6.5, (150, 2))
    points = points[np.abs(points).max(axis=1) > 1.1]  # clear of the nest's margin
    layout = Layout(points, np.full(len(points), -1), "test")
    changed = base.replace(
        {
            "mmdf.search_spacing": 0.5,
            "mmdf.dropoff": "on_sight",
            "mmdf.sector_angle_deg": 90.0,
            "mmdf.wait_radius": 3.0,
        }
    )
    a = simulate(base.replace({"targets.count": len(layout)}), layout=layout)
    b = simulate(changed.replace({"targets.count": len(layout)}), layout=layout)
    assert a.targets.equals(b.targets)
    assert a.robots.equals(b.robots)
    assert a.metrics["delivered"] > 20


@pytest.mark.parametrize("name", algorithm_names())
def test_conformance(name):
    check_algorithm(name)


def test_conformance_at_ten_thousand_robots():
    """The world's rules hold at every step of a 10,000-robot crowd (2.8 robots per m^2 in a 60 m
    arena: started half a metre apart, DDSA's spirals pack them about the nest)."""
    crowd = Scenario().replace(
        {
            "robots.start_spacing": 0.5,
            "robots.count": 10_000,
            "targets.count": 20_000,
            "arena.size": 60.0,
            "duration": 60.0,
            "recording.rate": 0.5,
        }
    )
    check_algorithm("ddsa", crowd)
