"""Motion (compiled): the controllers, the kinematics of paper eq. 1, and hard contacts.

Contacts are hard and symmetric. After every robot has integrated its command, overlaps are removed
along each touching pair's normal. With ``robots.contacts = "push"`` (the default: Gazebo's rigid
bodies, one driving on pushes another out of its way) the two robots of an overlap each undo half
of it, as bodies of equal mass would: a robot driving into one standing still moves it, at half its
own speed. With ``"hold"`` each robot undoes the part of its own motion that went *into* the other
(a robot that stood still is not pushed; two robots closing on each other share the correction in
proportion to how much each approached). Tangential motion is kept, so a blocked robot stops or
slides; nothing is teleported. Walls clamp the same way. A tangle of several robots that still
overlaps after a few Jacobi passes (on threads) is settled pair by pair: Gauss-Seidel sweeps over
its robots in index order, each overlapping pair separated at once by the same shares, what a wall
keeps one robot from undoing undone by the other (a robot pushed against a wall stops the one
pushing it), until a sweep finds no overlap. Only if that has not happened after 200 sweeps do the
robots still involved keep their positions of the step before, which were overlap-free (each such
robot-step counts in the robot's ``contact_fallbacks``): the invariant "no two robots overlap, no
robot leaves the arena" holds at every step.
Polygonal walls and obstacles (``engine.arena``) hold robots the same way: a disc is moved out of a
segment along the line from its nearest point, and one still caught in a corner after a few passes
keeps its position of the step before.
"""

from __future__ import annotations

import math

from numba import prange

from .arena import clear_walls, touched_polygons
from .arena import in_nest_area as in_nest_area_of
from .codes import BACK, DRIVE, PIVOT, STOP, VELOCITY
from .geometry import clamp, wrap_angle
from .jit import jit, phase
from .rng import normal_pair
from .state import MAX_TOUCHING

_CONTACT_PASSES = 6  # Jacobi passes (on threads) before a tangle is settled pair by pair
_SETTLE_SWEEPS = 200  # most Gauss-Seidel sweeps over a tangle before the last resort
_SETTLE_SLACK = 1e-9  # m: a pair settled pair by pair ends this far apart beyond touching
_TOUCH_SLACK = 1e-6  # m: discs closer than 2 r + this are touching


# ------------------------------------------------------------------------------------- controllers
@jit
def _turn_toward(p, error):
    """Turn rate (rad/s) rotating in place toward a heading ``error`` away, without overshooting."""
    rate = min(p.turn_rate, abs(error) / p.dt)
    if error < 0.0:
        return -rate
    return rate


@jit
def command(p, rob):
    """Set the command (v, w) of robot ``rob`` from its motion mode, goal and *estimated* pose.

    DRIVE is the waypoint controller of paper eq. 2: rotate in place while the heading error exceeds
    ``heading_tolerance``, else drive at the robot's ``cruise`` speed (the cruise speed, unless a
    handling routine slows it) with w = heading_gain * error (limited). PIVOT rotates in place until
    facing the goal within ``pivot_tolerance``, then becomes DRIVE. BACK drives straight backwards
    at ``reverse_speed``. VELOCITY keeps the command the decision set (a robot driven from outside,
    ``forage.env``, which keeps it within the platform's limits).
    """
    if rob.motion == VELOCITY:
        return
    if rob.motion == STOP:
        rob.v = 0.0
        rob.w = 0.0
        return
    if rob.motion == BACK:
        rob.v = -p.reverse_speed
        rob.w = 0.0
        return
    error = wrap_angle(math.atan2(rob.goal_y - rob.est_y, rob.goal_x - rob.est_x) - rob.est_theta)
    if rob.motion == PIVOT:
        if abs(error) > p.pivot_tolerance:
            rob.v = 0.0
            rob.w = _turn_toward(p, error)
            return
        rob.motion = DRIVE
    if abs(error) > p.heading_tolerance:
        rob.v = 0.0
        rob.w = _turn_toward(p, error)
    else:
        rob.v = rob.cruise
        rob.w = clamp(p.heading_gain * error, -p.turn_rate, p.turn_rate)


