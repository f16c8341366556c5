"""CPFA, the Central-Place Foraging Algorithm (Hecker & Moses 2015, "Beyond pheromones: evolving
error-tolerant, flexible, and scalable ant-inspired robot swarms", Swarm Intelligence 9(1)), as its
reference code BCLab-UNM/CPFA-ARGoS implements it (``source/CPFA/CPFA_controller.cpp``,
``CPFA_loop_functions.cpp``, ``source/Base/Pheromone.cpp``; its evolved parameters are
``experiments/CPFA.xml``). docs/algorithms.md gives each rule's source and forage's choices.

A robot **departs** from the nest to a place: a random point on the edge of the arena (switching to
search early, each step with probability ``p_switch``), the site of its last find (*site
fidelity*) or a site another robot marked (a *pheromone*). There it **searches**: a correlated
random walk whose turns are normal with standard deviation ``uninformed_variation``; after site
fidelity or a pheromone, an *informed* search whose turns start nearly uniform and tighten to the
uninformed ones, sigma_t = w + (4 pi - w) exp(-informed_decay t), t in steps. Each step it may give
up (``p_return``). A target in view is approached and picked up; the robot then **surveys**,
turning once in place while it counts the targets its camera sees, and **returns** to drop it off.
At the nest, with k the targets it counted plus the one it carries, it lays a pheromone at its find
if POIS_CDF(k; ``pheromone_rate``) beats a uniform draw, and goes back to its find if
POIS_CDF(k; ``fidelity_rate``) beats another; else it follows a pheromone it has heard of, chosen in
proportion to its strength, else it departs at random.

Pheromones are messages on the bus (topic ``pheromone``: the site, and the step it was laid), so they
reach other robots with the bus's latency and loss; a pheromone's strength decays as
exp(-``pheromone_decay`` t) and it is forgotten below 0.001, like the reference code's.

It decides by the contract's ``decide(o, i)`` (``engine.intents``): it reads its observation and
the message log through the bus queries (``received``, ``message_x``, ...), and orders motion
(drive to a place, turn in place, approach the nearest detection, bring the cargo home); the
engine carries the orders out, and runs the approach, the obstacle episodes and the drop-off.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, ClassVar

import numpy as np

from ...configuration.params import Section, param
from ..contract import (
    ACT_COLLECTING,
    ACT_SEARCHING,
    AVOID_NAMES,
    BACKED_AWAY,
    DELIVERED_CARGO,
    DROPOFF_NAMES,
    DROPPED_CARGO,
    GRASPED,
    NOT_THERE,
    ROLE_FORAGER,
    Plan,
    Topic,
    approach,
    arena_boundary,
    drive_to,
    go_home_nearest,
    jit,
    message_x,
    message_y,
    my_nest_nearest,
    normal,
    obstacle_response_param,
    publish_message,
    random,
    received,
    records,
    topic_codes,
    turn_to,
    wrap_angle,
)
from .state import TALLY, Shared

if TYPE_CHECKING:
    from ...configuration.scenario import Scenario

NAME = "cpfa"
SUMMARY = (
    "Central-Place Foraging Algorithm (Hecker & Moses 2015): correlated random walks, site "
    "fidelity and pheromone recruitment over the bus"
)
USES_BUS = True
# Its own message topic: where a robot found resources (Pheromone.cpp's waypoint), a place.
TOPICS = (Topic("pheromone", "place", "a pheromone laid at (x, y), where resources were found"),)
(PHEROMONE,) = topic_codes(TOPICS)
COLOUR = "#009e73"  # Okabe-Ito bluish green, in figures that compare algorithms
LOOK_AHEAD = 1.0  # m: a walk's goal lies this far along its heading, so the robot drives on


@dataclass(frozen=True)
class Params(Section):
    """CPFA's evolved parameters (BCLab-UNM/CPFA-ARGoS ``experiments/CPFA.xml``) and its walk.

    The ranges ``forage evolve`` searches (``search=``, docs/evolution.md): the Swarmathon CPFA's
    ``CPFAParameters.h`` ranges (uninformed variation 0 to pi, the two Poisson rates 0 to 20),
    and 0 to 20 for the two decays, which holds every value of CPFA-ARGoS's evolved sets
    (``CPFA.xml``, ``CPFAC2_27_16GA.xml``, ``CPFAU2_27_16GA.xml``)."""

    name: ClassVar[str] = NAME
    p_switch: float = param(
        0.5044407248497009,
        "",
        "chance per step of travel that a robot departing at random starts searching",
        ge=0,
        le=1,
    )
    p_return: float = param(
        0.0, "", "chance per step of search that a robot gives up and returns", ge=0, le=1
    )
    uninformed_variation_deg: float = param(
        13.2744146,
        "deg",
        "standard deviation of a turn of the uninformed walk",
        ge=0,
        le=720,
        search=(0.0, 180.0),
    )
    informed_decay: float = param(
        0.2838849127292633,
        "1/step",
        "decay of the informed walk's turns toward uninformed",
        ge=0,
        search=(0.0, 20.0),
    )
    fidelity_rate: float = param(
        4.26935863494873,
        "",
        "Poisson rate lambda of the site-fidelity decision",
        gt=0,
        search=(0.0, 20.0),
    )
    pheromone_rate: float = param(
        3.74975037574768,
        "",
        "Poisson rate lambda of the pheromone-laying decision",
        gt=0,
        search=(0.0, 20.0),
    )
    pheromone_decay: float = param(
        0.03360721096396446, "1/s", "decay rate of a pheromone's strength", ge=0, search=(0.0, 20.0)
    )
    search_step: float = param(
        0.08, "m", "length of one step of the walks (a new heading after each)", gt=0
    )
    dropoff: str = param(
        "pass_over",
        "",
        "how cargo is dropped: pass_over (the Swarmathon base code's), edge, on_sight",
        choices=DROPOFF_NAMES,
    )
    obstacle_response: str = obstacle_response_param(
        "sidestep", "the paper's, as for MMDF and DDSA"
    )


PHEROMONE_THRESHOLD = 0.001  # Pheromone.cpp: a pheromone is active while its strength exceeds this
SURVEY_CAPACITY = 256  # most distinct targets one survey counts
# m: a survey's detections this near one another (as offsets from the robot, which turns in place)
# are one target: half the 0.1 m forage's layouts keep between targets (targets.min_spacing,
# targets.cluster_pitch), and far more than a turn in place moves them.
SAME_TARGET = 0.05

PARAMS = np.dtype(
    [
        ("p_switch", np.float64),
        ("p_return", np.float64),
        ("uninformed_sigma", np.float64),  # rad
        ("informed_decay", np.float64),  # per step
        ("fidelity_rate", np.float64),
        ("pheromone_rate", np.float64),
        ("decay_per_step", np.float64),  # pheromone decay per step
        ("lifetime_steps", np.int64),  # steps until a pheromone falls below the threshold
        ("step_every", np.int64),  # steps between walk decisions (one search step of travel)
        ("edge", np.float64),  # m: half-side of the square whose edge random departures aim at
        ("dropoff", np.int64),
        ("obstacle_response", np.int64),  # engine.codes AVOID_*
        ("pivot_tolerance", np.float64),  # rad: a turn in place is done within this (controller)
        ("square_walls", np.bool_),  # the arena is the square (else shared.boundary's polygon)
        ("radius", np.float64),  # m: the robot's
        ("n_nests", np.int64),
    ],
    align=True,
)

MEMORY = np.dtype(
    [
        ("informed", np.bool_),  # travelling to, or searching about, a known site
        ("informed_steps", np.int64),  # t of the informed walk's decay
        ("next_step", np.int64),  # step of the next walk decision
        ("has_site", np.bool_),  # its last trip ended with a find (the reference's updateFidelity)
        ("site_x", np.float64),
        ("site_y", np.float64),  # where it found its last target (as it believes)
        ("density", np.int64),  # k: targets counted at that find, the one carried included
        ("survey_from", np.float64),  # rad: heading at the start of the survey
        ("quarters", np.int64),  # quarter turns of the survey done
        ("to_nest", np.bool_),  # the first departure: to the nest, before any random one
    ],
    align=True,
)

# State-machine states (robots.mode).
DEPART = 0  # travel to a place: random edge point, site of its last find, or a pheromone
SEARCH = 1  # correlated random walk, uninformed or informed
APPROACH = 2  # a target in view: drive to it and pick it up
SURVEY = 3  # turn once in place, counting the targets in view
RETURN = 4  # carry the target home and drop it off
MODE_NAMES = ("depart", "search", "approach", "survey", "return")
MODE_ACTIVITY = np.array(
    [ACT_SEARCHING, ACT_SEARCHING, ACT_COLLECTING, ACT_COLLECTING, ACT_COLLECTING], dtype=np.int8
)


# --------------------------------------------------------------------------------------- planning
def plan(scenario: Scenario) -> Plan:
    """CPFA plans nothing: no waypoints."""
    return Plan([np.zeros((0, 2)) for _ in range(scenario.robots.count)])


def parameters(scenario: Scenario) -> np.recarray:
    """CPFA's compiled parameters, (1,) ``PARAMS``, in loop units."""
    s = scenario.section(Params)
    lifetime_s = (
        math.log(1.0 / PHEROMONE_THRESHOLD) / s.pheromone_decay if s.pheromone_decay > 0 else 1e12
    )
    return records(
        1,
        PARAMS,
        p_switch=s.p_switch,
        p_return=s.p_return,
        uninformed_sigma=math.radians(s.uninformed_variation_deg),
        informed_decay=s.informed_decay,
        fidelity_rate=s.fidelity_rate,
        pheromone_rate=s.pheromone_rate,
        decay_per_step=s.pheromone_decay * scenario.dt,
        lifetime_steps=min(scenario.steps + 1, math.ceil(lifetime_s / scenario.dt)),
        step_every=max(1, round(s.search_step / (scenario.robots.speed * scenario.dt))),
        edge=scenario.arena.size / 2 - scenario.robots.radius,
        dropoff=DROPOFF_NAMES.index(s.dropoff),
        obstacle_response=AVOID_NAMES.index(s.obstacle_response),
        pivot_tolerance=scenario.controller.pivot_tolerance,
        square_walls=len(arena_boundary(scenario)) == 0,
        radius=scenario.robots.radius,
        n_nests=max(1, len(scenario.arena.nests)),
    )


