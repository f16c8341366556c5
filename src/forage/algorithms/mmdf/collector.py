"""MMDF's collector protocol (Algorithms 1 and 2): claiming the nearest claimable target,
releasing a claim, waiting, the retries of a waiting collector, withdrawing from a conflicting
claim, and what wakes an idle collector."""

from __future__ import annotations

import math

from ...engine import behaviours
from ...engine.bus import publish, target_view, visible
from ...engine.codes import (
    BACKED_AWAY,
    CLAIMED,
    DELIVERED_CARGO,
    DETECTED,
    DRIVE,
    DROPPED_CARGO,
    DROPPED_OFF,
    EV_CLAIMED,
    EV_MARKED_LOST,
    EV_UNCLAIMED,
    GRASPED,
    MARK_LOST,
    PICKED_UP,
    T_CLAIMED,
    T_DETECTED,
    T_UNKNOWN,
    UNCLAIMED,
)
from ...engine.geometry import angle_between
from ...engine.jit import inlined, jit
from ...engine.recording import log_event
from ...engine.rules import backing_away
from ...engine.sensors import believed_position
from .claims import bearing_from_nest, claimable_view, nearest_claimable
from .routes import improve_route, route_metres
from .sectors import in_locked_arc, locked_arcs, unlocks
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
def broadcast(p, c, board, targets, robots, topic, r, t, x, y, step):
    """Publish a message on the bus (``engine.bus.publish``); returns its index."""
    return publish(p, c, board.messages, targets, robots, board.reports, topic, r, t, x, y, step)


@jit
def register_claimer(board, mem, r):
    """List robot ``r`` among the claimers (robots that have published sector messages)."""
    if not mem.is_claimer:
        mem.is_claimer = True
        tally = board.tally[0]
        board.claimers[tally.claimers] = r
        tally.claimers += 1


@jit
def release(p, c, board, targets, robots, events, mem, r, step, lost):
    """Release robot ``r``'s claim (``unclaimed``), optionally noting the target lost in its table."""
    t = mem.claimed
    if t < 0:
        return
    broadcast(p, c, board, targets, robots, UNCLAIMED, r, t, mem.claim_x, mem.claim_y, step)
    log_event(c, events, step, t, EV_UNCLAIMED, r)
    if lost:
        broadcast(p, c, board, targets, robots, MARK_LOST, r, t, mem.claim_x, mem.claim_y, step)
        log_event(c, events, step, t, EV_MARKED_LOST, r)
    mem.claimed = -1
    passed(board, mem, r, t)


@jit
def go_wait(p, ap, rob, mem, step):
    """Wait for a sector to free up, out of the way: a collector nearer the nest than the inner edge
    of its own region (at least ``wait_radius``) withdraws there along its bearing; regions have
    equal areas, so waiting robots spread over the arena instead of ringing the nest."""
    rob.mode = WAIT
    mem.retry_at = step + ap.retry_steps
    cx = p.nests[rob.nest, 0]
    cy = p.nests[rob.nest, 1]
    rho = math.hypot(rob.est_x - cx, rob.est_y - cy)
    if rho >= mem.wait_distance:
        behaviours.stand_still(rob)
        return
    bearing = rob.est_theta
    if rho > 1e-9:
        bearing = math.atan2(rob.est_y - cy, rob.est_x - cx)
    behaviours.set_goal(
        p,
        rob,
        cx + mem.wait_distance * math.cos(bearing),
        cy + mem.wait_distance * math.sin(bearing),
        DRIVE,
    )


@jit
def claim(p, c, robots, r, targets, board, events, mem, t, x, y, step):
    """Claim target ``t``, believed at (x, y): broadcast it and head there."""
    rob = robots[r]
    broadcast(p, c, board, targets, robots, CLAIMED, r, t, x, y, step)
    log_event(c, events, step, t, EV_CLAIMED, r)
    register_claimer(board, mem, r)
    mem.claimed = t
    mem.claim_step = step
    mem.claim_x = x
    mem.claim_y = y
    mem.in_locked = False
    rob.mode = GO_TO_TARGET
    behaviours.set_goal(p, rob, x, y, DRIVE)