@jit
def integrate(p, rob):
    """Advance the true pose by one step of the unicycle model (paper eq. 1), exact to second order
    (midpoint heading). The position is only tentative until contacts are resolved."""
    mid = rob.theta + 0.5 * rob.w * p.dt
    rob.start_x = rob.x
    rob.start_y = rob.y
    rob.x += rob.v * math.cos(mid) * p.dt
    rob.y += rob.v * math.sin(mid) * p.dt
    rob.theta = wrap_angle(rob.theta + rob.w * p.dt)


@jit
def localise(p, rob, step):
    """After the robot has moved: add the distance driven to its odometer, count steps it was held
    in place while commanded to drive (less than a quarter of its command), and update its pose
    estimate: the true pose plus its GPS-like error (a first-order Gauss-Markov process, stationary
    standard deviation ``noise.gps_std``) and its odometry drift (a random walk of standard
    deviation ``noise.odometry_drift`` per square root of metre driven). The errors change once a
    second (``fix_steps``), as GPS fixes arrive; the drift then adds the whole distance driven since.
    With both at zero the estimate is the true pose and no random number is drawn."""
    dx = rob.x - rob.start_x
    dy = rob.y - rob.start_y
    # Not math.hypot: CPython's and the C library's differ in the last bit for about 0.1% of
    # arguments, and the odometry drift feeds the estimate, hence decisions: compiled and plain
    # Python runs must agree to the bit (tests/engine/test_determinism.py).
    moved = math.sqrt(dx * dx + dy * dy)
    rob.distance += moved
    if rob.v > 0.0 and moved < 0.25 * rob.v * p.dt:
        rob.stalled += 1
    else:
        rob.stalled = 0
    rob.unfixed += moved
    if step % p.fix_steps == 0:
        if p.gps_b > 0.0:
            kick_x, kick_y = normal_pair(rob.noise_rng)
            rob.gps_x = p.gps_a * rob.gps_x + p.gps_b * kick_x
            rob.gps_y = p.gps_a * rob.gps_y + p.gps_b * kick_y
        if p.odometry_drift > 0.0 and rob.unfixed > 0.0:
            spread = p.odometry_drift * math.sqrt(rob.unfixed)
            kick_x, kick_y = normal_pair(rob.noise_rng)
            rob.drift_x += spread * kick_x
            rob.drift_y += spread * kick_y
        rob.unfixed = 0.0
    rob.est_x = rob.x + rob.gps_x + rob.drift_x
    rob.est_y = rob.y + rob.gps_y + rob.drift_y
    rob.est_theta = rob.theta


@jit
def start_estimates(p, robots):
    """Draw each robot's initial GPS-like error from its stationary distribution (if modelled)."""
    if p.gps_b <= 0.0:
        return
    std = p.gps_b / math.sqrt(1.0 - p.gps_a * p.gps_a)
    for r in range(robots.shape[0]):
        rob = robots[r]
        kick_x, kick_y = normal_pair(rob.noise_rng)
        rob.gps_x = std * kick_x
        rob.gps_y = std * kick_y
        rob.est_x = rob.x + rob.gps_x
        rob.est_y = rob.y + rob.gps_y


# ---------------------------------------------------------------------------------------- contacts
@jit
def _clamp_to_walls(p, rob):
    rob.x = clamp(rob.x, -p.reach, p.reach)
    rob.y = clamp(rob.y, -p.reach, p.reach)
    if p.n_walls > 0:
        _clear_polygon_walls(p, rob)


@jit
def _clear_polygon_walls(p, rob):
    """Walls of a polygonal boundary and of obstacles: the robot's disc is moved out of them
    (``arena.clear_walls``); in a corner it cannot get out of, it stays where it began the step."""
    if not clear_walls(p, rob, p.radius):
        rob.x = rob.start_x
        rob.y = rob.start_y


