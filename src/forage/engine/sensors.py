"""What a robot senses (compiled): the target camera, home tags and the three-ray sonar.

Sensors read the *true* world (positions of targets, robots, walls, obstacles and nests) relative to the robot's true
pose: they measure geometry, they do not know where the robot thinks it is. The robot spatial hash
used by the sonar and by contacts also lives here.
"""

from __future__ import annotations

import math

from numba import prange

from .arena import ray_to_segments, wall_within
from .geometry import (
    in_trapezoid,
    ray_hits_disc,
    ray_to_walls,
    segment_meets_trapezoid,
    to_robot_frame,
)
from .jit import jit, phase

SONAR_LEFT = 1
SONAR_CENTRE = 2
SONAR_RIGHT = 4
_ALL_RAYS = SONAR_LEFT | SONAR_CENTRE | SONAR_RIGHT
_RAY_BITS = (SONAR_LEFT, SONAR_CENTRE, SONAR_RIGHT)


# ------------------------------------------------------------------------------- robot spatial hash
@jit
def _bucket(p, cx, cy):
    """The robot hash's bucket of cell (cx, cy): column cx's place by Fibonacci hashing (the top
    log2(buckets) of the low 32 bits of cx x 2^32 / golden ratio, which spreads neighbouring
    columns over the whole table for any table size), plus cy. The cells of a column follow each
    other, so that a cell's column of three neighbours is one run of buckets."""
    column = ((cx * 2654435769) & 0xFFFFFFFF) >> p.robot_shift
    return (column + cy) & p.robot_mask


@jit
def build_robot_grid(p, robots, buckets, order, slot_xy, slot_cells, hashed_xy):
    """Counting sort of the robots (by true position) into the hash ``buckets`` (B + 1,), robot ids
    sorted by bucket into ``order`` (N,); each robot's cell is stored in its record. The slots of
    the sort also get compact copies of each robot's position, ``slot_xy`` (N, 2) float64 (m), and
    cell, ``slot_cells`` (N, 2) int64, so that scanning a bucket reads contiguous memory rather
    than whole robot records; ``hashed_xy`` (N, 2) float64 gets the positions by robot id, for the
    sensors that look at a robot's neighbours (:func:`sonar`)."""
    n = robots.shape[0]
    buckets[:] = 0
    for r in range(n):
        rob = robots[r]
        hashed_xy[r, 0] = rob.x
        hashed_xy[r, 1] = rob.y
        rob.cell_x = int(math.floor(rob.x / p.robot_cell))
        rob.cell_y = int(math.floor(rob.y / p.robot_cell))
        buckets[_bucket(p, rob.cell_x, rob.cell_y)] += 1
    total = 0
    for b in range(p.robot_mask + 1):  # exclusive prefix sum: buckets[b] = first slot of bucket b
        count = buckets[b]
        buckets[b] = total
        total += count
    for r in range(n):  # place robots; buckets[b] advances to the end of bucket b
        rob = robots[r]
        b = _bucket(p, rob.cell_x, rob.cell_y)
        slot = buckets[b]
        order[slot] = r
        slot_xy[slot, 0] = rob.x
        slot_xy[slot, 1] = rob.y
        slot_cells[slot, 0] = rob.cell_x
        slot_cells[slot, 1] = rob.cell_y
        buckets[b] += 1
    for b in range(p.robot_mask + 1, 0, -1):  # shift back: buckets[b] = first slot of bucket b
        buckets[b] = buckets[b - 1]
    buckets[0] = 0


