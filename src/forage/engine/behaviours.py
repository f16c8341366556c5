"""Behaviours algorithms may share (compiled): a library they call, not a rule of the world.

Navigation goals, the waypoint stack, obstacle handling (SPEC section 3, paper section II), the
pick-up controller's approach to a target in view, bringing cargo home and dropping it off (the
Swarmathon code's routines, three styles), and the randomized search about a location. The
world's own rules (taking a target, releasing cargo, backing away, dying, timed actions) are in
``engine.rules``.

Functions take the robot's record ``rob`` (a row of ``robots``, read and written in place) and the
arrays they touch. Obstacle handling: on an Obstacle Detection event the robot pushes its current
goal onto a stack and drives to an alternate location to the side away from the obstacle; while
events keep coming it keeps side-stepping (pushing each side step); when the side step is reached
(or the episode is ``sidestep_timeout`` old), its goal becomes the *oldest* entry of the stack and it
resumes. Only the oldest entry is ever resumed, so the stack is stored as that entry
(``resume_x``, ``resume_y``, ``resume_motion``): the behaviour of the stack, without its dead entries.
"""

from __future__ import annotations

import math

import numpy as np

from .arena import free_point, nest_at, nest_distance
from .codes import (
    AVOID_ROTATE,
    DRIVE,
    DROP_AT_EDGE,
    DROP_ON_SIGHT,
    HOME_DRIVE,
    HOME_DRIVE_IN,
    HOME_EDGE,
    ON_GROUND,
    PIVOT,
    STOP,
)
from .geometry import clamp, distance_to_square, inside_square, to_robot_frame
from .jit import jit
from .rng import uniform
from .rules import begin_drop_off, gripper_position, take_target
from .sensors import (
    SONAR_CENTRE,
    SONAR_LEFT,
    SONAR_RIGHT,
    believed_position,
    home_in_view,
)

# Outcomes of one step of approaching a target.
APPROACHING = 0
PICKED = 1
NOT_THERE = 2

_GOAL_MARGIN = 0.02  # m: goals are kept this far inside the square a robot centre can reach


# ------------------------------------------------------------------------------------------- goals
@jit
def set_goal(p, rob, x, y, motion):
    """Give the robot a new goal (clipped to where its centre can go), to be driven to at cruise
    speed, and forget obstacle history."""
    limit = p.reach - _GOAL_MARGIN
    rob.goal_x = clamp(x, -limit, limit)
    rob.goal_y = clamp(y, -limit, limit)
    if p.n_walls > 0:
        _free_goal(p, rob)
    rob.motion = motion
    rob.cruise = p.speed
    rob.goal_episodes = 0
    rob.avoiding = False


@jit
def _free_goal(p, rob):
    """Polygonal walls and obstacles: a goal the robot cannot reach (in an obstacle, outside the
    boundary, or so near a wall that its centre cannot come within the goal tolerance of it) is
    moved to the nearest place it can reach (``engine.arena.free_point``)."""
    clearance = max(0.0, p.radius - p.goal_tolerance) + _GOAL_MARGIN
    rob.goal_x, rob.goal_y = free_point(p, rob.goal_x, rob.goal_y, clearance)


@jit
def turn_to(rob, heading):
    """Turn in place to face ``heading`` (rad; the rotation pivot controller): the goal lies far
    along it, unclipped, so that only its direction counts, even beside a wall."""
    rob.goal_x = rob.est_x + 100.0 * math.cos(heading)
    rob.goal_y = rob.est_y + 100.0 * math.sin(heading)
    rob.motion = PIVOT
    rob.goal_episodes = 0
    rob.avoiding = False


@jit
def stand_still(rob):
    rob.motion = STOP
    rob.avoiding = False


@jit
def distance_to_goal(rob):
    """Distance (m) from where the robot believes it is to its goal."""
    return math.hypot(rob.goal_x - rob.est_x, rob.goal_y - rob.est_y)


@jit
def goal_reached(p, rob):
    return distance_to_goal(rob) < p.goal_tolerance