@jit
def _clear_body(p, rob, bodies, r):
    """Robot ``r``'s compact copy in ``bodies`` (see :func:`resolve_contacts`) moved out of the
    polygon walls as :func:`_clear_polygon_walls` moves its record (which is left at that place)."""
    rob.x = bodies[r, 0]
    rob.y = bodies[r, 1]
    _clear_polygon_walls(p, rob)
    bodies[r, 0] = rob.x
    bodies[r, 1] = rob.y


@jit
def _share(bodies, a, b, nx, ny):
    """The part of an overlap between robots ``a`` and ``b`` (unit normal (nx, ny) from a to b) that
    robot ``a`` undoes: in proportion to how far each moved into the other this step; if neither
    moved into the other (sliding past, an overlap can appear while moving away along the final
    normal), in proportion to how far each moved at all. A robot that stood still undoes nothing.
    ``bodies``: see :func:`resolve_contacts`."""
    dax = bodies[a, 0] - bodies[a, 2]
    day = bodies[a, 1] - bodies[a, 3]
    dbx = bodies[b, 0] - bodies[b, 2]
    dby = bodies[b, 1] - bodies[b, 3]
    approach_a = max(0.0, dax * nx + day * ny)
    approach_b = max(0.0, -dbx * nx - dby * ny)
    if approach_a + approach_b > 0.0:
        return approach_a / (approach_a + approach_b)
    moved_a = math.hypot(dax, day)
    moved_b = math.hypot(dbx, dby)
    if moved_a + moved_b > 0.0:
        return moved_a / (moved_a + moved_b)
    return 0.5


@jit
def _contact_shift(p, bodies, near, n_near, r):
    """The correction (m) robot ``r`` makes this pass, summed over the neighbours it overlaps, and
    whether it overlaps any (one Jacobi pass: every robot reads the positions of the pass start)."""
    diameter = 2.0 * p.radius
    sx = 0.0
    sy = 0.0
    overlapping = False
    for k in range(n_near[r]):
        j = near[r, k]
        dx = bodies[j, 0] - bodies[r, 0]
        dy = bodies[j, 1] - bodies[r, 1]
        d2 = dx * dx + dy * dy
        if d2 >= diameter * diameter:
            continue
        overlapping = True
        dist = math.sqrt(d2)
        if dist > 1e-12:
            nx = dx / dist
            ny = dy / dist
        else:  # exactly coincident: separate along the index order, deterministically
            nx = 1.0
            if r > j:
                nx = -1.0
            ny = 0.0
        share = 0.5 if p.push else _share(bodies, r, j, nx, ny)
        depth = diameter - dist
        sx -= nx * depth * share
        sy -= ny * depth * share
    return sx, sy, overlapping