@phase
def find_neighbours(params, buckets, order, slot_xy, slot_cells, near, n_near):
    """For every robot, the other robots within ``p.robot_cell`` of it (true positions, as hashed
    by :func:`build_robot_grid`): their ids in ``near[r, :n_near[r]]``. Everything that interacts
    within one step (sonar rays that can fire, contacts) is among them. ``near`` is (N, K) with K
    large enough for the densest packing of discs (see ``state.neighbour_capacity``).

    ``params``: the engine's (1,) PARAMS. Robots are taken in the hash's order, so that robots of
    one cell, which scan the same buckets, follow each other (the buckets stay in cache). Each
    column of three neighbouring cells is one run of slots (see :func:`_bucket`); each list is in
    the order of the scan (column by column, cell by cell, robot ids rising).
    """
    cell2 = params[0].robot_cell * params[0].robot_cell
    table = params[0].robot_mask + 1  # buckets
    for slot in prange(order.shape[0]):
        r = order[slot]
        x = slot_xy[slot, 0]
        y = slot_xy[slot, 1]
        cy = slot_cells[slot, 1]
        count = 0
        for dx in range(-1, 2):
            cx = slot_cells[slot, 0] + dx
            b = _bucket(params[0], cx, cy - 1)
            # The column's run of three buckets; where it wraps round the table's end, its rest
            # is at the table's beginning (else that part is empty: buckets[0] is 0).
            for part in range(2):
                first = buckets[b] if part == 0 else 0
                end = buckets[min(b + 3, table)] if part == 0 else buckets[max(0, b + 3 - table)]
                for k in range(first, end):
                    if slot_cells[k, 0] != cx or abs(slot_cells[k, 1] - cy) > 1:
                        continue
                    if (slot_xy[k, 0] - x) ** 2 + (slot_xy[k, 1] - y) ** 2 <= cell2:
                        j = order[k]
                        if j != r:
                            near[r, count] = j
                            count += 1
        n_near[r] = count


# ------------------------------------------------------------------------------------------ camera
@jit
def camera(p, targets, target_grid, x, y, theta, seen, seen_d2):
    """Targets on the ground inside the camera trapezoid of a robot at (x, y, theta).

    Writes up to ``p.cam_max`` target ids to ``seen``, nearest (to the robot centre) first, with their
    squared distances in ``seen_d2``; returns how many.
    """
    c = math.cos(theta)
    s = math.sin(theta)
    xmin = math.inf
    xmax = -math.inf
    ymin = math.inf
    ymax = -math.inf
    for corner in range(4):
        ahead = p.cam_near if corner < 2 else p.cam_far
        half = p.cam_near_half if corner < 2 else p.cam_far_half
        left = half if corner % 2 == 0 else -half
        wx = x + c * ahead - s * left
        wy = y + s * ahead + c * left
        xmin = min(xmin, wx)
        xmax = max(xmax, wx)
        ymin = min(ymin, wy)
        ymax = max(ymax, wy)
    g = p.grid_n
    size = p.grid_size
    origin = -p.arena_half
    ix0 = max(0, int((xmin - origin) / size))
    ix1 = min(g - 1, int((xmax - origin) / size))
    iy0 = max(0, int((ymin - origin) / size))
    iy1 = min(g - 1, int((ymax - origin) / size))
    n = 0
    for iy in range(iy0, iy1 + 1):
        for ix in range(ix0, ix1 + 1):
            t = target_grid[iy * g + ix]
            while t != -1:
                dx = targets[t].x - x
                dy = targets[t].y - y
                if in_trapezoid(
                    c * dx + s * dy,
                    c * dy - s * dx,
                    p.cam_near,
                    p.cam_far,
                    p.cam_near_half,
                    p.cam_far_half,
                ):
                    n = insert_nearest(seen, seen_d2, n, p.cam_max, t, dx * dx + dy * dy)
                t = targets[t].grid_next
    return n


@jit
def insert_nearest(ids, d2s, n, capacity, t, d2):
    """Insert (t, d2) into the sorted prefix ids[:n] (ties by id), keeping at most ``capacity``."""
    if n == capacity and (d2 > d2s[n - 1] or (d2 == d2s[n - 1] and t > ids[n - 1])):
        return n
    k = n if n < capacity else capacity - 1
    while k > 0 and (d2s[k - 1] > d2 or (d2s[k - 1] == d2 and ids[k - 1] > t)):
        ids[k] = ids[k - 1]
        d2s[k] = d2s[k - 1]
        k -= 1
    ids[k] = t
    d2s[k] = d2
    return n + 1 if n < capacity else n


