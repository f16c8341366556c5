"""Sensors in, intent out: the decision contract ``decide(o, i)``, and the engine's side of it.

Each step the engine fills robot r's observation ``o`` (what the robot senses and knows of itself:
an :class:`Observation`), calls the algorithm's ``decide(o, i)``, and carries out the intent ``i``
it leaves (robot r's :data:`INTENT` record, kept from step to step): its mode and role, the
messages to publish, a motion order, a grip. The engine does the rest as for every robot alike:
the pick-up controller's approach, bringing cargo home in the style ordered, the obstacle
episodes (the algorithm's ``AVOIDANCE``), the timed grasp and drop-off, backing away.

A decision cannot reach the world's truth: nothing in ``o`` leads to it. ``o.me`` and
``o.params`` are read-only (``running.audit`` refuses a write); the robot's own memory
(``o.memory``) and the algorithm's shared state (``o.shared``) are its own to write, and so is the
intent. Order helpers (:func:`drive_to`, :func:`approach`, :func:`go_home`, ...) write an intent.
The message log is read through the bus queries (:func:`received`, :func:`message_x`, ...): ``o.bus``
holds the engine's records they read, which a decision's own code may not (``running.audit``).
"""

from __future__ import annotations

import inspect
import math
from types import ModuleType
from typing import NamedTuple

import numpy as np
from numba.core import types
from numba.extending import overload

from . import behaviours
from .arena import nearest_nest, nest_at
from .bus import send, visible
from .codes import AVOID_SIDESTEP, DRIVE, GRASPED, PIVOT, STOP, VELOCITY
from .geometry import clamp
from .jit import jit
from .rng import normal_pair, uniform
from .rules import backing_away, begin_drop_off, gripper_position, take_target, target_in_reach
from .sensors import believed_position, sees_home, sonar

SEEN = 16  # detections in an observation, nearest first
HEARD = 16  # messages in an observation (first received this step), in the log's order
PUBLISH = 4  # messages one intent may publish

# Motion orders (INTENT.motion). An order stands until the next one.
HALT = 0  # stand still
GOAL = 1  # drive to (x, y), m
TURN = 2  # turn in place to heading x, rad
SPEED = 3  # drive at v = x (m/s), omega = y (rad/s), clipped to the platform's limits
APPROACH = (
    4  # approach detection `target` of the observation and pick it up (the pick-up controller)
)
HOME = 5  # bring the cargo home and drop it off in style `target` (codes.DROP_*)

# Grip orders (INTENT.grip, bits; one step each).
TAKE = 1  # take a target within reach of the gripper, if there is one
RELEASE = 2  # open the gripper where it is (the cargo is delivered if it falls inside a nest)
RELEASE_OVER_NEST = 4  # open it only with the gripper over a nest

# What became of an approach (OBSERVATION.approach).
NOT_APPROACHING = -1
APPROACHING = behaviours.APPROACHING
NOT_THERE = behaviours.NOT_THERE

# ------------------------------------------------------------ following the plan, parking (DDSA's)
# Orders and fields for an algorithm that follows its planned waypoints (``Plan.waypoints``, the
# robot's waypoint stack), parks when done, and resumes what it was doing when an approach finds
# nothing: DDSA's needs. Their checks come after the step's obstacle handling, where DDSA's
# engine-level decision made them. Hooks elsewhere: observe (the PLAN_FIELDS), carry_out (the
# fallback of an approach, a step of FOLLOW), _new_order (FOLLOW, PARK), approach (else_motion).
FOLLOW = 6  # follow its planned waypoints: turn in place to face the next, then drive to it; on
# arrival (within controller.goal_tolerance, m) or give-up (avoidance.give_up_after obstacle
# episodes), checked after the step's obstacle handling, that waypoint is done with and the next
# follows in the same step; with none left (OBSERVATION.waypoints_left is 0) it parks (as PARK).
# With a lead-in (follow_from) it first drives to (x, y), m, and the waypoints begin, in the mode
# the order named (INTENT.then_mode), after the obstacle handling of the step it is there or gives
# up, or, once the algorithm says it is there by a rule of its own (lead_in_done), of the first
# step no obstacle episode takes
PARK = 7  # drive to its parking place (its start position beside its nest, m) and stay there
LEAD_IN = 1  # INTENT.target of a FOLLOW order driving to (x, y) first (0: on the waypoints)
ARRIVED = 2  # INTENT.target of a FOLLOW order whose lead-in is over: the waypoints begin

