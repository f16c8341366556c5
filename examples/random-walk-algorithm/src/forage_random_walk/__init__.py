"""A random-walk foraging baseline, written against forage's algorithm contract
(``forage.algorithms.contract``: sensors in, intent out) from outside forage.

Each robot drives straight, and every ``turn_interval`` turns by a uniform angle within
``max_turn_deg`` either way; a target in view it approaches and picks up; carrying, it goes home
and drops the target off the Swarmathon base code's way (the engine does both); then it walks on.
It keeps no memory of its own: ``MEMORY = None``.

It also shows an algorithm's own message topic: at each pick-up a robot publishes ``found``, a
place (where it picked the target up); a walking robot that hears of a find within
``recruit_radius`` turns toward it instead of at random (a pheromone of one message).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from forage.algorithms import contract as fc
from forage.configuration.params import Section, param

NAME = "random-walk"
SUMMARY = "Random walk (an example written outside forage): turn at random, collect on sight"
USES_BUS = True
HEARS = True  # its observations list the messages received (a find heard of)
TOPICS = (fc.Topic("found", "place", "a target was picked up at (x, y)"),)
(FOUND,) = fc.topic_codes(TOPICS)


@dataclass(frozen=True)
class Params(Section):
    """The random walk's parameters: the scenario section [random-walk]."""

    name: ClassVar[str] = NAME
    turn_interval: float = param(2.0, "s", "time between turns of the walk", gt=0)
    max_turn_deg: float = param(90.0, "deg", "largest turn either way", ge=0, le=180)
    recruit_radius: float = param(
        5.0, "m", "a walker turns toward a find it hears of within this distance (0: never)", ge=0
    )


PARAMS = np.dtype(
    [("turn_steps", np.int64), ("max_turn", np.float64), ("recruit_radius", np.float64)],
    align=True,
)
MEMORY = None  # nothing to remember: the next turn comes every turn_steps steps

WALK = 0
APPROACH = 1
RETURN = 2
MODE_NAMES = ("walk", "approach", "return")
MODE_ACTIVITY = np.array([fc.ACT_SEARCHING, fc.ACT_COLLECTING, fc.ACT_COLLECTING], dtype=np.int8)
LOOK_AHEAD = 2.0  # m: the walk's goal lies this far ahead


def plan(scenario):
    """No waypoints."""
    return fc.Plan([np.zeros((0, 2)) for _ in range(scenario.robots.count)])


def parameters(scenario):
    """The compiled parameters, (1,) PARAMS, in loop units."""
    s = scenario.section(Params)
    return fc.records(
        1,
        PARAMS,
        turn_steps=max(1, scenario.duration_steps(s.turn_interval)),
        max_turn=math.radians(s.max_turn_deg),
        recruit_radius=s.recruit_radius,
    )


@fc.jit
def _walk(o, i, heading):
    """Walk on along ``heading`` (rad): a goal LOOK_AHEAD ahead that way."""
    i.mode = WALK
    fc.drive_to(i, o.me.x + LOOK_AHEAD * math.cos(heading), o.me.y + LOOK_AHEAD * math.sin(heading))


@fc.jit
def _turn_at_random(o, i):
    _walk(o, i, fc.wrap_angle(o.me.theta + o.params.max_turn * (2.0 * fc.random(i) - 1.0)))


@fc.jit
def _heard_find(o, i):
    """Walk toward the nearest find within ``recruit_radius`` heard this step; False if none."""
    me = o.me
    best = o.params.recruit_radius**2
    found = -1
    for k in range(me.n_heard):
        d2 = (me.heard_x[k] - me.x) ** 2 + (me.heard_y[k] - me.y) ** 2
        if me.heard_topic[k] == FOUND and d2 <= best:
            best = d2
            found = k
    if found >= 0:
        _walk(o, i, math.atan2(me.heard_y[found] - me.y, me.heard_x[found] - me.x))
    return found >= 0


@fc.jit
def decide(o, i):
    me = o.me
    if me.step == 0:
        i.role = fc.ROLE_FORAGER
        _turn_at_random(o, i)
    if me.completed == fc.GRASPED:
        fc.publish(i, FOUND, me.x, me.y)  # where it found a target
        i.mode = RETURN
        fc.go_home(i, fc.DROP_PASS_OVER)
    elif me.completed != fc.NOTHING_ENDED and not me.backing_away:  # delivered, dropped, backed
        _turn_at_random(o, i)
    if i.mode == WALK and me.n_seen > 0 and me.n_carried < me.capacity:
        i.mode = APPROACH
        fc.approach(i, 0)  # the nearest detection
    elif i.mode == APPROACH and me.approach == fc.NOT_THERE:
        _turn_at_random(o, i)
    elif i.mode == WALK and not me.avoiding and not _heard_find(o, i):
        if me.step % o.params.turn_steps == 0 or me.goal_reached:
            _turn_at_random(o, i)
