"""The compiled time loop and its Python driver.

One step, for every robot in index order: tick its timed action; sense (the camera; the sonar and
home tags when the decision needs them), on the state at the start of the step; decide (its
algorithm). Then, for all robots: command (the
controllers), integrate (paper eq. 1), resolve contacts, update pose estimates, count contacts,
rebuild the robot hash. Trajectories are sampled at the start of a step. A message published at step
s reaches others at step s + latency_steps or later, so decisions within a step do not depend on the
robot order, except for true-world conflicts (two robots taking one target: the lower index wins).

The loop runs in chunks: it returns early when a log is nearly full (the driver grows it and calls
again) and at chunk boundaries chosen by the driver for progress reporting. Results do not depend
on the chunking.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from types import ModuleType

import numba
import numpy as np
from numba import prange

from .bus import advance_window
from .codes import (
    ACT_DEAD,
    EV_DETECTED,
    FINISHED,
    GHOST,
    NEEDS_SPACE,
    NO_ACTION,
    NOTHING_ENDED,
    RUNNING,
)
from .dispatch import (
    algorithm_of,
    decide_robot,
    finished_robot,
    inlined_decision,
    start_robots,
)
from .geometry import in_trapezoid
from .jit import copy_of, entry, inlined, inlined_phase, jit, phase, threaded_entry
from .physics import command, count_contacts, integrate, localise, resolve_contacts, start_estimates
from .recording import log_event, sample_trajectories, tally_time
from .rng import uniform
from .rules import die, outcome_of, tick_action
from .sensors import build_robot_grid, camera, find_neighbours, insert_nearest
from .state import View, World, grown

GHOSTS_PER_FRAME = 16  # most false detections one frame can add


@jit
def _all_finished(w):
    robots = w.robots
    for r in range(robots.shape[0]):
        if not robots[r].alive:
            continue
        if not finished_robot(w, robots, w.intents, r):
            return False
    return True


@jit
def _false_detections(p, c, targets, seen, seen_d2, rob, n_seen):
    """Add this frame's false detections to what robot ``rob`` sees (``seen``, ``seen_d2``: see
    :func:`_sense`): a Poisson number (mean ``noise.false_detection_rate``) of ghost targets at
    random points of its footprint, written to spare rows of ``targets``."""
    chance = math.exp(-p.false_detection_rate)
    cumulative = chance
    draw = uniform(rob.noise_rng)
    count = 0
    while draw > cumulative and count < GHOSTS_PER_FRAME:
        count += 1
        chance *= p.false_detection_rate / count
        cumulative += chance
    c_, s_ = math.cos(rob.theta), math.sin(rob.theta)
    for _ in range(count):
        g = p.n_real + c.ghosts  # the driver keeps room for 16 a robot per step (see run_steps)
        while True:  # a uniform point of the trapezoid, by rejection from its bounding box
            ahead = p.cam_near + (p.cam_far - p.cam_near) * uniform(rob.noise_rng)
            left = p.cam_far_half * (2.0 * uniform(rob.noise_rng) - 1.0)
            if in_trapezoid(ahead, left, p.cam_near, p.cam_far, p.cam_near_half, p.cam_far_half):
                break
        ghost = targets[g]
        ghost.x = rob.x + c_ * ahead - s_ * left
        ghost.y = rob.y + s_ * ahead + c_ * left
        ghost.state = GHOST
        c.ghosts += 1
        n_seen = insert_nearest(seen, seen_d2, n_seen, p.cam_max, g, ahead * ahead + left * left)
    return n_seen


@jit
def _sense(p, c, targets, target_grid, seen, seen_d2, rob):
    """What robot ``rob``'s camera reports this frame: targets in its footprint, each seen with
    probability ``noise.detection_probability``, plus false detections. Returns how many, their ids
    in ``seen[:n]`` nearest first and their squared distances (m^2) in ``seen_d2[:n]``.

    It takes the World's arrays one by one, not the World: a compiled call passes every array of
    a tuple as its fields, and the World's 29 cost some 200 words pushed per robot and step (a
    tenth of the paper run's time, measured with perf; docs/benchmarks.md)."""
    n_seen = camera(p, targets, target_grid, rob.x, rob.y, rob.theta, seen, seen_d2)
    if p.detection_probability < 1.0:
        kept = 0
        for k in range(n_seen):
            if uniform(rob.noise_rng) < p.detection_probability:
                seen[kept] = seen[k]
                seen_d2[kept] = seen_d2[k]
                kept += 1
        n_seen = kept
    if p.false_detection_rate > 0.0:
        n_seen = _false_detections(p, c, targets, seen, seen_d2, rob, n_seen)
    return n_seen


