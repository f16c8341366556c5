"""Robots driven from outside forage (a learning policy), beside robots the scenario's algorithm
drives: one more algorithm of the contract (``forage.algorithms.contract``), run by the same
compiled loop, world and rules as ``forage run``.

A policy robot's decision is the action Python wrote into ``shared.actions`` before the step: a
command (v, omega), clipped to the platform's limits (``robots.speed``, ``robots.turn_rate``), that
the engine integrates and whose contacts it resolves like any other (motion ``VELOCITY``); and its
gripper, automatic or explicit (:class:`Params`). Picking up is the world's rule: a target on the
ground within ``handling.pickup_radius`` of the gripper point is taken, and the grasp lasts
``handling.pickup_duration`` (the robot stands still, no decisions). Dropping off is the gripper
opening ``handling.dropoff_release`` after the robot stops: what it carries falls under the
gripper point, delivered if that point is inside the nest, else back on the ground.

A scripted robot runs the scenario's algorithm exactly as ``forage run`` does: its plan, memory,
shared state, messages and decisions (the wrapped algorithm's parts live in :class:`Shared`; its
module is resolved at compile time from ``Shared.algorithm``, as the loop resolves a World's).
Between its decisions its ``robots.mode`` holds this module's mode (what its own mode counts as),
its own mode kept in ``memory.inner_mode``: the loop indexes this module's ``MODE_ACTIVITY``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar, NamedTuple

import numpy as np

from ..configuration.params import Section, param
from ..engine.codes import (
    ACT_COLLECTING,
    ACT_IDLE,
    ACT_SEARCHING,
    ACT_WAITING,
    STOP,
    VELOCITY,
)
from ..engine.dispatch import algorithm_of
from ..engine.geometry import clamp, inside_square
from ..engine.jit import jit
from ..engine.rules import begin_drop_off, gripper_position, take_target, target_in_reach
from ..engine.state import Parts, View, algorithm_tag, records
from ..errors import ConfigError

NAME = "controlled"
SUMMARY = "Robots driven from outside (forage.env), beside robots the scenario's algorithm drives"
USES_BUS = False  # policy robots publish nothing; the scripted algorithm's bus is its own

PICKUP_MODES = ("auto", "explicit")
REWARD_MODES = ("team", "individual")


@dataclass(frozen=True)
class Params(Section):
    """The learning interface's options (not a scenario section: ``forage.env`` takes them)."""

    name: ClassVar[str] = NAME
    scripted: tuple = param(
        (), "", "robots (1..N) the scenario's algorithm drives; the others are the policy's"
    )
    pickup: str = param(
        "auto",
        "",
        "auto: take a target in reach, drop off when the gripper is over the nest; explicit: the "
        "action's third component decides (> 0.5 take, < -0.5 drop)",
        choices=PICKUP_MODES,
    )
    reward: str = param(
        "team",
        "",
        "team: every policy robot gets the deliveries of all policy robots; individual: its own",
        choices=REWARD_MODES,
    )
    pickup_reward: float = param(0.0, "", "shaping: reward per target picked up (0 = off)")
    camera_targets: int = param(
        4, "", "targets in view reported in an observation, nearest first", ge=0, le=64
    )
    messages: bool = param(False, "", "add a summary of the messages received to observations")

    def __post_init__(self) -> None:
        super().__post_init__()
        robots = []
        for robot in self.scripted:
            if isinstance(robot, bool) or not isinstance(robot, int) or robot < 1:
                raise ConfigError(f"controlled.scripted: robots are numbered 1..N, got {robot!r}")
            robots.append(robot)
        if len(set(robots)) != len(robots):
            raise ConfigError(f"controlled.scripted names a robot twice: {list(robots)}")
        object.__setattr__(self, "scripted", tuple(sorted(robots)))


PARAMS = np.dtype(
    [
        ("explicit", np.bool_),  # explicit pick-up and drop-off (else automatic)
        ("team", np.bool_),  # team reward (else individual)
        ("pickup_reward", np.float64),  # shaping: reward per pick-up
        ("camera_targets", np.int64),  # targets in view per observation
        ("messages", np.bool_),  # observations summarise the messages received
    ],
    align=True,
)
MEMORY = np.dtype([("inner_mode", np.int8)], align=True)

# Modes (robots.mode). Scripted robots' modes say what their own algorithm's mode counts as.
POLICY = 0
POLICY_CARRYING = 1
SCRIPTED = 2  # + the activity (ACT_SEARCHING .. ACT_IDLE) of the scripted robot's own mode
SCRIPTED_FINISHED = 6
MODE_NAMES = (
    "policy",
    "policy_carrying",
    "scripted_searching",
    "scripted_collecting",
    "scripted_waiting",
    "scripted_idle",
    "scripted_finished",
)
MODE_ACTIVITY = np.array(
    [
        ACT_SEARCHING,
        ACT_COLLECTING,
        ACT_SEARCHING,
        ACT_COLLECTING,
        ACT_WAITING,
        ACT_IDLE,
        ACT_IDLE,
    ],
    dtype=np.int8,
)
assert SCRIPTED + ACT_IDLE == SCRIPTED_FINISHED - 1

ACTION_SIZE = {"auto": 2, "explicit": 3}
_GRIP_THRESHOLD = 0.5


