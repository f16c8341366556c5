"""Sensors in, intent out: the decision contract ``decide(o, i)`` (the engine's side of it is
``engine.execution``).

Each step the engine fills robot r's observation ``o`` (what the robot senses and knows of itself:
an :class:`Observation`), calls the algorithm's ``decide(o, i)``, and carries out the intent ``i``
it leaves (robot r's :data:`INTENT` record, kept from step to step): its mode and role, the
messages to publish, a motion order, a grip. The engine does the rest as for every robot alike:
the pick-up controller's approach, bringing cargo home in the style ordered, the obstacle
episodes (the algorithm's ``obstacle_response``), the timed grasp and drop-off, backing away.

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

from . import behaviours
from .arena import nearest_nest
from .bus import known, target_view, visible
from .bus import publish as bus_publish
from .heartbeats import presumed_dead
from .jit import jit
from .recording import log_event
from .rng import normal_pair, uniform

SEEN = 64  # detections in an observation, nearest first (camera.max_targets by default)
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
APPROACH_KNOWN = 8  # approach target `target`, believed at (x, y), m (known by message, not in
# view), and pick it up (the pick-up controller, as APPROACH)
SEARCH_NEAR = 9  # search randomly about (x, y), m: drive to a point drawn uniformly in the disc of
# radius INTENT.radius, m, about it, and on arrival (checked after the step's obstacle handling)
# to the next one, until told otherwise
SWEEP = 10  # sweep the waypoint stack as a search path, leaving no part of a leg unseen: after an
# obstacle episode back to where the camera stopped covering the leg, a goal given up passed by a
# camera depth (behaviours.sweep_on); INTENT.target: the robot whose planned waypoints it sweeps,
# all of them (-1: its own stack, from the next waypoint); with none left it stands
# (OBSERVATION.waypoints_left is 0 from the next step on)

# Grip orders (INTENT.grip, bits; one step each).
TAKE = 1  # take a target within reach of the gripper, if there is one
RELEASE = 2  # open the gripper where it is (the cargo is delivered if it falls inside a nest)
RELEASE_OVER_NEST = 4  # open it only with the gripper over a nest

# What became of an approach (OBSERVATION.approach).
NOT_APPROACHING = -1
APPROACHING = behaviours.APPROACHING
NOT_THERE = behaviours.NOT_THERE
PICKED = 3  # (only in a decision called back after the approach: it picked the target up)

# Call-backs (INTENT.call_back bits, this step only) and the phase a decision is made in
# (OBSERVATION.phase). A decision may ask the engine to call it again within the step, at a point
# of its carrying out where an engine-level decision makes rules of its own: after the approach
# step, if the approach picked up or gave up (OBSERVATION.approach says which, approached_* what);
# after the obstacle handling, if it lets the robot navigate (before the standing order's step);
# once a SWEEP is over. Called back, its mode, messages and new order are carried out, and the
# step goes on from that point (after a pick-up it is over; after a sweep the new order meets the
# obstacle handling). begin_only(i): a new order is begun, and nothing more is done this step.
DECIDING = 0  # the step's decision
CALL_AFTER_APPROACH = 1
CALL_AFTER_OBSTACLES = 2
CALL_WHEN_SWEPT = 4
AFTER_APPROACH = CALL_AFTER_APPROACH
AFTER_OBSTACLES = CALL_AFTER_OBSTACLES
SWEPT = CALL_WHEN_SWEPT

# ------------------------------------------------------------------- following the plan, parking
# Orders and fields for an algorithm that follows its planned waypoints (``Plan.waypoints``, the
# robot's waypoint stack), parks when done, and resumes what it was doing when an approach finds
# nothing (DDSA does all three). Their checks come after the step's obstacle handling, where an
# engine-level decision makes them (engine.execution: observe fills the PLAN_FIELDS; carry_out
# begins FOLLOW and PARK, steps FOLLOW, and makes an approach's fallback).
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
        ("n_released", _i8),  # targets its last release let go (released_target names them)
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
        ("seen_target", _i8, (SEEN,)),  # each detection's target id (its tag, as messages name it)
        ("seen_x", _f8, (SEEN,)),
        ("seen_y", _f8, (SEEN,)),  # m, where it believes each detection is, nearest first
        ("n_heard", _i8),  # messages received for the first time this step (at most HEARD)
        ("heard_topic", _i8, (HEARD,)),
        ("heard_sender", _i8, (HEARD,)),
        ("heard_x", _f8, (HEARD,)),
        ("heard_y", _f8, (HEARD,)),  # m: the message's place
        ("heard_target", _i8, (HEARD,)),  # the target the message is about (-1: none)
        # The log indices heard_first .. heard_end - 1: the messages that reach robots for the
        # first time this step (the bus's window, its own and those lost to it included: read them
        # with received and the message_* queries, beyond HEARD)
        ("heard_first", _i8),
        ("heard_end", _i8),
        ("nest", _i8),  # its nest's index (as nest_of names other robots')
        ("mode", _i1),
        ("role", _i1),  # as the last intent set them
        ("phase", _i1),  # DECIDING, or the call-back this decision is made in (AFTER_APPROACH ...)
        ("approached_target", _i8),  # AFTER_APPROACH: the target picked up or given up
        ("approached_x", _f8),
        ("approached_y", _f8),  # m: where the robot believes it is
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
        ("publish_target", _i8, (PUBLISH,)),  # the target each is about (-1: none; publish_about)
        ("publish_event", _i8, (PUBLISH,)),  # the event (codes.EV_*) each notes (-1: none)
        ("takeovers", _i8),  # takeovers of a dead robot's work to count this step (count_takeover)
        ("radius", _f8),  # m: SEARCH_NEAR's disc
        ("call_back", _i1),  # CALL_* bits: where to call the decision again this step
        ("begin_only", _b1),  # the new order is begun, nothing more this step (begin_only)
        ("clear_plan", _b1),  # done with the waypoint stack (clear_waypoints)
        ("rng", np.uint64, (4,)),  # the robot's own random stream, lent for the decision
        ("done", _b1),  # it will never act again
        ("nearest_nest", _b1),  # HOME: first make the nest nearest to it its nest (go_home_nearest)
        *ELSE_FIELDS,
    ],
    align=True,
)


class Bus(NamedTuple):
    """What the bus queries (:func:`received`, :func:`message_x`, :func:`target_entry`,
    :func:`presumed_dead_robot`, ...) read: the engine's records, which a decision never reads
    itself (``running.audit`` refuses a read of any member)."""

    params: np.record  # the engine's PARAMS (latency, loss, blackouts, nests)
    counters: np.record  # the engine's COUNTERS (the log's length)
    messages: np.recarray  # (K,) MESSAGE: the bus log
    targets: np.recarray  # (M,) TARGET: for the target-table queries (each target's messages)
    robots: np.recarray  # (N,) ROBOT: for the heartbeat, nest and plan queries
    cargo: np.ndarray  # (N, capacity) int64: for released_target
    reports: tuple  # (report_heads, report_rings): the polar index of reports (publish_now)
    events: np.recarray  # (E,) EVENT: the target event log (note_now)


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
    return publish_about(i, topic, -1, x, y)


@jit
def publish_about(i, topic, t, x, y):
    """:func:`publish`, about target ``t`` (an id as messages and OBSERVATION.seen_target name
    targets; -1: none), e.g. a report of a target in view; False if this step's PUBLISH messages
    are taken."""
    k = i.n_publish
    if k >= PUBLISH:
        return False
    i.publish_topic[k] = topic
    i.publish_target[k] = t
    i.publish_event[k] = -1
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
def message_target(o, m):
    """The target message ``m`` is about, if the robot has received it (else -1; -1 also for a
    message about no target)."""
    return o.bus.messages[m].target if received(o, m) else -1


@jit
def message_step(o, m):
    """The step message ``m`` was published at, if the robot has received it (else -1)."""
    return o.bus.messages[m].step if received(o, m) else -1


@jit
def publish_message(o, i, topic, x, y):
    """:func:`publish`, returning the index message will have in the log (for the queries above),
    or -1 if it is not queued: this step's PUBLISH messages are taken, or the robot is backing away
    (nothing is published then). It is in the log from this step's carry_out on."""
    return publish_message_about(o, i, topic, -1, x, y)


