"""CPFA (Hecker & Moses 2015, after BCLab-UNM/CPFA-ARGoS): each rule in a small hand-made scenario
that would come out differently without it."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats

from forage import Scenario, simulate
from forage.algorithms import cpfa
from forage.engine import bus, codes, execution, intents, loop
from forage.engine.state import View, grown
from support.worlds import placed_world


def cpfa_world(poses, targets=(), **overrides):
    world = placed_world(poses, targets=list(targets) or None, algorithm="cpfa", **overrides)
    return world._replace(messages=grown(world.messages, 2000), events=grown(world.events, 2000))


def advance(world, first, last):
    with np.errstate(over="ignore"):
        step, status = loop.run_steps(world, first, last, 64, 64)
    assert status != codes.NEEDS_SPACE
    return step


def lay_pheromone(world, robot, x, y, step):
    """Robot ``robot`` publishes a pheromone at (x, y) and indexes it, as _next_trip does."""
    p, c = world.params[0], world.counters[0]
    reports = (world.report_heads, world.report_rings)
    m = bus.publish(
        p,
        c,
        world.messages,
        world.targets,
        world.robots,
        reports,
        cpfa.PHEROMONE,
        robot,
        -1,
        x,
        y,
        step,
    )
    tally = world.shared.tally[0]
    world.shared.pheromones[tally.pheromones] = m
    world.shared.laid[tally.pheromones] = step
    tally.pheromones += 1
    return m


def next_trip(world, r, step):
    """Robot ``r`` at the nest at ``step`` takes its next trip (_next_trip), as one decision of the
    loop does: the engine's observation, the decision, the engine carrying out its intent."""
    p, c, ap = world.params[0], world.counters[0], world.algorithm_params[0]
    view = View._make(
        (world.report_heads, world.report_rings) if name == "reports" else getattr(world, name)
        for name in View._fields
    )
    me, i = world.observation[0], world.intents[r]
    execution.observe(p, c, view, me, i, r, step, 0, codes.NOTHING_ENDED, True)
    bus_view = intents.Bus(
        p, c, world.messages, world.targets, world.robots, world.cargo, view.reports, world.events
    )
    o = intents.Observation(me, ap, world.memory[r], world.shared, bus_view)
    cpfa._next_trip(o, i, world.memory[r])
    execution.carry_out(p, c, view, me, i, r, step, ap.obstacle_response)


def test_the_defaults_are_the_evolved_parameters():
    s = Scenario().section("cpfa")
    assert s.p_switch == pytest.approx(0.5044407248497009)
    assert s.p_return == 0.0
    assert s.uninformed_variation_deg == pytest.approx(13.2744146)
    assert (s.fidelity_rate, s.pheromone_rate) == pytest.approx(
        (4.26935863494873, 3.74975037574768)
    )
    assert s.pheromone_decay == pytest.approx(0.03360721096396446)


@pytest.mark.parametrize("rate", [0.5, 3.75, 4.27])
def test_the_poisson_cdf_is_the_poisson_cdf(rate):
    for k in range(12):
        assert cpfa.poisson_cdf(k, rate) == pytest.approx(stats.poisson.cdf(k, rate), rel=1e-12)


@pytest.mark.parametrize(("fidelity_rate", "returns"), [(1e-6, True), (1e3, False)])
def test_site_fidelity_returns_to_the_pick_up_site(fidelity_rate, returns):
    """A robot that found a target, with site fidelity certain (a tiny Poisson rate: the CDF is 1)
    departs from the nest straight back to where it found it and searches there; with it
    impossible it departs elsewhere."""
    world = cpfa_world(
        [(1.5, 0.0, 0.0)],
        **{"cpfa.fidelity_rate": fidelity_rate, "cpfa.pheromone_rate": 1e3},
    )
    mem = world.memory[0]
    mem.has_site, mem.site_x, mem.site_y, mem.density = True, 4.0, -3.0, 5
    next_trip(world, 0, 100)
    rob = world.robots[0]
    assert rob.mode == cpfa.DEPART and bool(mem.informed) is returns
    at_site = math.hypot(rob.goal_x - 4.0, rob.goal_y + 3.0) < 1e-9
    assert at_site is returns
    if returns:  # it drives there, and starts an informed search where it found the target
        for step in range(100, 400):
            advance(world, step, step + 1)
            if rob.mode == cpfa.SEARCH:
                break
        assert rob.mode == cpfa.SEARCH and mem.informed
        assert math.hypot(rob.x - 4.0, rob.y + 3.0) < 0.2


def test_a_laid_pheromone_recruits_another_robot_once_it_has_heard_of_it():
    world = cpfa_world([(1.5, 0.0, 0.0), (0.0, 1.5, 0.0)], **{"comms.latency": 2.0})
    lay_pheromone(world, 0, -5.0, 4.0, step=100)
    next_trip(world, 1, 110)  # one second later: not heard of yet
    rob = world.robots[1]
    assert not world.memory[1].informed
    next_trip(world, 1, 121)  # after the latency it has
    assert world.memory[1].informed and (rob.goal_x, rob.goal_y) == (-5.0, 4.0)