PLAN_FIELDS = [
    ("gave_up", np.bool_),  # obstacles interrupted its goal avoidance.give_up_after times
    ("waypoints_left", np.int64),  # planned waypoints not done with, its goal's included (0: none)
    ("lead_in", np.bool_),  # its FOLLOW order has not yet begun on the waypoints
]
# In the INTENT: the mode the engine names as a FOLLOW's lead-in hands over, and what an approach
# ordered by approach_or_resume falls back on: the mode and the order (as INTENT's motion, x, y,
# target) it interrupted; else_motion is -1 for approach().
ELSE_FIELDS = [
    ("then_mode", np.int8),  # the mode a FOLLOW's lead-in hands over in (follow_from; -1: none)
    ("else_mode", np.int8),
    ("else_motion", np.int8),
    ("else_x", np.float64),
    ("else_y", np.float64),
    ("else_target", np.int64),
]


@jit
def follow(i):
    """Order: follow the planned waypoints from the next one not yet done with (see FOLLOW); once
    none is left, park (see PARK)."""
    i.motion = FOLLOW
    i.target = 0
    i.then_mode = -1
    i.fresh = True


@jit
def follow_from(i, x, y, mode):
    """Order: drive to (x, y), m, until there or given up (checked after the step's obstacle
    handling, from this step on), then follow the planned waypoints (see FOLLOW) in ``mode``:
    the engine names it as they begin (INTENT.then_mode)."""
    i.motion = FOLLOW
    i.target = LEAD_IN
    i.x = x
    i.y = y
    i.then_mode = mode
    i.fresh = True


@jit
def lead_in_done(i, done):
    """For a FOLLOW order still leading in (or one an approach falls back on): whether the robot
    counts as there by the algorithm's own rule (``done``: the waypoints begin after this step's
    obstacle handling, when no obstacle episode takes it), or not (it leads in on). No new order:
    an obstacle episode goes on."""
    if i.motion == FOLLOW and (i.target == LEAD_IN or i.target == ARRIVED):
        i.target = ARRIVED if done else LEAD_IN
    elif i.motion == APPROACH and i.else_motion == FOLLOW and i.else_target != 0:
        i.else_target = ARRIVED if done else LEAD_IN


@jit
def approach_or_resume(i, k):
    """Order: approach detection ``k`` of the observation and pick it up, as :func:`approach`;
    if the target is not there (the approach gives up), the engine resumes in that step, before
    the step's obstacle handling, the mode and the order the intent held when this was called,
    as a new order (its observation's approach then reads NOT_APPROACHING)."""
    mode = i.mode
    motion = i.motion
    x = i.x
    y = i.y
    target = i.target
    approach(i, k)
    i.else_mode = mode
    i.else_motion = motion
    i.else_x = x
    i.else_y = y
    i.else_target = target


@jit
def park(i):
    """Order: drive to its parking place (its start position, beside its nest) and stay there."""
    i.motion = PARK
    i.fresh = True


@jit
def _observe_plan(p, rob, me, i):
    """The PLAN_FIELDS of robot ``rob``'s observation ``me`` (``i``: its intent)."""
    me.gave_up = behaviours.gave_up_goal(p, rob)
    me.waypoints_left = max(0, rob.wp_end - rob.wp_next)
    me.lead_in = i.motion == FOLLOW and i.target != 0


@jit
def _begin_plan_order(p, view, i, rob):
    """Begin a FOLLOW (its lead-in, or its next waypoint) or PARK order."""
    if i.motion == FOLLOW and i.target != 0:
        behaviours.set_goal(p, rob, i.x, i.y, DRIVE)
    elif i.motion == PARK or not behaviours.head_for_waypoint(p, rob, view.waypoints, PIVOT):
        behaviours.go_park(p, rob)


@jit
def _follow_step(p, view, i, rob):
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
    if not behaviours.head_for_waypoint(p, rob, view.waypoints, PIVOT):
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


