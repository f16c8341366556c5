"""MMDF's collector protocol (Algorithms 1 and 2): claiming the nearest claimable target,
releasing a claim, waiting, the retries of a waiting collector, withdrawing from a conflicting
claim, and what wakes an idle collector. Its messages are published at once (``publish_now``):
the robot's own table has them for the rest of its decision, as the protocol needs; the claim
index and the sectors are read through the engine's claim queries (``engine.claims``)."""

from __future__ import annotations

import math

from ..contract import (
    CALL_AFTER_APPROACH,
    CALL_AFTER_OBSTACLES,
    CLAIMED,
    DETECTED,
    EV_CLAIMED,
    EV_MARKED_LOST,
    EV_UNCLAIMED,
    MARK_LOST,
    PICKED,
    PICKED_UP,
    T_CLAIMED,
    T_DETECTED,
    T_UNKNOWN,
    UNCLAIMED,
    approach,
    call_back,
    drive_to,
    go_home,
    halt,
    inlined,
    jit,
    message_sender,
    message_step,
    message_target,
    message_topic,
    message_x,
    message_y,
    nearest_claimable_for,
    nearest_reported_since,
    nest_of,
    news_since,
    note_now,
    park,
    publish_now,
    received,
    search_near,
    target_entry,
    wrap_angle,
)
from .routes import improve_route, route_metres
from .state import (
    APPROACH,
    GO_TO_HOME,
    GO_TO_TARGET,
    IDLE,
    NEED_TARGET,
    PARK,
    SEARCH_TARGET,
    WAIT,
)


@jit
def angle_between(a, b):
    """The smallest absolute difference of two bearings (rad), in [0, pi]."""
    return abs(wrap_angle(a - b))


@jit
def bearing_from_nest(me, x, y):
    """Bearing (rad) of the point (x, y) from the centre of the nest of the robot observed in
    ``me`` (``o.me``): the apex of the sectors it claims and respects."""
    return math.atan2(y - me.nest_y, x - me.nest_x)


@jit
def register_claimer(o, mem):
    """List the robot among the claimers (robots that have published sector messages)."""
    if not mem.is_claimer:
        mem.is_claimer = True
        s = o.shared
        tally = s.tally[0]
        s.claimers[tally.claimers] = o.me.robot
        tally.claimers += 1


@jit
def release(o, i, mem, lost):
    """Release the robot's claim (``unclaimed``), optionally noting the target lost in its table."""
    t = mem.claimed
    if t < 0:
        return
    publish_now(o, i, UNCLAIMED, t, mem.claim_x, mem.claim_y)
    note_now(o, t, EV_UNCLAIMED)
    if lost:
        publish_now(o, i, MARK_LOST, t, mem.claim_x, mem.claim_y)
        note_now(o, t, EV_MARKED_LOST)
    mem.claimed = -1
    passed(o, mem, t)


@jit
def go_wait(o, i, mem):
    """Wait for a sector to free up, out of the way: a collector nearer the nest than the inner edge
    of its own region (at least ``wait_radius``) withdraws there along its bearing; regions have
    equal areas, so waiting robots spread over the arena instead of ringing the nest."""
    me = o.me
    i.mode = WAIT
    mem.retry_at = me.step + o.params.retry_steps
    cx = me.nest_x
    cy = me.nest_y
    rho = math.hypot(me.x - cx, me.y - cy)
    if rho >= mem.wait_distance:
        halt(i)
        return
    bearing = me.theta
    if rho > 1e-9:
        bearing = math.atan2(me.y - cy, me.x - cx)
    drive_to(
        i, cx + mem.wait_distance * math.cos(bearing), cy + mem.wait_distance * math.sin(bearing)
    )


