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

It decides by ``decide(o, i)`` (sensors in, intent out: docs/algorithms.md). Sector locking and
the claim index read the bus's records, so they are the engine's claim queries
(``engine.claims``); the collector's rules that follow the engine's approach step and obstacle
handling, and the searcher's once its sweep is over, are made when the engine calls the decision
back (``contract.call_back``), at the same point of the step as before (docs/mmdf.md, section 5).

The package, by concern: ``state`` (its section, parameters, modes, memory, shared state),
``planning`` (regions and spirals), ``collector`` (the collector protocol), ``routes`` (planned
routes when carrying more than one target), ``searcher`` (the searchers and the failure
takeover); this module holds the contract's entry points and the decision that ties them
together.
"""

from __future__ import annotations

import math

import numpy as np

from ..contract import (
    AFTER_APPROACH,
    AFTER_OBSTACLES,
    BACKED_AWAY,
    DECIDING,
    DELIVERED_CARGO,
    DETECTED,
    DROPPED_CARGO,
    DROPPED_OFF,
    GRASPED,
    NOTHING_ENDED,
    ROLE_COLLECTOR,
    ROLE_SEARCHER,
    inlined,
    jit,
    publish_now,
    released_target,
    target_known,
)
from .camera import camera_swath, inner_corner_inset
from .collector import after_approach, after_obstacles, collect_step, drop_route, head_home
from .planning import (
    partition_sides,
    pass_half_widths,
    plan,
    spiral_through,
    turning_waypoints,
)
from .searcher import finish_search, look_for_orphans, search_step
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
    "initial_state",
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
    "turning_waypoints",
]


def initial_state(scenario, plan):
    """The robots' mode and role before their first decision (``contract``: the step-0
    trajectory sample): searchers of their regions, collectors where a region is empty."""
    searching = np.array([len(w) > 0 for w in plan.waypoints], dtype=bool)
    modes = np.where(searching, SEARCH, NEED_TARGET).astype(np.int8)
    roles = np.where(searching, ROLE_SEARCHER, ROLE_COLLECTOR).astype(np.int8)
    return modes, roles


@jit
def end_action(o, i):
    """What the robot does as a timed action ends (``o.me.completed``): after the grasp, claim
    again or (full) head home, its claims left going; after the release (the engine has opened the
    gripper and backs the robot away), report what it let fall; after backing away, claim again.
    False while it still backs away (its decision for this step is then made)."""
    me = o.me
    mem = o.memory
    completed = me.completed
    if completed == GRASPED:
        mem.claimed = -1
        if me.n_carried < me.capacity:
            i.mode = NEED_TARGET
        else:
            drop_route(o, i, mem)  # full: the claims left go
            head_home(o, i)
    elif completed == DELIVERED_CARGO or completed == DROPPED_CARGO:
        for k in range(me.n_released):
            publish_now(o, i, DROPPED_OFF, released_target(o, k), 0.0, 0.0)
        mem.route_len = 0  # the route, if any, is done
        mem.route_pos = 0
        if me.backing_away:
            return False  # still GO_TO_HOME until it has backed away
        i.mode = NEED_TARGET
    elif completed == BACKED_AWAY:
        i.mode = NEED_TARGET
    return True


@inlined
def report_in_view(o, i):
    """Algorithm 1, lines 1-3: the robot reports every target in view its table has UNKNOWN."""
    me = o.me
    for k in range(me.n_seen):
        t = me.seen_target[k]
        if not target_known(o, t):
            publish_now(o, i, DETECTED, t, me.seen_x[k], me.seen_y[k])
            o.memory.reported_at = me.step


@jit
def swept(o, i):
    """Called back once its sweep is over: the searcher becomes a collector, takes over a dead
    searcher's region or claims, in that step."""
    finish_search(o, i)
    if look_for_orphans(o, i, NEED_TARGET) != DECIDED:
        collect_step(o, i, NEED_TARGET)


@jit
def decide(o, i):
    """One MMDF decision (see the module docstring): the end of a timed action, the reports of what
    it sees, then its searcher's step and, unless that made the decision, its collector's; the
    collector's rules after the engine's approach step and obstacle handling, and the searcher's
    once its sweep is over, are made when the engine calls it back (``o.me.phase``). The parts it
    calls every step are inlined into it; the rare ones (a timed action's end, the approach's
    outcome, a sweep's end) are called (docs/algorithms.md, "A decision in parts")."""
    phase = o.me.phase
    if phase == AFTER_APPROACH:
        after_approach(o, i)
        return
    if phase == AFTER_OBSTACLES:
        after_obstacles(o, i)
        return
    if phase != DECIDING:
        swept(o, i)
        return
    if o.me.completed != NOTHING_ENDED and not end_action(o, i):
        return
    report_in_view(o, i)
    mode = search_step(o, i, i.mode)
    if mode != DECIDED:
        collect_step(o, i, mode)
