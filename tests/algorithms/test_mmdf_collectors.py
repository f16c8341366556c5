"""MMDF collectors (SPEC section 3, the paper's Algorithms 1 and 2): each rule shown by a small
constructed scenario that would come out differently without it."""

from __future__ import annotations

import math

import numpy as np
import pytest

from forage import Scenario, simulate
from forage.algorithms import mmdf
from forage.engine import bus, codes, intents, loop
from forage.engine import claims as sectors
from support.worlds import collector_world, publish


def stay_idle(world, robot):
    """Robot ``robot`` stays put holding its claim, idle (its intent's mode and order)."""
    world.robots.motion[robot] = 0
    world.robots.mode[robot] = mmdf.IDLE
    world.intents.motion[robot] = intents.HALT
    world.intents.mode[robot] = mmdf.IDLE


def advance(world, first, last):
    with np.errstate(over="ignore"):
        step, status = loop.run_steps(world, first, last, 200, 200)
    assert status != codes.NEEDS_SPACE
    return step


def events(world, kind=None, robot=None):
    log = world.events[: world.counters[0].events]
    keep = np.ones(len(log), dtype=bool)
    if kind is not None:
        keep &= log.kind == codes.EVENT_NAMES.index(kind)
    if robot is not None:
        keep &= log.robot == robot
    return log[keep]


# Robot 0 holds a claim on T0 at bearing 0. T1 lies inside that sector and nearer to robot 1 than
# T2, which lies outside it.
SECTOR_TARGETS = [(5.0, 0.0), (3.0, 0.3), (-4.0, 2.0)]
SECTOR_REPORTS = [(t, x, y) for t, (x, y) in enumerate(SECTOR_TARGETS)]


@pytest.mark.parametrize(("sector_deg", "expected"), [(30.0, 2), (1.0, 1)])
def test_claims_the_nearest_target_outside_the_sectors_claimed_by_others(sector_deg, expected):
    world = collector_world(
        [(2.0, -0.5, 0.0), (0.0, -2.0, 0.0)],
        SECTOR_TARGETS,
        SECTOR_REPORTS,
        claims=[(0, 0)],
        **{"mmdf.sector_angle_deg": sector_deg},
    )
    advance(world, 0, 1)
    assert world.memory.claimed[1] == expected
    assert world.robots.mode[1] == mmdf.GO_TO_TARGET


@pytest.mark.parametrize("n_sectors", [0, 1, 3, 40])
def test_the_merged_locked_arcs_lock_exactly_the_bearings_within_a_sector(n_sectors):
    """The binary search over merged arcs agrees with 'within half a sector of some claim',
    including sectors that wrap around +-pi and overlapping ones."""
    rng = np.random.default_rng(n_sectors)
    half = math.radians(15.0)
    centres = rng.uniform(-math.pi, math.pi, n_sectors)
    if n_sectors:
        centres[0] = math.pi - 0.1  # wraps past +pi
    arcs = np.zeros((4 * n_sectors + 4, 2))
    n_merged, _ = sectors.sector_arcs(centres, n_sectors, half, arcs)
    bearings = np.concatenate([rng.uniform(-math.pi, math.pi, 2000), [-math.pi, math.pi, 0.0]])
    for bearing in bearings:
        expected = any(
            abs(math.remainder(bearing - centre, 2 * math.pi)) < half for centre in centres
        )
        assert sectors.in_locked_arc(arcs, n_merged, bearing) == expected


def test_with_every_target_in_a_claimed_sector_claims_the_nearest_of_them_and_keeps_the_claim():
    """Algorithm 2 has no waiting state: a collector whose every remaining target lies in another's
    sector claims the nearest one anyway; the earlier claim's sector does not make it withdraw
    (only an earlier claim of the same target would), and it collects the target."""
    world = collector_world(
        [(2.0, -0.5, 0.0), (0.0, -1.0, 0.0)],
        SECTOR_TARGETS[:2],
        SECTOR_REPORTS[:2],
        claims=[(0, 0)],
    )
    stay_idle(world, 0)  # robot 0 stays put holding its claim
    advance(world, 0, 1)
    assert world.memory.claimed[1] == 1 and world.memory.in_locked[1]
    advance(world, 1, 600)
    assert len(events(world, "unclaimed", robot=1)) == 0
    assert world.targets.state[1] == codes.DELIVERED and world.targets.delivered_by[1] == 1