class Shared(NamedTuple):
    """What the robots of a controlled run share: the policy's actions and the scripted
    algorithm's parts.

    Attributes:
        actions: (N, 3) float64: each robot's action for the next step: v (m/s), omega (rad/s),
            grip (explicit pick-up only); rows of scripted robots are ignored.
        policy: (N,) bool: driven by the policy (else by the scripted algorithm).
        algorithm: (0,) the scripted algorithm's tag (``engine.state.algorithm_tag``).
        algorithm_params: (1,) its parameters.
        memory: (N,) its per-robot memory.
        shared: its shared state.
    """

    actions: np.ndarray
    policy: np.ndarray
    algorithm: np.ndarray
    algorithm_params: np.recarray
    memory: np.recarray
    shared: tuple


def parameters(options: Params) -> np.recarray:
    """The compiled parameters, (1,) ``PARAMS``."""
    return records(
        1,
        PARAMS,
        explicit=options.pickup == "explicit",
        team=options.reward == "team",
        pickup_reward=options.pickup_reward,
        camera_targets=options.camera_targets,
        messages=options.messages,
    )


def policy_robots(options: Params, n_robots: int) -> np.ndarray:
    """(N,) bool: which of ``n_robots`` robots the policy drives (those ``options.scripted``
    does not name)."""
    policy = np.ones(n_robots, dtype=np.bool_)
    for robot in options.scripted:
        if robot > n_robots:
            raise ConfigError(f"controlled.scripted names robot {robot}; robots.count = {n_robots}")
        policy[robot - 1] = False
    return policy


def parts(options: Params, inner: Parts, n_robots: int) -> Parts:
    """This module's share of a World whose robots ``options.scripted`` run the algorithm whose
    parts are ``inner`` (as ``contract.parts_of`` built them) and the others the policy."""
    shared = Shared(
        actions=np.zeros((n_robots, 3)),
        policy=policy_robots(options, n_robots),
        algorithm=inner.tag,
        algorithm_params=inner.params,
        memory=inner.memory,
        shared=inner.shared,
    )
    return Parts(
        tag=np.zeros(0, dtype=algorithm_tag(__name__)),
        params=parameters(options),
        memory=records(n_robots, MEMORY),
        shared=shared,
        uses_bus=inner.uses_bus,
        topic_about=inner.topic_about,
    )


@jit
def _hand_over(rob, memory, r, inner):
    """After a scripted robot's own algorithm set its mode: keep that mode in its memory and show
    what it counts as."""
    memory[r].inner_mode = rob.mode
    if inner.finished(rob):
        rob.mode = SCRIPTED_FINISHED
    else:
        rob.mode = SCRIPTED + inner.MODE_ACTIVITY[rob.mode]


@jit
def start(p, ap, robots, waypoints, memory, shared):
    inner = algorithm_of(shared)
    inner.start(p, shared.algorithm_params[0], robots, waypoints, shared.memory, shared.shared)
    for r in range(robots.shape[0]):
        rob = robots[r]
        if shared.policy[r]:
            memory[r].inner_mode = 0
            rob.mode = POLICY
            rob.motion = STOP
            rob.v = 0.0
            rob.w = 0.0
        else:
            _hand_over(rob, memory, r, inner)


@jit
def _policy_decide(p, ap, c, rob, r, cargo, targets, target_grid, events, actions, step):
    """One step of policy robot ``r``: take or drop as the gripper mode says, else drive at the
    commanded (v, omega), clipped to the limits. (A drop-off's release is the engine's: a policy
    robot's does not back away.)"""
    grip = actions[r, 2]
    if rob.n_carried < p.capacity and (not ap.explicit or grip > _GRIP_THRESHOLD):
        t = target_in_reach(p, rob, targets, target_grid)
        if t >= 0:
            take_target(p, c, rob, r, cargo, targets, target_grid, events, t, step)
            rob.mode = POLICY_CARRYING
            return
    if rob.n_carried > 0:
        if ap.explicit:
            drop = grip < -_GRIP_THRESHOLD
        else:
            gx, gy = gripper_position(p, rob)
            drop = inside_square(gx, gy, p.nest_half)
        if drop:
            begin_drop_off(p, rob, False, False)
            rob.motion = STOP
            rob.v = 0.0
            rob.w = 0.0
            return
    rob.mode = POLICY_CARRYING if rob.n_carried > 0 else POLICY
    rob.motion = VELOCITY
    rob.v = clamp(actions[r, 0], -p.speed, p.speed)
    rob.w = clamp(actions[r, 1], -p.turn_rate, p.turn_rate)


@jit
def _inner_view(view):
    """``view`` as the scripted robots' own algorithm sees it: its memory and shared state (kept
    in this algorithm's shared state) in place of this algorithm's."""
    inner = view.shared
    return View(  # every member by name: a member added to View is an error here, not a shift
        robots=view.robots,
        cargo=view.cargo,
        waypoints=view.waypoints,
        targets=view.targets,
        target_grid=view.target_grid,
        messages=view.messages,
        reports=view.reports,
        events=view.events,
        memory=inner.memory,
        shared=inner.shared,
        seen=view.seen,
        near=view.near,
        n_near=view.n_near,
    )


@jit
def decide(p, ap, c, view, r, step, n_seen, completed):
    robots, cargo, targets, target_grid = view.robots, view.cargo, view.targets, view.target_grid
    events, memory, shared = view.events, view.memory, view.shared
    rob = robots[r]
    if shared.policy[r]:
        _policy_decide(p, ap, c, rob, r, cargo, targets, target_grid, events, shared.actions, step)
        return
    inner = algorithm_of(shared)
    rob.mode = memory[r].inner_mode
    inner.decide(p, shared.algorithm_params[0], c, _inner_view(view), r, step, n_seen, completed)
    _hand_over(rob, memory, r, inner)


@jit
def finished(rob):
    """A scripted robot whose algorithm has nothing left to do; policy robots never finish."""
    return rob.mode == SCRIPTED_FINISHED