@jit
def claim_next(p, ap, c, robots, r, targets, board, events, mem, step):
    """Needing a target: claim the nearest claimable one, else go home with cargo; if every target
    left lies in a sector another robot claimed, claim the nearest of them (Algorithm 2 has no
    waiting state: after a drop-off "goal = getNextTargetGoal()") or, with
    ``mmdf.when_all_locked = "wait"``, wait; with none left, park."""
    rob = robots[r]
    best = board.best
    searched = False
    if ap.routes:  # capacity > 1: along the route, then home; setting out, plan a route
        if next_in_route(p, c, robots, r, targets, board, events, mem, step):
            return
        if rob.n_carried > 0:
            rob.mode = GO_TO_HOME
            behaviours.head_home(p, rob)
            return
        if plan_route(p, ap, c, robots, r, targets, board, events, mem, step) > 0:
            return
        searched = True  # best holds that search: nothing is claimable
    if not searched:
        nearest_claimable(p, ap, board, targets, robots, r, step, rob.est_x, rob.est_y, True)
    t = int(best[1])
    if t >= 0:
        claim(p, c, robots, r, targets, board, events, mem, t, best[2], best[3], step)
    elif rob.n_carried > 0:
        rob.mode = GO_TO_HOME
        behaviours.head_home(p, rob)
    elif best[4] > 0.0 and ap.claim_in_locked:
        nearest_claimable(p, ap, board, targets, robots, r, step, rob.est_x, rob.est_y, False)
        t = int(best[1])
        claim(p, c, robots, r, targets, board, events, mem, t, best[2], best[3], step)
        mem.in_locked = True
        if ap.routes:  # a route of one
            board.route[r, 0] = t
            board.route_xy[r, 0, 0] = best[2]
            board.route_xy[r, 0, 1] = best[3]
            mem.route_len = 1
            mem.route_pos = 0
    elif best[4] > 0.0:
        mem.failed_at = step
        go_wait(p, ap, rob, mem, step)
    else:
        rob.mode = PARK
        behaviours.go_park(p, rob)


@jit
def _first_published_after(c, messages, step):
    """Index of the first message published after ``step`` (the log is in publication order)."""
    lo = 0
    hi = c.messages
    while lo < hi:
        mid = (lo + hi) // 2
        if messages[mid].step <= step:
            lo = mid + 1
        else:
            hi = mid
    return lo


@jit
def _note_latest(messages, tally_last, tally_other, m):
    """(latest, latest from another sender) after message ``m``, given them before it."""
    if tally_last == -1 or messages[tally_last].sender == messages[m].sender:
        return m, tally_other
    return m, tally_last


@jit
def _classify_log(p, c, board, step):
    """Classify the log's messages that every robot but their senders has at ``step`` (perfect
    communication: those published at or before step - latency): note the latest report
    (``detected``) and the latest sector message that unlocks a sector, with the latest of each from
    another sender. A sector message unlocks when its sender's previous one held a lock (claimed or
    picked up): under perfect communication that previous one has reached whoever has this one, so
    it is what :func:`sectors.unlocks` finds for every robot."""
    messages = board.messages
    tally = board.tally[0]
    due = step - p.latency_steps
    m = tally.classified
    while m < c.messages and messages[m].step <= due:
        msg = messages[m]
        previous = msg.prev_same_sender
        if msg.topic == DETECTED:
            tally.report_last, tally.report_other = _note_latest(
                messages, tally.report_last, tally.report_other, m
            )
        elif previous != -1 and (
            messages[previous].topic == CLAIMED or messages[previous].topic == PICKED_UP
        ):
            tally.unlock_last, tally.unlock_other = _note_latest(
                messages, tally.unlock_last, tally.unlock_other, m
            )
        m += 1
    tally.classified = m