@jit
def publish_message_about(o, i, topic, t, x, y):
    """:func:`publish_message`, about target ``t`` (:func:`publish_about`)."""
    if o.me.backing_away:
        return -1
    k = i.n_publish
    if not publish_about(i, topic, t, x, y):
        return -1
    return o.bus.counters.messages + k


# ------------------------------------------- several nests, normal draws (CPFA's, for decide)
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


# ------------------------------------------------- orders and queries of targets known by message
@jit
def approach_known(i, t, x, y):
    """Order: approach target ``t``, believed at (x, y), m (known by message: it need not be in
    view), and pick it up (APPROACH_KNOWN); the observation's approach tells what became of it,
    as for :func:`approach`."""
    i.motion = APPROACH_KNOWN
    i.target = t
    i.x = x
    i.y = y
    i.else_motion = -1
    i.fresh = True


@jit
def search_near(i, x, y, radius):
    """Order: search randomly about (x, y), m, within ``radius``, m (SEARCH_NEAR): the goal is a
    point drawn uniformly in that disc (from the robot's own random stream), and a new one each time
    the robot gets there (checked after the step's obstacle handling)."""
    i.motion = SEARCH_NEAR
    i.x = x
    i.y = y
    i.radius = radius
    i.fresh = True


@jit
def target_entry(o, t):
    """The robot's table entry of target ``t`` as the messages it has received make it (SPEC's
    target table): (state codes.T_*, believed x, believed y (m; NaN if UNKNOWN), defining report
    (the message index of its first detection or claim received; -1: none), holder (the robot whose
    claim stands or who carries it; -1: none)). Claims are ordered by publication step, then robot
    id: the earliest stands."""
    bus = o.bus
    return target_view(bus.params, bus.messages, bus.targets, t, o.me.robot, o.me.step)