@phase
def resolve_contacts(params, robots, near, n_near, bodies, shift, lists):
    """Remove every overlap created by this step's motion (see the module docstring).

    ``params``: the engine's (1,) PARAMS. ``near``, ``n_near``: the neighbour lists of the start
    of the step (robots moved less than the list radius since). Scratch space: ``bodies`` (N, 4)
    float64, compact copies of each robot's (x, y, start_x, start_y) in m (neighbours are met in
    no particular order and whole robot records are large); ``shift`` (N, 2) float64, the
    corrections; ``lists`` (N, 4) int64, the robots to examine in a pass, those found overlapping,
    marks, and whether each examined robot overlaps. The passes' examinations run on threads in
    the threaded loop; compacting their findings stays serial (the same order on any threads).

    The first pass examines every robot; a later pass only the robots that overlapped in the pass
    before and their neighbours: any other robot saw nothing move about it, overlapped nothing and
    would again. The corrections are therefore those of passes over every robot, to the bit. What
    the passes leave is settled (:func:`_settle`), and what that leaves goes back to where it was
    (:func:`_restore_overlapping`).
    """
    p = params[0]
    n = robots.shape[0]
    examine, found, marks, overlaps = lists[:, 0], lists[:, 1], lists[:, 2], lists[:, 3]
    for r in range(n):
        rob = robots[r]
        _clamp_to_walls(p, rob)
        bodies[r, 0] = rob.x
        bodies[r, 1] = rob.y
        bodies[r, 2] = rob.start_x
        bodies[r, 3] = rob.start_y
        examine[r] = r
        marks[r] = -1
    n_examine = n
    n_found = 0
    for attempt in range(_CONTACT_PASSES):
        for i in prange(n_examine):  # one Jacobi pass: each robot reads the pass's start only
            r = examine[i]
            sx, sy, overlapping = _contact_shift(params[0], bodies, near, n_near, r)
            shift[r, 0] = sx
            shift[r, 1] = sy
            overlaps[i] = overlapping
        n_found = 0
        for i in range(n_examine):
            if overlaps[i]:
                found[n_found] = examine[i]
                n_found += 1
        if n_found == 0:
            break
        n_examine = 0
        for i in range(n_found):  # apply the pass, and choose whom the next pass examines
            r = found[i]
            bodies[r, 0] = clamp(bodies[r, 0] + shift[r, 0], -p.reach, p.reach)
            bodies[r, 1] = clamp(bodies[r, 1] + shift[r, 1], -p.reach, p.reach)
            if p.n_walls > 0:  # pushed out of a polygonal boundary's or an obstacle's walls too
                _clear_body(p, robots[r], bodies, r)
            for k in range(-1, n_near[r]):
                j = r if k < 0 else near[r, k]
                if marks[j] != attempt:
                    marks[j] = attempt
                    examine[n_examine] = j
                    n_examine += 1
    unsettled = 0
    if n_found > 0:
        unsettled = _settle(p, robots, bodies, near, n_near, examine[:n_examine], marks, found)
    if unsettled > 0:
        _restore_overlapping(p, robots, bodies, near, n_near, found[:unsettled], marks)
    for r in range(n):
        robots[r].x = bodies[r, 0]
        robots[r].y = bodies[r, 1]


@jit
def _move_along(p, robots, bodies, r, ux, uy, amount):
    """Move robot ``r``'s body (``bodies``, see :func:`resolve_contacts`) ``amount`` m along the
    unit vector (ux, uy), kept in the arena (the square's clamp, the polygon walls); returns the
    part of the move it made along (ux, uy), m (less than ``amount`` where a wall stops it)."""
    if amount <= 0.0:
        return 0.0
    x0 = bodies[r, 0]
    y0 = bodies[r, 1]
    bodies[r, 0] = clamp(x0 + ux * amount, -p.reach, p.reach)
    bodies[r, 1] = clamp(y0 + uy * amount, -p.reach, p.reach)
    if p.n_walls > 0:
        _clear_body(p, robots[r], bodies, r)
    return (bodies[r, 0] - x0) * ux + (bodies[r, 1] - y0) * uy


@jit
def _settle_pair(p, robots, bodies, a, b):
    """Separate robots ``a`` and ``b`` if they overlap, to ``_SETTLE_SLACK`` beyond touching; True
    if they overlapped. Each undoes its share of the overlap (:func:`_contact_shift`'s: half when
    contacts push, else by approach); what a wall keeps one from undoing the other undoes, and
    what the wall then keeps the other from undoing the first (a robot pushed against a wall is
    not pushed through it: the one pushing stops)."""
    diameter = 2.0 * p.radius
    dx = bodies[b, 0] - bodies[a, 0]
    dy = bodies[b, 1] - bodies[a, 1]
    d2 = dx * dx + dy * dy
    if d2 >= diameter * diameter:
        return False
    dist = math.sqrt(d2)
    if dist > 1e-12:
        nx = dx / dist
        ny = dy / dist
    else:  # exactly coincident: separate along the index order, deterministically
        nx = 1.0 if a < b else -1.0
        ny = 0.0
    depth = diameter + _SETTLE_SLACK - dist
    share = 0.5 if p.push else _share(bodies, a, b, nx, ny)
    undone = _move_along(p, robots, bodies, a, -nx, -ny, depth * share)
    undone += _move_along(p, robots, bodies, b, nx, ny, depth - undone)
    _move_along(p, robots, bodies, a, -nx, -ny, depth - undone)
    return True


