"""The engine's side of ``decide(o, i)`` (``engine.intents``): filling robot r's observation
before its decision and carrying out its intent after it, as ``engine.dispatch`` calls them.

Carrying out, in this order: the mode and role; the messages; a new motion order; the grip; one
step of the approach (its fallback if it gives up); the obstacle episode (the algorithm's
response, on the observation's sonar reading); one step of bringing cargo home, of following the
plan or of parking, or of a random search about a point (a new goal on arrival). The
decision's checks that a plan's waypoint or lead-in is over are made here, after the step's
obstacle handling, where an engine-level decision makes them.
"""

from __future__ import annotations

from numba.core import types
from numba.extending import overload

from . import behaviours
from .arena import nearest_nest, nest_at
from .bus import send, visible
from .codes import AVOID_SIDESTEP, DRIVE, GRASPED, PIVOT, STOP, VELOCITY
from .geometry import clamp
from .intents import (
    AFTER_APPROACH,
    AFTER_OBSTACLES,
    APPROACH,
    APPROACH_KNOWN,
    APPROACHING,
    CALL_AFTER_APPROACH,
    CALL_AFTER_OBSTACLES,
    CALL_WHEN_SWEPT,
    DECIDING,
    FOLLOW,
    GOAL,
    HALT,
    HEARD,
    HOME,
    LEAD_IN,
    NOT_APPROACHING,
    NOT_THERE,
    PARK,
    PICKED,
    RELEASE,
    RELEASE_OVER_NEST,
    SEARCH_NEAR,
    SEEN,
    SPEED,
    SWEEP,
    SWEPT,
    TAKE,
    TURN,
)
from .jit import inlined, jit
from .recording import log_event
from .rules import backing_away, begin_drop_off, gripper_position, take_target, target_in_reach
from .sensors import believed_position, sees_home, sonar


@jit
def _observe_plan(p, rob, me, i):
    """The PLAN_FIELDS of robot ``rob``'s observation ``me`` (``i``: its intent)."""
    me.gave_up = behaviours.gave_up_goal(p, rob)
    me.waypoints_left = max(0, rob.wp_end - rob.wp_next)
    me.lead_in = i.motion == FOLLOW and i.target != 0


@inlined
def _observe_state(p, rob, me, i, phase):
    """What carrying out an intent may change within a step, into robot ``rob``'s observation
    ``me`` for its decision in ``phase`` (its cargo count, backing away, avoiding, goal and plan
    progress, mode and role), and lend intent ``i`` the robot's random stream, no call-back
    asked yet. :func:`observe` fills it at a step's beginning, :func:`observe_again` when the
    decision is called back."""
    me.phase = phase
    me.n_carried = rob.n_carried
    me.backing_away = backing_away(rob)
    me.avoiding = rob.avoiding
    me.goal_reached = behaviours.goal_reached(p, rob)
    me.mode = rob.mode
    me.role = rob.role
    _observe_plan(p, rob, me, i)
    i.call_back = 0
    for k in range(4):
        i.rng[k] = rob.rng[k]


@jit
def _begin_plan_order(p, view, i, rob):
    """Begin a FOLLOW (its lead-in, or its next waypoint) or PARK order."""
    if i.motion == FOLLOW and i.target != 0:
        behaviours.set_goal(p, rob, i.x, i.y, DRIVE)
    elif i.motion == PARK or not behaviours.head_for_waypoint(p, rob, view.waypoints, PIVOT):
        behaviours.go_park(p, rob)


@jit
def _follow_step(p, waypoints, i, rob):
    """A step of FOLLOW when no obstacle episode took it: its lead-in is over (ARRIVED, or its
    goal reached or given up: the mode becomes its then_mode), or the waypoint reached or given
    up is done with; the next waypoint becomes the goal (none left: park)."""
    if i.target == 0:
        if rob.wp_next >= rob.wp_end:  # parking
            return
        if not (behaviours.goal_reached(p, rob) or behaviours.gave_up_goal(p, rob)):
            return
        behaviours.pop_waypoint(rob)
    else:
        if i.target == LEAD_IN and not (
            behaviours.goal_reached(p, rob) or behaviours.gave_up_goal(p, rob)
        ):
            return
        if i.then_mode >= 0:  # the handover: the mode it follows the waypoints in
            i.mode = i.then_mode
            rob.mode = i.mode
    i.target = 0
    if not behaviours.head_for_waypoint(p, rob, waypoints, PIVOT):
        behaviours.go_park(p, rob)


@jit
def _fall_back(p, view, me, i, rob):
    """The approach gave up: resume the mode and order it interrupted (approach_or_resume)."""
    i.mode = i.else_mode
    rob.mode = i.mode
    i.motion = i.else_motion
    i.x = i.else_x
    i.y = i.else_y
    i.target = i.else_target
    i.else_motion = -1
    _new_order(p, view, me, i, rob)