@jit
def target_known(o, t):
    """True if the robot's table has target ``t`` as anything but UNKNOWN (the same answer as
    ``target_entry(o, t)[0] != T_UNKNOWN``, sooner)."""
    bus = o.bus
    return known(bus.params, bus.messages, bus.targets, t, o.me.robot, o.me.step)


@jit
def presumed_dead_robot(o, j):
    """True if the robot has heard no heartbeat from robot ``j`` for ``failures.heartbeat_timeout``
    (never itself)."""
    bus = o.bus
    return presumed_dead(bus.params, bus.robots, j, o.me.robot, o.me.step)


@jit
def nest_of(o, j):
    """The index of robot ``j``'s nest (robots know one another's nests: each announces it)."""
    return o.bus.robots[j].nest


@jit
def note_event(i, kind):
    """The message this intent published last (:func:`publish_about`) also notes event ``kind``
    (codes.EV_*: a claim, a release, a target marked lost) about its target in the run's target
    event log, as it is sent. False if it has published nothing this step."""
    k = i.n_publish
    if k == 0:
        return False
    i.publish_event[k - 1] = kind
    return True


@jit
def released_target(o, k):
    """The id of the k-th target (0 .. o.me.n_released - 1) the robot's last release let go."""
    return o.bus.cargo[o.me.robot, k]


# ------------------------------------------------------ sweeping a plan, taking over a robot's work
@jit
def sweep(i):
    """Order: sweep the waypoint stack from its next waypoint on as a search path (SWEEP), heading
    for that waypoint first."""
    i.motion = SWEEP
    i.target = -1
    i.fresh = True


@jit
def sweep_plan_of(i, j):
    """Order: sweep robot ``j``'s planned waypoints, all of them, as a search path (SWEEP): they
    become the robot's stack (e.g. a dead robot's region, where it stopped being unknown)."""
    i.motion = SWEEP
    i.target = j
    i.fresh = True


@jit
def plan_size(o, j):
    """How many waypoints the plan gave robot ``j`` (0: none)."""
    rob = o.bus.robots[j]
    return max(0, rob.wp_plan_end - rob.wp_begin)


@jit
def count_takeover(i):
    """Count, in the run's metrics, that the robot took over the work of one it presumes dead."""
    i.takeovers += 1


# ------------------------------------------------------------------ call-backs, publishing at once
@jit
def call_back(i, bits):
    """Ask to be called again this step at the points ``bits`` name (CALL_AFTER_APPROACH,
    CALL_AFTER_OBSTACLES, CALL_WHEN_SWEPT): the call-backs of the decision being made; a decision
    called back asks again for what it wants next."""
    i.call_back = bits


@jit
def begin_only(i):
    """The new order is begun, and nothing more is done this step (no obstacle handling, no step
    of the order)."""
    i.begin_only = True


@jit
def publish_now(o, i, topic, t, x, y):
    """Publish a message of ``topic`` about target ``t`` (-1: none) and the place (x, y), m, at
    once: it is in the log (and the robot's own table) when this returns, its index returned, as
    an engine-level decision's messages are; others receive it as any message. Sent even while the
    robot backs away (a release's report)."""
    bus = o.bus
    return bus_publish(
        bus.params,
        bus.counters,
        bus.messages,
        bus.targets,
        bus.robots,
        bus.reports,
        topic,
        o.me.robot,
        t,
        x,
        y,
        o.me.step,
    )


@jit
def note_now(o, t, kind):
    """Note event ``kind`` (codes.EV_*) about target ``t`` in the run's target event log, at once."""
    bus = o.bus
    log_event(bus.counters, bus.events, o.me.step, t, kind, o.me.robot)


@jit
def clear_waypoints(i):
    """The robot is done with its waypoint stack (what is left of it is dropped:
    OBSERVATION.waypoints_left reads 0), as the intent is carried out."""
    i.clear_plan = True