@jit
def gave_up_goal(p, rob):
    """True if obstacles have interrupted the current goal ``give_up_after`` times (0 = never)."""
    if p.give_up_after <= 0:
        return False
    return rob.goal_episodes >= p.give_up_after


@jit
def random_goal_near(p, rob, cx, cy, radius):
    """Send the robot to a point drawn uniformly in the disc of ``radius`` about (cx, cy)."""
    angle = 2.0 * math.pi * uniform(rob.rng)
    dist = radius * math.sqrt(uniform(rob.rng))
    set_goal(p, rob, cx + dist * math.cos(angle), cy + dist * math.sin(angle), DRIVE)


@jit
def go_park(p, rob):
    """Head for the robot's parking place (its start position, beside the nest) to stop there."""
    set_goal(p, rob, rob.park_x, rob.park_y, DRIVE)


# ---------------------------------------------------------------------------------- waypoint stack
@jit
def head_for_waypoint(p, rob, waypoints, motion):
    """Make the top of the robot's waypoint stack its goal; False if the stack is empty."""
    if rob.wp_next >= rob.wp_end:
        return False
    set_goal(p, rob, waypoints[rob.wp_next, 0], waypoints[rob.wp_next, 1], motion)
    return True


@jit
def pop_waypoint(rob):
    if rob.wp_next < rob.wp_end:
        rob.wp_next += 1


# ------------------------------------------------------------------------- sweeping a search path
@jit
def _leg(rob, waypoints):
    """The leg robot ``rob`` sweeps: (x0, y0, ux, uy, length) of the line from the waypoint
    before its goal waypoint to it (m; unit direction); length 0 when the goal waypoint is the
    first of its traversal (``wp_start``: driven to, not swept) or the stack is empty."""
    k = rob.wp_next
    if k <= rob.wp_start or k >= rob.wp_end:
        return 0.0, 0.0, 1.0, 0.0, 0.0
    x0 = waypoints[k - 1, 0]
    y0 = waypoints[k - 1, 1]
    dx = waypoints[k, 0] - x0
    dy = waypoints[k, 1] - y0
    length = math.hypot(dx, dy)
    if length < 1e-9:
        return x0, y0, 1.0, 0.0, 0.0
    return x0, y0, dx / length, dy / length, length


@jit
def _next_leg(rob):
    """The goal waypoint is done with: pop it and start the next leg, nothing of it seen yet."""
    pop_waypoint(rob)
    rob.leg_seen = 0.0
    rob.leg_rejoin = -1.0


@jit
def _track(p, rob, x0, y0, ux, uy, length):
    """Extend how far along the leg the camera has covered: while the robot is on the leg (within
    the goal tolerance of its line) and faces along it, its footprint reaches ``cam_far`` ahead."""
    along = (rob.est_x - x0) * ux + (rob.est_y - y0) * uy
    across = (rob.est_x - x0) * -uy + (rob.est_y - y0) * ux
    if abs(across) > p.goal_tolerance or along < -p.goal_tolerance or along > length:
        return
    facing = math.cos(rob.est_theta) * ux + math.sin(rob.est_theta) * uy
    if facing < math.cos(p.heading_tolerance):
        return
    rob.leg_seen = max(rob.leg_seen, min(length, along + p.cam_far))


@jit
def _rejoin(p, rob, x0, y0, ux, uy, along):
    """Drive back to the point ``along`` (m) the leg, from where the sweep goes on."""
    rob.leg_rejoin = along
    set_goal(p, rob, x0 + along * ux, y0 + along * uy, DRIVE)