_f8, _i8, _i1, _b1 = np.float64, np.int64, np.int8, np.bool_

OBSERVATION = np.dtype(
    [
        ("robot", _i8),  # its index (0 .. N-1)
        ("step", _i8),
        ("time", _f8),  # s since the start
        ("x", _f8),
        ("y", _f8),  # m, where it believes it is
        ("theta", _f8),  # rad, its believed heading
        ("odometer", _f8),  # m driven
        ("n_carried", _i8),
        ("capacity", _i8),  # targets it can carry
        ("nest_x", _f8),
        ("nest_y", _f8),
        ("nest_half", _f8),  # m: its nest's centre and half side
        ("completed", _i1),  # what ended this step (codes.GRASPED ... NOTHING_ENDED)
        ("backing_away", _b1),  # the drop-off's last part: it backs away, nothing to decide
        ("approach", _i1),  # APPROACHING, NOT_THERE (gave up) or NOT_APPROACHING
        ("avoiding", _b1),  # an obstacle episode lasts (the engine drives it)
        ("goal_reached", _b1),  # within the goal tolerance of its goal
        ("sees_home", _b1),  # home tags in view
        ("sonar", _i1),  # rays nearer than the trigger distance (codes.SONAR_* bits)
        ("sonar_range", _f8),  # m, the nearest ray's range
        ("n_seen", _i8),  # detections this frame (at most SEEN)
        ("seen_x", _f8, (SEEN,)),
        ("seen_y", _f8, (SEEN,)),  # m, where it believes each detection is, nearest first
        ("n_heard", _i8),  # messages received for the first time this step (at most HEARD)
        ("heard_topic", _i8, (HEARD,)),
        ("heard_sender", _i8, (HEARD,)),
        ("heard_x", _f8, (HEARD,)),
        ("heard_y", _f8, (HEARD,)),  # m: the message's place
        ("mode", _i1),
        ("role", _i1),  # as the last intent set them
        *PLAN_FIELDS,
    ],
    align=True,
)

INTENT = np.dtype(
    [
        ("mode", _i1),
        ("role", _i1),
        ("motion", _i1),  # HALT .. HOME, FOLLOW, PARK: the standing order
        ("fresh", _b1),  # the order is new this step (the helpers set it)
        ("x", _f8),
        ("y", _f8),  # the order's numbers (see the motion orders)
        ("target", _i8),  # the order's index or style
        ("grip", _i1),  # TAKE | RELEASE | RELEASE_OVER_NEST bits, this step
        ("n_publish", _i8),
        ("publish_topic", _i8, (PUBLISH,)),
        ("publish_x", _f8, (PUBLISH,)),
        ("publish_y", _f8, (PUBLISH,)),
        ("rng", np.uint64, (4,)),  # the robot's own random stream, lent for the decision
        ("done", _b1),  # it will never act again
        ("nearest_nest", _b1),  # HOME: first make the nest nearest to it its nest (go_home_nearest)
        *ELSE_FIELDS,
    ],
    align=True,
)


class Bus(NamedTuple):
    """What the bus queries (:func:`received`, :func:`message_x`, ...) read: the engine's records,
    which a decision never reads itself (``running.audit`` refuses a read of any member)."""

    params: np.record  # the engine's PARAMS (latency, loss, blackouts, nests)
    counters: np.record  # the engine's COUNTERS (the log's length)
    messages: np.recarray  # (K,) MESSAGE: the bus log


class Observation(NamedTuple):
    """What robot r's decision receives: ``decide(o, i)``'s ``o``."""

    me: np.record  # OBSERVATION: what it senses and knows of itself this step (read-only)
    params: np.record  # its algorithm's parameters (read-only)
    memory: np.record  # its own memory (the algorithm's MEMORY): its to read and write
    shared: tuple  # what the algorithm's robots share: theirs to read and write
    bus: Bus  # the message log as this robot receives it: for the bus queries only


