"""Worlds for tests: a scenario's World at step 0, robots placed by hand, the compiled loop run
step by step, messages published by hand."""

from __future__ import annotations

import numpy as np

import forage
from forage.algorithms import contract, mmdf
from forage.configuration.shipped import MAPS as MAPS_DIR
from forage.engine import behaviours, bus, codes, intents, loop, sensors
from forage.engine.state import grown
from forage.running.assembly import assemble

MAPS = MAPS_DIR / "swarmathon2017"  # the Swarmathon 2017 maps shipped in the package


def world_of(scenario: forage.Scenario, positions: np.ndarray | None = None):
    """The engine's World at step 0 for ``scenario`` (targets at ``positions`` if given)."""
    return assemble(scenario, positions=positions).world


def step_through(world, steps: int, check=None):
    """Run the loop for ``steps`` steps one step at a time (through the real driver, which grows
    the logs as needed), calling ``check(world, step)`` after each; returns the Outcome."""
    world.params.n_steps = steps
    return loop.run(world, inspect=check)


def placed_world(poses, *, targets=None, **overrides):
    """A World whose robots stand at ``poses`` ((N, 3): x, y, theta), ready for ``loop.move``:
    the robot hash and neighbour lists are built, every robot is told to STOP."""
    poses = np.asarray(poses, dtype=np.float64).reshape(-1, 3)
    scenario = forage.Scenario().replace({"robots.count": len(poses), **overrides})
    positions = (
        np.zeros((0, 2))
        if targets is None
        else np.asarray(targets, dtype=np.float64).reshape(-1, 2)
    )
    world = world_of(scenario, positions)
    loop.prepare(world)
    rob = world.robots
    rob.x, rob.y, rob.theta = poses.T
    rob.est_x, rob.est_y, rob.est_theta = poses.T
    rob.start_x, rob.start_y = poses[:, 0], poses[:, 1]
    rob.motion = 0
    loop.prepare_hash(world)
    return world


def publish(world, topic, sender, target, step, x=0.0, y=0.0):
    """Publish a message on ``world``'s bus as robot ``sender`` at ``step``; returns its index."""
    p, c = world.params[0], world.counters[0]
    reports = (world.report_heads, world.report_rings)
    return bus.publish(
        p,
        c,
        world.messages,
        world.targets,
        world.robots,
        reports,
        topic,
        sender,
        target,
        x,
        y,
        step,
    )


def drive_to(world, r, x, y):
    """Order robot ``r`` to drive (waypoint controller) to (x, y)."""
    world.robots.goal_x[r] = x
    world.robots.goal_y[r] = y
    world.robots.motion[r] = 1


ROOM = 5000  # rows of message and event log kept free for a hand-built MMDF world


def collector_world(poses, targets, reported=(), claims=(), **overrides):
    """An MMDF World whose robots are all collectors needing a target, at ``poses``. ``reported``
    are (target, x, y) reports every robot has received by step 0; ``claims`` (robot, target)
    claims standing at step 0 (the robot heading for its target)."""
    world = placed_world(poses, targets=targets, algorithm="mmdf", **overrides)
    world = world._replace(
        messages=grown(world.messages, 4 * ROOM), events=grown(world.events, 4 * ROOM)
    )
    rob = world.robots
    rob.role = contract.ROLE_COLLECTOR
    rob.mode = mmdf.NEED_TARGET
    rob.wp_next = rob.wp_end
    for target, x, y in reported:
        publish(world, codes.DETECTED, 0, target, -5, x, y)
    for robot, target in claims:
        x, y = world.targets.x[target], world.targets.y[target]
        publish(world, codes.CLAIMED, robot, target, -5, x, y)
        mem = world.memory[robot]
        mem.claimed, mem.claim_step, mem.claim_x, mem.claim_y = target, -5, x, y
        mem.is_claimer = True
        tally = world.shared.tally[0]
        world.shared.claimers[tally.claimers] = robot
        tally.claimers += 1
        rob.mode[robot] = mmdf.GO_TO_TARGET
        rob.goal_x[robot], rob.goal_y[robot], rob.motion[robot] = x, y, 1
        i = world.intents  # decide(o, i): its standing order, as if its decision had given it
        i.motion[robot], i.x[robot], i.y[robot] = intents.GOAL, x, y
    world.intents.mode, world.intents.role = rob.mode, rob.role
    return world


def sonar_of(world, r=0):
    """Robot ``r``'s sonar reading now (side bits, nearest range in m): ``sensors.sonar`` on the
    neighbour lists of the world's last hash build."""
    return sensors.sonar(
        world.params[0], world.robots, world.hashed_xy, world.near, world.n_near, r
    )


def obstacle_step(world, r=0, response=codes.AVOID_SIDESTEP):
    """One step of robot ``r``'s obstacle handling on its sonar reading now, as the engine's
    carrying out of an intent makes it: True while an obstacle episode lasts."""
    mask, nearest = sonar_of(world, r)
    return behaviours.handle_obstacles_sensed(
        world.params[0], world.robots[r], mask, nearest, response
    )