def memory(scenario: Scenario, plan: Plan) -> np.recarray:
    """Every robot's CPFA record, (N,) ``MEMORY``: uninformed, no site yet."""
    return records(scenario.robots.count, MEMORY)


def shared(scenario: Scenario, plan: Plan) -> Shared:
    """Room for a pheromone per target (one is laid at most per delivery), survey scratch, and the
    arena's boundary."""
    n = scenario.robots.count
    return Shared(
        pheromones=np.zeros(scenario.targets.count + 1, dtype=np.int64),
        laid=np.zeros(scenario.targets.count + 1, dtype=np.int64),
        tally=records(1, TALLY),
        surveyed_x=np.zeros((n, SURVEY_CAPACITY)),
        surveyed_y=np.zeros((n, SURVEY_CAPACITY)),
        n_surveyed=np.zeros(n, dtype=np.int64),
        boundary=arena_boundary(scenario),
    )


# -------------------------------------------------------------------------------------- decisions
@jit
def poisson_cdf(k, rate):
    """P(X <= k) for X ~ Poisson(``rate``) (the reference's GetPoissonCDF)."""
    term = math.exp(-rate)
    total = term
    for i in range(1, k + 1):
        term *= rate / i
        total += term
    return total


@jit
def _walk(o, i, heading):
    """Head on along ``heading`` (rad): a goal LOOK_AHEAD along it (clipped to the arena)."""
    me = o.me
    drive_to(i, me.x + LOOK_AHEAD * math.cos(heading), me.y + LOOK_AHEAD * math.sin(heading))