@jit
def _sees_nest(p, k, x, y, theta):
    """True if the border of nest ``k`` (its home tags) meets the camera footprint."""
    cx = p.nests[k, 0]
    cy = p.nests[k, 1]
    h = p.nests[k, 2]
    for edge in range(4):
        if edge == 0:
            x0, y0, x1, y1 = -h, -h, h, -h
        elif edge == 1:
            x0, y0, x1, y1 = h, -h, h, h
        elif edge == 2:
            x0, y0, x1, y1 = h, h, -h, h
        else:
            x0, y0, x1, y1 = -h, h, -h, -h
        a0, l0 = to_robot_frame(x - cx, y - cy, theta, x0, y0)
        a1, l1 = to_robot_frame(x - cx, y - cy, theta, x1, y1)
        if segment_meets_trapezoid(
            a0, l0, a1, l1, p.cam_near, p.cam_far, p.cam_near_half, p.cam_far_half
        ):
            return True
    return False


@jit
def home_in_view(p, x, y, theta):
    """The nest whose border (home tags) meets the camera footprint of a robot at (x, y, theta),
    the nearest if several; -1 if none. Nests too far for the footprint to reach are skipped."""
    reach = math.hypot(p.cam_far, max(p.cam_far_half, p.cam_near_half))
    seen = -1
    seen_d2 = math.inf
    for k in range(p.n_nests):
        d2 = (x - p.nests[k, 0]) ** 2 + (y - p.nests[k, 1]) ** 2
        limit = reach + 1.4142135623730951 * p.nests[k, 2] + 1e-9
        if d2 > limit * limit or d2 >= seen_d2:
            continue
        if _sees_nest(p, k, x, y, theta):
            seen = k
            seen_d2 = d2
    return seen


@jit
def sees_home(p, rob):
    """True if robot ``rob``'s camera sees home tags (a nest's border meets its footprint)."""
    return home_in_view(p, rob.x, rob.y, rob.theta) >= 0


@jit
def believed_position(rob, tgt):
    """Where robot ``rob`` places target ``tgt`` it sees (m): the camera's offset of the target from
    the robot, added to the robot's own estimate of where it is."""
    return rob.est_x + tgt.x - rob.x, rob.est_y + tgt.y - rob.y


# ------------------------------------------------------------------------------------------- sonar
@jit
def _ray_directions(p, theta):
    """The unit directions of the sonar's three rays (left, centre, right) of a robot heading
    ``theta`` (rad): (x components, y components)."""
    dxs = (math.cos(theta + p.sonar_side), math.cos(theta), math.cos(theta - p.sonar_side))
    dys = (math.sin(theta + p.sonar_side), math.sin(theta), math.sin(theta - p.sonar_side))
    return dxs, dys


@jit
def _wall_range(p, x, y, dx, dy):
    """Range (m) along the unit ray (dx, dy) from (x, y) to the nearest wall (the square's, the
    boundary's or an obstacle's), at most ``sonar_range``."""
    d = p.sonar_range
    if p.square_walls:
        d = min(d, ray_to_walls(x, y, dx, dy, p.arena_half))
    if p.n_walls > 0:
        d = ray_to_segments(p, x, y, dx, dy, d)
    return d


