"""The simulation state: one NumPy record array per kind of entity, passed into compiled code.

Every robot is a row of ``robots`` (dtype :data:`ROBOT`), every target a row of ``targets``
(:data:`TARGET`), every message a row of the bus log (:data:`MESSAGE`), and so on; compiled code reads
and writes fields by name (``rob = robots[r]; rob.goal_x = 1.0``). Scalar parameters are the one row
of ``params`` (:data:`PARAMS`) and running totals the one row of ``counters`` (:data:`COUNTERS`).

Why records and not a NamedTuple of one array per field: a call between compiled functions passes a
record array as one pointer-sized struct and a record as one pointer, while a NamedTuple of 40 arrays
is flattened into about 300 arguments, copied on every call (measured: 0.3 us per robot decision).

Units are SI (metres, seconds, radians, counter-clockwise from +x); times are whole steps of
``params.dt``; ids are 0-based (robots are numbered from 1 only in outputs). Shapes use N robots,
M targets, K message-log capacity, E event-log capacity, S trajectory samples.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from . import codes

MAX_TOUCHING = 6  # a disc touches at most six equal discs
# The arena's nests and walls live in the parameter record, where every compiled function that
# has ``p`` (an algorithm's decision included) can read them: at most this many of each.
MAX_NESTS = 16
MAX_WALLS = 1024  # wall segments: a polygonal boundary's edges and every obstacle's
MAX_POLYGONS = 128  # polygon 0 is a polygonal boundary, 1.. the obstacles
MAX_WALL_CELLS = 64  # cells per side of the walls' spatial index
MAX_WALL_ITEMS = 16384  # (cell, segment) entries of that index
f8, i8, i1, b1, u8, f4 = np.float64, np.int64, np.int8, np.bool_, np.uint64, np.float32

PARAMS = np.dtype(
    [
        ("dt", f8),  # s, time step
        ("n_steps", i8),  # steps of the full duration
        ("arena_half", f8),  # m, walls at +-arena_half
        ("reach", f8),  # m, largest |x| or |y| of a robot centre (arena_half - radius)
        ("nest_half", f8),  # m
        ("radius", f8),  # m, robot disc
        ("speed", f8),  # m/s, cruise speed
        ("turn_rate", f8),  # rad/s, max |omega|
        ("heading_tolerance", f8),  # rad
        ("heading_gain", f8),  # 1/s
        ("goal_tolerance", f8),  # m
        ("pivot_tolerance", f8),  # rad
        ("cam_near", f8),
        ("cam_far", f8),
        ("cam_near_half", f8),
        ("cam_far_half", f8),  # m
        ("cam_max", i8),  # targets reported per frame
        ("sonar_side", f8),  # rad, side-ray angle
        ("sonar_range", f8),
        ("sonar_trigger", f8),  # m
        ("sidestep_distance", f8),
        ("sidestep_angle", f8),  # m, rad
        ("sidestep_steps", i8),
        ("give_up_after", i8),
        ("stall_steps", i8),
        ("capacity", i8),
        ("gripper_offset", f8),
        ("pickup_radius", f8),  # m
        ("approach_speed", f8),
        ("approach_min_speed", f8),  # m/s, final approach to a target in view
        ("pickup_steps", i8),  # the grasp
        ("dropoff_inset", f8),  # m, how far inside the nest edge DROP_AT_EDGE puts the gripper
        ("dropoff_drive_speed", f8),  # m/s, DROP_PASS_OVER's drive-in
        ("dropoff_pass_steps", i8),  # home tags out of view this long: passed over
        ("release_steps", i8),  # from the start of the drop-off until the gripper opens
        ("dropoff_steps", i8),  # the whole drop-off: release, then backing away
        ("reverse_speed", f8),  # m/s, backing away after the release
        ("home_search_radius", f8),  # m
        ("nest_obstacle", b1),  # the nest is an obstacle to robots not carrying
        ("avoid_in_dropoff", b1),  # obstacle handling stays on during a drop-off
        ("ignore_centre_after_pickup", b1),  # the centre ray is ignored after a pick-up
        ("rotate_clear_steps", i8),  # rotate response: no ray under the trigger this long: clear
        ("rotate_forward", f8),  # m, rotate response: the waypoint straight ahead once clear
        ("push", b1),  # contacts push (rigid bodies of equal mass) rather than hold
        ("latency_steps", i8),  # >= 1
        ("loss", f8),  # probability
        ("loss_key", u8),  # key of the loss hash
        ("record_every", i8),  # steps between trajectory samples (0 = none)
        ("nest_area_radius", f8),  # m
        ("grid_size", f8),
        ("grid_n", i8),  # target grid: cell side (m), cells per side
        ("robot_cell", f8),
        ("robot_mask", i8),  # robot hash: cell side (m), buckets - 1,
        ("robot_shift", i8),  # and 32 - log2(buckets) (sensors._bucket)
        ("ring_width", f8),
        ("n_rings", i8),  # polar index of reports (see report_rings)
        # real targets: rows n_real.. of ``targets`` are false detections ("ghosts")
        ("n_real", i8),
        ("fix_steps", i8),  # steps between updates of the error models (a GPS fix a second)
        ("gps_a", f8),
        ("gps_b", f8),  # GPS-like error: e' = a e + b N(0, 1) per update and axis
        ("odometry_drift", f8),  # m per sqrt(m) driven, per axis
        ("detection_probability", f8),
        ("false_detection_rate", f8),  # expected per frame
        ("blackout_fraction", f8),
        ("blackout_steps", i8),
        ("blackout_key", u8),
        ("perfect_comms", b1),  # no loss and no blackouts: every robot receives every message
        ("drop_cargo", b1),
        ("heartbeat_steps", i8),
        ("heartbeat_timeout_steps", i8),
        ("heartbeat_key", u8),
        # What each topic code's target field names (codes.TOPIC_ABOUT_*; -1: no topic of the
        # algorithm's own): how the bus indexes the algorithm's topics (bus.publish).
        ("topic_about", i1, (codes.MAX_TOPICS,)),
        # The nests (forage.world.arena): x, y (m) of the centre and half the side (m); nest 0 is the
        # one at nest_half above in the paper's world.
        ("n_nests", i8),
        ("nests", f8, (MAX_NESTS, 3)),
        # The walls: the bounding square's (+-arena_half) unless the arena has a polygonal
        # boundary; then that boundary's edges, and every obstacle's, as segments (x0, y0, x1, y1)
        # of polygons (0: the boundary, 1..: obstacles; segments polygon_start[k] ..
        # polygon_start[k + 1] - 1, counter-clockwise, bounding box polygon_box[k]).
        ("square_walls", b1),
        ("n_walls", i8),
        ("walls", f8, (MAX_WALLS, 4)),
        ("wall_polygon", i8, (MAX_WALLS,)),
        ("n_polygons", i8),
        ("polygon_start", i8, (MAX_POLYGONS + 1,)),
        ("polygon_box", f8, (MAX_POLYGONS, 4)),
        # Spatial index of the segments: a grid of wall_grid_n x wall_grid_n cells of side
        # wall_cell (m) from (-arena_half, -arena_half); cell c lists, in wall_items[wall_heads[c]
        # .. wall_heads[c + 1] - 1], every segment within sonar range of it.
        ("wall_cell", f8),
        ("wall_grid_n", i8),
        ("wall_heads", i8, (MAX_WALL_CELLS * MAX_WALL_CELLS + 1,)),
        ("wall_items", i8, (MAX_WALL_ITEMS,)),
    ],
    align=True,
)

ROBOT = np.dtype(
    [
        ("x", f8),
        ("y", f8),
        ("theta", f8),  # true pose
        ("est_x", f8),
        ("est_y", f8),
        ("est_theta", f8),  # the robot's own pose estimate (its belief)
        ("gps_x", f8),
        ("gps_y", f8),  # GPS-like part of the estimate's error
        ("drift_x", f8),
        ("drift_y", f8),  # odometry part of the estimate's error
        ("unfixed", f8),  # m driven since the last update of the error models
        ("alive", b1),
        ("death_step", i8),  # dies at death_step (a huge number: never)
        ("start_x", f8),
        ("start_y", f8),  # true position at the start of the step
        ("park_x", f8),
        ("park_y", f8),  # start position, where it parks when it stops
        ("cell_x", i8),
        ("cell_y", i8),  # robot-hash cell, as of the last rebuild
        ("v", f8),
        ("w", f8),  # command: m/s, rad/s
        ("motion", i1),  # STOP, DRIVE, PIVOT or BACK
        ("goal_x", f8),
        ("goal_y", f8),  # navigation goal
        ("cruise", f8),  # m/s, speed of DRIVE: the cruise speed unless a handling routine slows it
        ("mode", i1),
        ("role", i1),
        ("activity", i1),  # what its time counts as (codes.ACT_*)
        ("wp_next", i8),
        ("wp_end", i8),  # waypoint stack: rows wp_next .. wp_end-1 of the waypoints
        ("wp_begin", i8),
        ("wp_plan_end", i8),  # its own planned waypoints: rows wp_begin .. wp_plan_end-1
        ("avoiding", b1),  # in an obstacle episode (side-stepping, or rotating and clearing)
        ("rotating", b1),  # rotate response: turning in place until the rays are clear
        ("rotate_dir", f8),  # rotate response: +1 counter-clockwise, -1 clockwise
        ("clear_steps", i8),  # rotate response: steps since a ray last read under the trigger
        ("ignore_centre", b1),  # the centre sonar ray is ignored (after a pick-up)
        ("resume_x", f8),
        ("resume_y", f8),
        ("resume_motion", i1),  # oldest goal of the obstacle stack
        ("sidestep_left", i8),  # steps before the side step is abandoned
        ("goal_episodes", i8),  # obstacle episodes since the goal was set
        ("stalled", i8),  # consecutive steps commanded to drive but held in place by contacts
        ("action", i1),
        ("action_left", i8),  # NO_ACTION / PICKING / DROPPING / BACKING, steps left
        ("n_carried", i8),  # targets in the cargo row
        (
            "n_released",
            i8,
        ),  # targets the last release let fall: cargo[r, :n_released] until a grasp
        ("drop_anywhere", b1),  # the drop-off under way counts its cargo wherever it falls
        ("drop_backs_away", b1),  # the drop-off under way ends by backing away
        ("home_phase", i1),  # bringing cargo home: HOME_DRIVE, HOME_EDGE or HOME_DRIVE_IN
        ("tags_unseen", i8),  # HOME_DRIVE_IN: steps since home tags were last in view
        ("approach_target", i8),
        ("approach_x", f8),
        ("approach_y", f8),  # target being approached
        ("touching", i8, (MAX_TOUCHING,)),
        ("wall_touch", i8),  # walls touched at the end of the last step (bits: see count_contacts)
        ("touching_now", i8, (MAX_TOUCHING,)),  # scratch: contacts being counted
        ("last_claim_msg", i8),  # latest claimed/unclaimed/picked_up/dropped_off message sent
        ("rng", u8, (4,)),  # behaviour random stream (xoshiro256**)
        ("noise_rng", u8, (4,)),  # error-model random stream (drawn from only when a model is on)
        ("distance", f8),  # m driven
        ("robot_contacts", i8),
        ("wall_contacts", i8),
        ("nest_contacts", i8),
        ("obstacle_events", i8),
        ("nest_obstacle_events", i8),
        ("contact_fallbacks", i8),  # steps the contact solver's last resort kept it where it was
        ("pickups", i8),
        ("deliveries", i8),
        ("activity_steps", i8, (codes.N_ACTIVITIES,)),
        ("budget", i1),  # what its last step went on (codes.BUDGET_*)
        ("budget_steps", i8, (codes.N_BUDGET,)),  # the time budget (codes.BUDGET_*), in steps
        # Sweeping a search leg (behaviours.sweep_on): the first waypoint of the stack's
        # current traversal (driven to, not swept), how far along the current leg (m) the camera
        # has covered, the point along it (m) the robot is driving back to (-1: none), and the
        # metres of its legs passed over unseen.
        ("wp_start", i8),
        ("leg_seen", f8),
        ("leg_rejoin", f8),
        ("skipped", f8),
        ("nest", i8),  # its nest (forage.world.arena.robot_nests); algorithms may send it elsewhere
        ("home_nest", i8),  # the nest it is bringing cargo to (behaviours.head_home, bring_home)
        ("trips", i8),  # drop-offs that delivered, after a drop-off before (a round trip)
        ("trip_distance", f8),  # m driven on those trips, together
        ("trip_targets", i8),  # targets they delivered
        ("trip_start", f8),  # m driven when its last drop-off ended (-1: none yet)
    ],
    align=True,
)

TARGET = np.dtype(
    [
        ("x", f8),
        ("y", f8),  # true position
        ("state", i1),  # ON_GROUND, CARRIED, DELIVERED
        ("holder", i8),  # robot carrying it (-1 = none)
        ("grid_next", i8),
        ("grid_prev", i8),
        ("grid_cell", i8),  # linked list of its ground cell
        ("first_msg", i8),
        ("last_msg", i8),  # messages about it (-1 = none)
        ("detected_step", i8),
        ("detected_by", i8),  # first seen (-1 = never)
        ("claimed_step", i8),
        ("claimed_by", i8),
        ("n_claims", i8),
        ("picked_step", i8),
        ("picked_by", i8),
        ("delivered_step", i8),
        ("delivered_by", i8),
    ],
    align=True,
)

MESSAGE = np.dtype(
    [
        ("topic", i1),
        ("sender", i8),
        ("target", i8),
        ("step", i8),
        ("x", f8),
        ("y", f8),  # the target position it carries
        ("next_same_target", i8),  # next message about the same target
        ("prev_same_sender", i8),  # previous claim message of the same sender
        ("report_next", i8),  # next report in the same polar cell
    ],
    align=True,
)

EVENT = np.dtype([("step", i8), ("target", i8), ("kind", i1), ("robot", i8)], align=True)

SAMPLE = np.dtype(
    [
        ("x", f4),
        ("y", f4),
        ("theta", f4),
        ("est_x", f4),
        ("est_y", f4),
        ("mode", i1),
        ("role", i1),
        ("carried", i1),
        # The robot's timed action (codes NO_ACTION, PICKING, DROPPING, BACKING), plus
        # codes.SIDE_STEPPING while it side-steps an obstacle (for the replay's state strip and
        # obstacle-event heatmap).
        ("action", i1),
        ("budget", i1),  # its time-budget activity (codes.BUDGET_*; -1: dead)
    ]
)

COUNTERS = np.dtype(
    [
        ("messages", i8),
        ("events", i8),
        ("samples", i8),
        ("delivered", i8),
        ("window_lo", i8),
        ("window_hi", i8),  # messages others receive for the first time this step
        ("ghosts", i8),  # false detections made (rows n_real .. n_real + ghosts - 1 of the targets)
        ("deaths", i8),
        ("takeovers", i8),
        ("published", i8, (codes.MAX_TOPICS,)),  # messages sent, per topic code
        # robot pairs, of which in the nest area; walls, of which in the nest area
        ("contact_tally", i8, (4,)),
    ],
    align=True,
)


class World(NamedTuple):
    """Every array of a run. Compiled functions take the arrays they use, not the whole World."""

    params: np.recarray  # (1,) PARAMS
    counters: np.recarray  # (1,) COUNTERS
    robots: np.recarray  # (N,) ROBOT
    cargo: np.ndarray  # (N, capacity) int64: carried target ids (-1 = free slot)
    waypoints: np.ndarray  # (W, 2) float64: every robot's planned waypoints, concatenated
    targets: np.recarray  # (M,) TARGET
    target_grid: np.ndarray  # (G * G,) int64: first target on the ground in each cell (-1 = none)
    robot_buckets: np.ndarray  # (B + 1,) int64: robot-hash bucket starts
    robot_order: np.ndarray  # (N,) int64: robots sorted by bucket
    slot_xy: np.ndarray  # (N, 2) float64: robot positions (m) in bucket order (see robot_order)
    slot_cells: np.ndarray  # (N, 2) int64: robot-hash cells in bucket order
    hashed_xy: np.ndarray  # (N, 2) float64: each robot's position (m) as the hash was built
    messages: np.recarray  # (K,) MESSAGE
    report_heads: np.ndarray  # (cells,) int64: first report in each polar cell (-1 = none)
    report_rings: np.ndarray  # (n_rings + 1,) int64: first cell of each ring
    events: np.recarray  # (E,) EVENT
    trajectory: np.recarray  # (S, N) SAMPLE
    # The algorithm: its identity (an empty array whose record type names its module, see
    # algorithms.contract.algorithm_tag), its parameters, its per-robot memory and what its robots
    # share.
    algorithm: np.ndarray  # (0,) of the algorithm's tag
    algorithm_params: np.recarray  # (1,) its PARAMS
    memory: np.recarray  # (N,) its MEMORY
    shared: tuple  # its shared state (a NamedTuple of arrays, or empty)
    seen: np.ndarray  # (cam_max,) int64 scratch: targets in view, nearest first
    seen_d2: np.ndarray  # (cam_max,) float64 scratch: their squared distances
    observation: np.recarray  # (1,) intents.OBSERVATION scratch: what the deciding robot senses
    intents: np.recarray  # (N,) intents.INTENT: each robot's standing orders (decide(o, i))
    near: np.ndarray  # (N, K) int64: each robot's neighbours (see sensors.find_neighbours)
    n_near: np.ndarray  # (N,) int64: how many
    bodies: np.ndarray  # (N, 4) float64 scratch: positions and start positions (m) for contacts
    shift: np.ndarray  # (N, 2) float64 scratch: contact corrections
    contact_lists: np.ndarray  # (N, 4) int64 scratch: robots examined, overlapping, marks, flags


class View(NamedTuple):
    """What a robot's decision sees of the World: ``decide``'s ``view``, one typed value (the
    loop builds it once a step from the World; shapes use N robots, M targets)."""

    robots: np.recarray  # (N,) ROBOT: every robot, true state and belief
    cargo: np.ndarray  # (N, capacity) int64: robot r carries cargo[r, :n_carried]
    waypoints: np.ndarray  # (W, 2) float64: every robot's planned waypoints
    targets: np.recarray  # (M,) TARGET
    target_grid: np.ndarray  # (G * G,) int64: first target on the ground in each cell
    messages: np.recarray  # (K,) MESSAGE: the bus log
    reports: tuple  # (report_heads, report_rings): the bus's polar index of located reports
    events: np.recarray  # (E,) EVENT: the target event log
    memory: np.recarray  # (N,) MEMORY: the algorithm's per-robot records
    shared: tuple  # what the algorithm's robots share (its shared() tuple)
    seen: np.ndarray  # (cam_max,) int64: targets in the robot's camera view, nearest first
    near: np.ndarray  # (N, K) int64: each robot's neighbours
    n_near: np.ndarray  # (N,) int64: how many
    hashed_xy: np.ndarray  # (N, 2) float64: each robot's position (m) as they were listed
    observation: np.recarray  # (1,) intents.OBSERVATION: the deciding robot's observation
    intents: np.recarray  # (N,) intents.INTENT: each robot's intent


@dataclass(frozen=True)
class Parts:
    """An algorithm's share of a run's World (``World``), built by ``algorithms.contract.parts_of``.

    Attributes:
        tag: (0,) array whose record type names the algorithm's module (its identity).
        params: (1,) its PARAMS (or a placeholder record).
        memory: (N,) its MEMORY (or placeholder records).
        shared: its shared state (empty if it shares nothing).
        uses_bus: whether it publishes messages.
        topic_about: (MAX_TOPICS,) int8, what each topic code's target field names
            (engine.codes.TOPIC_ABOUT_*; -1 for codes that are no topic of the algorithm's own).
        initial: (modes, roles), (N,) each, the robots' mode and role before their first
            decision (the step-0 trajectory sample shows them), or None (0 and 0).
    """

    tag: np.ndarray
    params: np.recarray
    memory: np.recarray
    shared: tuple
    uses_bus: bool
    topic_about: np.ndarray
    initial: tuple[np.ndarray, np.ndarray] | None = None


def algorithm_tag(module_name: str) -> np.dtype:
    """The record type that names an algorithm's module in a World (``World.algorithm``, an empty
    array of it): the compiled loop is chosen by it, at compile time."""
    return np.dtype([(module_name, np.uint8)])


def module_of_tag(dtype: np.dtype) -> str:
    """The module name an :func:`algorithm_tag` carries."""
    names = dtype.names or ()
    if len(names) != 1:
        raise TypeError(f"not an algorithm tag: {dtype}")
    return names[0]


#: The record type of an algorithm's parameters or memory when it has none (nothing reads it).
NO_RECORD = np.dtype([("none", np.uint8)])


def records(n: int, dtype: np.dtype, **fill: float | int) -> np.recarray:
    """``n`` zeroed records of ``dtype`` with some fields set, as a recarray."""
    out = np.zeros(n, dtype=dtype).view(np.recarray)
    for name, value in fill.items():
        out[name] = value
    return out


def target_grid_shape(arena_half: float, n_targets: int) -> tuple[float, int]:
    """Cell side (m) and cells per side of the static target grid: about one target per cell, cells
    no smaller than 0.25 m and at most 2048 per side."""
    side = 2.0 * arena_half
    cell = max(0.25, side / max(1.0, math.sqrt(max(n_targets, 1))), side / 2048.0)
    return cell, int(math.ceil(side / cell)) + 1


def report_rings(arena_half: float) -> tuple[float, np.ndarray]:
    """Polar index of reports about the nest: ring width (m), and the first cell of each ring
    ((n_rings + 1,) int64). Ring k (radii k w to (k + 1) w) is cut into bearing buckets about
    0.5 m long at its middle radius, at least 8, so cells are roughly square everywhere."""
    reach = arena_half * math.sqrt(2.0)
    ring_width = max(0.25, reach / 512.0)
    n_rings = int(math.ceil(reach / ring_width)) + 1
    middle = (np.arange(n_rings) + 0.5) * ring_width
    buckets = np.maximum(8, np.ceil(2 * np.pi * middle / max(0.5, 2 * ring_width))).astype(np.int64)
    return ring_width, np.concatenate([[0], np.cumsum(buckets)]).astype(np.int64)


def neighbour_capacity(radius: float, list_radius: float) -> int:
    """Most discs of ``radius`` whose centres fit within ``list_radius`` of a disc's centre (a bound
    from the densest packing, 0.9069 of the area of the circle reaching their far edges)."""
    return int(math.ceil(0.9069 * ((list_radius + radius) / radius) ** 2)) + 1


def robot_hash_buckets(n_robots: int) -> int:
    buckets = 16
    while buckets < 2 * n_robots:
        buckets *= 2
    return buckets


def allocate_targets(
    positions: np.ndarray, arena_half: float, ghosts: int = 0
) -> tuple[np.recarray, np.ndarray]:
    """Targets on the ground at ``positions`` (M, 2), none seen yet, linked into their grid cells;
    and ``ghosts`` spare rows for false detections after them."""
    m = len(positions)
    cell, n = target_grid_shape(arena_half, m)
    targets = records(
        m + ghosts,
        TARGET,
        holder=-1,
        grid_next=-1,
        grid_prev=-1,
        first_msg=-1,
        last_msg=-1,
        detected_step=-1,
        detected_by=-1,
        claimed_step=-1,
        claimed_by=-1,
        picked_step=-1,
        picked_by=-1,
        delivered_step=-1,
        delivered_by=-1,
    )
    heads = np.full(n * n, -1, dtype=np.int64)
    targets.grid_cell[m:] = -1
    if m:
        targets.x[:m] = positions[:, 0]
        targets.y[:m] = positions[:, 1]
        ix = np.clip(((positions[:, 0] + arena_half) / cell).astype(np.int64), 0, n - 1)
        iy = np.clip(((positions[:, 1] + arena_half) / cell).astype(np.int64), 0, n - 1)
        cells = iy * n + ix
        targets.grid_cell[:m] = cells
        for t in range(m - 1, -1, -1):  # insert at the head: each cell lists its targets by id
            first = heads[cells[t]]
            targets.grid_next[t] = first
            if first >= 0:
                targets.grid_prev[first] = t
            heads[cells[t]] = t
    return targets, heads


NEVER = 2**62  # a step no run reaches


def allocate_robots(
    start_poses: np.ndarray,
    waypoints: list[np.ndarray],
    rng_state: np.ndarray,
    noise_state: np.ndarray,
    death_steps: np.ndarray,
) -> tuple[np.recarray, np.ndarray]:
    """Robots at their start poses (N, 3), each with its waypoint stack, random streams and step of
    death (``NEVER`` for none); and the waypoints (W, 2)."""
    n = len(start_poses)
    robots = records(
        n,
        ROBOT,
        approach_target=-1,
        last_claim_msg=-1,
        alive=True,
        trip_start=-1.0,
        leg_rejoin=-1.0,
    )
    robots.touching = -1
    ends = np.cumsum([len(w) for w in waypoints]).astype(np.int64) if n else np.zeros(0, np.int64)
    if n:
        robots.x, robots.y, robots.theta = start_poses.T
        robots.est_x, robots.est_y, robots.est_theta = start_poses.T
        robots.start_x = robots.park_x = robots.goal_x = start_poses[:, 0]
        robots.start_y = robots.park_y = robots.goal_y = start_poses[:, 1]
        robots.wp_end = robots.wp_plan_end = ends
        robots.wp_next = robots.wp_begin = robots.wp_start = ends - [len(w) for w in waypoints]
        robots.rng = rng_state
        robots.noise_rng = noise_state
        robots.death_step = death_steps
    flat = (
        np.concatenate([np.asarray(w, dtype=np.float64).reshape(-1, 2) for w in waypoints])
        if n
        else np.zeros((0, 2))
    )
    return robots, flat.reshape(-1, 2)


def empty_messages(capacity: int) -> np.recarray:
    """A message log of ``capacity`` rows, none used. The rows are zeros, not filled in: ``publish``
    writes every field of the row it takes, and no row past the count is read. Zeroed memory is
    mapped only as it is written, so the room the loop keeps free (robots x (camera's most + 8)
    rows, 7.2 million at 100,000 robots) costs neither time nor resident memory until used."""
    return records(capacity, MESSAGE)


def empty_events(capacity: int) -> np.recarray:
    return records(capacity, EVENT)


def grown(array: np.recarray, capacity: int) -> np.recarray:
    """A copy of the message log, event log or target table ``array`` with room for ``capacity``
    rows (new rows blank)."""
    if array.dtype == MESSAGE:
        out = empty_messages(capacity)
    elif array.dtype == TARGET:
        out = allocate_targets(np.zeros((0, 2)), 1.0, capacity)[0]
    else:
        out = empty_events(capacity)
    out[: len(array)] = array
    return out