@inlined
def _sense_and_decide(p, c, w, step):
    """Sense and decide, robot after robot, on the state at the start of the step. Inlined into
    the loop: a call would pass the World's 29 arrays as their fields, some 200-300 words pushed
    every step (4-6% of the paper run's time, measured with perf)."""
    robots = w.robots
    algorithm = algorithm_of(w)
    view = View(
        robots,
        w.cargo,
        w.waypoints,
        w.targets,
        w.target_grid,
        w.messages,
        (w.report_heads, w.report_rings),
        w.events,
        w.memory,
        w.shared,
        w.seen,
        w.near,
        w.n_near,
        w.hashed_xy,
        w.observation,
        w.intents,
    )
    for r in range(robots.shape[0]):
        rob = robots[r]
        if rob.alive and step >= rob.death_step:
            die(p, c, rob, r, w.cargo, w.targets, w.target_grid, w.events, step)
        if not rob.alive:
            rob.activity = ACT_DEAD
            rob.activity_steps[ACT_DEAD] += 1
            continue
        busy, completed = tick_action(rob)
        if not busy:
            n_seen = _sense(p, c, w.targets, w.target_grid, w.seen, w.seen_d2, rob)
            for k in range(n_seen):
                t = w.seen[k]
                if w.targets[t].detected_step < 0:
                    w.targets[t].detected_step = step
                    w.targets[t].detected_by = r
                    if t < p.n_real:
                        log_event(c, w.events, step, t, EV_DETECTED, r)
            ended = NOTHING_ENDED
            if completed != NO_ACTION:  # the rare step a timed action ends: no call otherwise
                ended = outcome_of(
                    p, c, rob, r, w.cargo, w.targets, w.target_grid, w.events, step, completed
                )
            decide_robot(w, p, c, view, r, step, n_seen, ended)
            rob.activity = algorithm.MODE_ACTIVITY[rob.mode]
        rob.activity_steps[rob.activity] += 1


@inlined_phase
def _move(p, c, w, step):
    """Motion for all robots: controllers, kinematics, contacts, estimates, then the robot hash and
    neighbour lists for the next step, and the contacts that began. Every robot loop here but the
    hash's counting sort runs on threads in a threaded loop (``steps_for(module, threaded=True)``)."""
    robots = w.robots
    params = w.params  # loops on threads read the record in its array (see jit.phase)
    for r in prange(robots.shape[0]):
        command(params[0], robots[r])
        integrate(params[0], robots[r])
    resolve_contacts(params, robots, w.near, w.n_near, w.bodies, w.shift, w.contact_lists)
    for r in prange(robots.shape[0]):
        localise(params[0], robots[r], step)
        if robots[r].alive:
            tally_time(params[0], robots[r])
    prepare_hash(w)
    count_contacts(params, robots, w.near, w.n_near, w.bodies, c.contact_tally)


@entry
def move(w):
    """One step of motion alone (no sensing, no decisions): for tests and tools."""
    _move(w.params[0], w.counters[0], w, 0)


def _run_steps(w, first, last, message_room, event_room):
    """Run steps ``first`` .. ``last - 1`` of the World ``w``; returns (next step, RUNNING |
    FINISHED | NEEDS_SPACE). Stops early when the message log has fewer than ``message_room`` free
    rows, the event log fewer than ``event_room`` (the most one step can use), or the target table
    fewer free rows than one step of false detections can take."""
    p = w.params[0]
    c = w.counters[0]
    robots = w.robots
    ghost_room = 0 if p.false_detection_rate == 0.0 else GHOSTS_PER_FRAME * robots.shape[0]
    for step in range(first, last):
        if (
            w.messages.shape[0] - c.messages < message_room
            or w.events.shape[0] - c.events < event_room
        ):
            return step, NEEDS_SPACE
        if w.targets.shape[0] - p.n_real - c.ghosts < ghost_room:
            return step, NEEDS_SPACE
        if p.record_every > 0 and step % p.record_every == 0:
            sample_trajectories(c, w.trajectory, robots)
        advance_window(p, c, w.messages, step)
        _sense_and_decide(p, c, w, step)
        _move(p, c, w, step)
        all_delivered = c.delivered == p.n_real and p.n_real > 0
        if all_delivered or _all_finished(w):
            return step + 1, FINISHED
    return last, RUNNING


run_steps = entry(_run_steps)


