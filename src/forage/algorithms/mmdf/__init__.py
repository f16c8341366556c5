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

from ...engine.bus import known, visible
from ...engine.codes import (
    BACKING,
    DETECTED,
    DRIVE,
    DROP_ON_SIGHT,
    DROPPED_OFF,
    DROPPING,
    PICKED_UP,
    PICKING,
    PIVOT,
    ROLE_COLLECTOR,
    ROLE_SEARCHER,
)
from ...engine.jit import jit
from ...engine.rules import release_cargo
from .. import behaviours
from .camera import camera_swath, inner_corner_inset
from .collector import (
    alternative_in_view,
    believed_position,
    broadcast,
    claim_next,
    claim_still_stands,
    drop_route,
    news_for_idle,
    passed,
    register_claimer,
    release,
    retry_claim,
)
from .planning import (
    partition_sides,
    pass_half_widths,
    plan,
    spiral_through,
    turning_waypoints,
)
from .searcher import finish_search, orphan, take_over
from .state import (
    APPROACH,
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

__all__ = [
    "MEMORY",
    "MODE_ACTIVITY",
    "MODE_NAMES",
    "NAME",
    "PARAMS",
    "SUMMARY",
    "USES_BUS",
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


@jit
def decide(
    p,
    ap,
    c,
    robots,
    r,
    cargo,
    waypoints,
    targets,
    target_grid,
    messages,
    reports,
    events,
    memory,
    shared,
    step,
    seen,
    n_seen,
    near,
    n_near,
    completed,
):
    """One MMDF decision of robot ``r`` at ``step`` (see the module docstring; the arguments are
    the contract's, ``contract.DECIDE_ARGUMENTS``)."""
    rob = robots[r]
    mem = memory[r]
    board = Board(
        messages,
        reports,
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
    if completed == PICKING:
        mem.claimed = -1
        if rob.n_carried < p.capacity:
            rob.mode = NEED_TARGET
        else:
            drop_route(p, c, board, targets, robots, events, mem, r, step)  # full: claims left go
            rob.mode = GO_TO_HOME
            behaviours.head_home(p, rob)
    elif completed == DROPPING:
        for k in range(rob.n_carried):
            broadcast(p, c, board, targets, robots, DROPPED_OFF, r, cargo[r, k], 0.0, 0.0, step)
        anywhere = ap.dropoff == DROP_ON_SIGHT
        release_cargo(p, c, rob, r, cargo, targets, target_grid, events, step, anywhere)
        mem.route_len = 0  # the route, if any, is done
        mem.route_pos = 0
        if behaviours.back_away(p, rob):
            return  # still GO_TO_HOME until it has backed away
        rob.mode = NEED_TARGET
    elif completed == BACKING:
        rob.mode = NEED_TARGET

    # Algorithm 1, lines 1-3: report every target in view that the robot's table has UNKNOWN.
    for k in range(n_seen):
        t = seen[k]
        if not known(p, messages, targets, t, r, step):
            x, y = believed_position(rob, targets[t])
            broadcast(p, c, board, targets, robots, DETECTED, r, t, x, y, step)
            mem.reported_at = step

    mode = rob.mode
    if mode == SEARCH and mem.covering >= 0:  # covering for a dead robot: someone else got there?
        first = memory[mem.covering].takeover_msg
        if messages[first].sender != r and visible(p, messages, first, r, step):
            mem.covering = -1
            rob.role = ROLE_COLLECTOR
            rob.wp_next = rob.wp_end
            mode = NEED_TARGET
    if mode == SEARCH:
        if behaviours.handle_obstacles(p, robots, r, near, n_near):
            return
        if not (behaviours.goal_reached(p, rob) or behaviours.gave_up_goal(p, rob)):
            return
        behaviours.pop_waypoint(rob)
        if behaviours.head_for_waypoint(p, rob, waypoints, PIVOT):
            return
        finish_search(p, ap, c, board, targets, robots, memory, r, step)
        mode = NEED_TARGET
    if (
        ap.takeover
        and rob.n_carried == 0
        and (
            mode == NEED_TARGET
            or ((mode == WAIT or mode == PARK or mode == IDLE) and step % p.heartbeat_steps == 0)
        )
    ):
        dead = orphan(p, messages, robots, memory, r, step)
        if dead >= 0:
            take_over(p, c, board, targets, robots, waypoints, memory, r, dead, step)
            return

    # ---- collector
    travelling = mode == GO_TO_TARGET or mode == SEARCH_TARGET
    if travelling and not claim_still_stands(p, ap, c, messages, robots, mem, r, step):
        release(p, c, board, targets, robots, events, mem, r, step, False)
        mode = NEED_TARGET
        travelling = False
    if travelling and rob.n_carried < p.capacity:
        t = alternative_in_view(p, messages, targets, mem, r, step, seen, n_seen)
        if t >= 0:
            if t != mem.claimed:
                release(p, c, board, targets, robots, events, mem, r, step, False)
            x, y = believed_position(rob, targets[t])
            behaviours.begin_approach(p, rob, t, x, y)
            mode = APPROACH
    if mode == APPROACH:
        t = rob.approach_target
        outcome = behaviours.approach(
            p, c, rob, r, cargo, targets, target_grid, events, seen, n_seen, step
        )
        if outcome == behaviours.PICKED:
            rob.mode = APPROACH  # until the pick-up completes
            mem.claimed = t
            passed(board, mem, r, t)
            x, y = believed_position(rob, targets[t])
            broadcast(p, c, board, targets, robots, PICKED_UP, r, t, x, y, step)
            register_claimer(board, mem, r)
            return
        if outcome == behaviours.NOT_THERE:  # it was taken from under its nose
            release(p, c, board, targets, robots, events, mem, r, step, False)
            mode = NEED_TARGET
    rob.mode = mode
    if mode == NEED_TARGET:
        claim_next(p, ap, c, robots, r, targets, board, events, mem, step)
        mode = rob.mode
    if behaviours.handle_obstacles(p, robots, r, near, n_near):
        return
    done = behaviours.goal_reached(p, rob)
    if mode == GO_TO_TARGET:
        if done:
            rob.mode = SEARCH_TARGET
            mem.deadline = step + ap.search_timeout_steps
            behaviours.random_goal_near(p, rob, mem.claim_x, mem.claim_y, ap.random_radius)
    elif mode == SEARCH_TARGET:
        if step >= mem.deadline:
            release(p, c, board, targets, robots, events, mem, r, step, True)
            claim_next(p, ap, c, robots, r, targets, board, events, mem, step)
        elif done:
            behaviours.random_goal_near(p, rob, mem.claim_x, mem.claim_y, ap.random_radius)
    elif mode == GO_TO_HOME:
        behaviours.bring_home(p, rob, ap.dropoff)
    elif mode == WAIT:
        if step >= mem.retry_at:
            retry_claim(p, ap, c, robots, r, targets, board, events, mem, step)
        elif done:
            behaviours.stand_still(rob)
    elif mode == PARK or mode == IDLE:
        if news_for_idle(p, c, messages, r, step):
            claim_next(p, ap, c, robots, r, targets, board, events, mem, step)
        elif mode == PARK and done:
            rob.mode = IDLE
            behaviours.stand_still(rob)


@jit
def finished(rob):
    """MMDF robots never finish for good: an idle collector may be woken by new reports."""
    return False