@jit
def claim(o, i, mem, t, x, y):
    """Claim target ``t``, believed at (x, y): broadcast it and head there."""
    publish_now(o, i, CLAIMED, t, x, y)
    note_now(o, t, EV_CLAIMED)
    register_claimer(o, mem)
    mem.claimed = t
    mem.claim_step = o.me.step
    mem.claim_x = x
    mem.claim_y = y
    mem.in_locked = False
    i.mode = GO_TO_TARGET
    drive_to(i, x, y)


@jit
def head_home(o, i):
    """Carry the cargo home (GO_TO_HOME) and drop it off in MMDF's style."""
    i.mode = GO_TO_HOME
    go_home(i, o.params.dropoff)


@jit
def claim_next(o, i, mem):
    """Needing a target: claim the nearest claimable one, else go home with cargo; if every target
    left lies in a sector another robot claimed, claim the nearest of them (Algorithm 2 has no
    waiting state: after a drop-off "goal = getNextTargetGoal()") or, with
    ``mmdf.when_all_locked = "wait"``, wait; with none left, park."""
    ap, s, me = o.params, o.shared, o.me
    best = s.best
    searched = False
    if ap.routes:  # capacity > 1: along the route, then home; setting out, plan a route
        if next_in_route(o, i, mem):
            return
        if me.n_carried > 0:
            head_home(o, i)
            return
        if plan_route(o, i, mem) > 0:
            return
        searched = True  # best holds that search: nothing is claimable
    if not searched:
        nearest_claimable_for(o, ap, s, me.x, me.y, True)
    t = int(best[1])
    if t >= 0:
        claim(o, i, mem, t, best[2], best[3])
    elif me.n_carried > 0:
        head_home(o, i)
    elif best[4] > 0.0 and ap.claim_in_locked:
        nearest_claimable_for(o, ap, s, me.x, me.y, False)
        t = int(best[1])
        claim(o, i, mem, t, best[2], best[3])
        mem.in_locked = True
        if ap.routes:  # a route of one
            r = me.robot
            s.route[r, 0] = t
            s.route_xy[r, 0, 0] = best[2]
            s.route_xy[r, 0, 1] = best[3]
            mem.route_len = 1
            mem.route_pos = 0
    elif best[4] > 0.0:
        mem.failed_at = me.step
        go_wait(o, i, mem)
    else:
        i.mode = PARK
        park(i)


@jit
def retry_claim(o, i, mem):
    """A waiting collector's next attempt. Its last attempt found nothing claimable, and its table
    changes only with what it sees and what reaches it, so it looks at the messages it got since
    (others' published after failed_at - latency, its own reports after failed_at): a sector message
    (a claim, a release, a pick-up, a drop-off) may have freed any target, so it searches again in
    full; new reports alone can only have made those targets claimable, so it considers just them.
    Same outcome as a full search every time, at a fraction of the cost when hundreds wait."""
    ap, s, step = o.params, o.shared, o.me.step
    unlocked, fresh, first = news_since(o, ap, s, mem.failed_at, mem.reported_at)
    if unlocked:
        claim_next(o, i, mem)
        return
    if fresh:  # the nearest claimable among the new reports
        nearest_reported_since(o, ap, s, first)
        best = s.best
        if best[1] >= 0:
            claim(o, i, mem, int(best[1]), best[2], best[3])
            return
    mem.failed_at = step
    mem.retry_at = step + ap.retry_steps


@inlined
def claim_still_stands(o, mem):
    """False if a message reaching the robot now shows its unpicked claim must go: an earlier
    conflicting claim (the same target, or either target inside the other's sector), or the target
    picked up by someone else."""
    me = o.me
    r = me.robot
    bearing = bearing_from_nest(me, mem.claim_x, mem.claim_y)
    for m in range(me.heard_first, me.heard_end):
        if not received(o, m):
            continue
        sender = message_sender(o, m)
        if sender == r:
            continue
        if nest_of(o, sender) != me.nest:
            continue  # claims for another nest lock nothing of its own
        topic = message_topic(o, m)
        target = message_target(o, m)
        if topic == PICKED_UP and target == mem.claimed:
            return False
        if topic == CLAIMED:
            sent = message_step(o, m)
            earlier = sent < mem.claim_step or (sent == mem.claim_step and sender < r)
            if earlier:
                # A claim made inside locked sectors (nothing else was left) yields only to an
                # earlier claim of the same target: the sectors it shares it knew of.
                if target == mem.claimed or (
                    not mem.in_locked
                    and angle_between(
                        bearing_from_nest(me, message_x(o, m), message_y(o, m)), bearing
                    )
                    < o.params.sector_half
                ):
                    return False
    return True


