"""Many worlds of one scenario stepped in one compiled call: the core of every ``forage.env`` class.

A :class:`WorldBatch` holds ``num_worlds`` Worlds (``engine.state.World``) of the same scenario,
each with its own seed, in a ``numba.typed.List``; :meth:`WorldBatch.step` writes every policy
robot's action into its World, runs one step of the engine's own loop (``engine.loop.run_steps``)
for every world, and builds rewards and observations, all in one compiled call. Observations and
actions are NumPy arrays of shape (num_worlds, agents, ...), agents being the policy robots in
robot order. Worlds run the scenario's rules unchanged: the robots ``options.scripted`` names run
the scenario's algorithm, the others the policy (``forage.env.controlled``).

A world that has ended (every target delivered, or no robot can act again: *terminated*; the
scenario's duration reached: *truncated*) is not stepped again until it is reset with
:meth:`WorldBatch.reset_world`; the Gymnasium and PettingZoo classes decide when.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numba import typed

from ..configuration.scenario import Scenario
from ..engine.codes import FINISHED, NEEDS_SPACE, RUNNING
from ..engine.jit import batch_entry, entry, jit
from ..engine.loop import prepare, rooms, run_steps, with_room
from ..engine.state import Parts, World
from ..errors import ConfigError
from ..running.assembly import assemble
from . import controlled
from .observe import observation_bounds, observation_names, observe

ENDED = 3  # status of a world that has ended and waits for a reset


@jit
def _step_world(w, actions, step, policy_index, obs, rewards, message_room, event_room):
    """One step of World ``w``: the policy robots' ``actions`` (A, a) in, their ``rewards`` (A,)
    and observations ``obs`` (A, D) out. Returns (next step, status) of ``run_steps``; on
    NEEDS_SPACE nothing was done."""
    op = w.algorithm_params[0]
    robots = w.robots
    for a in range(policy_index.shape[0]):
        r = policy_index[a]
        for j in range(actions.shape[1]):
            w.shared.actions[r, j] = actions[a, j]
        rewards[a] = -(robots[r].deliveries + op.pickup_reward * robots[r].pickups)
    next_step, status = run_steps(w, step, step + 1, message_room, event_room)
    if status == NEEDS_SPACE:
        return next_step, status
    total = 0.0
    for a in range(policy_index.shape[0]):
        r = policy_index[a]
        rewards[a] += robots[r].deliveries + op.pickup_reward * robots[r].pickups
        total += rewards[a]
    if op.team:
        for a in range(policy_index.shape[0]):
            rewards[a] = total
    observe(w, policy_index, obs, step)
    return next_step, status


@batch_entry
def _step_worlds(
    worlds, todo, actions, steps, status, policy_index, obs, rewards, delivered, rooms
):
    """Step every world ``k`` with ``todo[k]`` (then cleared): see :func:`_step_world`;
    ``delivered[k]`` is then its count of targets delivered."""
    for k in range(len(worlds)):
        if not todo[k]:
            continue
        todo[k] = False
        w = worlds[k]
        steps[k], status[k] = _step_world(
            w, actions[k], steps[k], policy_index, obs[k], rewards[k], rooms[0], rooms[1]
        )
        delivered[k] = w.counters[0].delivered


@entry
def _start_world(w, policy_index, out):
    """Initial modes and goals of World ``w``, and its first observation."""
    prepare(w)
    observe(w, policy_index, out, -1)


@dataclass(frozen=True)
class Spaces:
    """The shapes of a batch's arrays, and what their components mean.

    Attributes:
        agents: the policy robots' names (``robot_<n>``, n = 1..N as in every output).
        observation_names: (D,) what each component of an observation row is (see
            ``forage.env.observe``).
        observation_low, observation_high: (D,) float32 bounds of an observation row.
        action_low, action_high: (a,) float32 bounds of an action row: v (m/s), omega (rad/s)
            and, with explicit pick-up, grip (-1 .. 1).
    """

    agents: tuple[str, ...]
    observation_names: tuple[str, ...]
    observation_low: np.ndarray
    observation_high: np.ndarray
    action_low: np.ndarray
    action_high: np.ndarray


def options_of(options: controlled.Params | Mapping[str, Any] | None) -> controlled.Params:
    """The interface's options from themselves, a dict of them, or None (the defaults)."""
    if options is None:
        return controlled.Params()
    if isinstance(options, controlled.Params):
        return options
    return controlled.Params.from_dict(options)  # type: ignore[return-value]


