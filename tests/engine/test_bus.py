"""The message bus (SPEC section 1): latency, loss, per-topic counts, and target tables as folds."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats

from forage import Scenario
from forage.algorithms.mmdf.state import SEARCHED
from forage.engine import bus, codes
from forage.engine.claims import sector_view
from forage.engine.state import empty_messages
from support.worlds import publish, world_of


def _bus_world(**overrides):
    scenario = Scenario().replace(
        {"algorithm": "mmdf", "robots.count": 4, "targets.count": 8, **overrides}
    )
    world = world_of(scenario)
    return world, world.params[0], world.counters[0]


def _publish(world, topic, sender, target, step, x=1.0, y=2.0):
    return publish(world, topic, sender, target, step, x, y)


@pytest.mark.parametrize(("latency", "steps"), [(0.0, 1), (0.1, 1), (0.25, 3), (1.0, 10)])
def test_messages_arrive_after_their_latency(latency, steps):
    world, p, _ = _bus_world(**{"comms.latency": latency})
    assert p.latency_steps == steps
    m = _publish(world, codes.DETECTED, 0, 3, step=20)
    assert bus.visible(p, world.messages, m, 0, 20)  # the sender knows at once
    for r in (1, 2, 3):
        assert not bus.visible(p, world.messages, m, r, 20 + steps - 1)
        assert bus.visible(p, world.messages, m, r, 20 + steps)


def test_messages_are_lost_at_their_rate_independently_of_evaluation_order():
    _, p, _ = _bus_world(**{"comms.loss": 0.3, "robots.count": 3})
    log = empty_messages(4000)
    pairs = [(m, r) for m in range(4000) for r in range(3)]
    lost = np.array([bus.is_lost(p, log, m, r) for m, r in pairs])
    rate = lost.mean()
    interval = stats.binomtest(int(lost.sum()), len(lost), 0.3).proportion_ci(0.999)
    assert interval.low <= 0.3 <= interval.high, rate
    again = np.array([bus.is_lost(p, log, m, r) for m, r in reversed(pairs)])[::-1]
    assert np.array_equal(lost, again)
    # Receivers are independent: being lost for robot 0 says nothing about robot 1.
    per_robot = lost.reshape(-1, 3)
    both = (per_robot[:, 0] & per_robot[:, 1]).mean()
    assert abs(both - 0.09) < 0.03


def test_a_lost_message_never_arrives_and_no_loss_means_none_lost():
    world, p, _ = _bus_world(**{"comms.loss": 0.5})
    m = _publish(world, codes.DETECTED, 0, 1, step=0)
    fates = [bus.visible(p, world.messages, m, r, 50) for r in (1, 2, 3)]
    assert fates == [not bus.is_lost(p, world.messages, m, r) for r in (1, 2, 3)]
    world, p, _ = _bus_world()
    log = empty_messages(500)
    assert not any(bus.is_lost(p, log, m, r) for m in range(500) for r in range(4))


def test_a_message_row_is_written_whole_so_free_rows_may_hold_anything():
    """The log's free rows are left as allocated (zeros, unmapped until used: engine/state.py's
    empty_messages): publish writes every field, -1 for the links its topic does not use."""
    world, _, _ = _bus_world()
    world.messages.prev_same_sender = 7  # rows as a reused or garbage-filled log would have them
    world.messages.report_next = 7
    world.messages.next_same_target = 7
    for topic in (codes.MARK_LOST, codes.PICKED_UP, codes.DETECTED, SEARCHED):
        m = _publish(world, topic, 1, 2, step=5)
        row = world.messages[m]
        assert row.next_same_target == -1
        assert row.prev_same_sender == (-1 if topic != codes.PICKED_UP else row.prev_same_sender)
        assert row.report_next == (-1 if topic != codes.DETECTED else row.report_next)
        assert row.prev_same_sender != 7 and row.report_next != 7
    assert not empty_messages(1000).view(np.uint8).any()  # allocated zeroed, never filled


def test_messages_are_counted_per_topic_and_private_notes_are_not():
    world, _, c = _bus_world()
    for topic in (codes.DETECTED, codes.DETECTED, codes.CLAIMED, codes.PICKED_UP, codes.MARK_LOST):
        _publish(world, topic, 1, 2, step=5)
    assert list(c.published) == [2, 1, 0, 1, 0] + [0] * (codes.MAX_TOPICS - 5)
    assert c.messages == 5


def test_a_target_table_is_the_fold_of_what_reached_the_robot():
    world, p, _ = _bus_world()
    view = lambda t, r, step: bus.target_view(p, world.messages, world.targets, t, r, step)  # noqa: E731
    assert view(5, 2, 100)[0] == codes.T_UNKNOWN
    _publish(world, codes.DETECTED, 0, 5, step=10, x=3.0, y=-1.0)
    assert view(5, 0, 10)[:3] == (codes.T_DETECTED, 3.0, -1.0)
    assert view(5, 2, 10)[0] == codes.T_UNKNOWN  # not arrived yet
    assert view(5, 2, 11)[:3] == (codes.T_DETECTED, 3.0, -1.0)
    _publish(
        world, codes.DETECTED, 1, 5, step=12, x=3.5, y=-1.5
    )  # a second report: first one stands
    assert view(5, 2, 20)[1:3] == (3.0, -1.0)
    _publish(world, codes.CLAIMED, 2, 5, step=20, x=3.0, y=-1.0)
    _publish(
        world, codes.CLAIMED, 1, 5, step=20, x=3.0, y=-1.0
    )  # same step, lower id: this one stands
    assert view(5, 3, 21)[0] == codes.T_CLAIMED and view(5, 3, 21)[4] == 1
    _publish(world, codes.UNCLAIMED, 2, 5, step=21)  # the loser withdraws: still claimed by 1
    assert view(5, 3, 22)[0] == codes.T_CLAIMED and view(5, 3, 22)[4] == 1
    _publish(world, codes.UNCLAIMED, 1, 5, step=23)
    assert view(5, 3, 24)[0] == codes.T_DETECTED
    _publish(world, codes.MARK_LOST, 3, 5, step=25)  # robot 3's private note
    assert view(5, 3, 25)[0] == codes.T_LOST
    assert view(5, 0, 30)[0] == codes.T_DETECTED
    _publish(world, codes.PICKED_UP, 0, 5, step=30)
    _publish(world, codes.DROPPED_OFF, 0, 5, step=40)
    assert view(5, 3, 35)[0] == codes.T_CARRIED and view(5, 3, 41)[0] == codes.T_DELIVERED


def test_sectors_lock_from_claim_until_drop_off_arrives():
    world, p, _ = _bus_world(**{"comms.latency": 0.3})
    sector = lambda j, r, step: sector_view(p, world.messages, world.robots, j, r, step)  # noqa: E731
    assert sector(1, 0, 100) == (False, 0.0)
    _publish(world, codes.CLAIMED, 1, 4, step=10, x=0.0, y=2.0)
    assert not sector(1, 0, 12)[0]
    locked, bearing = sector(1, 0, 13)
    assert locked and abs(bearing - np.pi / 2) < 1e-12
    _publish(world, codes.PICKED_UP, 1, 4, step=30, x=0.0, y=2.0)
    _publish(world, codes.DROPPED_OFF, 1, 4, step=60)
    assert sector(1, 0, 62)[0] and not sector(1, 0, 63)[0]


def test_known_agrees_with_the_fold_whatever_reached_the_robot():
    """``bus.known`` (stops at the first message that settles it) says the same as the table's fold
    for every target, robot and step, over random histories with latency and loss."""
    world, p, _ = _bus_world(**{"comms.latency": 0.3, "comms.loss": 0.3, "targets.count": 40})
    rng = np.random.default_rng(7)
    topics = [codes.DETECTED, codes.CLAIMED, codes.UNCLAIMED, codes.PICKED_UP]
    topics += [codes.DROPPED_OFF, codes.MARK_LOST]
    for step in range(0, 300, 2):
        _publish(world, int(rng.choice(topics)), int(rng.integers(4)), int(rng.integers(40)), step)
    answers = set()
    for t in range(40):
        for r in range(4):
            for step in range(0, 310, 7):
                folded = bus.target_view(p, world.messages, world.targets, t, r, step)[0]
                found = bus.known(p, world.messages, world.targets, t, r, step)
                assert found == (folded != codes.T_UNKNOWN), (t, r, step, folded)
                answers.add(found)
    assert answers == {True, False}


def test_an_algorithm_s_own_topics_are_indexed_as_it_declares():
    """A topic about a target joins that target's chain (the target tables ignore it); one about
    a robot or a place stays out of every chain. Each is counted under its own code."""
    world, p, c = _bus_world()
    first = codes.FIRST_ALGORITHM_TOPIC
    p.topic_about[first : first + 3] = (
        codes.TOPIC_ABOUT_TARGET,
        codes.TOPIC_ABOUT_ROBOT,
        codes.TOPIC_ABOUT_PLACE,
    )
    detected = _publish(world, codes.DETECTED, 1, 2, step=5)
    about_target = _publish(world, first, 1, 2, step=6)
    _publish(world, first + 1, 1, 3, step=6)  # about robot 3: target 3 keeps no chain
    _publish(world, first + 2, 1, -1, step=6)
    assert world.targets[2].first_msg == detected and world.targets[2].last_msg == about_target
    assert world.messages[detected].next_same_target == about_target
    assert world.targets[3].first_msg == -1
    assert list(c.published[first : first + 3]) == [1, 1, 1]
    view = bus.target_view(p, world.messages, world.targets, 2, 1, 6)
    assert view[0] == codes.T_DETECTED  # the table folds the engine's topics only
