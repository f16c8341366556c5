"""MMDF's own state: its scenario section and compiled parameters, its modes, each robot's memory,
and what its robots share (the sector list, the claimers, scratch space of the claim search)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, ClassVar, NamedTuple

import numpy as np

from ...configuration.limits import check_heartbeats, check_search_passes
from ...configuration.params import Section, param
from ..contract import (
    ACT_COLLECTING,
    ACT_IDLE,
    ACT_SEARCHING,
    ACT_WAITING,
    AVOID_NAMES,
    DROPOFF_NAMES,
    Plan,
    Topic,
    obstacle_response_param,
    records,
    topic_codes,
)
from .camera import camera_swath

if TYPE_CHECKING:
    from ...configuration.scenario import Scenario

NAME = "mmdf"
f8, i8, b1 = np.float64, np.int64, np.bool_


@dataclass(frozen=True)
class Params(Section):
    """MMDF (the paper's algorithm): SPEC section 3, with issue 11's readings (docs/mmdf.md)."""

    name: ClassVar[str] = NAME
    search_spacing: float | str = param(
        "swath",
        "m",
        "distance between consecutive parallel search passes: swath (the camera's, gap-free) or metres",
        gt=0,
        choices=("swath",),
    )
    dropoff: str = param(
        "edge",
        "",
        "how cargo is dropped: edge (Algorithm 1, line 8), pass_over, on_sight (a what-if)",
        choices=DROPOFF_NAMES,
    )
    obstacle_response: str = obstacle_response_param("sidestep", "the paper")
    sector_angle_deg: float = param(30.0, "deg", "angle beta of a claimed sector", gt=0, lt=360)
    when_all_locked: str = param(
        "claim_nearest",
        "",
        "every target left in another's sector: claim_nearest (Algorithm 2 never waits) or wait",
        choices=("claim_nearest", "wait"),
    )
    search_timeout: float = param(
        60.0, "s", "randomized search for a missing target gives up after this", gt=0
    )
    random_search_radius: float = param(
        1.0, "m", "random nearby goals lie within this of the expected location", gt=0
    )
    claim_retry_interval: float = param(
        1.0, "s", "a waiting collector tries to claim again this often", gt=0
    )
    wait_radius: float = param(
        1.5, "m", "a waiting collector keeps at least this far from (0, 0)", gt=0
    )
    share_views: bool = param(
        True,
        "",
        "with perfect communication, robots with the same view share its work (same results)",
    )

    def check(self, scenario: Scenario) -> None:
        check_search_passes("mmdf.search_spacing", search_spacing(scenario), scenario.arena.size)
        if scenario.failures.takeover:  # the takeover listens to the heartbeats
            check_heartbeats(scenario)


def search_spacing(scenario: Scenario) -> float:
    """``mmdf.search_spacing`` in metres: the camera's swath (:func:`camera_swath`) by default."""
    spacing = scenario.section(Params).search_spacing
    return camera_swath(scenario.camera) if spacing == "swath" else float(spacing)


PARAMS = np.dtype(
    [
        ("sector_half", f8),  # rad: half the sector angle
        ("search_timeout_steps", i8),
        ("random_radius", f8),  # m
        ("retry_steps", i8),
        ("wait_radius", f8),  # m
        ("claim_in_locked", b1),  # every target left in a locked sector: claim the nearest
        ("takeover", b1),  # failures.takeover: robots search the regions of dead searchers
        ("dropoff", i8),  # drop-off style (engine.codes DROP_*)
        ("obstacle_response", i8),  # engine.codes AVOID_*
        ("routes", b1),  # handling.capacity > 1: a collector plans a route through its claims
        ("share_views", b1),  # share per-step work between robots with the same view
        ("heartbeat_steps", i8),  # failures.heartbeat_interval: the takeover looks this often
    ],
    align=True,
)

MEMORY = np.dtype(
    [
        ("claimed", i8),  # target claimed or being picked up (-1 = none)
        ("claim_step", i8),  # publication step of the claim
        ("claim_x", f8),
        ("claim_y", f8),  # where the robot believes the target is
        ("deadline", i8),  # end of the randomized search for it
        ("retry_at", i8),  # next claim attempt while waiting
        ("failed_at", i8),  # step of the last claim attempt that found nothing claimable
        ("reported_at", i8),  # step of its latest detection report (-1 = none yet)
        ("in_locked", b1),  # its claim lies in a sector claimed by another (nothing else was left)
        # m from the nest centre: the inner edge of its region (>= wait_radius)
        ("wait_distance", f8),
        ("is_claimer", b1),  # has published sector messages (listed in ``claimers``)
        ("covering", i8),  # whose region it is searching in place of a dead robot (-1 = its own)
        # Its route (capacity > 1): targets shared.route[r, :route_len], the one it is after at
        # route_pos; the route's planned length (m) from where it was to its nest, and summed
        # over its routes, with the length of the same targets in the order claimed.
        ("route_len", i8),
        ("route_pos", i8),
        ("routes", i8),
        ("route_m", f8),
        ("claim_order_m", f8),
    ],
    align=True,
)

# Counts and validity of what is shared: the list of locked sectors (recomputed once per step when
# no message is lost), the arcs they split the circle into as seen by a robot of nest ``arcs_nest``
# owning none of them (``arcs`` holds them while ``arcs_step`` is the current step), and the log's
# sector messages that unlock a sector or report a target, classified up to message ``classified``: the latest of each
# kind and the latest whose sender differs from that one's (enough to tell any robot whether one
# from another robot lies beyond a given message).
TALLY = np.dtype(
    [
        ("claimers", i8),
        ("sectors_step", i8),
        ("n_sectors", i8),
        ("arcs_step", i8),
        ("arcs_nest", i8),
        ("n_merged", i8),
        ("n_free", i8),
        ("classified", i8),
        ("unlock_last", i8),
        ("unlock_other", i8),
        ("report_last", i8),
        ("report_other", i8),
    ],
    align=True,
)

# State-machine states (robots.mode).
SEARCH = 0  # searcher: follow the spiral
NEED_TARGET = 1  # collector: about to claim (never seen at the end of a step)
GO_TO_TARGET = 2  # drive to the claimed target's expected location
SEARCH_TARGET = 3  # randomized search about the expected location
APPROACH = 4  # a target is in view: drive to it and pick it up
GO_TO_HOME = 5  # carry cargo home (randomized search about home if the tags are not in view)
WAIT = 6  # every remaining target lies in a claimed sector: wait outside the nest
PARK = 7  # nothing left: drive to the parking place
IDLE = 8  # parked; wakes up when new targets are reported
DECIDED = -1  # not a mode: what a step of decide returns once the robot's decision is made
# Its own message topics (the failure takeover's), each about a robot's region.
TOPICS = (
    Topic("searched", "robot", "a searcher finished the region of the robot named"),
    Topic("takeover", "robot", "the sender searches the region of the dead robot named"),
)
SEARCHED, TAKEOVER = topic_codes(TOPICS)
MODE_NAMES = (
    "search",
    "need_target",
    "go_to_target",
    "search_target",
    "approach",
    "go_to_home",
    "wait",
    "park",
    "idle",
)
MODE_ACTIVITY = np.array(
    [
        ACT_SEARCHING,
        ACT_COLLECTING,
        ACT_COLLECTING,
        ACT_COLLECTING,
        ACT_COLLECTING,
        ACT_COLLECTING,
        ACT_WAITING,
        ACT_IDLE,
        ACT_IDLE,
    ],
    dtype=np.int8,
)


class Shared(NamedTuple):
    """What MMDF's robots share, allocated once per run (``shared``). C is the capacity."""

    claimers: np.ndarray  # (N,) int64: robots that have published sector messages
    sectors: np.ndarray  # (N C, 2) float64: locked sectors (owner, bearing) shared within a step
    listed: np.ndarray  # (N,) int64: the step at which the robot's sector was last in ``sectors``
    locked: np.ndarray  # (N C,) float64 scratch: bearings of the sectors locked for one robot
    arcs: np.ndarray  # (4 N C + 4, 2) float64 scratch: locked and free bearing intervals
    best: np.ndarray  # (5,) float64 scratch: [d2, target, x, y, exists] of a search
    tally: np.recarray  # (1,) TALLY
    route: np.ndarray  # (N, C) int64: each collector's route (its claimed targets, in order)
    route_xy: np.ndarray  # (N, C, 2) float64: where it believes they are
    route_seen: np.ndarray  # (8 C + 8,) int64 scratch: targets met reading a robot's claims
    searched_msg: np.ndarray  # (N,) int64: the "searched" message about each region (-1: not yet)
    takeover_msg: np.ndarray  # (N,) int64: the first "takeover" of each region (-1: none)


def parameters(scenario: Scenario) -> np.recarray:
    """MMDF's compiled parameters, (1,) ``PARAMS``, in loop units."""
    s = scenario.section(Params)
    return records(
        1,
        PARAMS,
        sector_half=math.radians(s.sector_angle_deg) / 2,
        search_timeout_steps=scenario.duration_steps(s.search_timeout),
        random_radius=s.random_search_radius,
        retry_steps=max(1, scenario.duration_steps(s.claim_retry_interval)),
        wait_radius=s.wait_radius,
        claim_in_locked=s.when_all_locked == "claim_nearest",
        takeover=scenario.failures.takeover,
        dropoff=DROPOFF_NAMES.index(s.dropoff),
        obstacle_response=AVOID_NAMES.index(s.obstacle_response),
        routes=scenario.handling.capacity > 1,
        share_views=s.share_views,
        heartbeat_steps=max(1, scenario.duration_steps(scenario.failures.heartbeat_interval)),
    )


def memory(scenario: Scenario, plan: Plan) -> np.recarray:
    """Every robot's MMDF record, (N,) ``MEMORY``: no claim yet; a waiting collector withdraws to
    the inner edge of its region (``plan.regions``; in other arenas, as far from its nest as its
    region's nearest point, ``plan.shapes``), at least ``mmdf.wait_radius`` out."""
    memory = records(
        scenario.robots.count,
        MEMORY,
        claimed=-1,
        claim_step=-1,
        reported_at=-1,
        covering=-1,
    )
    if plan.regions is not None:
        inner = np.array([region[1] for region in plan.regions], dtype=np.float64)
    else:
        inner = _region_distances(scenario, plan)
    memory.wait_distance = np.maximum(inner, scenario.section(Params).wait_radius)
    return memory


def _region_distances(scenario: Scenario, plan: Plan) -> np.ndarray:
    """Distance (m) from each robot's nest centre to its region (``plan.shapes``; 0 without)."""
    from shapely.geometry import Point

    from ...world.arena import robot_nests, shape_of
    from ..contract import shape_geometry

    n = scenario.robots.count
    if not plan.shapes:
        return np.zeros(n)
    nests = shape_of(scenario).nests
    of = robot_nests(n, len(nests))
    return np.array(
        [
            shape_geometry(rings).distance(Point(nests[of[r]].x, nests[of[r]].y)) if rings else 0.0
            for r, rings in enumerate(plan.shapes)
        ],
        dtype=np.float64,
    )


def shared(scenario: Scenario, plan: Plan) -> Shared:
    """The shared state, empty, for ``robots.count`` robots of ``handling.capacity``."""
    n = max(scenario.robots.count, 1)
    capacity = scenario.handling.capacity  # a collector with a route holds up to this many claims
    return Shared(
        claimers=np.zeros(n, dtype=np.int64),
        sectors=np.zeros((n * capacity, 2)),
        listed=np.full(n, -1, dtype=np.int64),
        locked=np.zeros(n * capacity),
        arcs=np.zeros((4 * scenario.robots.count * capacity + 4, 2)),
        best=np.zeros(5),
        tally=records(
            1,
            TALLY,
            sectors_step=-1,
            arcs_step=-1,
            unlock_last=-1,
            unlock_other=-1,
            report_last=-1,
            report_other=-1,
        ),
        route=np.full((n, capacity), -1, dtype=np.int64),
        route_xy=np.zeros((n, capacity, 2)),
        route_seen=np.zeros(8 * capacity + 8, dtype=np.int64),
        searched_msg=np.full(n, -1, dtype=np.int64),
        takeover_msg=np.full(n, -1, dtype=np.int64),
    )