@jit
def _advance(p, rob, waypoints):
    """The robot gave up its goal (a waypoint or a point it was driving back to): go on one
    camera depth (``cam_far - cam_near``) further along the leg than it has covered or was driving
    back to, adding to ``rob.skipped`` whatever of the leg that leaves unseen; past the leg's end,
    on to the next leg. False if no waypoint is left."""
    x0, y0, ux, uy, length = _leg(rob, waypoints)
    if length == 0.0:  # its traversal's first waypoint cannot be reached: sweep on from the next
        _next_leg(rob)
        x0, y0, ux, uy, length = _leg(rob, waypoints)
        if rob.wp_next >= rob.wp_end:
            return False
    depth = p.cam_far - p.cam_near
    target = max(rob.leg_seen - p.cam_near, rob.leg_rejoin) + depth
    target = max(target, 0.0)
    if target + p.cam_near >= length:
        rob.skipped += max(0.0, length - rob.leg_seen)
        _next_leg(rob)
        if rob.wp_next >= rob.wp_end:
            return False
        x0, y0, ux, uy, length = _leg(rob, waypoints)
        _rejoin(p, rob, x0, y0, ux, uy, 0.0)
        return True
    rob.skipped += max(0.0, target + p.cam_near - rob.leg_seen)
    rob.leg_seen = max(rob.leg_seen, target + p.cam_near)
    _rejoin(p, rob, x0, y0, ux, uy, target)
    return True


@jit
def sweep_on(p, rob, waypoints, was_avoiding):
    """One step of robot ``rob`` sweeping its waypoint stack as a search path, leaving no part of a
    leg unseen (``mmdf``'s searchers), once the step's obstacle handling let it navigate
    (``was_avoiding``: an obstacle episode lasted as the step began): False once the stack is
    empty, else True (the step is spent).

    An obstacle episode takes the robot off its leg, so when it ends the robot drives back to the
    point of the leg up to which its camera had covered it (``leg_seen`` less the footprint's near
    edge) and turns to face the waypoint there, rather than cutting across to the waypoint. A goal
    given up after ``give_up_after`` episodes (the waypoint, or the point it was driving back to)
    is passed by one camera depth further along the leg (:func:`_advance`), which leaves nothing
    unseen the first time; what a blockage that lasts makes the robot pass over is added to
    ``rob.skipped`` (m)."""
    if rob.wp_next >= rob.wp_end:
        return False
    x0, y0, ux, uy, length = _leg(rob, waypoints)
    if was_avoiding and length > 0.0 and rob.leg_rejoin < 0.0:  # back to where the sweep stopped
        back = min(length, max(0.0, rob.leg_seen - p.cam_near))
        bx = x0 + back * ux
        by = y0 + back * uy
        if math.hypot(bx - rob.est_x, by - rob.est_y) >= p.goal_tolerance:
            _rejoin(p, rob, x0, y0, ux, uy, back)
            return True
    if rob.leg_rejoin >= 0.0:
        if goal_reached(p, rob):
            rob.leg_rejoin = -1.0
            head_for_waypoint(p, rob, waypoints, PIVOT)  # face the waypoint: sweep on from here
        elif gave_up_goal(p, rob):
            return _advance(p, rob, waypoints)
        return True
    if length > 0.0:
        _track(p, rob, x0, y0, ux, uy, length)
    if goal_reached(p, rob):
        _next_leg(rob)
        return head_for_waypoint(p, rob, waypoints, PIVOT)
    if gave_up_goal(p, rob):
        return _advance(p, rob, waypoints)
    return True


@jit
def begin_traversal(p, rob, waypoints, first, end, motion):
    """Make rows ``first`` .. ``end - 1`` of the waypoints the robot's stack, a fresh traversal
    (its first waypoint driven to, the legs after it swept), and head for the first; False if
    there are none."""
    rob.wp_next = first
    rob.wp_end = end
    rob.wp_start = first
    rob.leg_seen = 0.0
    rob.leg_rejoin = -1.0
    return head_for_waypoint(p, rob, waypoints, motion)


# ------------------------------------------------------------------------------- obstacle handling
@jit
def in_drop_off(rob):
    """True from the first sight of home tags while carrying until the cargo is released (the base
    code's drop-off state; the timed actions that follow are never decisions)."""
    return rob.n_carried > 0 and rob.home_phase != HOME_DRIVE


