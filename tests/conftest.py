"""Shared fixtures: small scenarios, a way to run the compiled loop step by step, and a headless
Chromium for the replay tests."""

from __future__ import annotations

import numpy as np
import pytest

import forage
from forage.assembly import assemble
from forage.engine import bus, loop
from forage.layouts import MAPS_DIR
from forage.simulation import resolve

MAPS = MAPS_DIR / "swarmathon2017"  # the Swarmathon 2017 maps shipped in the package


def world_of(scenario: forage.Scenario, positions: np.ndarray | None = None):
    """The engine's World at step 0 for ``scenario`` (targets at ``positions`` if given)."""
    return assemble(scenario, positions=positions).world


def step_through(world, steps: int, check=None):
    """Run the loop for ``steps`` steps one step at a time (through the real driver, which grows
    the logs as needed), calling ``check(world, step)`` after each; returns the Outcome."""
    world.params.n_steps = steps
    return loop.run(world, inspect=check)


@pytest.fixture(scope="session")
def paper_runs():
    """One DDSA and one MMDF run of the paper scenario (seed 1)."""
    return {alg: forage.simulate(resolve(algorithm=alg, seed=1)) for alg in ("ddsa", "mmdf")}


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


@pytest.fixture(scope="module")
def browser():
    """Debian's Chromium, headless, through Playwright (see replay_support.py)."""
    from replay_support import CHROMIUM, CHROMIUM_ARGS

    assert CHROMIUM.is_file(), "the replay tests need Debian's chromium: apt-get install chromium"
    from playwright.sync_api import sync_playwright

    with sync_playwright() as playwright:
        chromium = playwright.chromium.launch(executable_path=str(CHROMIUM), args=CHROMIUM_ARGS)
        yield chromium
        chromium.close()


@pytest.fixture
def open_page(browser):
    """Opens replay pages (``open_page(path, viewport=..., hash="#t=...")`` -> a Replay) and
    closes them after the test."""
    from replay_support import Replay

    opened = []

    def open_one(path, **options):
        replay = Replay(browser, path, **options)
        opened.append(replay)
        return replay

    yield open_one
    for replay in opened:
        replay.page.close()
