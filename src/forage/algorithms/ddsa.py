"""DDSA, the Distributed Deterministic Spiral Search Algorithm (Fricke et al., IROS 2016), as SPEC
section 4 describes it (after the BCLab-UNM reference code).

Robot i of N (i = 1..N) drives to the nest centre (entering the nest is enough: only one robot fits at
its centre), then follows a clockwise square spiral of moves
north, east, south, west whose lengths, in units of the gap g, are for circuit j = 0, 1, 2, ...

    N_j = E_j = i                 S_j = W_j = 2 i               (j = 0)
    N_j = E_j = 2 i + (2 j - 1) N  S_j = W_j = 2 i + 2 j N       (j >= 1)

so after circuit j it stands at (-(i + jN), -(i + jN)) g and the N robots' rings interleave g apart.
Corners beyond the wall margin are clipped to it; the pattern ends once the first ring to reach the
margin is complete (its west side is the next circuit's north leg). A robot that sees a target (while
it has room) picks up the nearest in view,
returns it to the nest, drives back to the pick-up point and resumes the spiral. DDSA robots share
nothing and publish no messages. With its pattern exhausted a robot goes home (its start position
beside the nest) and stops.

Handling follows the Swarmathon base code, which DDSA-ROS uses (see docs/behaviour.md): the slow
final approach and the grasp of its pick-up controller, and its drop-off controller (drive in slowly
on first sight of the nest, pass over it, release, back away: ``ddsa.dropoff = "pass_over"``).

It decides by the contract's ``decide(o, i)`` (``forage.algorithms.contract``): what it senses in,
its intent out. Its own memory is the pick-up point and the mode an approach interrupted; the
engine carries the orders out (the approach and grasp, the obstacle episodes, following the spiral's
corners, bringing cargo home, parking).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, ClassVar

import numpy as np

from ..configuration.limits import check_search_passes
from ..configuration.params import Section, param
from ..world.arena import shape_of
from ..world.territory import Router, clip_path, memo, plan_key, robot_territories
from .contract import (
    ACT_COLLECTING,
    ACT_IDLE,
    ACT_SEARCHING,
    AVOID_NAMES,
    BACKED_AWAY,
    DELIVERED_CARGO,
    DROPOFF_NAMES,
    DROPPED_CARGO,
    GRASPED,
    ROLE_FORAGER,
    Plan,
    approach_or_resume,
    finish,
    follow,
    follow_from,
    go_home,
    halt,
    jit,
    lead_in_done,
    obstacle_response_param,
    park,
    records,
)

NAME = "ddsa"
SUMMARY = (
    "Distributed Deterministic Spiral Search (Fricke et al. 2016): interleaved square spirals, "
    "collect on sight, return to the pick-up point"
)
USES_BUS = False
COLOUR = "#d55e00"  # Okabe-Ito vermilion, in figures that compare algorithms


@dataclass(frozen=True)
class Params(Section):
    """DDSA (Fricke et al. 2016): SPEC section 4."""

    name: ClassVar[str] = NAME
    gap: float = param(0.5, "m", "spiral gap g between interleaved rings", gt=0)
    dropoff: str = param(
        "pass_over",
        "",
        "how cargo is dropped: pass_over (the base code's drop-off controller), edge, on_sight",
        choices=DROPOFF_NAMES,
    )
    obstacle_response: str = obstacle_response_param(
        "sidestep", "SPEC section 4: the paper's, as for MMDF"
    )

    def check(self, scenario: Scenario) -> None:
        check_search_passes("ddsa.gap", self.gap, scenario.arena.size)


# Its drop-off style (engine.codes DROP_*) and obstacle response (AVOID_*).
PARAMS = np.dtype([("dropoff", np.int64), ("obstacle_response", np.int64)], align=True)
# Per-robot memory: the pick-up point it returns to, the mode an approach interrupted.
MEMORY = np.dtype(
    [
        ("pickup_x", np.float64),
        ("pickup_y", np.float64),
        ("before_approach", np.int8),
        ("ending", np.bool_),  # it named the end of its spiral, its last corner reached
    ],
    align=True,
)

if TYPE_CHECKING:
    from ..configuration.scenario import Scenario

# State-machine states (robots.mode).
GO_TO_NEST = 0  # drive to the nest, where every spiral starts
SEARCH = 1  # follow the spiral waypoints, pivoting at each corner
APPROACH = 2  # drive to a target in view
RETURN = 3  # carry it to the nest
GO_BACK = 4  # drive back to the pick-up point
FINISH = 5  # pattern exhausted: go home
STOPPED = 6
MODE_NAMES = ("go_to_nest", "search", "approach", "return", "go_back", "finish", "stopped")
MODE_ACTIVITY = np.array(
    [
        ACT_SEARCHING,
        ACT_SEARCHING,
        ACT_COLLECTING,
        ACT_COLLECTING,
        ACT_COLLECTING,
        ACT_SEARCHING,
        ACT_IDLE,
    ],
    dtype=np.int8,
)


# --------------------------------------------------------------------------------------- planning
def spiral_legs(robot: int, n_robots: int, circuits: int) -> list[tuple[str, int]]:
    """The legs (direction, length in gaps) of robot ``robot`` (1..N) for ``circuits`` circuits."""
    legs = []
    for j in range(circuits):
        north = robot if j == 0 else 2 * robot + (2 * j - 1) * n_robots
        south = 2 * robot if j == 0 else 2 * robot + 2 * j * n_robots
        legs += [("N", north), ("E", north), ("S", south), ("W", south)]
    return legs


_DIRECTIONS = {"N": (0.0, 1.0), "E": (1.0, 0.0), "S": (0.0, -1.0), "W": (-1.0, 0.0)}


def spiral_waypoints(robot: int, n_robots: int, gap: float, limit: float) -> np.ndarray:
    """Corner waypoints (k, 2) of robot ``robot``'s spiral from the nest centre, clipped to
    |x|, |y| <= ``limit``. Circuit j sweeps the north, east and south sides of the ring of
    half-width (i + jN) g and circuit j + 1's north leg its west side, so the pattern ends with the
    north leg after the first circuit whose ring reaches the limit: every ring is then complete."""
    return spiral_about(robot, n_robots, gap, (0.0, 0.0), (-limit, -limit, limit, limit))


def spiral_about(
    robot: int,
    n_robots: int,
    gap: float,
    centre: tuple[float, float],
    box: tuple[float, float, float, float],
) -> np.ndarray:
    """Corner waypoints (k, 2) of robot ``robot``'s spiral about ``centre`` (its nest's), clipped to
    the ``box`` (x0, y0, x1, y1), its rings growing until they reach the box's farthest edge from
    the centre (:func:`spiral_waypoints` for the paper's nest and square)."""
    x0, y0, x1, y1 = box
    reach = max(centre[0] - x0, x1 - centre[0], centre[1] - y0, y1 - centre[1])
    circuits = 1
    while (robot + (circuits - 1) * n_robots) * gap < reach:
        circuits += 1
    position = np.array(centre, dtype=np.float64)
    low = np.array([x0, y0])
    high = np.array([x1, y1])
    corners = []
    for direction, length in spiral_legs(robot, n_robots, circuits + 1)[: 4 * circuits + 1]:
        position = position + gap * length * np.asarray(_DIRECTIONS[direction])
        corner = np.clip(position, low, high)
        if not corners or not np.array_equal(corner, corners[-1]):
            corners.append(corner)
    return np.asarray(corners, dtype=np.float64).reshape(-1, 2)


def plan(scenario: Scenario) -> Plan:
    """Every robot's spiral corners; paths keep ``targets.wall_margin`` from the walls. In an
    arena other than the paper's, :func:`general_plan`."""
    if not shape_of(scenario).paper:
        return general_plan(scenario)
    limit = scenario.arena.size / 2 - scenario.targets.wall_margin
    n = scenario.robots.count
    gap = scenario.section(Params).gap
    return Plan([spiral_waypoints(i + 1, n, gap, limit) for i in range(n)])


def general_plan(scenario: Scenario) -> Plan:
    """The spirals in any arena: the robots of each nest interleave their spirals about it, as the
    paper's robots do about their one nest (the j-th robot of a nest of N_k robots is robot j of
    N_k), within its territory (``forage.world.territory``: the nests share the arena as MMDF's do),
    corners clipped to the box about the part of the territory where targets may lie. Whatever
    of a spiral runs where a robot cannot search (outside the arena's boundary, within the wall
    margin of an obstacle, or in another nest's territory) is left out, the pieces joined by the
    shortest route round obstacles, and its length reported (``Plan.skipped_m``). Remembered
    for the runs that share it (:func:`forage.world.territory.memo`)."""
    return memo(plan_key(scenario, NAME), lambda: _general_plan(scenario))


def _general_plan(scenario: Scenario) -> Plan:
    shape = shape_of(scenario)
    n = scenario.robots.count
    gap = scenario.section(Params).gap
    margin = scenario.targets.wall_margin
    band = shape.free().buffer(-margin)
    router = Router(shape.free(), scenario.robots.radius)
    waypoints: list[np.ndarray] = [np.zeros((0, 2))] * n
    skipped = [0.0] * n
    for k, (part, members) in enumerate(robot_territories(shape, n)):
        area = part.free.intersection(band)
        if area.is_empty:
            continue
        x0, y0, x1, y1 = (float(v) for v in area.bounds)
        box = (x0, y0, x1, y1)
        centre = (shape.nests[k].x, shape.nests[k].y)
        for j, r in enumerate(members):
            corners = spiral_about(j + 1, len(members), gap, centre, box)
            waypoints[r], skipped[r] = clip_path(corners, area, router, np.array(centre))
    return Plan(waypoints, skipped_m=[round(v, 6) for v in skipped])


def parameters(scenario: Scenario) -> np.recarray:
    """DDSA's compiled parameters, (1,) ``PARAMS``."""
    s = scenario.section(Params)
    return records(
        1,
        PARAMS,
        dropoff=DROPOFF_NAMES.index(s.dropoff),
        obstacle_response=AVOID_NAMES.index(s.obstacle_response),
    )


def memory(scenario: Scenario, plan: Plan) -> np.recarray:
    """Every robot's DDSA record, (N,) ``MEMORY``."""
    return records(scenario.robots.count, MEMORY)


# -------------------------------------------------------------------------------------- decisions
@jit
def _finish(o, i):
    """Pattern exhausted: take any cargo home, else go and park."""
    if o.me.n_carried > 0:
        i.mode = RETURN
        go_home(i, o.params.dropoff)
    else:
        i.mode = FINISH
        park(i)


@jit
def _after_lead_in(o):
    """The mode it follows the spiral in, after a drive to the nest or back (the engine names it
    at the handover): searching, or finishing if no corner is left (the spiral exhausted, FOLLOW
    parks it; carrying, it finds that out the step after and goes home)."""
    if o.me.waypoints_left > 0 or o.me.n_carried > 0:
        return SEARCH
    return FINISH


@jit
def _resume(o, i, mode):
    """Enter navigation mode ``mode`` (a mode code, int64: callers widen ``memory``'s int8 field,
    so that one compilation serves them all) with its order."""
    i.mode = mode
    if mode == GO_TO_NEST:  # its nest's centre, where its spiral starts (see decide)
        follow_from(i, o.me.nest_x, o.me.nest_y, _after_lead_in(o))
    elif mode == SEARCH:
        if o.me.waypoints_left == 0:
            _finish(o, i)
        else:
            follow(i)  # the engine pivots to each corner, and is done with it on arrival or give-up
    elif mode == GO_BACK:  # the engine drives back to the pick-up point, then follows the spiral
        follow_from(i, o.memory.pickup_x, o.memory.pickup_y, _after_lead_in(o))
    elif mode == FINISH:
        _finish(o, i)


@jit
def _spiral_done(o, i):
    """Its spiral is done (FOLLOW parks it): cargo goes home, else it is finishing."""
    if o.me.n_carried > 0:
        _finish(o, i)
    else:
        i.mode = FINISH


@jit
def _ending(o, i):
    """Its spiral ends in this step, after the obstacle handling (the engine's FOLLOW): name the
    mode it ends in (DDSA's old decision set it then); its order follows next step if need be."""
    o.memory.ending = True
    i.mode = RETURN if o.me.n_carried > 0 else FINISH


@jit
def _at_nest(me):
    """In its nest's square by belief, or its tags in view: the spiral may start."""
    inside = abs(me.x - me.nest_x) <= me.nest_half and abs(me.y - me.nest_y) <= me.nest_half
    return inside or me.sees_home


@jit
def decide(o, i):
    """One DDSA decision (see the module docstring): sensors in (``o``), intent out (``i``). DDSA
    uses neither the bus nor shared state.

    The engine carries the intent out after the decision (``engine.execution.carry_out``): the
    approach, the obstacle episode, then the spiral (FOLLOW). DDSA's engine-level decision
    checked its arrivals after the step's obstacle handling; the engine's orders now do, at that
    point of the step: a corner reached or given up is done with, the drive to the nest or back to
    the pick-up point (FOLLOW's lead-in) hands over to the spiral and names its mode, and an
    approach that finds nothing resumes what it interrupted (``approach_or_resume``). The end of
    the spiral the decision names itself, predicting it from the observation (docs/behaviour.md,
    DDSA)."""
    me = o.me
    mem = o.memory
    if me.step == 0:  # the start: drive to the nest
        i.role = ROLE_FORAGER
        _resume(o, i, GO_TO_NEST)
    if me.backing_away:  # the drop-off's end is the engine's
        return
    completed = me.completed
    if completed == GRASPED:
        mem.pickup_x = me.x
        mem.pickup_y = me.y
        if me.n_carried < me.capacity:
            _resume(o, i, np.int64(mem.before_approach))
        else:
            i.mode = RETURN
            go_home(i, o.params.dropoff)
    elif completed == DELIVERED_CARGO or completed == DROPPED_CARGO or completed == BACKED_AWAY:
        _resume(o, i, GO_BACK)

    if i.mode == STOPPED:
        return
    # It named the end of its spiral a step ago: if an obstacle episode held its last corner back,
    # it is still searching.
    ended = mem.ending
    mem.ending = False
    if ended and not i.fresh and me.waypoints_left > 0:
        i.mode = SEARCH
    if i.mode == APPROACH and mem.before_approach == GO_TO_NEST:  # should the target not be there
        lead_in_done(i, _at_nest(me))
    if (i.mode == SEARCH or ended) and not i.fresh and not me.lead_in and me.waypoints_left == 0:
        _spiral_done(o, i)  # the FOLLOW order parks once the plan is exhausted
    # A target in view and room to carry it: go for the nearest one.
    mode = i.mode
    if me.n_seen > 0 and me.n_carried < me.capacity and mode != APPROACH and mode != RETURN:
        mem.before_approach = mode
        approach_or_resume(i, 0)  # if it is not there, the engine resumes what it was doing
        i.mode = APPROACH
        return
    # Arrivals. The engine hands over from the drive to the nest or back to the pick-up point
    # (FOLLOW's lead-in) to the spiral, and names SEARCH, after the step's obstacle handling.
    settled = not i.fresh and not me.avoiding
    done = settled and (me.goal_reached or me.gave_up)
    if mode == GO_TO_NEST:  # the spiral starts from the nest: being at it is enough
        lead_in_done(i, _at_nest(me))
    elif mode == SEARCH:  # its last corner reached: the spiral ends (FOLLOW then parks)
        if done and me.waypoints_left == 1 and not me.lead_in:
            _ending(o, i)
    elif mode == FINISH:
        if settled and me.goal_reached:
            i.mode = STOPPED
            halt(i)
            finish(i)