@jit
def handle_obstacles_sensed(p, rob, mask, nearest, response):
    """Obstacle handling for one step of robot ``rob`` on the sonar reading it took this step
    (``sensors.sonar``: side bits, nearest range in m; ``engine.intents``: its observation's):
    True while an obstacle episode lasts (the algorithm's own navigation is then suspended),
    False when it may navigate.

    An Obstacle Detection event needs a robot driving to a goal (not turning in place: a robot
    pivoting at a corner by a wall drives into nothing), a sonar ray interrupted nearer than the
    trigger distance, and that obstacle nearer than the goal. A robot held in place by contacts for
    ``stall_timeout`` while driving (which no sonar ray may show: robots jammed side by side) gets
    the same event, as if blocked straight ahead; so does a robot not carrying that drives at the
    nest with its tags in view (``avoidance.nest_is_obstacle``, see :func:`_nest_ahead`). After a
    pick-up the centre ray is ignored until it reads beyond the trigger distance
    (``avoidance.ignore_centre_after_pickup``), and during a drop-off (:func:`in_drop_off`) there
    are no events unless ``avoidance.during_dropoff``: the Swarmathon base code's rules.

    ``response`` is the algorithm's (``codes.AVOID_*``): the paper's side step
    (:func:`_side_step`) or the base code's rotation (:func:`_rotate_away`). An episode's first
    event is counted (and, within ``nest_area_radius`` of the nest centre, counted as a nest-area
    event).
    """
    if not _may_meet_obstacles(p, rob):
        return False
    return _respond(p, rob, np.int64(mask), nearest, response)


@jit
def _may_meet_obstacles(p, rob):
    """Whether the robot can have an Obstacle Detection event this step: not turning in place,
    and not dropping off (unless ``avoidance.during_dropoff``; an episode then ends)."""
    if rob.motion == STOP:
        return False
    if not p.avoid_in_dropoff and in_drop_off(rob):
        if rob.avoiding:
            _end_episode(rob)
        rob.stalled = 0
        return False
    return True


@jit
def _respond(p, rob, mask, nearest, response):
    """The obstacle response to this step's sonar reading (see :func:`handle_obstacles_sensed`)."""
    mask, nearest, nest = _obstacle_reading(p, rob, mask, nearest)
    if response == AVOID_ROTATE:
        return _rotate_away(p, rob, mask, nearest, nest)
    return _side_step(p, rob, mask, nearest)


@jit
def _obstacle_reading(p, rob, mask, nearest):
    """What the robot reads as obstacles this step, from its sonar's (side bits, nearest range
    in m): (side bits, distance in m, whether the nearest is a nest): the sonar (its centre ray
    ignored after a pick-up until it reads clear), a stall as a blocked centre, the nest ahead as
    an obstacle to a robot not carrying."""
    if rob.ignore_centre:
        if mask & SONAR_CENTRE:
            mask &= ~SONAR_CENTRE
            if mask == 0:
                nearest = p.sonar_range
        else:
            rob.ignore_centre = False
    if p.stall_steps > 0 and rob.stalled >= p.stall_steps:
        mask |= SONAR_CENTRE
        nearest = 0.0
        rob.stalled = 0
    nest = False
    if p.nest_obstacle and rob.n_carried == 0 and rob.v > 0.0:
        nest_mask, nest_range = _nest_ahead(p, rob)
        if nest_mask != 0 and nest_range < nearest:
            mask |= nest_mask
            nearest = nest_range
            nest = True
    return mask, nearest, nest


@jit
def _begin_episode(p, rob):
    """An obstacle episode begins: save the goal (the oldest entry of the stack) and count it."""
    rob.avoiding = True
    rob.rotating = False
    rob.resume_x = rob.goal_x
    rob.resume_y = rob.goal_y
    rob.resume_motion = rob.motion
    rob.sidestep_left = p.sidestep_steps
    rob.goal_episodes += 1
    rob.obstacle_events += 1
    if nest_distance(p, rob.x, rob.y) <= p.nest_area_radius:
        rob.nest_obstacle_events += 1


@jit
def _end_episode(rob):
    """The episode is over: resume the oldest saved goal."""
    rob.avoiding = False
    rob.rotating = False
    rob.goal_x = rob.resume_x
    rob.goal_y = rob.resume_y
    rob.motion = rob.resume_motion


@jit
def _episode_goes_on(p, rob):
    """An episode's step toward its side step (or its waypoint ahead): True while it lasts; it
    ends, the oldest goal resumed, when that goal is reached or ``sidestep_timeout`` after it was
    set. False if there is no episode."""
    if not rob.avoiding:
        return False
    rob.sidestep_left -= 1
    if goal_reached(p, rob) or rob.sidestep_left <= 0:
        _end_episode(rob)
        return False
    return True