@jit
def _one_from_another(messages, last, other, first, r):
    """True if a classified message of a kind whose latest is ``last`` (and latest from another
    sender ``other``) lies at or after ``first`` and was sent by a robot other than ``r``."""
    return last >= first and (messages[last].sender != r or other >= first)


@jit
def _news_since(p, ap, c, board, mem, r, step, first):
    """What reached waiting robot ``r`` among the messages from ``first`` on, beyond what its last
    attempt (at ``failed_at``) knew: (a sector message that may free a sector, new reports).

    With perfect communication and ``mmdf.share_views``, every waiter has the same messages of
    others, so the log is classified once for all of them (:func:`_classify_log`) and each asks
    two questions in constant time (its own new reports: ``reported_at``). Otherwise each reads
    the messages itself."""
    messages = board.messages
    if p.perfect_comms and ap.share_views:
        _classify_log(p, c, board, step)
        tally = board.tally[0]
        unlocked = _one_from_another(messages, tally.unlock_last, tally.unlock_other, first, r)
        fresh = mem.reported_at > mem.failed_at or _one_from_another(
            messages, tally.report_last, tally.report_other, first, r
        )
        return unlocked, fresh
    fresh = False
    for m in range(first, c.messages):
        msg = messages[m]
        if not visible(p, messages, m, r, step) or (msg.sender == r and msg.step <= mem.failed_at):
            continue
        if msg.topic == DETECTED:
            fresh = True
        elif msg.topic != MARK_LOST and msg.sender != r and unlocks(p, messages, m, r, step):
            return True, fresh
    return False, fresh


@jit
def retry_claim(p, ap, c, robots, r, targets, board, events, mem, step):
    """A waiting collector's next attempt. Its last attempt found nothing claimable, and its table
    changes only with what it sees and what reaches it, so it looks at the messages it got since
    (others' published after failed_at - latency, its own reports after failed_at): a sector message
    (a claim, a release, a pick-up, a drop-off) may have freed any target, so it searches again in
    full; new reports alone can only have made those targets claimable, so it considers just them.
    Same outcome as a full search every time, at a fraction of the cost when hundreds wait."""
    messages, best = board.messages, board.best
    first = _first_published_after(c, messages, mem.failed_at - p.latency_steps)
    unlocked, fresh = _news_since(p, ap, c, board, mem, r, step, first)
    if unlocked:
        claim_next(p, ap, c, robots, r, targets, board, events, mem, step)
        return
    if fresh:  # the nearest claimable among the new reports
        rob = robots[r]
        n_merged = -1  # the locked arcs, computed once a new report passes the table check
        best[0] = math.inf
        best[1] = -1.0
        for m in range(first, c.messages):
            msg = messages[m]
            if msg.topic != DETECTED or not visible(p, messages, m, r, step):
                continue
            claimable, bx, by, report = claimable_view(
                p, ap, messages, targets, robots, msg.target, r, step
            )
            if not claimable or report != m:
                continue
            if n_merged < 0:
                n_merged, _ = locked_arcs(p, ap, board, robots, r, step)
            if not in_locked_arc(board.arcs, n_merged, bearing_from_nest(p, rob, bx, by)):
                d2 = (bx - rob.est_x) ** 2 + (by - rob.est_y) ** 2
                if d2 < best[0] or (d2 == best[0] and msg.target < best[1]):
                    best[0] = d2
                    best[1] = msg.target
                    best[2] = bx
                    best[3] = by
        if best[1] >= 0:
            claim(
                p, c, robots, r, targets, board, events, mem, int(best[1]), best[2], best[3], step
            )
            return
    mem.failed_at = step
    mem.retry_at = step + ap.retry_steps