@inlined
def news_for_idle(o):
    """True if a message reaching the robot now may have made a target claimable (a new report, or
    a claim released)."""
    me = o.me
    for m in range(me.heard_first, me.heard_end):
        if received(o, m):
            topic = message_topic(o, m)
            if (topic == DETECTED or topic == UNCLAIMED) and message_sender(o, m) != me.robot:
                return True
    return False


@inlined
def alternative_in_view(o, mem):
    """Algorithm 1, lines 9-14: the detection of the claimed target if in view, else of the nearest
    UNKNOWN or DETECTED target in view (to pick up instead), else -1."""
    me = o.me
    for k in range(me.n_seen):
        if me.seen_target[k] == mem.claimed:
            return k
    for k in range(me.n_seen):
        view = target_entry(o, me.seen_target[k])[0]
        if view == T_DETECTED or view == T_UNKNOWN:
            return k
    return -1


# ------------------------------------------------------------------------ routes (capacity > 1)
@jit
def plan_route(o, i, mem):
    """Claim up to the capacity (nearest neighbour: each claim the nearest claimable target to the
    one before, the first nearest to the collector), then order them by 2-opt
    (``routes.improve_route``), and set off for the first. Returns how many targets were claimed (0: none
    claimable, and ``best`` tells whether any DETECTED target is left at all)."""
    ap, s, me = o.params, o.shared, o.me
    r = me.robot
    best = s.best
    route = s.route[r]
    xy = s.route_xy[r]
    room = me.capacity - me.n_carried
    px = me.x
    py = me.y
    k = 0
    while k < room:
        nearest_claimable_for(o, ap, s, px, py, True)
        t = int(best[1])
        if t < 0:
            break
        claim(o, i, mem, t, best[2], best[3])
        route[k] = t
        xy[k, 0] = best[2]
        xy[k, 1] = best[3]
        px = best[2]
        py = best[3]
        k += 1
    if k == 0:
        return 0
    ex = me.nest_x
    ey = me.nest_y
    mem.claim_order_m += route_metres(xy, k, me.x, me.y, ex, ey)
    improve_route(route, xy, k, me.x, me.y, ex, ey)
    mem.route_m += route_metres(xy, k, me.x, me.y, ex, ey)
    mem.routes += 1
    mem.route_len = k
    mem.route_pos = 0
    _set_off(i, mem, route[0], xy[0, 0], xy[0, 1])
    return k


@jit
def _set_off(i, mem, t, x, y):
    """Drive to route target ``t``, believed at (x, y)."""
    mem.claimed = t
    mem.claim_x = x
    mem.claim_y = y
    i.mode = GO_TO_TARGET
    drive_to(i, x, y)


@jit
def next_in_route(o, i, mem):
    """Set off for the next target of the route that is still the collector's own claim in its
    table, releasing those that no longer are. False if none is left."""
    s = o.shared
    r = o.me.robot
    while mem.route_pos < mem.route_len:
        t = s.route[r, mem.route_pos]
        view = target_entry(o, t)
        x = s.route_xy[r, mem.route_pos, 0]
        y = s.route_xy[r, mem.route_pos, 1]
        if view[0] == T_CLAIMED and view[4] == r:
            _set_off(i, mem, t, x, y)
            return True
        mem.claimed = t  # another robot's now: withdraw (release advances the route)
        mem.claim_x = x
        mem.claim_y = y
        release(o, i, mem, False)
    return False