@jit
def _side_step(p, rob, mask, nearest):
    """The paper's response (section II): on each event a new side step from where the robot is,
    except while it is turning in place toward its side step (re-planning then, each time its
    turning sonar sweeps past an obstacle, would leave it spinning in a crowd). The episode ends
    when a side step is reached or ``sidestep_timeout`` after it began."""
    driving = rob.v > 0.0  # last step's command
    if mask != 0 and nearest < distance_to_goal(rob) and driving:
        if not rob.avoiding:
            _begin_episode(p, rob)
        # Side-step away from the obstacle: to the right unless only the right ray is blocked.
        turn = -p.sidestep_angle
        if (mask & SONAR_RIGHT) and not (mask & SONAR_LEFT):
            turn = p.sidestep_angle
        _goal_ahead(p, rob, rob.est_theta + turn, p.sidestep_distance)
    return _episode_goes_on(p, rob)


@jit
def _rotate_away(p, rob, mask, nearest, nest):
    """The Swarmathon base code's response (``ObstacleController``, SwarmBaseCode-ROS @0ee11c3): on
    an event the robot rotates in place (clockwise; away from the side of the nest for the nest)
    until no ray has read under the trigger distance for ``rotate_clear_time``, then drives to a
    waypoint ``rotate_forward`` straight ahead; an event on the way rotates it again. The episode
    ends at that waypoint (or ``sidestep_timeout`` after the robot began driving to it)."""
    if rob.avoiding and rob.rotating:
        if mask != 0 and nearest < math.hypot(rob.resume_x - rob.est_x, rob.resume_y - rob.est_y):
            rob.clear_steps = 0
        else:
            rob.clear_steps += 1
        if rob.clear_steps > 0 and rob.clear_steps >= p.rotate_clear_steps:
            if p.rotate_forward <= 0.0:
                _end_episode(rob)
                return False
            rob.rotating = False
            rob.sidestep_left = p.sidestep_steps
            _goal_ahead(p, rob, rob.est_theta, p.rotate_forward)
        else:
            _spin(rob)
        return True
    if mask != 0 and nearest < distance_to_goal(rob) and rob.v > 0.0:
        if not rob.avoiding:
            _begin_episode(p, rob)
        rob.rotating = True
        rob.clear_steps = 0
        # Physical obstacles: always the same way (-K_angular); the nest: away from its side.
        rob.rotate_dir = 1.0 if nest and (mask & SONAR_RIGHT) else -1.0
        _spin(rob)
        return True
    return _episode_goes_on(p, rob)


@jit
def _spin(rob):
    """Turn in place in the episode's direction (toward a heading a right angle round, re-set
    each step, so that it turns at the full turn rate)."""
    heading = rob.est_theta + rob.rotate_dir * 0.5 * math.pi
    rob.goal_x = rob.est_x + 100.0 * math.cos(heading)
    rob.goal_y = rob.est_y + 100.0 * math.sin(heading)
    rob.motion = PIVOT


@jit
def _goal_ahead(p, rob, heading, distance):
    """Drive to the point ``distance`` (m) from the robot along ``heading`` (rad), clipped to
    where its centre can go."""
    limit = p.reach - _GOAL_MARGIN
    rob.goal_x = clamp(rob.est_x + distance * math.cos(heading), -limit, limit)
    rob.goal_y = clamp(rob.est_y + distance * math.sin(heading), -limit, limit)
    if p.n_walls > 0:
        _free_goal(p, rob)
    rob.motion = DRIVE


