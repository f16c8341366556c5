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
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, ClassVar

import numpy as np

from ...configuration.params import Section, param
from ...engine import behaviours
from ...engine.arena import nearest_nest
from ...engine.bus import publish, visible
from ...engine.codes import (
    ACT_COLLECTING,
    ACT_SEARCHING,
    AVOID_NAMES,
    BACKED_AWAY,
    DELIVERED_CARGO,
    DRIVE,
    DROPOFF_NAMES,
    DROPPED_CARGO,
    GRASPED,
)
from ...engine.geometry import wrap_angle
from ...engine.jit import jit
from ...engine.rng import normal_pair, uniform
from ...engine.rules import backing_away
from ...engine.sensors import sees_home
from ...engine.state import records
from ..contract import ROLE_FORAGER, Plan, Topic, obstacle_response_param, topic_codes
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
    )


def memory(scenario: Scenario, plan: Plan) -> np.recarray:
    """Every robot's CPFA record, (N,) ``MEMORY``: uninformed, no site yet."""
    return records(scenario.robots.count, MEMORY)


def shared(scenario: Scenario, plan: Plan) -> Shared:
    """Room for a pheromone per target (one is laid at most per delivery), and survey scratch."""
    n = scenario.robots.count
    return Shared(
        pheromones=np.zeros(scenario.targets.count + 1, dtype=np.int64),
        tally=records(1, TALLY),
        surveyed=np.zeros((n, SURVEY_CAPACITY), dtype=np.int64),
        n_surveyed=np.zeros(n, dtype=np.int64),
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
def _walk(p, rob, heading):
    """Head on along ``heading`` (rad): a goal LOOK_AHEAD along it (clipped to the arena)."""
    behaviours.set_goal(
        p,
        rob,
        rob.est_x + LOOK_AHEAD * math.cos(heading),
        rob.est_y + LOOK_AHEAD * math.sin(heading),
        DRIVE,
    )


@jit
def _edge_point(p, ap, rob):
    """A uniform point of the arena's edge, a robot's radius inside: of a side of the square
    chosen at random (the reference's four walls), or, for a polygonal boundary, a point drawn
    uniformly along its perimeter."""
    if p.square_walls:
        side = min(int(4.0 * uniform(rob.rng)), 3)
        along = ap.edge * (2.0 * uniform(rob.rng) - 1.0)
        if side == 0:
            return along, ap.edge
        if side == 1:
            return along, -ap.edge
        if side == 2:
            return ap.edge, along
        return -ap.edge, along
    perimeter = 0.0
    for s in range(p.polygon_start[0], p.polygon_start[1]):
        perimeter += math.hypot(p.walls[s, 2] - p.walls[s, 0], p.walls[s, 3] - p.walls[s, 1])
    left = perimeter * uniform(rob.rng)
    s = p.polygon_start[0]
    for s in range(p.polygon_start[0], p.polygon_start[1]):
        length = math.hypot(p.walls[s, 2] - p.walls[s, 0], p.walls[s, 3] - p.walls[s, 1])
        if left <= length or s == p.polygon_start[1] - 1:
            break
        left -= length
    ex = p.walls[s, 2] - p.walls[s, 0]
    ey = p.walls[s, 3] - p.walls[s, 1]
    length = max(math.hypot(ex, ey), 1e-12)
    t = min(left / length, 1.0)
    # A robot's radius inside, along the edge's left normal (the boundary runs counter-clockwise).
    return (
        p.walls[s, 0] + t * ex - p.radius * ey / length,
        p.walls[s, 1] + t * ey + p.radius * ex / length,
    )


@jit
def _depart_at_random(p, ap, rob, mem, step):
    """Uninformed: head for a uniform point on the edge of the arena (:func:`_edge_point`)."""
    x, y = _edge_point(p, ap, rob)
    mem.informed = False
    rob.mode = DEPART
    mem.next_step = step + ap.step_every
    behaviours.set_goal(p, rob, x, y, DRIVE)


@jit
def _depart_to(p, ap, rob, mem, x, y, step):
    """Informed: head for a known site, to search about it on arrival."""
    mem.informed = True
    rob.mode = DEPART
    mem.next_step = step + ap.step_every
    behaviours.set_goal(p, rob, x, y, DRIVE)


@jit
def _start_search(ap, rob, mem, step):
    """Search where it is: the walk's first step is this step; an informed one starts its decay."""
    rob.mode = SEARCH
    mem.informed_steps = 0
    mem.next_step = step


@jit
def _pheromone_strength(ap, messages, m, step):
    return math.exp(-ap.decay_per_step * (step - messages[m].step))


@jit
def _known_here(p, messages, m, rob, r, step):
    """True if robot ``r`` has received pheromone ``m`` and it belongs to the nest the robot is at:
    with several nests, pheromones are kept per nest (MPFA: each nest's own list), a pheromone
    belonging to the nest nearest to its site, the nest its layer brought that find to."""
    if not visible(p, messages, m, r, step):
        return False
    return p.n_nests == 1 or nearest_nest(p, messages[m].x, messages[m].y) == rob.nest


@jit
def _choose_pheromone(p, ap, shared, messages, rob, r, step):
    """A pheromone robot ``r`` has heard of and that is still active, chosen with probability in
    proportion to its strength (the reference's roulette wheel); -1 if it knows none."""
    tally = shared.tally[0]
    while (
        tally.first_active < tally.pheromones
        and step - messages[shared.pheromones[tally.first_active]].step >= ap.lifetime_steps
    ):
        tally.first_active += 1  # forgotten by every robot: all pheromones live equally long
    total = 0.0
    for k in range(tally.first_active, tally.pheromones):
        m = shared.pheromones[k]
        if _known_here(p, messages, m, rob, r, step):
            total += _pheromone_strength(ap, messages, m, step)
    if total <= 0.0:
        return -1
    draw = total * uniform(rob.rng)
    chosen = -1
    for k in range(tally.first_active, tally.pheromones):
        m = shared.pheromones[k]
        if _known_here(p, messages, m, rob, r, step):
            chosen = m
            draw -= _pheromone_strength(ap, messages, m, step)
            if draw < 0.0:
                return m
    return chosen


@jit
def _next_trip(p, ap, c, robots, r, targets, messages, reports, mem, shared, step):
    """At the nest (with its cargo delivered, or having given up): lay a pheromone at its last find,
    then go back there (site fidelity), or follow a pheromone, or depart at random (the reference's
    Returning()). A robot with no find since it last gave up does neither of the first two."""
    rob = robots[r]
    lay = poisson_cdf(mem.density, ap.pheromone_rate) > uniform(rob.rng)
    stay = poisson_cdf(mem.density, ap.fidelity_rate) > uniform(rob.rng)
    if mem.has_site and lay:
        m = publish(
            p, c, messages, targets, robots, reports, PHEROMONE, r, -1, mem.site_x, mem.site_y, step
        )
        tally = shared.tally[0]
        shared.pheromones[tally.pheromones] = m
        tally.pheromones += 1
    if mem.has_site and stay:
        _depart_to(p, ap, rob, mem, mem.site_x, mem.site_y, step)
        return
    m = _choose_pheromone(p, ap, shared, messages, rob, r, step)
    if m >= 0:
        _depart_to(p, ap, rob, mem, messages[m].x, messages[m].y, step)
    else:
        _depart_at_random(p, ap, rob, mem, step)


@jit
def _count_new(shared, r, seen, n_seen):
    """Survey: how many of the targets in view robot ``r`` had not seen yet in this survey (the
    last quarter turn sees the first one's ground again); remembers them (up to SURVEY_CAPACITY)."""
    fresh = 0
    for k in range(n_seen):
        known = False
        for q in range(shared.n_surveyed[r]):
            if shared.surveyed[r, q] == seen[k]:
                known = True
                break
        if not known:
            fresh += 1
            if shared.n_surveyed[r] < shared.surveyed.shape[1]:
                shared.surveyed[r, shared.n_surveyed[r]] = seen[k]
                shared.n_surveyed[r] += 1
    return fresh


@jit
def _survey(p, rob, mem, shared, r, seen, n_seen):
    """One step of the survey (the reference's Surveying(), which turns to 0, pi/2, pi, 3 pi/2 and
    2 pi): count what came into view; True when the turn is complete."""
    mem.density += _count_new(shared, r, seen, n_seen)
    target = mem.survey_from + (mem.quarters + 1) * 0.5 * math.pi
    if abs(wrap_angle(target - rob.est_theta)) <= p.pivot_tolerance:
        mem.quarters += 1
        if mem.quarters >= 4:
            return True
        target += 0.5 * math.pi
    behaviours.turn_to(rob, target)
    return False


@jit
def _head_to_nearest_nest(p, rob):
    """Return to the nest nearest to where the robot believes it is (MPFA's SetClosestNest, at a
    find or when giving up), which becomes its nest: the one whose pheromones it follows next."""
    if p.n_nests > 1:
        rob.nest = nearest_nest(p, rob.est_x, rob.est_y)
    behaviours.head_home(p, rob)


@jit
def start(p, ap, robots, waypoints, memory, shared):
    """Every robot departs for the nest first (the reference's initial target), then at random."""
    for r in range(robots.shape[0]):
        rob = robots[r]
        rob.role = ROLE_FORAGER
        rob.mode = DEPART
        memory[r].to_nest = True
        behaviours.set_goal(p, rob, p.nests[rob.nest, 0], p.nests[rob.nest, 1], DRIVE)


@jit
def decide(p, ap, c, view, r, step, n_seen, completed):
    """One CPFA decision of robot ``r`` at ``step`` (see the module docstring; the arguments are
    the contract's, ``contract.DECIDE_ARGUMENTS``)."""
    robots, cargo, targets, target_grid = view.robots, view.cargo, view.targets, view.target_grid
    messages, reports, events, memory = view.messages, view.reports, view.events, view.memory
    shared, seen, near, n_near = view.shared, view.seen, view.near, view.n_near
    rob = robots[r]
    mem = memory[r]
    if completed == GRASPED:  # found: remember the site, then survey it
        mem.site_x = rob.est_x
        mem.site_y = rob.est_y
        mem.has_site = True
        mem.density = 1  # the target it carries (the reference counts it too)
        mem.survey_from = rob.est_theta
        mem.quarters = 0
        shared.n_surveyed[r] = 0
        rob.mode = SURVEY
    elif completed == DELIVERED_CARGO or completed == DROPPED_CARGO:
        if completed == DROPPED_CARGO:
            mem.has_site = False  # it fell outside the nest: nothing to tell
        if not backing_away(rob):
            _next_trip(p, ap, c, robots, r, targets, messages, reports, mem, shared, step)
        return
    elif completed == BACKED_AWAY:
        _next_trip(p, ap, c, robots, r, targets, messages, reports, mem, shared, step)

    mode = rob.mode
    if mode == SURVEY:
        if _survey(p, rob, mem, shared, r, seen, n_seen):
            rob.mode = RETURN
            _head_to_nearest_nest(p, rob)
        return
    if mode == SEARCH and n_seen > 0 and rob.n_carried < p.capacity:
        t = seen[0]  # the nearest target in view
        rob.mode = APPROACH
        behaviours.approach_in_view(p, rob, targets, t)
        mode = APPROACH
    if mode == APPROACH:
        outcome = behaviours.approach(
            p, c, rob, r, cargo, targets, target_grid, events, seen, n_seen, step
        )
        if outcome == behaviours.PICKED:
            return
        if outcome == behaviours.NOT_THERE:
            _start_search(ap, rob, mem, step)
            mode = SEARCH
    if behaviours.handle_obstacles(p, robots, r, near, n_near, ap.obstacle_response):
        return
    if mode == RETURN:
        if rob.n_carried > 0:
            behaviours.bring_home(p, rob, ap.dropoff)
        elif behaviours.goal_reached(p, rob) or sees_home(p, rob):
            _next_trip(p, ap, c, robots, r, targets, messages, reports, mem, shared, step)
    elif mode == DEPART:
        if behaviours.goal_reached(p, rob) or (mem.to_nest and sees_home(p, rob)):
            mem.to_nest = False
            if mem.informed:
                _start_search(ap, rob, mem, step)
            else:  # at the nest (the start) or at the edge: off at random again
                _depart_at_random(p, ap, rob, mem, step)
        elif not mem.informed and not mem.to_nest and step >= mem.next_step:
            mem.next_step = step + ap.step_every
            if uniform(rob.rng) < ap.p_switch:
                _start_search(ap, rob, mem, step)
    elif mode == SEARCH and step >= mem.next_step:
        mem.next_step = step + ap.step_every
        if uniform(rob.rng) < ap.p_return:  # give up: home, with nothing to tell
            mem.has_site = False
            mem.density = 0
            rob.mode = RETURN
            _head_to_nearest_nest(p, rob)
            return
        sigma = ap.uninformed_sigma
        if mem.informed:
            decay = math.exp(-ap.informed_decay * mem.informed_steps)
            sigma = ap.uninformed_sigma + (4.0 * math.pi - ap.uninformed_sigma) * decay
            mem.informed_steps += 1
        heading = wrap_angle(rob.est_theta + sigma * normal_pair(rob.rng)[0])
        _walk(p, rob, heading)


@jit
def finished(rob):
    """CPFA robots forage until the end."""
    return False