@inlined
def observe(p, c, view, me, i, r, step, n_seen, completed, hears):
    """Fill ``me`` (an OBSERVATION record) with what robot ``r`` senses this step, and lend the
    robot's random stream to its intent ``i``. ``hears``: fill the messages received."""
    rob = view.robots[r]
    me.robot = r
    me.step = step
    me.time = step * p.dt
    me.x = rob.est_x
    me.y = rob.est_y
    me.theta = rob.est_theta
    me.odometer = rob.distance
    me.n_released = rob.n_released
    me.capacity = p.capacity
    me.nest_x = p.nests[rob.nest, 0]
    me.nest_y = p.nests[rob.nest, 1]
    me.nest_half = p.nests[rob.nest, 2]
    me.completed = completed
    i.begin_only = False
    me.approach = NOT_APPROACHING
    me.approached_target = -1
    if i.motion == APPROACH or i.motion == APPROACH_KNOWN:
        me.approach = APPROACHING if rob.approach_target >= 0 or completed == GRASPED else NOT_THERE
    me.sees_home = sees_home(p, rob)
    me.sonar, me.sonar_range = sonar(p, view.robots, view.hashed_xy, view.near, view.n_near, r)
    n = min(n_seen, SEEN)
    # The detections are written through the observation's array (view.observation, whose one
    # row ``me`` is): compiled with the decision called rather than inlined (loop.run_steps,
    # env's scripted robots), writes through ``me``'s array fields were lost.
    seen_x = view.observation.seen_x[0]
    seen_y = view.observation.seen_y[0]
    seen_target = view.observation.seen_target[0]
    for k in range(n):
        seen_x[k], seen_y[k] = believed_position(rob, view.targets[view.seen[k]])
        seen_target[k] = view.seen[k]
    me.n_seen = n
    me.nest = rob.nest
    me.n_heard = 0
    me.heard_first = c.window_lo
    me.heard_end = c.window_hi
    if hears:
        _hear(p, c, view.messages, me, r, step)
    _observe_state(p, rob, me, i, DECIDING)


@jit
def _hear(p, c, messages, me, r, step):
    """The messages robot ``r`` receives for the first time this step (the bus's window), from
    others, into ``me``'s heard_* fields."""
    n = 0
    for m in range(c.window_lo, c.window_hi):
        if n == HEARD:
            break
        msg = messages[m]
        if msg.sender == r or not visible(p, messages, m, r, step):
            continue
        me.heard_topic[n] = msg.topic
        me.heard_sender[n] = msg.sender
        me.heard_x[n] = msg.x
        me.heard_y[n] = msg.y
        me.heard_target[n] = msg.target
        n += 1
    me.n_heard = n


@inlined
def carry_out(p, c, view, me, i, r, step, avoidance):
    """Carry out robot ``r``'s intent ``i`` after its decision on observation ``me``: its mode,
    role and messages, a new motion order, the grip, then one step of the standing order (the
    approach, the obstacle episodes ``avoidance``, bringing cargo home, following the plan)
    (:func:`carry_out_from` the step's beginning, no call-back made)."""
    carry_out_from(p, c, view, me, i, r, step, avoidance, DECIDING)


@inlined
def carry_out_from(p, c, view, me, i, r, step, avoidance, phase):
    """Carry out robot ``r``'s intent ``i`` from where its decision in ``phase`` was made
    (intents.DECIDING: the step's beginning; else the call-back it asked for, INTENT.call_back).
    Returns the phase to call the decision back in (:func:`observe_again`), or DECIDING when the
    step is over. Called back, the decision's mode, messages and new order are carried out first,
    then the step goes on from that point: after the approach, the obstacle handling (a pick-up
    ends the step); after the obstacle handling, the standing order's step; once a sweep is over,
    the obstacle handling again, for the new order."""
    rob = view.robots[r]
    for k in range(4):
        rob.rng[k] = i.rng[k]
    rob.mode = i.mode
    rob.role = i.role
    if i.clear_plan:
        i.clear_plan = False
        rob.wp_next = rob.wp_end
    if backing_away(rob):  # the drop-off's end is the engine's
        return DECIDING
    for k in range(i.n_publish):
        t = i.publish_target[k]
        send(p, c, view, i.publish_topic[k], r, t, i.publish_x[k], i.publish_y[k], step)
        if i.publish_event[k] >= 0:
            log_event(c, view.events, step, t, i.publish_event[k], r)
    i.n_publish = 0
    c.takeovers += i.takeovers
    i.takeovers = 0
    fresh = i.fresh
    if fresh:
        i.fresh = False
        _new_order(p, view, me, i, rob)
    if phase == AFTER_OBSTACLES and fresh:  # the new order's first step is the next
        return DECIDING
    if i.begin_only:  # the order is begun: nothing more this step
        i.begin_only = False
        return DECIDING
    calls = i.call_back
    if phase == AFTER_APPROACH and me.approach == PICKED:
        return DECIDING
    if phase == DECIDING:
        bits = i.grip
        i.grip = 0
        if bits != 0 and _grip(p, c, view, rob, r, step, bits):
            return DECIDING
        if i.motion == SPEED:
            rob.motion = VELOCITY
            rob.v = clamp(i.x, -p.speed, p.speed)
            rob.w = clamp(i.y, -p.turn_rate, p.turn_rate)
            return DECIDING
        if i.motion == HALT and not calls & CALL_AFTER_OBSTACLES:
            return DECIDING
        if (i.motion == APPROACH or i.motion == APPROACH_KNOWN) and rob.approach_target >= 0:
            t = rob.approach_target
            picked = behaviours.approach(
                p,
                c,
                rob,
                r,
                view.cargo,
                view.targets,
                view.target_grid,
                view.events,
                view.seen,
                me.n_seen,
                step,
            )
            if calls & CALL_AFTER_APPROACH and picked != behaviours.APPROACHING:
                me.approach = PICKED if picked == behaviours.PICKED else NOT_THERE
                me.approached_target = t
                me.approached_x, me.approached_y = believed_position(rob, view.targets[t])
                return AFTER_APPROACH
            if picked == behaviours.PICKED:
                return DECIDING
            if picked == behaviours.NOT_THERE and i.else_motion >= 0:
                _fall_back(p, view, me, i, rob)
    if phase != AFTER_OBSTACLES:
        if behaviours.handle_obstacles_sensed(p, rob, me.sonar, me.sonar_range, avoidance):
            return DECIDING
        if calls & CALL_AFTER_OBSTACLES:
            return AFTER_OBSTACLES
    if i.motion == HOME and rob.n_carried > 0:
        behaviours.bring_home(p, rob, i.target)
    elif i.motion == FOLLOW:
        _follow_step(p, view.waypoints, i, rob)
    elif i.motion == SWEEP:
        if not behaviours.sweep_on(p, rob, view.waypoints, me.avoiding) and calls & CALL_WHEN_SWEPT:
            return SWEPT
    elif i.motion == SEARCH_NEAR and behaviours.goal_reached(p, rob):
        behaviours.random_goal_near(p, rob, i.x, i.y, i.radius)
    return DECIDING