def test_waits_outside_the_nest_while_every_target_is_in_a_claimed_sector_then_claims_on_release():
    """The other reading (``mmdf.when_all_locked = "wait"``): it waits outside the nest and claims
    once the sector is released."""
    world = collector_world(
        [(2.0, -0.5, 0.0), (0.0, -1.0, 0.0)],
        SECTOR_TARGETS[:2],
        SECTOR_REPORTS[:2],
        claims=[(0, 0)],
        **{"mmdf.claim_retry_interval": 1.0, "mmdf.when_all_locked": "wait"},
    )
    stay_idle(world, 0)  # robot 0 stays put holding its claim
    advance(world, 0, 30)
    assert world.robots.mode[1] == mmdf.WAIT and world.memory.claimed[1] == -1
    assert math.hypot(world.robots.x[1], world.robots.y[1]) >= 1.5 - 0.16  # out of the nest
    publish(world, codes.DROPPED_OFF, 0, 0, 29)  # robot 0's drop-off releases its sector
    advance(world, 30, 45)
    assert world.memory.claimed[1] == 1  # claimed at its next try


def test_two_robots_claiming_one_target_resolve_it_by_claim_order():
    world = collector_world([(0.0, 2.0, 0.0), (0.0, -2.0, 0.0)], [(4.0, 0.0)], [(0, 4.0, 0.0)])
    advance(world, 0, 3)
    claimed = events(world, "claimed")
    assert sorted(claimed.robot.tolist()) == [0, 1] and set(claimed.step) == {
        0
    }  # both claimed at once
    withdrawn = events(world, "unclaimed")
    assert withdrawn.robot.tolist() == [1] and withdrawn.step.tolist() == [
        1
    ]  # the later (higher id) yields
    # With the only target claimed by robot 0, none is DETECTED for robot 1: it goes home to idle
    # (an unclaimed, should robot 0 release it, would wake it up).
    assert world.memory.claimed[0] == 0 and world.robots.mode[1] == mmdf.PARK


@pytest.mark.parametrize("known", [True, False])
def test_a_target_met_on_the_way_is_picked_up_instead(known):
    targets = [(-5.0, 3.0), (-2.0, 3.0)]  # T1 lies on the way to the claimed T0
    reports = [(0, -5.0, 3.0)] + ([(1, -2.0, 3.0)] if known else [])
    world = collector_world([(0.0, 3.0, math.pi)], targets, reports, claims=[(0, 0)])
    advance(world, 0, 200)
    picked = events(world, "picked_up")
    assert picked.target.tolist()[:1] == [1]
    assert events(world, "unclaimed").target.tolist()[:1] == [0]  # the old claim released
    log = world.messages[: world.counters[0].messages]
    assert ((log.topic == codes.PICKED_UP) & (log.target == 1)).any()
    assert ((log.topic == codes.DETECTED) & (log.target == 1)).any()  # reported, known or not


def test_a_target_not_where_expected_is_searched_for_then_released_and_marked_lost():
    # Reported at (3, 3), actually at (3, -3): the collector searches about (3, 3) and gives up.
    world = collector_world(
        [(1.5, 1.5, math.pi / 4)],
        [(3.0, -3.0)],
        [(0, 3.0, 3.0)],
        **{"mmdf.search_timeout": 20.0, "mmdf.random_search_radius": 0.8},
    )
    advance(world, 0, 600)
    arrived = None
    lost = events(world, "marked_lost")
    assert lost.target.tolist() == [0]
    unclaimed = events(world, "unclaimed")
    assert unclaimed.step.tolist() == lost.step.tolist()
    view = bus.target_view(world.params[0], world.messages, world.targets, 0, 0, 600)[0]
    assert view == codes.T_LOST
    claimed_at = events(world, "claimed").step[0]
    searching = lost.step[0] - claimed_at
    assert 200 <= searching <= 200 + 200, (
        arrived,
        searching,
    )  # drive there (< 20 s), then 20 s of search
    assert world.robots.mode[0] in (mmdf.PARK, mmdf.IDLE)  # nothing else left to claim