@jit
def _edge_point(o, i):
    """A uniform point of the arena's edge, a robot's radius inside: of a side of the square
    chosen at random (the reference's four walls), or, for a polygonal boundary, a point drawn
    uniformly along its perimeter."""
    ap = o.params
    if ap.square_walls:
        side = min(int(4.0 * random(i)), 3)
        along = ap.edge * (2.0 * random(i) - 1.0)
        if side == 0:
            return along, ap.edge
        if side == 1:
            return along, -ap.edge
        if side == 2:
            return ap.edge, along
        return -ap.edge, along
    walls = o.shared.boundary
    n = walls.shape[0]
    perimeter = 0.0
    for s in range(n):
        perimeter += math.hypot(walls[s, 2] - walls[s, 0], walls[s, 3] - walls[s, 1])
    left = perimeter * random(i)
    s = 0
    for s in range(n):
        length = math.hypot(walls[s, 2] - walls[s, 0], walls[s, 3] - walls[s, 1])
        if left <= length or s == n - 1:
            break
        left -= length
    ex = walls[s, 2] - walls[s, 0]
    ey = walls[s, 3] - walls[s, 1]
    length = max(math.hypot(ex, ey), 1e-12)
    t = min(left / length, 1.0)
    # A robot's radius inside, along the edge's left normal (the boundary runs counter-clockwise).
    return (
        walls[s, 0] + t * ex - ap.radius * ey / length,
        walls[s, 1] + t * ey + ap.radius * ex / length,
    )