def takes_intent(module: ModuleType) -> bool:
    """Whether algorithm ``module`` decides by ``decide(o, i)`` (else by the engine-level
    ``decide(p, ap, c, view, r, step, n_seen, completed)``)."""
    decide = getattr(module, "decide", None)
    target = getattr(decide, "py_func", decide)
    if not callable(target):
        return False
    try:
        return len(inspect.signature(target).parameters) == 2
    except (TypeError, ValueError):
        return False


# ------------------------------------------------------------------------------ orders (for decide)
@jit
def drive_to(i, x, y):
    """Order: drive to (x, y), m (its belief's frame)."""
    i.motion = GOAL
    i.x = x
    i.y = y
    i.fresh = True


@jit
def turn_to(i, heading):
    """Order: turn in place to ``heading``, rad."""
    i.motion = TURN
    i.x = heading
    i.fresh = True


@jit
def halt(i):
    """Order: stand still."""
    i.motion = HALT
    i.fresh = True


@jit
def drive(i, v, w):
    """Order: drive at ``v`` m/s turning at ``w`` rad/s (clipped to the platform's limits), until
    told otherwise; no obstacle episodes."""
    i.motion = SPEED
    i.x = v
    i.y = w
    i.fresh = True


@jit
def approach(i, k):
    """Order: approach detection ``k`` of the observation (0: the nearest) and pick it up."""
    i.motion = APPROACH
    i.target = k
    i.else_motion = -1
    i.fresh = True


@jit
def go_home(i, style):
    """Order: bring the cargo home and drop it off in ``style`` (codes.DROP_AT_EDGE,
    DROP_PASS_OVER, DROP_ON_SIGHT)."""
    i.motion = HOME
    i.target = style
    i.nearest_nest = False
    i.fresh = True


@jit
def grip(i, bits):
    """Order, for this step: TAKE, RELEASE and/or RELEASE_OVER_NEST (bits)."""
    i.grip = bits


@jit
def publish(i, topic, x, y):
    """Publish a message of ``topic`` about the place (x, y), m; False if this step's PUBLISH
    messages are taken."""
    k = i.n_publish
    if k >= PUBLISH:
        return False
    i.publish_topic[k] = topic
    i.publish_x[k] = x
    i.publish_y[k] = y
    i.n_publish = k + 1
    return True


@jit
def random(i):
    """A uniform draw in [0, 1) from the robot's own random stream."""
    return uniform(i.rng)


@jit
def finish(i):
    """The robot will never act again (the run ends when every robot has finished)."""
    i.done = True


# ------------------------------------------------------- bus queries (for decide: read-only, o.bus)
# The log as robot o.me.robot receives it at step o.me.step: message m (an index of the log, in
# publication order) is received once it has reached the robot (the bus's latency and loss; its
# own at once). The observation's heard_* fields are what reached it this step; these queries
# answer for any message, e.g. one whose index the algorithm kept (:func:`publish_message`).
@jit
def received(o, m):
    """True if robot ``o.me.robot`` has received message ``m`` by now (its own: once sent)."""
    bus = o.bus
    if m < 0 or m >= bus.counters.messages:
        return False
    return visible(bus.params, bus.messages, m, o.me.robot, o.me.step)


@jit
def message_topic(o, m):
    """The topic of message ``m``, if the robot has received it (else -1)."""
    return o.bus.messages[m].topic if received(o, m) else -1


@jit
def message_sender(o, m):
    """The robot that published message ``m``, if the robot has received it (else -1)."""
    return o.bus.messages[m].sender if received(o, m) else -1


@jit
def message_x(o, m):
    """The place of message ``m`` (x, m), if the robot has received it (else NaN)."""
    return o.bus.messages[m].x if received(o, m) else math.nan


@jit
def message_y(o, m):
    """The place of message ``m`` (y, m), if the robot has received it (else NaN)."""
    return o.bus.messages[m].y if received(o, m) else math.nan


@jit
def message_step(o, m):
    """The step message ``m`` was published at, if the robot has received it (else -1)."""
    return o.bus.messages[m].step if received(o, m) else -1


@jit
def publish_message(o, i, topic, x, y):
    """:func:`publish`, returning the index message will have in the log (for the queries above),
    or -1 if it is not queued: this step's PUBLISH messages are taken, or the robot is backing away
    (nothing is published then). It is in the log from this step's carry_out on."""
    if o.me.backing_away:
        return -1
    k = i.n_publish
    if not publish(i, topic, x, y):
        return -1
    return o.bus.counters.messages + k