@jit
def observe_again(p, view, me, i, r, phase):
    """Refresh ``me`` for robot ``r``'s decision called back in ``phase`` (the approach's outcome
    and target, set by :func:`carry_out_from`, stay), and lend it its random stream again."""
    _observe_state(p, view.robots[r], me, i, phase)


@jit
def _new_order(p, view, me, i, rob):
    """Begin motion order ``i.motion``."""
    if i.motion == GOAL:
        behaviours.set_goal(p, rob, i.x, i.y, DRIVE)
    elif i.motion == TURN:
        behaviours.turn_to(rob, i.x)
    elif i.motion == HALT or i.motion == SPEED:
        behaviours.stand_still(rob)
    elif i.motion == APPROACH:
        rob.approach_target = -1
        if 0 <= i.target < me.n_seen:
            behaviours.approach_in_view(p, rob, view.targets, view.seen[i.target])
    elif i.motion == APPROACH_KNOWN:
        behaviours.begin_approach(p, rob, i.target, i.x, i.y)
    elif i.motion == SEARCH_NEAR:
        behaviours.random_goal_near(p, rob, i.x, i.y, i.radius)
    elif i.motion == SWEEP:
        if i.target >= 0:
            j = view.robots[i.target]
            behaviours.begin_traversal(p, rob, view.waypoints, j.wp_begin, j.wp_plan_end, DRIVE)
        else:
            behaviours.head_for_waypoint(p, rob, view.waypoints, DRIVE)
    elif i.motion == HOME:
        if i.nearest_nest and p.n_nests > 1:
            rob.nest = nearest_nest(p, rob.est_x, rob.est_y)
        i.nearest_nest = False
        behaviours.head_home(p, rob)
    elif i.motion == FOLLOW or i.motion == PARK:
        _begin_plan_order(p, view, i, rob)


@jit
def _grip(p, c, view, rob, r, step, bits):
    """This step's grip orders; True if the robot began a grasp or a drop-off (it stands still)."""
    if bits & TAKE and rob.n_carried < p.capacity:
        t = target_in_reach(p, rob, view.targets, view.target_grid)
        if t >= 0:
            take_target(
                p, c, rob, r, view.cargo, view.targets, view.target_grid, view.events, t, step
            )
            return True
    if rob.n_carried == 0:
        return False
    drop = bits & RELEASE != 0
    if not drop and bits & RELEASE_OVER_NEST:
        gx, gy = gripper_position(p, rob)
        drop = nest_at(p, gx, gy) >= 0
    if drop:
        begin_drop_off(p, rob, False, False)
        rob.motion = STOP
        rob.v = 0.0
        rob.w = 0.0
    return drop


def avoidance_of(ap):
    """The obstacle response (codes.AVOID_*) of an algorithm whose parameters are ``ap``: its
    ``obstacle_response`` field if it has one (``contract.obstacle_response_param``), else the
    paper's side step."""
    return getattr(ap, "obstacle_response", AVOID_SIDESTEP)


@overload(avoidance_of)
def _avoidance_of_compiled(ap):
    if isinstance(ap, types.Record) and "obstacle_response" in ap.fields:
        return lambda ap: ap.obstacle_response
    return lambda ap: AVOID_SIDESTEP