@jit
def sonar(p, robots, hashed_xy, near, n_near, r):
    """The three sonar rays of robot ``r``: (bitmask of rays nearer than the trigger distance,
    nearest range over the rays in m). Rays start at the robot centre and stop at walls and at the
    discs of the robot's neighbours (``near``, ``n_near``: see :func:`find_neighbours`; their
    positions read in ``hashed_xy``, (N, 2) m, see :func:`build_robot_grid`: robots have not
    moved since, and a whole record read per neighbour missed the cache in crowds).

    Each ray's range is the nearest of its wall range (the square's, the boundary's or an
    obstacle's, at most ``sonar_range``) and its hits on the neighbours' discs. The three rays go
    through the neighbours together, and a neighbour too far to change the reading is passed over
    without tracing a ray (in a crowd, most are once the nearest has interrupted every ray)."""
    x = robots[r].x
    y = robots[r].y
    theta = robots[r].theta
    wall_margin = p.arena_half - p.sonar_trigger
    walls_far = not p.square_walls or (abs(x) < wall_margin and abs(y) < wall_margin)
    if p.n_walls > 0 and walls_far:
        walls_far = not wall_within(p, x, y, p.sonar_trigger)
    if n_near[r] == 0 and walls_far:
        return 0, p.sonar_range  # nothing within the trigger distance: no ray can fire
    dxs, dys = _ray_directions(p, theta)
    mask = 0
    nearest = p.sonar_range
    for ray in range(3):
        wall = _wall_range(p, x, y, dxs[ray], dys[ray])
        if wall < p.sonar_trigger:
            mask |= _RAY_BITS[ray]
        nearest = min(nearest, wall)
    for i in range(n_near[r]):
        # A neighbour changes the reading only if a ray meets it nearer than the nearest range
        # yet, or nearer than the trigger distance on a ray not yet interrupted; no ray meets it
        # nearer than its centre's distance less its radius (the margin covers rounding).
        reach = nearest if mask == _ALL_RAYS else max(nearest, p.sonar_trigger)
        reach += p.radius + 1e-9
        j = near[r, i]
        cx = hashed_xy[j, 0]
        cy = hashed_xy[j, 1]
        if (cx - x) ** 2 + (cy - y) ** 2 > reach * reach:
            continue
        for ray in range(3):
            hit = ray_hits_disc(x, y, dxs[ray], dys[ray], cx, cy, p.radius)
            if hit < 0.0:
                continue
            if hit < p.sonar_trigger:
                mask |= _RAY_BITS[ray]
            nearest = min(nearest, hit)
    return mask, nearest


_SCAN_ALL_BELOW = 64  # robots: fewer than this, a full sonar range scan tests every robot


@jit
def sonar_ranges(p, robots, buckets, order, slot_xy, slot_cells, r, out, at):
    """The range (m) of each of robot ``r``'s three sonar rays (left, centre, right) over the
    whole ``sonar_range`` (walls and every robot's disc, not only its neighbours), into
    ``out[at : at + 3]``. Uses the robot hash in crowds (``buckets``, ``order`` and its compact
    copies ``slot_xy``, ``slot_cells``, as :func:`build_robot_grid` left them)."""
    x = robots[r].x
    y = robots[r].y
    theta = robots[r].theta
    dxs, dys = _ray_directions(p, theta)
    for k in range(3):
        out[at + k] = _wall_range(p, x, y, dxs[k], dys[k])
    n = robots.shape[0]
    if n < _SCAN_ALL_BELOW:
        for j in range(n):
            if j != r:
                _rays_meet_disc(p, x, y, dxs, dys, robots[j].x, robots[j].y, out, at)
        return
    reach = p.sonar_range + p.radius
    cx0 = int(math.floor((x - reach) / p.robot_cell))
    cx1 = int(math.floor((x + reach) / p.robot_cell))
    cy0 = int(math.floor((y - reach) / p.robot_cell))
    cy1 = int(math.floor((y + reach) / p.robot_cell))
    for cx in range(cx0, cx1 + 1):
        for cy in range(cy0, cy1 + 1):
            b = _bucket(p, cx, cy)
            for slot in range(buckets[b], buckets[b + 1]):
                if slot_cells[slot, 0] == cx and slot_cells[slot, 1] == cy and order[slot] != r:
                    ox = slot_xy[slot, 0]
                    oy = slot_xy[slot, 1]
                    _rays_meet_disc(p, x, y, dxs, dys, ox, oy, out, at)


@jit
def _rays_meet_disc(p, x, y, dxs, dys, cx, cy, out, at):
    for k in range(3):
        hit = ray_hits_disc(x, y, dxs[k], dys[k], cx, cy, p.radius)
        if 0.0 <= hit < out[at + k]:
            out[at + k] = hit
