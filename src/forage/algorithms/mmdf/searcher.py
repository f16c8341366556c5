"""MMDF's searchers under the failure takeover (``failures.takeover``): a robot that presumes a
searcher dead (silent for ``heartbeat_timeout``) searches its region in its place; a searcher that
finishes a region says so (``searched``), and the first ``takeover`` of a region stands."""

from __future__ import annotations

from ..contract import (
    CALL_WHEN_SWEPT,
    ROLE_COLLECTOR,
    ROLE_SEARCHER,
    SWEEP,
    begin_only,
    call_back,
    clear_waypoints,
    count_takeover,
    inlined,
    jit,
    message_sender,
    plan_size,
    presumed_dead_robot,
    publish_now,
    received,
    sweep,
    sweep_plan_of,
)
from .state import DECIDED, IDLE, NEED_TARGET, PARK, SEARCH, SEARCHED, TAKEOVER, WAIT


@jit
def orphan(o):
    """The region of a dead searcher that the robot should search: the first robot it presumes
    dead whose region is neither finished nor taken over (as far as it has heard); -1 if none."""
    s = o.shared
    r = o.me.robot
    for j in range(s.searched_msg.shape[0]):
        if j == r or plan_size(o, j) == 0:
            continue
        m = s.searched_msg[j]
        if m != -1 and received(o, m):
            continue
        m = s.takeover_msg[j]
        if m != -1 and received(o, m):
            continue
        if presumed_dead_robot(o, j):
            return j
    return -1


@jit
def take_over(o, i, j):
    """The robot searches dead robot ``j``'s region, all of it (where j stopped is not known)."""
    s = o.shared
    m = publish_now(o, i, TAKEOVER, j, 0.0, 0.0)
    if s.takeover_msg[j] == -1:
        s.takeover_msg[j] = m
    count_takeover(i)
    o.memory.covering = j
    i.role = ROLE_SEARCHER
    i.mode = SEARCH
    sweep_plan_of(i, j)
    begin_only(i)  # the traversal is begun: nothing more this step


@jit
def finish_search(o, i):
    """The waypoint stack is empty: the searcher becomes a collector (and, with the failure takeover
    on, tells the others the region it searched is done)."""
    mem = o.memory
    s = o.shared
    if o.params.takeover:
        done = o.me.robot if mem.covering < 0 else mem.covering
        m = publish_now(o, i, SEARCHED, done, 0.0, 0.0)
        if s.searched_msg[done] == -1:
            s.searched_msg[done] = m
        mem.covering = -1
    i.role = ROLE_COLLECTOR


@inlined
def search_step(o, i, mode):
    """The searcher's step in ``mode``: cover its region waypoint after waypoint (or a dead
    searcher's, until another robot is found to cover it); the engine sweeps, and calls the
    decision back once the sweep is over (:func:`swept`). With ``failures.takeover``, a free robot
    takes over the region of a searcher it presumes dead. Returns the mode the collector's step
    goes on in, or DECIDED when the robot's decision for this step is made."""
    me = o.me
    mem = o.memory
    if mode == SEARCH and mem.covering >= 0:  # covering for a dead robot: someone else got there?
        first = o.shared.takeover_msg[mem.covering]
        if received(o, first) and message_sender(o, first) != me.robot:
            mem.covering = -1
            i.role = ROLE_COLLECTOR
            clear_waypoints(i)
            mode = NEED_TARGET
    if mode == SEARCH:
        if i.motion != SWEEP:
            sweep(i)
        call_back(i, CALL_WHEN_SWEPT)
        return DECIDED
    return look_for_orphans(o, i, mode)


@inlined
def look_for_orphans(o, i, mode):
    """With the failure takeover on, a robot free to (needing a target, or waiting, parked or idle
    at a heartbeat) takes over the region of a searcher it presumes dead: DECIDED, else ``mode``."""
    me = o.me
    ap = o.params
    if (
        ap.takeover
        and me.n_carried == 0
        and (
            mode == NEED_TARGET
            or (
                (mode == WAIT or mode == PARK or mode == IDLE) and me.step % ap.heartbeat_steps == 0
            )
        )
    ):
        dead = orphan(o)
        if dead >= 0:
            take_over(o, i, dead)
            return DECIDED
    return mode