@jit
def _depart_at_random(o, i, mem):
    """Uninformed: head for a uniform point on the edge of the arena (:func:`_edge_point`)."""
    x, y = _edge_point(o, i)
    mem.informed = False
    i.mode = DEPART
    mem.next_step = o.me.step + o.params.step_every
    drive_to(i, x, y)


@jit
def _depart_to(o, i, mem, x, y):
    """Informed: head for a known site, to search about it on arrival."""
    mem.informed = True
    i.mode = DEPART
    mem.next_step = o.me.step + o.params.step_every
    drive_to(i, x, y)


@jit
def _start_search(i, mem, step):
    """Search where it is: the walk's first step is at ``step``; an informed one starts its
    decay."""
    i.mode = SEARCH
    mem.informed_steps = 0
    mem.next_step = step


@jit
def _known_here(o, m, pending, px, py):
    """True if the robot has received pheromone ``m`` (or it is ``pending``, the one it lays this
    step at (px, py)) and it belongs to the nest the robot is at: with several nests, pheromones
    are kept per nest (MPFA: each nest's own list), a pheromone belonging to the nest nearest to
    its site, the nest its layer brought that find to."""
    if m == pending:
        return my_nest_nearest(o, px, py)
    if not received(o, m):
        return False
    return o.params.n_nests == 1 or my_nest_nearest(o, message_x(o, m), message_y(o, m))


@jit
def _choose_pheromone(o, i, pending, px, py):
    """A pheromone the robot has heard of and that is still active, chosen with probability in
    proportion to its strength (the reference's roulette wheel): its entry in the shared index, or
    -1 if it knows none. ``pending``: the index of the pheromone it lays this step, at (px, py)."""
    ap, shared, step = o.params, o.shared, o.me.step
    tally = shared.tally[0]
    while (
        tally.first_active < tally.pheromones
        and step - shared.laid[tally.first_active] >= ap.lifetime_steps
    ):
        tally.first_active += 1  # forgotten by every robot: all pheromones live equally long
    total = 0.0
    for k in range(tally.first_active, tally.pheromones):
        if _known_here(o, shared.pheromones[k], pending, px, py):
            total += math.exp(-ap.decay_per_step * (step - shared.laid[k]))
    if total <= 0.0:
        return -1
    draw = total * random(i)
    chosen = -1
    for k in range(tally.first_active, tally.pheromones):
        if _known_here(o, shared.pheromones[k], pending, px, py):
            chosen = k
            draw -= math.exp(-ap.decay_per_step * (step - shared.laid[k]))
            if draw < 0.0:
                return k
    return chosen


@jit
def _next_trip(o, i, mem):
    """At the nest (with its cargo delivered, or having given up): lay a pheromone at its last find,
    then go back there (site fidelity), or follow a pheromone, or depart at random (the reference's
    Returning()). A robot with no find since it last gave up does neither of the first two."""
    ap, shared = o.params, o.shared
    lay = poisson_cdf(mem.density, ap.pheromone_rate) > random(i)
    stay = poisson_cdf(mem.density, ap.fidelity_rate) > random(i)
    pending = -1
    if mem.has_site and lay:
        pending = publish_message(o, i, PHEROMONE, mem.site_x, mem.site_y)
        if pending >= 0:
            tally = shared.tally[0]
            shared.pheromones[tally.pheromones] = pending
            shared.laid[tally.pheromones] = o.me.step
            tally.pheromones += 1
    if mem.has_site and stay:
        _depart_to(o, i, mem, mem.site_x, mem.site_y)
        return
    k = _choose_pheromone(o, i, pending, mem.site_x, mem.site_y)
    if k < 0:
        _depart_at_random(o, i, mem)
    elif shared.pheromones[k] == pending:
        _depart_to(o, i, mem, mem.site_x, mem.site_y)
    else:
        m = shared.pheromones[k]
        _depart_to(o, i, mem, message_x(o, m), message_y(o, m))


@jit
def _count_new(o, r):
    """Survey: how many of the detections in view are not where one seen earlier in this survey
    was (within SAME_TARGET, as offsets from the robot: it turns in place; the last quarter turn
    sees the first one's ground again); remembers them (up to SURVEY_CAPACITY)."""
    me, shared = o.me, o.shared
    fresh = 0
    for k in range(me.n_seen):
        dx = me.seen_x[k] - me.x
        dy = me.seen_y[k] - me.y
        known = False
        for q in range(shared.n_surveyed[r]):
            ex = shared.surveyed_x[r, q] - dx
            ey = shared.surveyed_y[r, q] - dy
            if ex * ex + ey * ey <= SAME_TARGET * SAME_TARGET:
                known = True
                break
        if not known:
            fresh += 1
            q = shared.n_surveyed[r]
            if q < shared.surveyed_x.shape[1]:
                shared.surveyed_x[r, q] = dx
                shared.surveyed_y[r, q] = dy
                shared.n_surveyed[r] = q + 1
    return fresh