@jit
def claim_still_stands(p, ap, c, messages, robots, mem, r, step):
    """False if a message reaching robot ``r`` now shows its unpicked claim must go: an earlier
    conflicting claim (the same target, or either target inside the other's sector), or the target
    picked up by someone else."""
    rob = robots[r]
    bearing = bearing_from_nest(p, rob, mem.claim_x, mem.claim_y)
    for m in range(c.window_lo, c.window_hi):
        msg = messages[m]
        if msg.sender == r or not visible(p, messages, m, r, step):
            continue
        if robots[msg.sender].nest != rob.nest:
            continue  # claims for another nest lock nothing of its own
        if msg.topic == PICKED_UP and msg.target == mem.claimed:
            return False
        if msg.topic == CLAIMED:
            earlier = msg.step < mem.claim_step or (msg.step == mem.claim_step and msg.sender < r)
            if earlier:
                # A claim made inside locked sectors (nothing else was left) yields only to an
                # earlier claim of the same target: the sectors it shares it knew of.
                if msg.target == mem.claimed or (
                    not mem.in_locked
                    and angle_between(bearing_from_nest(p, rob, msg.x, msg.y), bearing)
                    < ap.sector_half
                ):
                    return False
    return True


@jit
def news_for_idle(p, c, messages, r, step):
    """True if a message reaching robot ``r`` now may have made a target claimable (a new report, or
    a claim released)."""
    for m in range(c.window_lo, c.window_hi):
        msg = messages[m]
        if (msg.topic == DETECTED or msg.topic == UNCLAIMED) and msg.sender != r:
            if visible(p, messages, m, r, step):
                return True
    return False


@jit
def alternative_in_view(p, messages, targets, mem, r, step, seen, n_seen):
    """Algorithm 1, lines 9-14: the claimed target if in view, else the nearest UNKNOWN or DETECTED
    target in view (to pick up instead), else -1."""
    for k in range(n_seen):
        if seen[k] == mem.claimed:
            return seen[k]
    for k in range(n_seen):
        view = target_view(p, messages, targets, seen[k], r, step)[0]
        if view == T_DETECTED or view == T_UNKNOWN:
            return seen[k]
    return -1


# ------------------------------------------------------------------------ routes (capacity > 1)
@jit
def plan_route(p, ap, c, robots, r, targets, board, events, mem, step):
    """Claim up to the capacity (nearest neighbour: each claim the nearest claimable target to the
    one before, the first nearest to the collector), then order them by 2-opt
    (``routes.improve_route``), and set off for the first. Returns how many targets were claimed (0: none
    claimable, and ``board.best`` tells whether any DETECTED target is left at all)."""
    rob = robots[r]
    best = board.best
    route = board.route[r]
    xy = board.route_xy[r]
    room = p.capacity - rob.n_carried
    px = rob.est_x
    py = rob.est_y
    k = 0
    while k < room:
        nearest_claimable(p, ap, board, targets, robots, r, step, px, py, True)
        t = int(best[1])
        if t < 0:
            break
        claim(p, c, robots, r, targets, board, events, mem, t, best[2], best[3], step)
        route[k] = t
        xy[k, 0] = best[2]
        xy[k, 1] = best[3]
        px = best[2]
        py = best[3]
        k += 1
    if k == 0:
        return 0
    ex = p.nests[rob.nest, 0]
    ey = p.nests[rob.nest, 1]
    mem.claim_order_m += route_metres(xy, k, rob.est_x, rob.est_y, ex, ey)
    improve_route(route, xy, k, rob.est_x, rob.est_y, ex, ey)
    mem.route_m += route_metres(xy, k, rob.est_x, rob.est_y, ex, ey)
    mem.routes += 1
    mem.route_len = k
    mem.route_pos = 0
    _set_off(p, rob, mem, route[0], xy[0, 0], xy[0, 1])
    return k


