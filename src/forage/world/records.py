"""From a Scenario to the engine's World at step 0: loop parameters, lifetimes, containers.

The translation between the configuration (``forage.configuration.scenario``) and the engine's records
(``forage.engine.state``), a layer above both: the engine itself knows no scenario.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from ..engine import state as st
from ..engine.intents import INTENT, OBSERVATION
from ..engine.rng import seed_streams
from ..engine.state import Parts
from .arena import engine_fields, robot_nests, start_poses

if TYPE_CHECKING:  # the algorithm's share of the World comes from the algorithm's parts
    from ..configuration.scenario import Scenario

GPS_FIX_INTERVAL_S = (
    1.0  # the localisation error models are updated once a second, as GPS fixes come
)


def make_params(scenario: Scenario, n_targets: int, keys: np.ndarray) -> np.recarray:
    """The loop's scalar parameters, in loop units (steps, radians), as a one-row record array.
    ``keys`` (3,) uint64 are the run's hash keys: message loss, blackouts, heartbeats."""
    s = scenario
    n = s.noise
    h = s.handling
    fix_steps = max(1, round(GPS_FIX_INTERVAL_S / s.dt))
    gps_a = math.exp(-fix_steps * s.dt / n.gps_correlation_time)
    half = s.arena.size / 2
    arena = engine_fields(s, s.sonar.range)
    grid_size, grid_n = st.target_grid_shape(half, n_targets)
    ring_width, rings = st.report_rings(half)
    return st.records(
        1,
        st.PARAMS,
        dt=s.dt,
        n_steps=s.steps,
        arena_half=half,
        reach=half - s.robots.radius,
        nest_half=s.arena.nest_size / 2,
        radius=s.robots.radius,
        speed=s.robots.speed,
        turn_rate=s.robots.turn_rate,
        heading_tolerance=s.controller.heading_tolerance,
        heading_gain=s.controller.heading_gain,
        goal_tolerance=s.controller.goal_tolerance,
        pivot_tolerance=s.controller.pivot_tolerance,
        cam_near=s.camera.near,
        cam_far=s.camera.far,
        cam_near_half=s.camera.near_half_width,
        cam_far_half=s.camera.far_half_width,
        cam_max=s.camera.max_targets,
        sonar_side=math.radians(s.sonar.side_angle_deg),
        sonar_range=s.sonar.range,
        sonar_trigger=s.sonar.trigger_distance,
        sidestep_distance=s.avoidance.sidestep_distance,
        sidestep_angle=math.radians(s.avoidance.sidestep_angle_deg),
        sidestep_steps=max(1, s.duration_steps(s.avoidance.sidestep_timeout)),
        give_up_after=s.avoidance.give_up_after,
        stall_steps=s.duration_steps(s.avoidance.stall_timeout),
        capacity=h.capacity,
        gripper_offset=h.gripper_offset,
        pickup_radius=h.pickup_radius,
        approach_speed=h.approach_speed,
        approach_min_speed=h.approach_min_speed,
        pickup_steps=s.duration_steps(h.pickup_duration),
        dropoff_inset=h.dropoff_inset,
        dropoff_drive_speed=h.dropoff_drive_speed,
        dropoff_pass_steps=max(1, s.duration_steps(h.dropoff_pass_time)),
        release_steps=s.duration_steps(h.dropoff_release),
        dropoff_steps=s.duration_steps(h.dropoff_duration),
        reverse_speed=h.dropoff_reverse_speed,
        home_search_radius=h.home_search_radius,
        nest_obstacle=s.avoidance.nest_is_obstacle,
        avoid_in_dropoff=s.avoidance.during_dropoff,
        ignore_centre_after_pickup=s.avoidance.ignore_centre_after_pickup,
        rotate_clear_steps=s.duration_steps(s.avoidance.rotate_clear_time),
        rotate_forward=s.avoidance.rotate_forward,
        push=s.robots.contacts == "push",
        latency_steps=max(1, s.duration_steps(s.comms.latency)),
        loss=s.comms.loss,
        loss_key=keys[0],
        record_every=0 if s.recording.rate == 0 else max(1, round(1.0 / (s.recording.rate * s.dt))),
        nest_area_radius=s.recording.nest_area_radius,
        grid_size=grid_size,
        grid_n=grid_n,
        # The robot hash must hold every interaction: contacts (2 r, plus a step of motion for each
        # robot) and sonar events (trigger distance plus the other robot's radius).
        robot_cell=max(
            2 * s.robots.radius + 2 * s.top_speed * s.dt,
            s.sonar.trigger_distance + s.robots.radius,
        ),
        robot_mask=st.robot_hash_buckets(s.robots.count) - 1,
        robot_shift=32 - int(math.log2(st.robot_hash_buckets(s.robots.count))),
        ring_width=ring_width,
        n_rings=len(rings) - 1,
        n_real=n_targets,
        fix_steps=fix_steps,
        gps_a=gps_a,
        gps_b=n.gps_std * math.sqrt(1.0 - gps_a * gps_a),
        odometry_drift=n.odometry_drift,
        detection_probability=n.detection_probability,
        false_detection_rate=n.false_detection_rate,
        blackout_fraction=n.blackout_fraction,
        blackout_steps=max(1, s.duration_steps(n.blackout_duration)),
        blackout_key=keys[1],
        perfect_comms=s.comms.loss == 0.0 and n.blackout_fraction == 0.0,
        drop_cargo=s.failures.drop_cargo,
        heartbeat_steps=max(1, s.duration_steps(s.failures.heartbeat_interval)),
        heartbeat_timeout_steps=max(1, s.duration_steps(s.failures.heartbeat_timeout)),
        heartbeat_key=keys[2],
        **arena,
    )