def test_without_home_tags_in_view_a_collector_searches_about_home():
    # A camera that sees only 0.25-0.3 m ahead never shows the nest border while the gripper is
    # entering the nest: the collector must search about home, leaving and re-entering, to deliver.
    world = collector_world(
        [(3.0, 0.0, math.pi)],
        [(2.0, 0.0)],
        [(0, 2.0, 0.0)],
        **{"camera.far": 0.3, "camera.far_half_width": 0.22},
    )
    advance(world, 0, 3000)
    assert events(world, "delivered").target.tolist() == [0]


def test_with_nothing_left_collectors_park_and_idle():
    world = collector_world([(2.0, 0.0, 0.0), (-2.0, 0.0, 0.0)], np.zeros((0, 2)))
    advance(world, 0, 300)
    rob = world.robots
    assert list(rob.mode) == [mmdf.IDLE, mmdf.IDLE]
    assert np.allclose(np.hypot(rob.x - rob.park_x, rob.y - rob.park_y), 0, atol=0.2)


def test_a_detected_report_wakes_an_idle_collector():
    world = collector_world([(2.0, 0.0, 0.0), (-2.0, 0.0, math.pi)], [(-3.0, -3.0)])
    advance(world, 0, 300)
    assert list(world.robots.mode) == [mmdf.IDLE, mmdf.IDLE]
    publish(world, codes.DETECTED, 1, 0, 299, -3.0, -3.0)  # robot 1 reports a target
    advance(world, 300, 301)
    assert world.memory.claimed[0] == 0  # robot 0 hears of it and claims it


# ------------------------------------------------------------------------- latency and loss at scale
def _busy(**overrides):
    return Scenario().replace(
        {
            "algorithm": "mmdf",
            "robots.count": 6,
            "arena.size": 12.0,
            "targets.count": 160,
            "duration": 1800.0,
            "seed": 4,
            **overrides,
        }
    )


def test_message_loss_makes_robots_report_targets_others_already_reported():
    clean = simulate(_busy()).metrics["messages"]["detected"]
    lossy = simulate(_busy(**{"comms.loss": 0.5})).metrics["messages"]["detected"]
    assert 160 <= clean <= 165  # every target reported once (bar two robots seeing one at once)
    assert lossy > clean + 20  # a robot that missed a report re-reports what it sees


def test_latency_makes_conflicting_claims_and_withdrawals():
    def withdrawals(latency):
        result = simulate(_busy(**{"comms.latency": latency}))
        return int((result.events.event == "unclaimed").sum()), result.metrics["delivered"]

    prompt, delivered = withdrawals(0.0)
    slow, _ = withdrawals(20.0)
    assert slow > prompt and delivered > 50


def test_many_sectors_merge_as_few_do():
    """The arcs of thousands of sectors (a large swarm) are the union of their intervals."""
    rng = np.random.default_rng(7)
    half = math.radians(0.5)
    centres = rng.uniform(-math.pi, math.pi, 3000)
    arcs = np.zeros((4 * len(centres) + 4, 2))
    n_merged, n_free = sectors.sector_arcs(centres, len(centres), half, arcs)
    merged = arcs[:n_merged]
    assert np.all(np.diff(merged[:, 0]) > 0) and np.all(merged[:-1, 1] < merged[1:, 0])
    bearings = rng.uniform(-math.pi, math.pi, 5000)
    inside = np.array([sectors.in_locked_arc(arcs, n_merged, b) for b in bearings])
    distance = np.abs(
        np.remainder(bearings[:, None] - centres[None, :] + math.pi, 2 * math.pi) - math.pi
    )
    assert np.array_equal(inside, (distance < half).any(axis=1))
    free = arcs[len(arcs) // 2 : len(arcs) // 2 + n_free]
    covered = (merged[:, 1] - merged[:, 0]).sum() + (free[:, 1] - free[:, 0]).sum()
    assert covered == pytest.approx(2 * math.pi)