@jit
def _survey(o, i, mem, r):
    """One step of the survey (the reference's Surveying(), which turns to 0, pi/2, pi, 3 pi/2 and
    2 pi): count what came into view; True when the turn is complete."""
    mem.density += _count_new(o, r)
    target = mem.survey_from + (mem.quarters + 1) * 0.5 * math.pi
    if abs(wrap_angle(target - o.me.theta)) <= o.params.pivot_tolerance:
        mem.quarters += 1
        if mem.quarters >= 4:
            return True
        target += 0.5 * math.pi
    turn_to(i, target)
    return False


@jit
def _search_step(o, i, mem, at):
    """A step of the walk, decided at step ``at``: give up (home to the nearest nest, which
    becomes its nest, with nothing to tell; True) or turn by a normal draw and walk on."""
    ap = o.params
    mem.next_step = at + ap.step_every
    if random(i) < ap.p_return:
        mem.has_site = False
        mem.density = 0
        i.mode = RETURN
        go_home_nearest(i, ap.dropoff)
        return True
    sigma = ap.uninformed_sigma
    if mem.informed:
        decay = math.exp(-ap.informed_decay * mem.informed_steps)
        sigma = ap.uninformed_sigma + (4.0 * math.pi - ap.uninformed_sigma) * decay
        mem.informed_steps += 1
    _walk(o, i, wrap_angle(o.me.theta + sigma * normal(i)))
    return False


@jit
def decide(o, i):
    """One CPFA decision of robot ``o.me.robot`` (see the module docstring). The first
    (``o.me.step == 0``) is the start: every robot departs for its nest, then at random."""
    me, ap, mem = o.me, o.params, o.memory
    r, step = me.robot, me.step
    if step == 0:  # the reference's initial target: the nest
        i.role = ROLE_FORAGER
        i.mode = DEPART
        mem.to_nest = True
        drive_to(i, me.nest_x, me.nest_y)
    completed = me.completed
    if completed == GRASPED:  # found: remember the site, then survey it
        mem.site_x = me.x
        mem.site_y = me.y
        mem.has_site = True
        mem.density = 1  # the target it carries (the reference counts it too)
        mem.survey_from = me.theta
        mem.quarters = 0
        o.shared.n_surveyed[r] = 0
        i.mode = SURVEY
    elif completed == DELIVERED_CARGO or completed == DROPPED_CARGO:
        if completed == DROPPED_CARGO:
            mem.has_site = False  # it fell outside the nest: nothing to tell
        if not me.backing_away:
            _next_trip(o, i, mem)
        return
    elif completed == BACKED_AWAY:
        _next_trip(o, i, mem)
        return

    mode = i.mode
    if mode == SURVEY:
        if _survey(o, i, mem, r):
            i.mode = RETURN
            go_home_nearest(i, ap.dropoff)
        return
    if mode == APPROACH and me.approach == NOT_THERE:
        # The engine gave the approach up last step: search from there, the walk's first step
        # then (unless an obstacle episode took over).
        _start_search(i, mem, step - 1)
        mode = SEARCH
        if not me.avoiding and _search_step(o, i, mem, step - 1):
            return
    if mode == SEARCH and me.n_seen > 0 and me.n_carried < me.capacity:
        i.mode = APPROACH
        approach(i, 0)  # the nearest target in view
        return
    if mode == APPROACH or me.avoiding:  # the engine approaches, or drives the obstacle episode
        return
    if mode == RETURN:
        if me.n_carried == 0 and (me.goal_reached or me.sees_home):  # gave up: at the nest
            _next_trip(o, i, mem)
    elif mode == DEPART:
        # (At the start the goal just ordered is the nest, which no robot starts at.)
        if (step > 0 and me.goal_reached) or (mem.to_nest and me.sees_home):
            mem.to_nest = False
            if mem.informed:
                _start_search(i, mem, step)
            else:  # at the nest (the start) or at the edge: off at random again
                _depart_at_random(o, i, mem)
        elif not mem.informed and not mem.to_nest and step >= mem.next_step:
            mem.next_step = step + ap.step_every
            if random(i) < ap.p_switch:
                _start_search(i, mem, step)
    elif mode == SEARCH and step >= mem.next_step:
        _search_step(o, i, mem, step)