def steps_for(module: ModuleType, threaded: bool = False) -> Callable:
    """The compiled loop of one algorithm (``module``): :data:`run_steps` (or, ``threaded``, its
    twin) with the algorithm's decision inlined into it at Numba's IR level
    (``dispatch.inlined_decision``), so that no call passes the View's arrays for each robot's
    decision. The driver (:func:`run`) runs it; ``run_steps`` calls the decision instead, for
    tools and tests that call the loop directly."""
    key = (module.__name__, threaded)
    if key not in _LOOPS:
        suffix = module.__name__.replace(".", "_")
        sense = inlined(copy_of(_sense_and_decide, suffix, decide_robot=inlined_decision(module)))
        steps = copy_of(_run_steps, suffix, _sense_and_decide=sense)
        _LOOPS[key] = threaded_entry(steps) if threaded else entry(steps)
    return _LOOPS[key]


_LOOPS: dict[tuple[str, bool], Callable] = {}  # steps_for's, by module name and threading


@phase
def prepare_hash(w):
    """Build the robot hash and neighbour lists from the robots' current positions."""
    p = w.params[0]
    build_robot_grid(
        p, w.robots, w.robot_buckets, w.robot_order, w.slot_xy, w.slot_cells, w.hashed_xy
    )
    find_neighbours(
        w.params, w.robot_buckets, w.robot_order, w.slot_xy, w.slot_cells, w.near, w.n_near
    )


@entry
def prepare(w):
    """Initial modes and goals, and the first robot hash."""
    p = w.params[0]
    start_robots(w, p, w.robots, w.waypoints)
    start_estimates(p, w.robots)
    prepare_hash(w)


@entry
def finish(w):
    """Record the final state as the last trajectory sample."""
    sample_trajectories(w.counters[0], w.trajectory, w.robots)


def rooms(world: World) -> tuple[int, int]:
    """The free rows ``run_steps`` must see in the message and event logs before a step (the most
    one step can use): (message_room, event_room). An algorithm that publishes nothing gets no
    message log."""
    event_room = len(world.robots) * (int(world.params[0].cam_max) + 8) + 16
    return (event_room if len(world.messages) > 0 else 0), event_room


def with_room(world: World) -> World:
    """The World with its message and event logs (and, with false detections, its target table)
    grown, for a ``run_steps`` that stopped with NEEDS_SPACE."""
    message_room, event_room = rooms(world)
    ghosts = world.params[0].false_detection_rate > 0
    return world._replace(
        messages=grown(world.messages, 2 * len(world.messages) + message_room),
        events=grown(world.events, 2 * len(world.events) + event_room),
        targets=grown(world.targets, 2 * len(world.targets) + GHOSTS_PER_FRAME * len(world.robots))
        if ghosts
        else world.targets,
    )


@dataclass
class Outcome:
    """The World after the run, and how the run went."""

    world: World
    steps: int  # steps simulated
    finished_early: bool  # every target delivered before the duration (not: robots all stopped)
    wall_time: float  # s spent in the loop


def run(
    world: World,
    progress: Callable[[int], None] | None = None,
    chunk_steps: int = 0,
    inspect: Callable[[World, int], None] | None = None,
    threads: int = 1,
) -> Outcome:
    """Drive the compiled loop to the end of the run.

    Args:
        progress: called with the number of steps done after every chunk.
        chunk_steps: steps per chunk when ``progress`` is given (0 = one chunk).
        inspect: called with the World (as it is now: logs may have been grown) and the step just
            simulated, after every step (the run then goes one step per chunk: for tests and tools).
        threads: threads of the motion phase (1: the single-threaded loop; at most Numba's
            ``NUMBA_NUM_THREADS``, checked by the caller). The results are the same for any number
            (see ``jit.phase``).
    """
    if threads > 1:
        numba.set_num_threads(threads)
    steps_of = steps_for(algorithm_of(world), threaded=threads > 1)
    if inspect is not None:
        chunk_steps = 1
    p = world.params[0]
    n_steps = int(p.n_steps)
    message_room, event_room = rooms(world)
    started = time.perf_counter()
    step = 0
    status = RUNNING
    with np.errstate(over="ignore"):  # uint64 hashing wraps by design (matters without the JIT)
        prepare(world)
        while step < n_steps:
            chunked = (progress is not None or inspect is not None) and chunk_steps > 0
            stop = min(n_steps, step + chunk_steps) if chunked else n_steps
            step, status = steps_of(world, step, stop, message_room, event_room)
            if status == NEEDS_SPACE:
                world = with_room(world)
                continue
            if progress is not None:
                progress(step)
            if inspect is not None:
                inspect(world, step - 1)
            if status == FINISHED:
                break
        finish(world)
    all_delivered = p.n_real > 0 and int(world.counters[0].delivered) == int(p.n_real)
    early = status == FINISHED and all_delivered and step < n_steps
    return Outcome(world, int(step), early, time.perf_counter() - started)
