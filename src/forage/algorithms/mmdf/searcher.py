"""MMDF's searchers under the failure takeover (``failures.takeover``): a robot that presumes a
searcher dead (silent for ``heartbeat_timeout``) searches its region in its place; a searcher that
finishes a region says so (``searched``), and the first ``takeover`` of a region stands."""

from __future__ import annotations

from ...engine import behaviours
from ...engine.bus import visible
from ...engine.codes import DRIVE
from ...engine.heartbeats import count_takeover, presumed_dead
from ...engine.jit import inlined, jit
from ..contract import ROLE_COLLECTOR, ROLE_SEARCHER
from .collector import broadcast
from .state import DECIDED, IDLE, NEED_TARGET, PARK, SEARCH, SEARCHED, TAKEOVER, WAIT


@jit
def orphan(p, messages, robots, memory, r, step):
    """The region of a dead searcher that robot ``r`` should search: the first robot it presumes
    dead whose region is neither finished nor taken over (as far as r has heard); -1 if none."""
    for j in range(robots.shape[0]):
        if j == r or robots[j].wp_begin >= robots[j].wp_plan_end:
            continue
        m = memory[j].searched_msg
        if m != -1 and visible(p, messages, m, r, step):
            continue
        m = memory[j].takeover_msg
        if m != -1 and visible(p, messages, m, r, step):
            continue
        if presumed_dead(p, robots, j, r, step):
            return j
    return -1


@jit
def take_over(p, c, board, targets, robots, waypoints, memory, r, j, step):
    """Robot ``r`` searches dead robot ``j``'s region, all of it (where j stopped is not known)."""
    rob = robots[r]
    m = broadcast(p, c, board, targets, robots, TAKEOVER, r, j, 0.0, 0.0, step)
    if memory[j].takeover_msg == -1:
        memory[j].takeover_msg = m
    count_takeover(c)
    memory[r].covering = j
    rob.role = ROLE_SEARCHER
    rob.mode = SEARCH
    behaviours.begin_traversal(p, rob, waypoints, robots[j].wp_begin, robots[j].wp_plan_end, DRIVE)


@jit
def finish_search(p, ap, c, board, targets, robots, memory, r, step):
    """The waypoint stack is empty: the searcher becomes a collector (and, with the failure takeover
    on, tells the others the region it searched is done)."""
    mem = memory[r]
    if ap.takeover:
        done = r if mem.covering < 0 else mem.covering
        m = broadcast(p, c, board, targets, robots, SEARCHED, r, done, 0.0, 0.0, step)
        if memory[done].searched_msg == -1:
            memory[done].searched_msg = m
        mem.covering = -1
    robots[r].role = ROLE_COLLECTOR


@inlined
def search_step(p, ap, c, board, view, r, step, mode):
    """The searcher's step of robot ``r`` in ``mode``: cover its region waypoint after waypoint
    (or a dead searcher's, until another robot is found to cover it), then become a collector;
    with ``failures.takeover``, a free robot takes over the region of a searcher it presumes
    dead. Returns the mode the collector's step goes on in, or DECIDED when the robot's decision
    for this step is made."""
    robots, waypoints, targets = view.robots, view.waypoints, view.targets
    messages, memory, near, n_near = view.messages, view.memory, view.near, view.n_near
    rob = robots[r]
    mem = memory[r]
    if mode == SEARCH and mem.covering >= 0:  # covering for a dead robot: someone else got there?
        first = memory[mem.covering].takeover_msg
        if messages[first].sender != r and visible(p, messages, first, r, step):
            mem.covering = -1
            rob.role = ROLE_COLLECTOR
            rob.wp_next = rob.wp_end
            mode = NEED_TARGET
    if mode == SEARCH:
        response = ap.obstacle_response
        if behaviours.sweep_waypoints(p, robots, r, near, n_near, response, waypoints):
            return DECIDED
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
            return DECIDED
    return mode