@jit
def _nest_ahead(p, rob):
    """A nest as an obstacle (the Swarmathon base code turns a rover that is not carrying away
    from the nest tags it sees): (side bits, distance) as a sonar reading would give them, when the
    robot's centre is outside the nests, home tags of a nest are in its camera's view and its goal
    lies beyond that nest (a goal inside a nest, or nearer than the nest, is let through); else
    (0, inf). The side is where the nest centre lies relative to the robot's heading."""
    if nest_at(p, rob.x, rob.y) >= 0 or nest_at(p, rob.goal_x, rob.goal_y) >= 0:
        return 0, math.inf
    k = home_in_view(p, rob.x, rob.y, rob.theta)
    if k < 0:
        return 0, math.inf
    cx = p.nests[k, 0]
    cy = p.nests[k, 1]
    distance = distance_to_square(rob.x - cx, rob.y - cy, p.nests[k, 2])
    if distance >= distance_to_goal(rob):
        return 0, math.inf
    left = to_robot_frame(rob.x, rob.y, rob.theta, cx, cy)[1]
    return (SONAR_LEFT if left > 0.0 else SONAR_RIGHT), distance


# ------------------------------------------------------------------------------ pick-up, drop-off
@jit
def begin_approach(p, rob, t, x, y):
    """Start driving to target ``t``, believed to be at (x, y)."""
    rob.approach_target = t
    rob.approach_x = x
    rob.approach_y = y
    set_goal(p, rob, x, y, DRIVE)


@jit
def approach_in_view(p, rob, targets, t):
    """Start driving to target ``t``, in view: believed where the camera shows it, at its offset
    from the robot added to the robot's own belief of where it is."""
    x, y = believed_position(rob, targets[t])
    begin_approach(p, rob, t, x, y)


@jit
def approach(p, c, rob, r, cargo, targets, target_grid, events, seen, n_seen, step):
    """One step of approaching the robot's target: pick it up when the gripper reaches it (PICKED),
    give up when the robot is where it believed the target to be and it is not there (NOT_THERE),
    else keep going (APPROACHING), steering on the camera's view of it while it is in sight."""
    t = rob.approach_target
    tgt = targets[t]
    if tgt.state == ON_GROUND and rob.n_carried < p.capacity:
        gx, gy = gripper_position(p, rob)
        if math.hypot(tgt.x - gx, tgt.y - gy) <= p.pickup_radius:
            rob.approach_target = -1
            take_target(p, c, rob, r, cargo, targets, target_grid, events, t, step)
            return PICKED
    for k in range(n_seen):
        if seen[k] == t:  # re-aim where the camera sees it, relative to the robot's own estimate
            rob.approach_x, rob.approach_y = believed_position(rob, tgt)
            if rob.avoiding:
                rob.resume_x = rob.approach_x
                rob.resume_y = rob.approach_y
            else:
                rob.goal_x = rob.approach_x
                rob.goal_y = rob.approach_y
    # The slow final approach of the Swarmathon pick-up controller: speed in proportion to the
    # distance, approach_speed per metre, between approach_min_speed and approach_speed.
    ahead = math.hypot(rob.approach_x - rob.est_x, rob.approach_y - rob.est_y)
    rob.cruise = clamp(p.approach_speed * ahead, p.approach_min_speed, p.approach_speed)
    if rob.avoiding:
        return APPROACHING
    gx = rob.est_x + p.gripper_offset * math.cos(rob.est_theta)
    gy = rob.est_y + p.gripper_offset * math.sin(rob.est_theta)
    if (
        math.hypot(rob.approach_x - gx, rob.approach_y - gy) < p.pickup_radius
        or math.hypot(rob.approach_x - rob.est_x, rob.approach_y - rob.est_y) < p.goal_tolerance
    ):
        rob.approach_target = -1
        return NOT_THERE
    return APPROACHING


@jit
def _begin_drop_off(p, rob, moving, anywhere):
    """The drop-off begins (``engine.rules.begin_drop_off``, ending by backing away), the robot
    standing still or, if ``moving``, driving on as it was; ``anywhere``: its cargo counts wherever
    it falls."""
    begin_drop_off(p, rob, anywhere, True)
    if not moving:
        stand_still(rob)


@jit
def head_home(p, rob):
    """Start bringing cargo home: drive to the centre of its nest (``rob.nest``)."""
    rob.home_phase = HOME_DRIVE
    rob.home_nest = rob.nest
    set_goal(p, rob, p.nests[rob.nest, 0], p.nests[rob.nest, 1], DRIVE)