class WorldBatch:
    """``num_worlds`` worlds of ``scenario``, stepped together (see the module docstring).

    Args:
        scenario: any scenario, or the path of a scenario file (default: the defaults); its
            algorithm drives the robots ``options.scripted`` names.
        num_worlds: how many worlds.
        options: the interface's options (``controlled.Params`` or a dict of them; default: all
            robots are the policy's, automatic pick-up, team reward, no shaping, 4 targets in
            view, no messages).

    Attributes:
        obs: (num_worlds, A, D) float32: every policy robot's latest observation (written in place).
        rewards: (num_worlds, A) float64: their rewards for the latest step.
        steps: (num_worlds,) int64: steps simulated in each world's episode.
        seeds: (num_worlds,) the seed of each world's episode.
    """

    def __init__(
        self,
        scenario: Scenario | str | Path | None = None,
        num_worlds: int = 1,
        options: controlled.Params | Mapping[str, Any] | None = None,
    ):
        if num_worlds < 1:
            raise ConfigError(f"num_worlds must be >= 1, got {num_worlds}")
        self.options = options_of(options)
        if scenario is None:
            scenario = Scenario()
        elif not isinstance(scenario, Scenario):
            scenario = Scenario.load(scenario)
        # Trajectories are not recorded: observations are the record.
        self.scenario = scenario.replace({"recording.rate": 0.0})
        policy = controlled.policy_robots(self.options, self.scenario.robots.count)
        self.policy_index = np.flatnonzero(policy).astype(np.int64)
        if len(self.policy_index) == 0:
            raise ConfigError("controlled.scripted names every robot: the policy drives none")
        self.num_worlds = num_worlds
        self.action_size = controlled.ACTION_SIZE[self.options.pickup]
        names = observation_names(self.options.camera_targets, self.options.messages)
        low, high = observation_bounds(
            self.scenario, self.options.camera_targets, self.options.messages
        )
        limits = [self.scenario.robots.speed, self.scenario.robots.turn_rate, 1.0]
        self.spaces = Spaces(
            agents=tuple(f"robot_{r + 1}" for r in self.policy_index),
            observation_names=tuple(names),
            observation_low=low,
            observation_high=high,
            action_low=-np.asarray(limits[: self.action_size], dtype=np.float32),
            action_high=np.asarray(limits[: self.action_size], dtype=np.float32),
        )
        agents = len(self.policy_index)
        self.obs = np.zeros((num_worlds, agents, len(names)), dtype=np.float32)
        self.rewards = np.zeros((num_worlds, agents))
        self.steps = np.zeros(num_worlds, dtype=np.int64)
        self.seeds = np.zeros(num_worlds, dtype=np.int64)
        self._delivered = np.zeros(num_worlds, dtype=np.int64)
        self._status = np.full(num_worlds, ENDED, dtype=np.int64)
        self._todo = np.zeros(num_worlds, dtype=np.bool_)
        self._actions = np.zeros((num_worlds, agents, self.action_size))
        self._n_steps = self.scenario.steps
        self._worlds: Any = None  # a numba.typed.List of Worlds, filled by reset_world
        self._rooms = np.zeros(2, dtype=np.int64)  # run_steps' message and event rooms

    @property
    def n_agents(self) -> int:
        return len(self.policy_index)

    def world(self, k: int) -> World:
        """World ``k`` as it is now (for tests and tools: read it, do not keep it)."""
        return self._worlds[k]  # type: ignore[no-any-return]

    def build(self, seed: int) -> World:
        """A World of the scenario with ``seed``, its robots split between the policy and the
        scenario's algorithm, at step 0 (not started)."""
        run = assemble(self.scenario.replace({"seed": int(seed)}))
        w = run.world
        inner = Parts(
            w.algorithm,
            w.algorithm_params,
            w.memory,
            w.shared,
            len(w.messages) > 0,
            w.params[0].topic_about.copy(),
            (w.robots.mode.copy(), w.robots.role.copy()),
        )
        parts = controlled.parts(self.options, inner, self.scenario.robots.count)
        return w._replace(
            algorithm=parts.tag,
            algorithm_params=parts.params,
            memory=parts.memory,
            shared=parts.shared,
        )

    def reset_world(self, k: int, seed: int) -> np.ndarray:
        """Start world ``k`` afresh with ``seed``; returns its first observation (A, D) (a view
        of :attr:`obs`)."""
        w = self.build(seed)
        _start_world(w, self.policy_index, self.obs[k])
        if self._worlds is None:  # every slot holds w until it is reset itself
            self._worlds = typed.List([w] * self.num_worlds)
            self._rooms = np.asarray(rooms(w), dtype=np.int64)
        else:
            self._worlds[k] = w
        self.steps[k] = 0
        self.seeds[k] = seed
        self._delivered[k] = 0
        self.rewards[k] = 0.0
        self._status[k] = RUNNING
        return self.obs[k]

    def step(self, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """One step of every running world, with ``actions`` (num_worlds, A, a): v (m/s) and
        omega (rad/s), clipped to the platform's limits, and with explicit pick-up the grip
        (> 0.5 take a target in reach, < -0.5 drop off). Non-finite actions are refused
        (ValueError). Rewards and observations are in :attr:`rewards`, :attr:`obs`.

        Returns (terminated, truncated), each (num_worlds,) bool: which worlds ended at this step.
        Ended worlds are not stepped again until reset (their rewards are 0).
        """
        if self._worlds is None:
            raise ConfigError("reset the worlds before stepping them")
        shape = (self.num_worlds, self.n_agents, self.action_size)
        actions = np.asarray(actions, dtype=np.float64)
        if actions.shape != shape:
            try:
                actions = np.broadcast_to(actions, shape)
            except ValueError:
                raise ValueError(f"actions must have shape {shape}, got {actions.shape}") from None
        if not np.isfinite(actions).all():
            raise ValueError("actions must be finite numbers")
        self._actions[...] = actions
        running = self._status == RUNNING
        self.rewards[~running] = 0.0
        self._todo[:] = running
        while True:
            _step_worlds(
                self._worlds,
                self._todo,
                self._actions,
                self.steps,
                self._status,
                self.policy_index,
                self.obs,
                self.rewards,
                self._delivered,
                self._rooms,
            )
            short = np.flatnonzero(self._status == NEEDS_SPACE)
            if len(short) == 0:
                break
            for k in short:
                self._worlds[k] = with_room(self._worlds[k])
                self._status[k] = RUNNING
                self._todo[k] = True
        terminated = running & (self._status == FINISHED)
        truncated = running & ~terminated & (self.steps >= self._n_steps)
        self._status[terminated | truncated] = ENDED
        return terminated, truncated

    def episodes(
        self, seeds: Sequence[int], act: Callable[[np.ndarray], np.ndarray]
    ) -> tuple[np.ndarray, np.ndarray]:
        """One whole episode in each world, world k with seed ``seeds[k]`` (the world of
        ``forage run --seed seeds[k]``), the policy robots' actions ``act(obs)`` for observations
        (num_worlds, A, D). Returns (each world's return, :meth:`team_rewards` summed over the
        episode, and its deliveries, every robot's), each (num_worlds,)."""
        if len(seeds) != self.num_worlds:
            raise ConfigError(f"episodes needs {self.num_worlds} seeds, got {len(seeds)}")
        for k, seed in enumerate(seeds):
            self.reset_world(k, int(seed))
        returns = np.zeros(self.num_worlds)
        running = np.ones(self.num_worlds, dtype=np.bool_)
        while running.any():
            terminated, truncated = self.step(act(self.obs))
            returns += self.team_rewards() * running
            running &= ~(terminated | truncated)
        return returns, self.delivered()

    def team_rewards(self) -> np.ndarray:
        """(num_worlds,) the latest step's reward of each world's policy robots as a team: the
        team reward, or the sum of the individual ones."""
        if self.options.reward == "team":
            return self.rewards[:, 0].copy()
        return self.rewards.sum(axis=1)

    def delivered(self) -> np.ndarray:
        """(num_worlds,) int64: targets delivered in each world's episode so far (every robot's)."""
        return self._delivered.copy()