@jit
def _revisit_about(near, n_near, marks, m, r, sweep, later):
    """Robot ``m`` moved during sweep ``sweep`` at robot ``r``: mark it and its neighbours to be
    visited again, in this sweep those whose index is still to come (mark ``sweep``), else in the
    next (``sweep + 1``). Returns the first robot the next sweep must visit (``later``, lowered)."""
    for i in range(-1, n_near[m]):
        q = m if i < 0 else near[m, i]
        if q > r:
            marks[q] = sweep
        elif marks[q] != sweep + 1:
            marks[q] = sweep + 1
            later = min(later, q)
    return later


@jit
def _settle(p, robots, bodies, near, n_near, suspects, marks, left):
    """Settle the tangles the Jacobi passes left: Gauss-Seidel sweeps over the robots in index
    order, each separating robot r from every neighbour it overlaps (:func:`_settle_pair`), until
    a sweep settles nothing or ``_SETTLE_SWEEPS`` have run. As :func:`_restore_overlapping` does,
    a sweep visits only the robots that can overlap: at first the ``suspects``, then the robots
    about a pair settled, in this sweep if their index is still to come, else in the next; the
    result is that of full sweeps. Returns how many robots may still overlap (0: settled), their
    indices in ``left[:count]`` for the last resort. ``marks`` (N,) int64: scratch (marks from
    ``_CONTACT_PASSES`` on; the Jacobi passes used those below)."""
    n = bodies.shape[0]
    touching2 = (2.0 * p.radius) * (2.0 * p.radius)
    mark = _CONTACT_PASSES
    for r in suspects:
        marks[r] = mark
    first = 0
    for _ in range(_SETTLE_SWEEPS):
        later = n  # the first robot the next sweep must visit
        for r in range(first, n):
            if marks[r] != mark:
                continue
            for k in range(n_near[r]):
                b = near[r, k]
                dx = bodies[b, 0] - bodies[r, 0]
                dy = bodies[b, 1] - bodies[r, 1]
                if dx * dx + dy * dy >= touching2:  # apart, as _settle_pair would find: no call
                    continue
                if not _settle_pair(p, robots, bodies, r, b):
                    continue
                for m in (r, near[r, k]):
                    later = _revisit_about(near, n_near, marks, m, r, mark, later)
        if later == n:
            return 0
        mark += 1
        first = later
    count = 0
    for r in range(first, n):
        if marks[r] == mark:
            left[count] = r
            count += 1
    return count


@jit
def _restore(bodies, r):
    """Put robot ``r`` back at its start-of-step position; False if it was there already."""
    if bodies[r, 0] == bodies[r, 2] and bodies[r, 1] == bodies[r, 3]:
        return False
    bodies[r, 0] = bodies[r, 2]
    bodies[r, 1] = bodies[r, 3]
    return True


@jit
def _restore_overlapping(p, robots, bodies, near, n_near, suspects, marks):
    """Last resort: robots still overlapping return to their (overlap-free) start-of-step positions.

    The rule is a sweep over the robots in index order, each overlapping pair met sending both
    robots back, repeated until a sweep changes nothing; it terminates (at worst every robot is
    restored). A sweep here visits only the robots that can overlap: at first the ``suspects``
    (every robot that can overlap anything), then the neighbours of robots sent back, in this
    sweep if their index is still to come, else in the next. Robots with nothing moved about them
    would find nothing, so the result is that of full sweeps. ``marks`` (N,) int64: scratch.
    Each robot sent back adds one to its ``contact_fallbacks``.
    """
    limit = (2.0 * p.radius) ** 2 - 1e-12
    sweep = _CONTACT_PASSES + _SETTLE_SWEEPS + 1  # marks below this were set before
    for r in suspects:
        marks[r] = sweep
    first = 0
    while True:
        later = bodies.shape[0]  # the first robot the next sweep must visit
        for r in range(first, bodies.shape[0]):
            if marks[r] != sweep:
                continue
            for k in range(n_near[r]):
                j = near[r, k]
                dx = bodies[j, 0] - bodies[r, 0]
                dy = bodies[j, 1] - bodies[r, 1]
                if dx * dx + dy * dy >= limit:
                    continue
                for m in (r, j):
                    if not _restore(bodies, m):
                        continue
                    robots[m].contact_fallbacks += 1
                    later = _revisit_about(near, n_near, marks, m, r, sweep, later)
        if later == bodies.shape[0]:
            return
        sweep += 1
        first = later