def test_a_laid_pheromone_is_indexed_where_the_log_holds_it():
    """The decision lays a pheromone as an intent (publish_message): the index it keeps is the row
    the engine then writes, and the layer may follow its own pheromone at once (strength 1)."""
    world = cpfa_world(  # a far target: room for two pheromones
        [(1.5, 0.0, 0.0)],
        targets=[(6.0, 6.0)],
        **{"cpfa.pheromone_rate": 1e-6, "cpfa.fidelity_rate": 1e3},
    )  # laying certain (the CDF is 1), site fidelity impossible (0)
    mem = world.memory[0]
    mem.has_site, mem.site_x, mem.site_y, mem.density = True, 4.0, -3.0, 5
    lay_pheromone(world, 0, -5.0, 4.0, step=0)
    next_trip(world, 0, 100)
    tally, c = world.shared.tally[0], world.counters[0]
    assert tally.pheromones == 2 and world.shared.laid[1] == 100
    m = world.shared.pheromones[1]
    msg = world.messages[m]
    assert m == c.messages - 1 and msg.topic == cpfa.PHEROMONE and msg.sender == 0
    assert (msg.x, msg.y, msg.step) == (4.0, -3.0, 100)
    rob = world.robots[0]
    assert mem.informed and (rob.goal_x, rob.goal_y) in ((4.0, -3.0), (-5.0, 4.0))


def test_a_pheromone_is_chosen_in_proportion_to_its_strength():
    far = [(6.0, 6.0), (-6.0, 6.0)]  # room for two pheromones (at most one per target is laid)
    world = cpfa_world([(0.0, 1.5, 0.0)], targets=far, **{"cpfa.pheromone_decay": 0.01})
    lay_pheromone(world, 0, -5.0, 4.0, step=0)  # laid 100 s before the choice: strength e^-1
    lay_pheromone(world, 0, 5.0, -4.0, step=1000)  # laid at the choice: strength 1
    chosen = []
    for _ in range(2000):
        next_trip(world, 0, 1000)
        chosen.append(world.robots.goal_x[0] > 0)
    share = np.mean(chosen)
    assert share == pytest.approx(1 / (1 + math.exp(-1)), abs=0.03)


def test_pheromones_decay_and_are_forgotten():
    """Strength exp(-decay t): below 0.001 (ln 1000 / decay seconds on) nobody follows it."""
    decay = 0.05
    world = cpfa_world([(0.0, 1.5, 0.0)], **{"cpfa.pheromone_decay": decay})
    lay_pheromone(world, 0, -5.0, 4.0, step=0)
    lifetime_steps = math.ceil(math.log(1000) / decay / 0.1)
    next_trip(world, 0, lifetime_steps - 1)
    assert world.memory[0].informed  # still active
    next_trip(world, 0, lifetime_steps)
    assert not world.memory[0].informed  # forgotten
    assert world.shared.tally[0].first_active == 1


def test_the_survey_turns_once_and_counts_the_targets_that_came_into_view():
    """After a pick-up the robot turns in place through a full circle, counting every target its
    camera saw: a ring of 12 at 0.6 m gives k = 13 (the one it carries included)."""
    angles = np.linspace(0, 2 * np.pi, 13)[:-1] + 0.1
    ring = [(0.6 * math.cos(a), 3.0 + 0.6 * math.sin(a)) for a in angles]
    # The first target lies where the gripper can take it at once (0.25 m from the gripper point).
    world = cpfa_world([(0.0, 3.0, 0.0)], targets=[(0.45, 3.0), *ring])
    rob, mem = world.robots[0], world.memory[0]
    rob.mode = world.intents[0].mode = cpfa.SEARCH  # searching from step 1 on (0 is the start)
    rob.motion = codes.DRIVE
    rob.goal_x, rob.goal_y = 1.0, 3.0
    turned = 0.0
    last = float(rob.theta)
    for step in range(1, 400):
        advance(world, step, step + 1)
        if rob.mode == cpfa.SURVEY:
            turned += abs(math.remainder(float(rob.theta) - last, 2 * math.pi))
            assert math.hypot(rob.x, rob.y - 3.0) < 0.02  # in place
        last = float(rob.theta)
        if rob.mode == cpfa.RETURN:
            break
    assert rob.mode == cpfa.RETURN and mem.density == 13
    assert turned == pytest.approx(2 * math.pi, abs=0.1)


def test_robots_depart_for_the_nest_then_at_random_and_switch_to_searching():
    result = simulate(
        Scenario().replace({"algorithm": "cpfa", "duration": 120.0, "recording.rate": 10.0})
    )
    traj = result.trajectory
    for robot in (1, 2, 3):
        mine = traj[traj.robot == robot].sort_values("time")
        searching = mine[mine["mode"] == cpfa.SEARCH]
        assert len(searching), "never searched"
        # With p_switch 0.5 per 8 cm step, the first departure ends a few steps out.
        first = mine[mine.time < searching.time.iloc[0]]
        assert len(first) > 0


def test_cpfa_collects_and_lays_pheromones_on_clusters_more_than_on_singles():
    clustered = simulate(
        Scenario().replace({"algorithm": "cpfa", "targets.distribution": "clustered", "seed": 3})
    )
    uniform = simulate(Scenario().replace({"algorithm": "cpfa", "seed": 3}))
    assert clustered.metrics["delivered"] > 40 and uniform.metrics["delivered"] > 40
    per_delivery = {
        name: r.metrics["messages"]["pheromone"] / r.metrics["delivered"]
        for name, r in (("clustered", clustered), ("uniform", uniform))
    }
    assert per_delivery["clustered"] > 2 * per_delivery["uniform"]