# ------------------------------------------------------------ CPFA's orders (for decide: Hecker
# & Moses 2015; a site's nest, a normal draw)
@jit
def go_home_nearest(i, style):
    """Order: :func:`go_home`, to the nest nearest to where the robot believes it is, which becomes
    its nest (MPFA's SetClosestNest; with one nest, its own)."""
    i.motion = HOME
    i.target = style
    i.nearest_nest = True
    i.fresh = True


@jit
def my_nest_nearest(o, x, y):
    """True if of the arena's nests the robot's own is the nearest to (x, y), m (the lowest index
    among equals; always, with one nest)."""
    p = o.bus.params
    if p.n_nests == 1:
        return True
    k = nearest_nest(p, x, y)
    return p.nests[k, 0] == o.me.nest_x and p.nests[k, 1] == o.me.nest_y


@jit
def normal(i):
    """A standard normal draw from the robot's own random stream."""
    return normal_pair(i.rng)[0]


# ------------------------------------------------------------------------------- the engine's side
@jit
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
    me.n_carried = rob.n_carried
    me.capacity = p.capacity
    me.nest_x = p.nests[rob.nest, 0]
    me.nest_y = p.nests[rob.nest, 1]
    me.nest_half = p.nests[rob.nest, 2]
    me.completed = completed
    me.backing_away = backing_away(rob)
    me.approach = NOT_APPROACHING
    if i.motion == APPROACH:
        me.approach = APPROACHING if rob.approach_target >= 0 or completed == GRASPED else NOT_THERE
    me.avoiding = rob.avoiding
    me.goal_reached = behaviours.goal_reached(p, rob)
    me.sees_home = sees_home(p, rob)
    me.sonar, me.sonar_range = sonar(p, view.robots, view.near, view.n_near, r)
    n = min(n_seen, SEEN)
    for k in range(n):
        me.seen_x[k], me.seen_y[k] = believed_position(rob, view.targets[view.seen[k]])
    me.n_seen = n
    me.n_heard = 0
    if hears:
        _hear(p, c, view.messages, me, r, step)
    me.mode = rob.mode
    me.role = rob.role
    _observe_plan(p, rob, me, i)
    for k in range(4):
        i.rng[k] = rob.rng[k]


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
        n += 1
    me.n_heard = n


@jit
def carry_out(p, c, view, me, i, r, step, avoidance):
    """Carry out robot ``r``'s intent ``i`` after its decision on observation ``me``: its mode,
    role and messages, a new motion order, the grip, then one step of the standing order (the
    approach, the obstacle episodes ``avoidance``, bringing cargo home, following the plan)."""
    rob = view.robots[r]
    for k in range(4):
        rob.rng[k] = i.rng[k]
    rob.mode = i.mode
    rob.role = i.role
    if backing_away(rob):  # the drop-off's end is the engine's
        return
    for k in range(i.n_publish):
        send(p, c, view, i.publish_topic[k], r, -1, i.publish_x[k], i.publish_y[k], step)
    i.n_publish = 0
    if i.fresh:
        i.fresh = False
        _new_order(p, view, me, i, rob)
    bits = i.grip
    i.grip = 0
    if _grip(p, c, view, rob, r, step, bits):
        return
    if i.motion == SPEED:
        rob.motion = VELOCITY
        rob.v = clamp(i.x, -p.speed, p.speed)
        rob.w = clamp(i.y, -p.turn_rate, p.turn_rate)
        return
    if i.motion == HALT:
        return
    if i.motion == APPROACH and rob.approach_target >= 0:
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
        if picked == behaviours.PICKED:
            return
        if picked == behaviours.NOT_THERE and i.else_motion >= 0:
            _fall_back(p, view, me, i, rob)
    if behaviours.handle_obstacles_sensed(p, rob, me.sonar, me.sonar_range, avoidance):
        return
    if i.motion == HOME and rob.n_carried > 0:
        behaviours.bring_home(p, rob, i.target)
    elif i.motion == FOLLOW:
        _follow_step(p, view, i, rob)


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