@phase
def count_contacts(params, robots, near, n_near, bodies, tally):
    """Count the contacts that began this step and remember who touches whom for the next step.

    A robot-robot contact begins when two robots touch that did not touch at the end of the last
    step; a wall contact when a robot touches a wall it did not touch (each side of the square,
    bits 0-3 of ``wall_touch``; a polygonal boundary or an obstacle, as a whole, bit 4 + its
    number). Per robot, every contact it is
    part of counts; ``tally`` (4,) counts each once: [robot pairs, of which within nest_area_radius
    (pair midpoint), walls, of which within nest_area_radius]. The neighbour lists must be current.
    ``params``: the engine's (1,) PARAMS. ``bodies`` (N, 4) float64: the robots' positions (m) in
    columns 0 and 1, as :func:`resolve_contacts` leaves them (the neighbours' are read there: a
    whole robot record per neighbour missed the cache for most of this function's time).
    """
    pairs = 0
    pairs_in_nest = 0
    walls = 0
    walls_in_nest = 0
    for r in prange(robots.shape[0]):
        fresh = _contacts_of(params[0], robots, near, n_near, bodies, r)
        pairs += fresh[0]
        pairs_in_nest += fresh[1]
        walls += fresh[2]
        walls_in_nest += fresh[3]
    tally[0] += pairs
    tally[1] += pairs_in_nest
    tally[2] += walls
    tally[3] += walls_in_nest


@jit
def _contacts_of(p, robots, near, n_near, bodies, r):
    """Robot ``r``'s part of :func:`count_contacts`: its own counters and touching list updated;
    returns the contacts that began, each counted by one robot: (robot pairs, of which in the nest
    area, walls, of which in the nest area)."""
    touch2 = (2.0 * p.radius + _TOUCH_SLACK) ** 2
    wall = p.reach - _TOUCH_SLACK
    pairs = 0
    pairs_in_nest = 0
    wall_count = 0
    walls_in_nest = 0
    rob = robots[r]
    in_nest_area = in_nest_area_of(p, rob.x, rob.y)
    walls = 0
    if p.square_walls:
        if rob.x <= -wall:
            walls |= 1
        if rob.x >= wall:
            walls |= 2
        if rob.y <= -wall:
            walls |= 4
        if rob.y >= wall:
            walls |= 8
    if p.n_walls > 0:
        walls |= touched_polygons(p, rob.x, rob.y, p.radius + _TOUCH_SLACK)
    fresh_walls = walls & ~rob.wall_touch
    while fresh_walls:
        if fresh_walls & 1:
            rob.wall_contacts += 1
            wall_count += 1
            if in_nest_area:
                rob.nest_contacts += 1
                walls_in_nest += 1
        fresh_walls >>= 1
    rob.wall_touch = walls
    slot = 0
    for k in range(n_near[r]):
        j = near[r, k]
        dx = bodies[j, 0] - rob.x
        dy = bodies[j, 1] - rob.y
        if dx * dx + dy * dy > touch2:
            continue
        known = False
        for q in range(MAX_TOUCHING):
            if rob.touching[q] == j:
                known = True
        if not known:
            rob.robot_contacts += 1
            pair_in_nest = in_nest_area_of(p, rob.x + 0.5 * dx, rob.y + 0.5 * dy)
            if pair_in_nest:
                rob.nest_contacts += 1
            if r < j:
                pairs += 1
                if pair_in_nest:
                    pairs_in_nest += 1
        if slot < MAX_TOUCHING:
            rob.touching_now[slot] = j
            slot += 1
    for q in range(MAX_TOUCHING):
        rob.touching[q] = -1
        if q < slot:
            rob.touching[q] = rob.touching_now[q]
    return pairs, pairs_in_nest, wall_count, walls_in_nest
