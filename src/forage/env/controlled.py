"""Robots driven from outside forage (a learning policy), beside robots the scenario's algorithm
drives: one more algorithm of the contract (``forage.algorithms.contract``), run by the same
compiled loop, world and rules as ``forage run``.

It routes each robot to one of two algorithms, each called by its own contract through
``engine.dispatch`` (as the loop calls a World's): a policy robot to ``env.policy``, whose
``decide(o, i)`` turns the action Python wrote into ``shared.actions`` before the step into an
intent (a command (v, omega) the engine clips to the platform's limits, and a grip, automatic or
explicit: :class:`Params`); a scripted robot to the scenario's algorithm, exactly as ``forage run``
runs it (its plan, memory, shared state, messages and decisions; its parts live in
:class:`Shared`). Picking up and dropping off are the engine's: a target within
``handling.pickup_radius`` of the gripper point is taken (the grasp lasts
``handling.pickup_duration``); the gripper opens ``handling.dropoff_release`` after the robot
stops, the cargo delivered if it falls inside a nest. A policy robot does not back away.

Between its decisions a scripted robot's ``robots.mode`` holds this module's mode (what its own
mode counts as), its own mode kept in ``memory.inner_mode``: the loop indexes this module's
``MODE_ACTIVITY``.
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
)
from ..engine.dispatch import algorithm_of, decide_robot, finished_robot, start_robots
from ..engine.jit import jit
from ..engine.state import NO_RECORD, Parts, View, algorithm_tag, records
from ..errors import ConfigError
from . import policy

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
POLICY = policy.POLICY
POLICY_CARRYING = policy.POLICY_CARRYING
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


class Part(NamedTuple):
    """One algorithm's share of a controlled World, as ``engine.dispatch`` calls it.

    Attributes:
        algorithm: (0,) its tag (``engine.state.algorithm_tag``).
        algorithm_params: (1,) its parameters.
        memory: (N,) its per-robot memory.
        shared: its shared state.
    """

    algorithm: np.ndarray
    algorithm_params: np.recarray
    memory: np.recarray
    shared: tuple


class Shared(NamedTuple):
    """What the robots of a controlled run share: the policy's actions, and the two algorithms
    its robots run.

    Attributes:
        actions: (N, 3) float64: each robot's action for the next step: v (m/s), omega (rad/s),
            grip (explicit pick-up only); rows of scripted robots are ignored.
        policy: (N,) bool: driven by the policy (else by the scripted algorithm).
        steered: the policy's robots' algorithm (``env.policy``; its shared state holds
            ``actions``).
        scripted: the scenario's algorithm.
    """

    actions: np.ndarray
    policy: np.ndarray
    steered: Part
    scripted: Part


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
    actions = np.zeros((n_robots, 3))
    shared = Shared(
        actions=actions,
        policy=policy_robots(options, n_robots),
        steered=Part(
            np.zeros(0, dtype=algorithm_tag(policy.__name__)),
            parameters(options),
            records(n_robots, NO_RECORD),
            policy.Actions(actions),
        ),
        scripted=Part(inner.tag, inner.params, inner.memory, inner.shared),
    )
    return Parts(
        tag=np.zeros(0, dtype=algorithm_tag(__name__)),
        params=parameters(options),
        memory=records(n_robots, MEMORY),
        shared=shared,
        uses_bus=inner.uses_bus,
        topic_about=inner.topic_about,
        initial=inner.initial,
    )


@jit
def _hand_over(robots, intents, memory, r, scripted):
    """After a scripted robot's own algorithm set its mode: keep that mode in its memory and show
    what it counts as."""
    rob = robots[r]
    memory[r].inner_mode = rob.mode
    if finished_robot(scripted, robots, intents, r):
        rob.mode = SCRIPTED_FINISHED
    else:
        rob.mode = SCRIPTED + algorithm_of(scripted).MODE_ACTIVITY[rob.mode]


@jit
def start(p, ap, robots, waypoints, memory, shared):
    start_robots(shared.scripted, p, robots, waypoints)
    for r in range(robots.shape[0]):
        rob = robots[r]
        if shared.policy[r]:
            memory[r].inner_mode = 0
            rob.mode = POLICY
            rob.motion = STOP
            rob.v = 0.0
            rob.w = 0.0
        else:
            memory[r].inner_mode = rob.mode
            rob.mode = SCRIPTED + algorithm_of(shared.scripted).MODE_ACTIVITY[rob.mode]


@jit
def _view_of(view, part):
    """``view`` as one of the two algorithms sees it: its memory and shared state in place of
    this module's."""
    return View(  # every member by name: a member added to View is an error here, not a shift
        robots=view.robots,
        cargo=view.cargo,
        waypoints=view.waypoints,
        targets=view.targets,
        target_grid=view.target_grid,
        messages=view.messages,
        reports=view.reports,
        events=view.events,
        memory=part.memory,
        shared=part.shared,
        seen=view.seen,
        near=view.near,
        n_near=view.n_near,
        hashed_xy=view.hashed_xy,
        observation=view.observation,
        intents=view.intents,
    )


@jit
def decide(p, ap, c, view, r, step, n_seen, completed):
    shared = view.shared
    if shared.policy[r]:
        decide_robot(shared.steered, p, c, view, r, step, n_seen, completed)
        return
    scripted = shared.scripted
    robots, memory = view.robots, view.memory
    robots[r].mode = memory[r].inner_mode
    decide_robot(scripted, p, c, _view_of(view, scripted), r, step, n_seen, completed)
    _hand_over(robots, view.intents, memory, r, scripted)


@jit
def finished(rob):
    """A scripted robot whose algorithm has nothing left to do; policy robots never finish."""
    return rob.mode == SCRIPTED_FINISHED