def death_steps(scenario: Scenario, seed: np.random.SeedSequence) -> np.ndarray:
    """The step at which each robot dies (``state.NEVER`` for none): the earlier of its scheduled
    death (``failures.schedule``) and an exponential lifetime of rate ``failures.rate`` per hour."""
    n = scenario.robots.count
    steps = np.full(n, st.NEVER, dtype=np.int64)
    if scenario.failures.rate > 0.0:
        lifetimes = np.random.default_rng(seed).exponential(3600.0 / scenario.failures.rate, size=n)
        steps = np.minimum(steps, np.ceil(lifetimes / scenario.dt).astype(np.int64))
    for robot, seconds in scenario.failures.schedule:
        steps[robot - 1] = min(steps[robot - 1], scenario.duration_steps(seconds))
    return steps


def ghost_capacity(scenario: Scenario) -> int:
    """Rows for false detections to start with: their expected number over the run (the driver
    grows the table if more come), or none when the model is off."""
    mean = scenario.noise.false_detection_rate * scenario.steps * scenario.robots.count
    return 0 if mean == 0 else int(mean + 16 * scenario.robots.count + 64)


def initial_world(
    scenario: Scenario,
    positions: np.ndarray,
    waypoints: list[np.ndarray],
    seeds: np.random.SeedSequence,
    algorithm: Parts,
) -> st.World:
    """Every array of a run of ``scenario`` with targets at ``positions`` (M, 2), every robot
    following its ``waypoints`` ((k, 2) each), at step 0, with the ``algorithm``'s parts (its
    identity, parameters, memory and shared state); random streams come from ``seeds`` (the run's
    SeedSequence child for the engine)."""
    robot_seeds, bus_seed, noise_seeds, failure_seed = seeds.spawn(4)
    n, m = scenario.robots.count, len(positions)
    params = make_params(scenario, m, bus_seed.generate_state(3, dtype=np.uint64))
    params[0].topic_about[:] = algorithm.topic_about
    p = params[0]
    robots, flat_waypoints = st.allocate_robots(
        start_poses(scenario),
        waypoints,
        seed_streams(robot_seeds, n),
        seed_streams(noise_seeds, n),
        death_steps(scenario, failure_seed),
    )
    robots.cruise = scenario.robots.speed
    robots.nest = robot_nests(n, int(p.n_nests))
    intents = st.records(n, INTENT)
    if algorithm.initial is not None:  # its robots' mode and role before their first decision
        intents.mode = robots.mode = algorithm.initial[0]
        intents.role = robots.role = algorithm.initial[1]
    targets, target_grid = st.allocate_targets(
        positions, float(p.arena_half), ghost_capacity(scenario)
    )
    rings = st.report_rings(float(p.arena_half))[1]
    samples = 0 if p.record_every == 0 else int(p.n_steps) // int(p.record_every) + 2
    cam_max = int(p.cam_max)
    return st.World(
        params=params,
        counters=st.records(1, st.COUNTERS),
        robots=robots,
        cargo=np.full((n, scenario.handling.capacity), -1, dtype=np.int64),
        waypoints=flat_waypoints,
        targets=targets,
        target_grid=target_grid,
        robot_buckets=np.zeros(int(p.robot_mask) + 2, dtype=np.int64),
        robot_order=np.zeros(n, dtype=np.int64),
        slot_xy=np.zeros((n, 2)),
        slot_cells=np.zeros((n, 2), dtype=np.int64),
        hashed_xy=np.zeros((n, 2)),
        messages=st.empty_messages(6 * m + 64 * n if algorithm.uses_bus else 0),
        report_heads=np.full(int(rings[-1]), -1, dtype=np.int64),
        report_rings=rings,
        events=st.empty_events(4 * m + 64),
        trajectory=np.zeros((samples, n), dtype=st.SAMPLE).view(np.recarray),
        algorithm=algorithm.tag,
        algorithm_params=algorithm.params,
        memory=algorithm.memory,
        shared=algorithm.shared,
        seen=np.zeros(cam_max, dtype=np.int64),
        seen_d2=np.zeros(cam_max),
        observation=st.records(1, OBSERVATION),
        intents=intents,
        near=np.zeros(
            (n, min(n, st.neighbour_capacity(float(p.radius), float(p.robot_cell)))), dtype=np.int64
        ),
        n_near=np.zeros(n, dtype=np.int64),
        bodies=np.zeros((n, 4)),
        shift=np.zeros((n, 2)),
        contact_lists=np.zeros((n, 4), dtype=np.int64),
    )