@jit
def passed(o, mem, t):
    """Target ``t`` is done with (picked up or released): if it is the route's current one, the
    route moves on."""
    if mem.route_pos < mem.route_len and o.shared.route[o.me.robot, mem.route_pos] == t:
        mem.route_pos += 1


@jit
def drop_route(o, i, mem):
    """Release every claim of the route not reached yet (going home full, or with its route cut
    short)."""
    s = o.shared
    r = o.me.robot
    for k in range(mem.route_pos, mem.route_len):
        t = s.route[r, k]
        if t == mem.claimed:
            continue
        x = s.route_xy[r, k, 0]
        y = s.route_xy[r, k, 1]
        publish_now(o, i, UNCLAIMED, t, x, y)
        note_now(o, t, EV_UNCLAIMED)
    mem.route_pos = mem.route_len


# ------------------------------------------------------------------ the collector's step, in parts
@inlined
def collect_step(o, i, mode):
    """The collector's step in ``mode`` (Algorithm 2) up to the engine's approach step: keep or
    drop its claim, take a target in view (approach it), claim the next. The rest follows in the
    call-backs: :func:`after_approach` (picked up, or not there) and :func:`after_obstacles`."""
    mem = o.memory
    me = o.me
    travelling = mode == GO_TO_TARGET or mode == SEARCH_TARGET
    if travelling and not claim_still_stands(o, mem):
        release(o, i, mem, False)
        mode = NEED_TARGET
        travelling = False
    if travelling and me.n_carried < me.capacity:
        k = alternative_in_view(o, mem)
        if k >= 0:
            if me.seen_target[k] != mem.claimed:
                release(o, i, mem, False)
            approach(i, k)
            mode = APPROACH
    i.mode = mode
    if mode == APPROACH:  # the engine's approach step; then, picked up or not there, back here
        call_back(i, CALL_AFTER_APPROACH)
        return
    if mode == NEED_TARGET:
        claim_next(o, i, mem)
    call_back(i, CALL_AFTER_OBSTACLES)


@jit
def after_approach(o, i):
    """The approach step picked the target up (broadcast ``picked_up``; the step is over) or found
    it gone (taken from under its nose: release the claim and claim the next)."""
    me = o.me
    mem = o.memory
    if me.approach == PICKED:
        t = me.approached_target
        i.mode = APPROACH  # until the pick-up completes
        mem.claimed = t
        passed(o, mem, t)
        publish_now(o, i, PICKED_UP, t, me.approached_x, me.approached_y)
        register_claimer(o, mem)
        return
    release(o, i, mem, False)
    i.mode = NEED_TARGET
    claim_next(o, i, mem)
    call_back(i, CALL_AFTER_OBSTACLES)


@inlined
def after_obstacles(o, i):
    """After the step's obstacle handling let the robot navigate: search about a claimed target
    reached, give it up after ``search_timeout``, wait and retry, park or idle until news."""
    me = o.me
    ap = o.params
    mem = o.memory
    mode = i.mode
    done = me.goal_reached
    step = me.step
    if mode == GO_TO_TARGET:
        if done:
            i.mode = SEARCH_TARGET
            mem.deadline = step + ap.search_timeout_steps
            search_near(i, mem.claim_x, mem.claim_y, ap.random_radius)
    elif mode == SEARCH_TARGET:
        if step >= mem.deadline:
            release(o, i, mem, True)
            claim_next(o, i, mem)
        elif done:
            search_near(i, mem.claim_x, mem.claim_y, ap.random_radius)
    elif mode == WAIT:
        if step >= mem.retry_at:
            retry_claim(o, i, mem)
        elif done:
            halt(i)
    elif mode == PARK or mode == IDLE:
        if news_for_idle(o):
            claim_next(o, i, mem)
        elif mode == PARK and done:
            i.mode = IDLE
            halt(i)
