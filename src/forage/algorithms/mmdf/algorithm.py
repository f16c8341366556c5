"""MMDF, the Multimodal Distributed Foraging algorithm (Dolan-Stern, Scrivnor, Isaacs), as SPEC
sections 2 and 3 read the paper (its Algorithms 1 and 2). See ``docs/mmdf.md`` for the partition
formulas as printed, why they cannot be taken literally, and the reading implemented here.

**Searchers.** The arena of side S is cut into N nested squares of equal area, l(k) = S sqrt(k/N);
robot i searches region i (between l(i-1) and l(i)) alone, on an inward counter-clockwise square
spiral from the region's upper-left corner whose passes are at most one search spacing apart (the
first half a spacing inside the region's outer edge, the last close outside its inner edge, both
within the band where targets may lie; the spacing is the camera's swath). Every UNKNOWN target in
view is broadcast ``detected``.
Searchers never pick up; with the waypoint stack empty a searcher becomes a collector.

**Collectors** (states GO_TO_TARGET, GO_TO_HOME, OBSTACLE of Algorithm 2, with the pick-up and
drop-off actions, the randomized searches and the waiting made explicit):

* needing a target, claim the closest DETECTED target of its own table lying outside every sector
  claimed by another robot (angle ``sector_angle_deg``, apex at the nest, bisected by the bearing of
  the claimed target) and broadcast ``claimed``; if every DETECTED target is in a locked sector,
  claim the nearest of them (Algorithm 2 never waits) or, with ``when_all_locked = "wait"``, wait
  outside the nest (at the inner edge of its own region, at least ``wait_radius`` out) and try again
  every ``claim_retry_interval``; with none left, park and idle (an idle collector wakes up when new
  targets are reported);
* on the way, any UNKNOWN or DETECTED target in view is picked up instead (``unclaimed`` for the old
  claim; the sector moves with ``picked_up``); at the expected location with nothing in view, search
  randomly about it, and after ``search_timeout`` release the claim and mark the target lost;
* on pick-up broadcast ``picked_up`` and go home; on the first sight of home tags put the gripper
  just inside the nest edge and drop (Algorithm 1, line 8); with home tags not in view at the nest
  centre, search randomly about it; the release broadcasts ``dropped_off``, which frees the sector.

**Conflicts.** Claims are ordered by publication step, then robot id. A robot whose standing claim
conflicts with an *earlier* claim it learns of (the same target, or a target inside the other's
sector) withdraws it with ``unclaimed`` and claims again; so does a robot that learns its target was
picked up by another. With latency or loss, robots act on what they have received, so conflicts are
real and resolved only as fast as messages arrive.

The package, by concern: ``state`` (its section, parameters, modes, memory, shared state),
``planning`` (regions and spirals), ``sectors`` (sector locking), ``claims`` (the claim index),
``collector`` (the collector protocol), ``routes`` (planned routes when carrying more than one
target), ``searcher`` (the failure takeover); this module holds the
contract's entry points and the decision that ties them together.
"""

from __future__ import annotations

import math

from ...engine import behaviours
from ...engine.bus import known
from ...engine.codes import DETECTED, DRIVE
from ...engine.jit import inlined, jit
from ...engine.sensors import believed_position
from ..contract import ROLE_COLLECTOR, ROLE_SEARCHER
from .camera import camera_swath, inner_corner_inset
from .collector import broadcast, collect_step, end_action
from .planning import (
    partition_sides,
    pass_half_widths,
    plan,
    spiral_through,
    turning_waypoints,
)
from .searcher import search_step
from .state import (
    APPROACH,
    DECIDED,
    GO_TO_HOME,
    GO_TO_TARGET,
    IDLE,
    MEMORY,
    MODE_ACTIVITY,
    MODE_NAMES,
    NAME,
    NEED_TARGET,
    PARAMS,
    PARK,
    SEARCH,
    SEARCH_TARGET,
    TOPICS,
    WAIT,
    Board,
    Params,
    memory,
    parameters,
    search_spacing,
    shared,
)

SUMMARY = (
    "Multimodal Distributed Foraging (Dolan-Stern et al.): searchers cover equal-area partitions, "
    "then collectors claim targets in locked sectors"
)
USES_BUS = True
LAYERS = frozenset({"sectors"})  # the replay and the video draw the sectors claims lock
COLOUR = "#0072b2"  # Okabe-Ito blue, in figures that compare algorithms


def sector_half_angle(scenario) -> float:
    """Half the angle (rad) of the sector a claim locks (``mmdf.sector_angle_deg``)."""
    return math.radians(scenario.section(Params).sector_angle_deg) / 2


__all__ = [
    "APPROACH",
    "COLOUR",
    "GO_TO_HOME",
    "GO_TO_TARGET",
    "IDLE",
    "LAYERS",
    "MEMORY",
    "MODE_ACTIVITY",
    "MODE_NAMES",
    "NAME",
    "NEED_TARGET",
    "PARAMS",
    "PARK",
    "SEARCH",
    "SEARCH_TARGET",
    "SUMMARY",
    "TOPICS",
    "USES_BUS",
    "WAIT",
    "Params",
    "camera_swath",
    "decide",
    "finished",
    "inner_corner_inset",
    "memory",
    "parameters",
    "partition_sides",
    "pass_half_widths",
    "plan",
    "search_spacing",
    "sector_half_angle",
    "shared",
    "spiral_through",
    "start",
    "turning_waypoints",
]


@jit
def start(p, ap, robots, waypoints, memory, shared):
    for r in range(robots.shape[0]):
        rob = robots[r]
        rob.role = ROLE_SEARCHER
        rob.mode = SEARCH
        if not behaviours.head_for_waypoint(p, rob, waypoints, DRIVE):
            rob.role = ROLE_COLLECTOR  # an empty region: collect straight away
            rob.mode = NEED_TARGET


@inlined
def report_in_view(p, c, board, view, r, step, n_seen):
    """Algorithm 1, lines 1-3: robot ``r`` reports every target in view its table has UNKNOWN."""
    robots, targets, messages, seen = view.robots, view.targets, view.messages, view.seen
    rob = robots[r]
    mem = view.memory[r]
    for k in range(n_seen):
        t = seen[k]
        if not known(p, messages, targets, t, r, step):
            x, y = believed_position(rob, targets[t])
            broadcast(p, c, board, targets, robots, DETECTED, r, t, x, y, step)
            mem.reported_at = step


@jit
def decide(p, ap, c, view, r, step, n_seen, completed):
    """One MMDF decision of robot ``r`` at ``step`` (see the module docstring; the arguments are
    the contract's, ``contract.DECIDE_ARGUMENTS``): the end of a timed action, the reports of
    what it sees, then its searcher's step and, unless that made the decision, its collector's."""
    shared = view.shared
    board = Board(
        view.messages,
        view.reports,
        shared.claimers,
        shared.sectors,
        shared.listed,
        shared.locked,
        shared.arcs,
        shared.best,
        shared.tally,
        shared.route,
        shared.route_xy,
        shared.route_seen,
    )
    if not end_action(p, ap, c, board, view, r, step, completed):
        return
    report_in_view(p, c, board, view, r, step, n_seen)
    mode = search_step(p, ap, c, board, view, r, step, view.robots[r].mode)
    if mode != DECIDED:
        collect_step(p, ap, c, board, view, r, step, n_seen, mode)


@jit
def finished(rob):
    """MMDF robots never finish for good: an idle collector may be woken by new reports."""
    return False
