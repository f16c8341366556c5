"""Sensors in, intent out (engine/intents.py): what a decide(o, i) hears and publishes through its
observation and intent, and how its intent ends a run."""

from __future__ import annotations

import pytest

from forage import Scenario
from forage.algorithms import registry
from forage.engine import loop
from forage.engine.bus import is_lost
from forage.running.assembly import assemble


@pytest.fixture
def listen():
    registry.register("twin-listen", "support.twins.listen")
    yield
    registry.unregister("twin-listen")


def _listened(latency_s: float, loss: float = 0.0):
    scenario = Scenario().replace(
        {
            "algorithm": "twin-listen",
            "robots.count": 2,
            "targets.count": 4,
            "duration": 10.0,
            "comms.latency": latency_s,
            "comms.loss": loss,
        }
    )
    return loop.run(assemble(scenario).world)


@pytest.mark.parametrize("latency_s", [0.0, 1.0, 2.5])
def test_a_robot_hears_the_others_messages_once_when_their_latency_has_passed(listen, latency_s):
    """Each robot publishes four messages at step 0 (a fifth is refused: an intent takes four);
    the other robot hears all four, once, at the step the latency (at least one step) has passed,
    and no robot hears itself."""
    outcome = _listened(latency_s)
    memory = outcome.world.memory
    dt = float(outcome.world.params[0].dt)
    arrives = max(1, round(latency_s / dt))
    assert list(memory.first_heard) == [arrives, arrives]
    assert list(memory.sender) == [1, 0]
    assert list(memory.heard) == [4, 4]
    assert list(memory.refused) == [True, True]
    assert int(outcome.world.counters[0].messages) == 8


def test_a_message_the_bus_loses_for_a_robot_is_not_heard_by_it(listen):
    """Loss is the bus's rule (engine.bus.is_lost, per message and receiver): a robot hears
    exactly the messages of the other robot that the rule does not lose for it."""
    world = _listened(0.0, loss=0.5).world
    p, messages = world.params[0], world.messages
    sent = range(int(world.counters[0].messages))
    kept = [
        sum(1 for m in sent if messages[m].sender != r and not is_lost(p, messages, m, r))
        for r in range(2)
    ]
    assert list(world.memory.heard) == kept
    assert sum(kept) < 8  # some were lost: the rule was applied


def test_a_run_ends_the_step_after_every_robot_said_it_finished(listen):
    outcome = _listened(0.0)
    assert outcome.steps == 31  # finish(i) at step 30; the duration is 100 steps


@pytest.fixture
def orders():
    registry.register("twin-orders", "support.twins.orders")
    yield
    registry.unregister("twin-orders")


def test_the_orders_and_queries_of_known_targets_sweeps_and_takeovers(orders):
    """publish_about names the target and note_event logs its event; count_takeover counts;
    robot 1's table holds the report (target_entry, target_known); approach_known drives to a
    target not in view and picks it up; a sweep empties the stack, and search_near's goals lie in
    its disc."""
    from forage.engine.codes import DETECTED, EV_CLAIMED, T_DETECTED
    from support.twins import orders as twin

    scenario = Scenario().replace(
        {"algorithm": "twin-orders", "robots.count": 2, "targets.count": 4, "duration": 120.0}
    )
    world = assemble(scenario).world
    ap, t0 = world.algorithm_params[0], world.targets[0]
    ap.target_x, ap.target_y = t0.x, t0.y  # robot 0 starts with no error: belief is truth
    world = loop.run(world).world
    message, memory = world.messages[0], world.memory
    assert (message.topic, message.target, message.sender) == (DETECTED, 3, 0)
    assert any(
        e.kind == EV_CLAIMED and e.target == 3 and e.robot == 0
        for e in world.events[: int(world.counters[0].events)]
    )
    assert int(world.counters[0].takeovers) == 1
    heard = memory[1]
    assert (heard.state, heard.report, heard.holder, heard.x) == (T_DETECTED, 0, -1, twin.REPORT_X)
    assert heard.known and not heard.dead and heard.nest == 0
    p = world.params[0]
    assert heard.heard_at == max(1, int(p.latency_steps))  # once, in the step's window
    assert memory[0].plan == 2
    assert memory[0].approached > 0
    assert world.targets[0].picked_step >= 0 and world.targets[0].picked_by == 0
    assert heard.swept_at > 0
    robot = world.robots[1]
    assert (robot.goal_x**2 + robot.goal_y**2) ** 0.5 <= 1.0 + 1e-9