@jit
def _set_off(p, rob, mem, t, x, y):
    """Drive to route target ``t``, believed at (x, y)."""
    mem.claimed = t
    mem.claim_x = x
    mem.claim_y = y
    rob.mode = GO_TO_TARGET
    behaviours.set_goal(p, rob, x, y, DRIVE)


@jit
def next_in_route(p, c, robots, r, targets, board, events, mem, step):
    """Set off for the next target of the route that is still the collector's own claim in its
    table, releasing those that no longer are. False if none is left."""
    rob = robots[r]
    while mem.route_pos < mem.route_len:
        t = board.route[r, mem.route_pos]
        view = target_view(p, board.messages, targets, t, r, step)
        x = board.route_xy[r, mem.route_pos, 0]
        y = board.route_xy[r, mem.route_pos, 1]
        if view[0] == T_CLAIMED and view[4] == r:
            _set_off(p, rob, mem, t, x, y)
            return True
        mem.claimed = t  # another robot's now: withdraw (release advances the route)
        mem.claim_x = x
        mem.claim_y = y
        release(p, c, board, targets, robots, events, mem, r, step, False)
    return False


@jit
def passed(board, mem, r, t):
    """Target ``t`` is done with (picked up or released): if it is the route's current one, the
    route moves on."""
    if mem.route_pos < mem.route_len and board.route[r, mem.route_pos] == t:
        mem.route_pos += 1


@jit
def drop_route(p, c, board, targets, robots, events, mem, r, step):
    """Release every claim of the route not reached yet (going home full, or with its route cut
    short)."""
    for k in range(mem.route_pos, mem.route_len):
        t = board.route[r, k]
        if t == mem.claimed:
            continue
        x = board.route_xy[r, k, 0]
        y = board.route_xy[r, k, 1]
        broadcast(p, c, board, targets, robots, UNCLAIMED, r, t, x, y, step)
        log_event(c, events, step, t, EV_UNCLAIMED, r)
    mem.route_pos = mem.route_len


@inlined
def end_action(p, ap, c, board, view, r, step, completed):
    """What robot ``r`` does as a timed action ends (``completed``): after the grasp, claim again
    or (full) head home, its claims left going; after the release (the engine has opened the
    gripper and backs the robot away), report what it let fall; after backing away, claim again.
    False while it still backs away (its decision for this step is then made)."""
    robots, cargo, targets, events = view.robots, view.cargo, view.targets, view.events
    rob = robots[r]
    mem = view.memory[r]
    if completed == GRASPED:
        mem.claimed = -1
        if rob.n_carried < p.capacity:
            rob.mode = NEED_TARGET
        else:
            drop_route(p, c, board, targets, robots, events, mem, r, step)  # full: claims left go
            rob.mode = GO_TO_HOME
            behaviours.head_home(p, rob)
    elif completed == DELIVERED_CARGO or completed == DROPPED_CARGO:
        for k in range(rob.n_released):
            broadcast(p, c, board, targets, robots, DROPPED_OFF, r, cargo[r, k], 0.0, 0.0, step)
        mem.route_len = 0  # the route, if any, is done
        mem.route_pos = 0
        if backing_away(rob):
            return False  # still GO_TO_HOME until it has backed away
        rob.mode = NEED_TARGET
    elif completed == BACKED_AWAY:
        rob.mode = NEED_TARGET
    return True


@inlined
def collect_step(p, ap, c, board, view, r, step, n_seen, mode):
    """The collector's step of robot ``r`` in ``mode`` (Algorithm 2): keep or drop its claim,
    take a target in view, approach and pick up, claim the next, travel, search about a claimed
    target, wait, park or idle until news."""
    robots, cargo, targets = view.robots, view.cargo, view.targets
    target_grid, messages, events, seen = view.target_grid, view.messages, view.events, view.seen
    near, n_near = view.near, view.n_near
    rob = robots[r]
    mem = view.memory[r]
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
    if behaviours.handle_obstacles(p, robots, r, near, n_near, ap.obstacle_response):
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