@jit
def bring_home(p, rob, style):
    """One step of bringing cargo home (after :func:`head_home`); True when the drop-off begins.

    Driving to its nest's centre, the robot watches for home tags (of any nest: the first it sees
    is where it drops); at the centre without them in view it searches randomly about it. What it
    does on first sight is its drop-off ``style``:

    * DROP_AT_EDGE (MMDF, Algorithm 1 line 8): the shortest way to put its gripper just inside the
      nest edge (``dropoff_inset`` inside it), where it stops and drops;
    * DROP_PASS_OVER (DDSA, the base code's DropOffController): it aligns on the nest centre and
      drives in at ``dropoff_drive_speed``; with its gripper over the nest, once home tags have
      been out of view for ``dropoff_pass_steps`` ("passed over": the footprint lies inside the
      nest, whose border carries the tags) or its gripper has passed the centre (on a line where
      the footprint never loses the border, it would otherwise carry the cube out of the nest), it
      drops, driving on;
    * DROP_ON_SIGHT (a what-if): it drops where it is.

    The rest is the engine's: the gripper opens after ``release_steps`` (the decision is told
    DELIVERED_CARGO or DROPPED_CARGO) and the robot backs away until ``dropoff_steps`` have passed
    (BACKED_AWAY; ``engine.rules.backing_away`` is true meanwhile).
    """
    seen = home_in_view(p, rob.x, rob.y, rob.theta)
    sees = seen >= 0
    if rob.home_phase == HOME_DRIVE:
        if sees:
            rob.home_nest = seen  # the tags in view are home: whichever nest they belong to
            cx = p.nests[seen, 0]
            cy = p.nests[seen, 1]
            half = p.nests[seen, 2]
            if style == DROP_ON_SIGHT:
                _begin_drop_off(p, rob, False, True)
                return True
            # The camera shows where the nest is relative to the robot: aim in the robot's own
            # frame of belief (its estimate plus that offset), as it does at targets.
            if style == DROP_AT_EDGE:
                inner = half - p.dropoff_inset
                aim_x = cx + clamp(rob.x - cx, -inner, inner)
                aim_y = cy + clamp(rob.y - cy, -inner, inner)
                rob.home_phase = HOME_EDGE
            else:  # aligned on the centre, aiming a nest's width beyond it: it drives on over
                rx = rob.x - cx
                ry = rob.y - cy
                scale = -2.0 * half / max(math.hypot(rx, ry), 1e-9)
                aim_x, aim_y = cx + rx * scale, cy + ry * scale
                rob.home_phase = HOME_DRIVE_IN
                rob.tags_unseen = 0
            set_goal(p, rob, rob.est_x + aim_x - rob.x, rob.est_y + aim_y - rob.y, DRIVE)
            if rob.home_phase == HOME_DRIVE_IN:
                rob.cruise = p.dropoff_drive_speed
        elif goal_reached(p, rob):
            k = rob.home_nest
            random_goal_near(p, rob, p.nests[k, 0], p.nests[k, 1], p.home_search_radius)
        return False
    cx = p.nests[rob.home_nest, 0]
    cy = p.nests[rob.home_nest, 1]
    half = p.nests[rob.home_nest, 2]
    if rob.home_phase == HOME_EDGE:
        gx, gy = gripper_position(p, rob)
        if inside_square(gx - cx, gy - cy, half - p.dropoff_inset):
            _begin_drop_off(p, rob, False, False)
            return True
        if goal_reached(p, rob):  # pushed off its line (an obstacle): look for the tags again
            head_home(p, rob)
        return False
    if sees:
        rob.tags_unseen = 0
    else:
        rob.tags_unseen += 1
    gx, gy = gripper_position(p, rob)
    if inside_square(gx - cx, gy - cy, half):
        over_centre = (gx - cx) * math.cos(rob.theta) + (gy - cy) * math.sin(rob.theta) >= 0.0
        if rob.tags_unseen >= p.dropoff_pass_steps or over_centre:
            _begin_drop_off(p, rob, True, False)
            return True
    elif goal_reached(p, rob):  # pushed off its line (an obstacle) and past the nest: again
        head_home(p, rob)
    return False
