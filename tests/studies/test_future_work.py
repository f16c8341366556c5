"""The paper's future work: several nests, loads above one with planned routes, arenas
of any shape with obstacles. Each rule by a small scenario that would come out differently
without it; the coverage of MMDF's regions by the independent reference of support/coverage.py."""

from __future__ import annotations

import json
import math
import re

import numpy as np
import pytest
import shapely
from shapely import unary_union
from shapely.ops import polylabel

from forage import Scenario, simulate
from forage.algorithms import ddsa, mmdf
from forage.algorithms.contract import shape_geometry
from forage.algorithms.mmdf.routes import improve_route, route_metres
from forage.cli import main
from forage.configuration import shipped
from forage.engine import codes, loop, rules
from forage.errors import ConfigError
from forage.running.conformance import step_world
from forage.world.arena import read_world_obstacles, shape_of, start_poses, target_area
from forage.world.layouts import Region, build_layout
from forage.world.territory import territories
from support.coverage import swept
from support.worlds import collector_world, placed_world, sonar_of, world_of

SCENARIOS = shipped.SCENARIOS
TWO_NESTS = [[-3.75, 0.0], [3.75, 0.0]]
FOUR_NESTS = [[-3.75, -3.75], [3.75, -3.75], [-3.75, 3.75], [3.75, 3.75]]
L_SHAPE = [[-7.5, -7.5], [7.5, -7.5], [7.5, 0.0], [0.0, 0.0], [0.0, 7.5], [-7.5, 7.5]]
BOXES = [
    [[2.0, 2.0], [3.5, 2.0], [3.5, 3.0], [2.0, 3.0]],
    [[-4.0, -1.0], [-3.0, -1.0], [-3.0, 1.0], [-4.0, 1.0]],
]

ARENAS = {
    "two-nests": {"robots.count": 4, "arena.nests": TWO_NESTS},
    "four-nests": {"robots.count": 8, "arena.nests": FOUR_NESTS},
    "uneven-nests": {"robots.count": 6, "arena.nests": [[-4.0, -3.0], [4.0, -3.0], [0.0, 4.0]]},
    "l-shape": {"robots.count": 3, "arena.boundary": L_SHAPE, "arena.nests": [[-3.75, -3.75]]},
    "boxes": {"robots.count": 3, "arena.obstacles": BOXES},
    "swarmathon-obstacles": {
        "robots.count": 3,
        "arena.obstacles_file": str(SCENARIOS / "swarmathon_obstacles.world"),
    },
}


def scenario_of(name, **more):
    return Scenario().replace({"algorithm": "mmdf", **ARENAS[name], **more})


# ------------------------------------------------------------------------------------------ nests
@pytest.mark.parametrize("nest", [0, 1])
def test_a_target_dropped_in_any_nest_is_delivered_once(nest):
    world = placed_world(
        [(0.0, 0.0, 0.0), (0.0, 3.0, 0.0)], targets=[(5.0, 5.0)], **{"arena.nests": TWO_NESTS}
    )
    p, c, rob = world.params[0], world.counters[0], world.robots[0]
    centre = TWO_NESTS[nest]
    rob.x, rob.y, rob.theta = centre[0] - p.gripper_offset, centre[1], 0.0  # gripper at its centre
    rules.take_target(
        p, c, rob, 0, world.cargo, world.targets, world.target_grid, world.events, 0, 1
    )
    args = (p, c, rob, 0, world.cargo, world.targets, world.target_grid, world.events)
    assert rules.release_cargo(*args, 90, False) == 1
    assert world.targets.state[0] == codes.DELIVERED and world.targets.delivered_step[0] == 90
    assert rules.release_cargo(*args, 95, False) == 0  # nothing left to deliver: not twice
    assert c.delivered == 1 and world.targets.delivered_step[0] == 90


def test_a_target_dropped_between_the_nests_is_not_delivered():
    world = placed_world(
        [(0.0, 0.0, 0.0), (0.0, 3.0, 0.0)], targets=[(5.0, 5.0)], **{"arena.nests": TWO_NESTS}
    )
    p, c, rob = world.params[0], world.counters[0], world.robots[0]
    rules.take_target(
        p, c, rob, 0, world.cargo, world.targets, world.target_grid, world.events, 0, 1
    )
    args = (p, c, rob, 0, world.cargo, world.targets, world.target_grid, world.events)
    assert rules.release_cargo(*args, 90, False) == 0
    assert world.targets.state[0] == codes.ON_GROUND and c.delivered == 0


@pytest.mark.parametrize("algorithm", ["mmdf", "ddsa", "cpfa"])
def test_with_two_nests_robots_start_about_and_deliver_to_both(algorithm):
    s = Scenario().replace(
        {"algorithm": algorithm, "robots.count": 4, "arena.nests": TWO_NESTS, "duration": 600.0}
    )
    poses = start_poses(s)
    nests = np.array(TWO_NESTS)
    of = np.arange(4) % 2  # robot i belongs to nest i mod 2
    assert np.allclose(np.hypot(*(poses[:, :2] - nests[of]).T), s.robots.start_radius)
    result = simulate(s)
    delivered = result.targets.dropna(subset=["delivered_time"])
    assert len(delivered) == result.metrics["delivered"] > 10
    assert delivered["id"].is_unique
    traj = result.trajectory
    where = []
    for _, target in delivered.iterrows():
        at = traj[(traj.robot == target.delivered_by) & (traj.time <= target.delivered_time)]
        x, y = at.x.iloc[-1], at.y.iloc[-1]
        where.append(int(np.argmin(np.hypot(nests[:, 0] - x, nests[:, 1] - y))))
    assert set(where) == {0, 1}
    if algorithm == "cpfa":  # CPFA makes the nest nearest to a find its own (MPFA's rule)
        assert set(result.robots["nest"]) <= {1, 2}
    else:
        assert result.robots["nest"].tolist() == [1, 2, 1, 2]


@pytest.mark.parametrize("name", ["two-nests", "four-nests", "uneven-nests"])
def test_each_nest_has_its_share_of_the_arena_and_equal_area_regions(name):
    s = scenario_of(name)
    shape = shape_of(s)
    counts = np.bincount(np.arange(s.robots.count) % len(shape.nests))
    parts = territories(shape, counts)
    free = shape.free().area
    for part, count in zip(parts, counts, strict=True):
        assert part.free.area == pytest.approx(free * count / counts.sum(), abs=1e-7 * free)
    plan = mmdf.plan(s)
    regions = [shape_geometry(rings) for rings in plan.shapes]
    areas = [g.area for g in regions]
    assert np.allclose(areas, free / s.robots.count, rtol=0, atol=1e-6 * free)
    for r, region in enumerate(regions):  # each robot's region lies in its own nest's territory
        own = parts[r % len(shape.nests)].free
        assert region.difference(own.buffer(1e-6)).area < 1e-9


def test_a_collector_locks_sectors_of_its_own_nest_only():
    """Robot 0 (nest 1) holds a claim on T0; T1 lies in that sector about nest 1 and is nearer to
    robots 1 and 2 than T2, outside it. Robot 2, of nest 1, leaves T1 alone; robot 1, of nest 2,
    whose paths to its own nest the sector does not protect, claims it."""
    nests = [[-5.0, -5.0], [5.0, 5.0]]
    targets = [(1.0, -5.0), (-1.0, -4.9), (-1.0, -1.0)]
    robots = [(1.5, -5.5, 0.0), (-1.5, -3.6, 0.0), (-1.3, -3.0, 0.0)]
    for r in (1, 2):
        x, y, _ = robots[r]
        assert math.dist((x, y), targets[1]) < math.dist((x, y), targets[2])
    bearing = [math.atan2(ty - nests[0][1], tx - nests[0][0]) for tx, ty in targets]
    assert abs(bearing[1] - bearing[0]) < math.radians(15) < abs(bearing[2] - bearing[0])
    world = collector_world(
        robots,
        targets,
        [(t, x, y) for t, (x, y) in enumerate(targets)],
        claims=[(0, 0)],
        **{"arena.nests": nests},
    )
    assert world.robots.nest.tolist() == [0, 1, 0]
    with np.errstate(over="ignore"):
        loop.run_steps(world, 0, 1, 200, 200)
    assert world.memory.claimed[2] == 2  # nest 1's sector holds T1 for robot 0
    assert world.memory.claimed[1] == 1  # robot 1 serves nest 2: the sector is not its concern


def test_cpfa_returns_to_the_nest_nearest_its_find():
    s = Scenario().replace({"algorithm": "cpfa", "robots.count": 2, "arena.nests": TWO_NESTS})
    world = world_of(s, np.array([[5.0, 3.0]]))
    loop.prepare(world)
    assert world.robots.nest.tolist() == [0, 1]
    rob = world.robots[0]  # of nest 1 (west), finding the target at the east
    rob.x, rob.y, rob.theta = 4.8, 3.0, 0.0
    rob.est_x, rob.est_y, rob.est_theta = 4.8, 3.0, 0.0
    from forage.algorithms import cpfa

    # The last quarter turn of its survey done (at step 1: step 0 is CPFA's start): it returns.
    rob.mode = world.intents.mode[0] = cpfa.SURVEY
    world.memory.quarters[0] = 3
    world.memory.survey_from[0] = 0.0
    with np.errstate(over="ignore"):
        assert loop.run_steps(world, 1, 2, 10, 10)[1] != codes.NEEDS_SPACE
    assert rob.mode == cpfa.RETURN and rob.nest == 1
    assert (rob.goal_x, rob.goal_y) == pytest.approx((3.75, 0.0))


# -------------------------------------------------------------------------------------- capacity
def test_two_opt_never_lengthens_a_route_and_keeps_its_targets():
    rng = np.random.default_rng(7)
    for trial in range(200):
        k = int(rng.integers(1, 9))
        xy = rng.uniform(-7, 7, (k, 2))
        route = np.arange(k, dtype=np.int64)
        before = route_metres(xy, k, 1.0, -2.0, 0.0, 0.0)
        original = xy.copy()
        improve_route(route, xy, k, 1.0, -2.0, 0.0, 0.0)
        assert route_metres(xy, k, 1.0, -2.0, 0.0, 0.0) <= before + 1e-12, trial
        assert sorted(route) == list(range(k))
        assert np.array_equal(xy, original[route])
    # A zig-zag the claims' order makes, which 2-opt undoes.
    xy = np.array([[1.0, 0.0], [3.0, 1.0], [2.0, 0.0], [4.0, 1.0]])
    route = np.arange(4, dtype=np.int64)
    assert improve_route(route, xy, 4, 0.0, 0.0, 5.0, 0.0) > 0
    assert route_metres(xy, 4, 0.0, 0.0, 5.0, 0.0) < route_metres(
        np.array([[1.0, 0.0], [3.0, 1.0], [2.0, 0.0], [4.0, 1.0]]), 4, 0.0, 0.0, 5.0, 0.0
    )


@pytest.mark.parametrize("capacity", [2, 4, 8])
def test_routes_stay_within_capacity_are_claimed_and_no_longer_than_claim_order(capacity):
    s = Scenario().replace(
        {
            "algorithm": "mmdf",
            "handling.capacity": capacity,
            "targets.distribution": "clustered",
            "duration": 1200.0,
            "seed": 4,
        }
    )
    seen = {"routes": 0}
    last = {"routes": np.zeros(s.robots.count), "route_m": None, "claim_m": None}

    def check(world, step):
        mem, rob = world.memory, world.robots
        assert np.all(mem.route_len <= capacity)
        assert np.all(mem.route_len - mem.route_pos + rob.n_carried <= capacity)
        grown = mem.routes > last["routes"]
        for r in np.flatnonzero(grown):  # a route planned this step
            route = world.shared.route[r, : mem.route_len[r]]
            claims = world.events[: world.counters[0].events]
            claims = claims[
                (claims.kind == codes.EVENT_NAMES.index("claimed")) & (claims.robot == r)
            ]
            assert set(route) <= set(claims.target[claims.step == step]), (step, r)
            planned = mem.route_m[r] - (last["route_m"][r] if last["route_m"] is not None else 0)
            ordered = mem.claim_order_m[r] - (
                last["claim_m"][r] if last["claim_m"] is not None else 0
            )
            assert planned <= ordered + 1e-9
            seen["routes"] += 1
        last["routes"], last["route_m"], last["claim_m"] = (
            mem.routes.copy(),
            mem.route_m.copy(),
            mem.claim_order_m.copy(),
        )

    outcome = step_world(s, check)
    assert seen["routes"] > 5
    assert outcome.world.counters[0].delivered > 0
    assert np.any(outcome.world.memory.route_m < outcome.world.memory.claim_order_m - 1e-9) or (
        capacity == 2
    )


def test_trips_are_reported_and_longer_loads_come_with_capacity():
    one = simulate(Scenario().replace({"algorithm": "mmdf", "seed": 2, "duration": 1800.0}))
    four = simulate(
        Scenario().replace(
            {"algorithm": "mmdf", "seed": 2, "duration": 1800.0, "handling.capacity": 4}
        )
    )
    for result in (one, four):
        trips = result.metrics["trips"]
        assert trips["count"] == int(result.robots["trips"].sum()) > 0
        assert trips["mean_length_m"] > 0
    assert one.metrics["trips"]["mean_targets"] == 1.0
    assert four.metrics["trips"]["mean_targets"] > 2.0


# ---------------------------------------------------------------------------------------- shapes
@pytest.mark.parametrize("name", ["l-shape", "boxes", "swarmathon-obstacles", "four-nests"])
def test_regions_have_equal_areas_and_tile_the_arena_minus_obstacles(name):
    s = scenario_of(name)
    free = shape_of(s).free()
    regions = [shape_geometry(rings) for rings in mmdf.plan(s).shapes]
    assert np.allclose([g.area for g in regions], free.area / len(regions), atol=1e-6 * free.area)
    assert unary_union(regions).symmetric_difference(free).area < 1e-6 * free.area
    for i, a in enumerate(regions):
        for b in regions[i + 1 :]:
            assert a.intersection(b).area < 1e-9


@pytest.mark.parametrize(
    "name", ["four-nests", "uneven-nests", "l-shape", "boxes", "swarmathon-obstacles"]
)
def test_every_point_where_a_target_may_lie_is_swept(name):
    s = scenario_of(name)
    plan = mmdf.plan(s)
    area = target_area(s)
    xs = np.arange(-s.arena.size / 2, s.arena.size / 2, 0.07)
    points = np.stack(np.meshgrid(xs, xs), -1).reshape(-1, 2)
    points = points[shapely.intersects_xy(area, points[:, 0], points[:, 1])]
    starts = start_poses(s)
    unseen = []
    for r, rings in enumerate(plan.shapes):
        region = shape_geometry(rings)
        mine = points[shapely.intersects_xy(region, points[:, 0], points[:, 1])]
        seen = swept(mine, plan.waypoints[r], s.camera, starts[r], s.controller.goal_tolerance)
        unseen.append(int((~seen).sum()))
    assert unseen == [0] * s.robots.count


def test_the_paper_arena_keeps_the_paper_partition():
    plan = mmdf.plan(Scenario().replace({"robots.count": 3}))
    assert plan.shapes is None and plan.regions is not None


@pytest.mark.parametrize("algorithm", ["mmdf", "ddsa", "cpfa"])
def test_no_robot_centre_is_ever_inside_an_obstacle(algorithm):
    s = scenario_of(
        "swarmathon-obstacles",
        **{"algorithm": algorithm, "robots.count": 10, "duration": 200.0, "targets.count": 120},
    )
    shape = shape_of(s)
    obstacles = unary_union(shape.obstacle_polygons())
    worst = {"gap": math.inf}

    def check(world, step):
        x, y = world.robots.x, world.robots.y
        assert not shapely.intersects_xy(obstacles, x, y).any(), step
        gaps = shapely.distance(obstacles, shapely.points(np.column_stack([x, y])))
        worst["gap"] = min(worst["gap"], float(gaps.min()))

    step_world(s, check)
    assert worst["gap"] >= s.robots.radius - 1e-6  # discs never overlap an obstacle either


def test_robots_pushed_by_others_are_not_pushed_into_an_obstacle():
    """A crowd about the nest among obstacles: the contact passes push robots about; each push,
    like a robot's own motion, ends clear of the obstacles' walls."""
    s = scenario_of(
        "boxes",
        **{
            "algorithm": "cpfa",
            "robots.count": 24,
            "arena.size": 9.0,
            "arena.obstacles": [
                [[0.8, -0.6], [1.4, -0.6], [1.4, 0.6], [0.8, 0.6]],
                [[-1.4, -0.6], [-0.8, -0.6], [-0.8, 0.6], [-1.4, 0.6]],
                [[-0.6, 0.8], [0.6, 0.8], [0.6, 1.4], [-0.6, 1.4]],
            ],
            "duration": 300.0,
            "targets.count": 60,
        },
    )
    obstacles = unary_union(shape_of(s).obstacle_polygons())
    worst = {"gap": math.inf}

    def check(world, step):
        points = shapely.points(np.column_stack([world.robots.x, world.robots.y]))
        worst["gap"] = min(worst["gap"], float(shapely.distance(obstacles, points).min()))

    step_world(s, check)
    assert worst["gap"] >= s.robots.radius - 1e-6


def test_no_robot_leaves_a_polygonal_boundary():
    s = scenario_of("l-shape", **{"algorithm": "cpfa", "robots.count": 8, "duration": 200.0})
    inside = shape_of(s).boundary_polygon().buffer(-s.robots.radius + 1e-6)

    def check(world, step):
        assert shapely.intersects_xy(inside, world.robots.x, world.robots.y).all(), step

    step_world(s, check)


def test_the_sonar_sees_obstacles():
    from forage.engine.sensors import SONAR_CENTRE

    # The box x in [-4, -3], y in [-1, 1]: 1.8 m away to the north-west, nothing fires.
    world = placed_world([(-2.0, -2.5, math.pi / 2)], **{"arena.obstacles": BOXES})
    mask, _ = sonar_of(world)
    assert mask == 0
    # Facing west 0.5 m from its east face: every ray is interrupted, the centre one at 0.5 m.
    world = placed_world([(-2.5, 0.0, math.pi)], **{"arena.obstacles": BOXES})
    mask, nearest = sonar_of(world)
    assert mask & SONAR_CENTRE and nearest == pytest.approx(0.5)
    # Without the obstacle, the same robot senses nothing.
    world = placed_world([(-2.5, 0.0, math.pi)])
    assert sonar_of(world)[0] == 0


def test_targets_are_never_inside_obstacles_nor_outside_the_boundary():
    for name in ("boxes", "swarmathon-obstacles", "l-shape"):
        for distribution in ("uniform", "clustered", "powerlaw"):
            s = scenario_of(name, **{"targets.distribution": distribution, "seed": 5})
            layout = build_layout(s, np.random.default_rng(5))
            assert Region.of(s).contains(layout.positions).all()
            shape = shape_of(s)
            points = layout.positions
            if shape.obstacles:
                obstacles = unary_union(shape.obstacle_polygons()).buffer(s.targets.wall_margin)
                assert not shapely.intersects_xy(obstacles, points[:, 0], points[:, 1]).any()
            assert shapely.intersects_xy(shape.boundary_polygon(), points[:, 0], points[:, 1]).all()


def test_ddsa_skips_what_it_cannot_reach_and_says_so():
    plain = ddsa.plan(Scenario())
    assert plain.skipped_m is None
    s = scenario_of("l-shape", algorithm="ddsa")
    plan = ddsa.plan(s)
    assert all(m > 1.0 for m in plan.skipped_m)  # the north-east quarter is not there
    drivable = shape_of(s).free().buffer(-s.robots.radius)  # routes round the corner included
    for path in plan.waypoints:
        assert shapely.intersects_xy(drivable, path[:, 0], path[:, 1]).all()
    result = simulate(s.replace({"duration": 300.0}))
    assert result.metrics["plan_skipped_m"] == pytest.approx(sum(plan.skipped_m))


def test_gazebo_static_boxes_and_cylinders_are_obstacles(tmp_path):
    world = tmp_path / "m.world"
    world.write_text(
        """<?xml version="1.0"?><sdf version="1.4"><world name="w">
        <model name="ground_plane"><static>1</static><link name="l"><collision name="c">
          <geometry><plane><normal>0 0 1</normal></plane></geometry></collision></link></model>
        <model name="at0"><static>0</static><pose>1 1 0 0 0 0</pose><link name="l"><collision name="c">
          <geometry><box><size>0.05 0.05 0.05</size></box></geometry></collision></link></model>
        <model name="crate"><static>true</static><pose>2 3 0.2 0 0 1.5707963267948966</pose>
          <link name="l"><pose>1 0 0 0 0 0</pose><collision name="c">
          <geometry><box><size>2 1 0.4</size></box></geometry></collision></link></model>
        <model name="post"><static>1</static><pose>-4 0 0 0 0 0</pose><link name="l"><collision name="c">
          <geometry><cylinder><radius>0.5</radius><length>1</length></cylinder></geometry>
          </collision></link></model>
        </world></sdf>"""
    )
    crate, post = (shapely.Polygon(v) for v in read_world_obstacles(world))
    # The link 1 m ahead of the model, turned a quarter: the crate's centre is (2, 4), 1 x 2 m.
    assert crate.centroid.coords[0] == pytest.approx((2.0, 4.0))
    assert crate.bounds == pytest.approx((1.5, 3.0, 2.5, 5.0))
    assert post.centroid.coords[0] == pytest.approx((-4.0, 0.0), abs=1e-9)
    assert shapely.Point(-4.0, 0.0).buffer(0.5, quad_segs=64).difference(post).area < 1e-9
    s = Scenario().replace({"arena.obstacles_file": str(world)})
    assert len(shape_of(s).obstacles) == 2


@pytest.mark.parametrize(
    ("geometry", "said"),
    [
        ("<box><size>-1 -1 1</size></box>", "a box of size -1 x -1 m (each side must be > 0)"),
        ("<box><size>0 2 1</size></box>", "a box of size 0 x 2 m"),
        (
            "<cylinder><radius>-0.5</radius><length>1</length></cylinder>",
            "a cylinder of radius -0.5 m",
        ),
    ],
)
def test_a_world_obstacle_without_a_positive_size_is_refused(tmp_path, geometry, said):
    """SDF sizes are > 0: a negative box would be drawn mirrored, the same box, and run."""
    world = tmp_path / "bad.world"
    world.write_text(
        '<sdf version="1.4"><world name="w"><model name="crate"><static>1</static><link name="l">'
        f'<collision name="c"><geometry>{geometry}</geometry></collision></link></model></world></sdf>'
    )
    with pytest.raises(ConfigError, match="model crate has " + re.escape(said)):
        read_world_obstacles(world)


def test_a_world_file_larger_than_the_limit_is_refused(tmp_path, monkeypatch):
    import forage.world.arena

    world = tmp_path / "big.world"
    world.write_text("<sdf><world>" + " " * 200 + "</world></sdf>")
    assert read_world_obstacles(world) == []
    monkeypatch.setattr(forage.world.arena, "MAX_LAYOUT_FILE_BYTES", 100)
    with pytest.raises(ConfigError, match="larger than the limit"):
        read_world_obstacles(world)


# ---------------------------------------------------------------------------- malformed arenas
@pytest.mark.parametrize(
    ("arena", "message"),
    [
        ({"boundary": [[-5.0, -5.0], [5.0, 5.0], [5.0, -5.0], [-5.0, 5.0]]}, "crosses itself"),
        ({"boundary": [[-5.0, -5.0], [5.0, -5.0]]}, "at least 3 vertices"),
        ({"nests": [[7.2, 0.0]]}, "not inside the arena"),
        ({"boundary": L_SHAPE, "nests": [[4.0, 4.0]]}, "not inside the arena"),
        ({"obstacles": [[[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]]]}, "covers nest 1"),
        ({"obstacles": [[[0.0, 3.0], [2.0, 5.0], [2.0, 3.0], [0.0, 5.0]]]}, "crosses itself"),
        ({"obstacles": [[[6.0, 6.0], [9.0, 6.0], [9.0, 7.0]]]}, "not inside the arena"),
        ({"nests": [[-3.0, 0.0], [-2.5, 0.0]]}, "overlap"),
        ({"nests": [[1e300, 0.0]]}, "coordinates must be within"),
        ({"obstacles": [[[0.0, 0.0], [1e300, 0.0], [0.0, 1.0]]]}, "coordinates must be within"),
    ],
)
def test_a_malformed_arena_is_refused_with_error_and_exit_2(tmp_path, capsys, arena, message):
    import tomli_w

    config = tmp_path / "bad.toml"
    config.write_text(tomli_w.dumps({"arena": arena}))
    assert main(["run", "--config", str(config), "--duration", "10", "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: ") and message in err[0]
    with pytest.raises(ConfigError, match=re.escape(message)):  # the library too, before a run
        simulate(Scenario.load(config).replace({"duration": 10.0}))


# ----------------------------------------------------------------------------- replay and video
L_BOXES = [
    [[2.0, -3.0], [3.5, -3.0], [3.5, -2.0], [2.0, -2.0]],
    [[-5.0, 1.0], [-4.0, 1.0], [-4.0, 3.0], [-5.0, 3.0]],
]
L_NESTS = [[-3.75, -3.75], [3.75, -3.75]]
OUTSIDE_THE_L = (3.75, 3.75)  # the walled-off quarter
SCENE = ("targets", "robots", "trails", "labels", "plan", "grid", "regions", "sectors")


@pytest.fixture(scope="module")
def l_run(tmp_path_factory):
    """MMDF, 4 robots and two nests in the L-shaped arena with two boxes, long enough for robots
    of both nests to claim sectors: the result and its replay page."""
    from forage.presentation.viewer import write_replay

    result = simulate(
        algorithm="mmdf",
        seed=2,
        duration=500,
        **{
            "robots.count": 4,
            "arena.boundary": L_SHAPE,
            "arena.nests": L_NESTS,
            "arena.obstacles": L_BOXES,
        },
    )
    return result, write_replay(result, tmp_path_factory.mktemp("l-replay") / "l.html")


def _only_layers(replay, *shown) -> None:
    layers = replay.call("forageReplay.layers()")
    for layer in SCENE:
        if layer in layers:
            replay.call(
                f"forageReplay.setLayer('{layer}', {'true' if layer in shown else 'false'})"
            )


def test_the_replay_draws_the_nests_the_boundary_and_the_obstacles(open_page, l_run):
    from forage.presentation.viewer import style
    from support.replay import pixels_near, rgb

    replay = open_page(l_run[1])
    _only_layers(replay)
    image = replay.screenshot()
    for x, y in L_NESTS:
        assert pixels_near(image, replay.world_point(x, y), 3, style.NEST_FILL) > 20
    for box in L_BOXES:
        centre = np.mean(box, axis=0)
        assert pixels_near(image, replay.world_point(*centre), 3, style.OBSTACLE_FILL) > 20
    floor = rgb(style.FLOOR)  # the page around the arena is only a little darker: compare exactly

    def floor_pixels(x, y):
        column, row = replay.world_point(x, y)
        window = image[row - 5 : row + 6, column - 5 : column + 6]
        return np.count_nonzero(np.abs(window - floor).sum(axis=-1) <= 3)

    assert floor_pixels(*OUTSIDE_THE_L) == 0
    assert floor_pixels(-3.75, 3.75) == 121
    assert pixels_near(image, replay.world_point(3.75, 0.0), 2, style.WALL) > 0  # the elbow's wall
    assert {"home nests (2)", "obstacle"} <= set(
        replay.page.locator("#legend .legend-row").all_inner_texts()
    )
    assert replay.errors == []


def test_the_replay_tints_each_robots_region_shape_in_its_colour(open_page, l_run):
    from forage.presentation.viewer import style
    from support.replay import rgb

    result, page = l_run
    replay = open_page(page)
    assert "regions" in replay.call("forageReplay.layers()")
    _only_layers(replay)
    plain = replay.screenshot()
    _only_layers(replay, "regions")
    tinted = replay.screenshot()
    floor = rgb(style.FLOOR)
    for r, polygons in enumerate(result.plan.shapes):
        largest = max(shape_geometry(polygons).geoms, key=lambda polygon: polygon.area)
        inside = polylabel(largest, tolerance=0.01)  # far from its edges and their dashes
        column, row = replay.world_point(inside.x, inside.y)
        change = tinted[row, column] - plain[row, column]
        expected = 0.07 * (rgb(style.ROBOT_COLOURS[r]) - floor)  # the fill: 7 % of its colour
        assert np.abs(change - expected).max() <= 1.5, r
    assert replay.errors == []


def test_claimed_sectors_open_about_their_claimers_nest(l_run):
    from forage.presentation.viewer.timeline import SectorTimeline
    from forage.world.arena import robot_nests

    result, page = l_run
    sectors = SectorTimeline.from_result(result)
    opened = np.flatnonzero(np.isfinite(sectors.bearings))
    senders = sectors.robots[opened]
    assert set(robot_nests(4, 2)[senders]) == {0, 1}, "claims about both nests"
    from forage.presentation.viewer.timeline import SECTOR_OPENING_TOPICS

    messages = result.messages.sort_values("time", kind="stable")
    claims = messages[messages["topic"].astype(str).isin(SECTOR_OPENING_TOPICS)]
    nests = np.array(L_NESTS)[(claims["sender"].to_numpy() - 1) % 2]  # robot i (from 1): i-1 mod 2
    expected = np.arctan2(claims["y"] - nests[:, 1], claims["x"] - nests[:, 0])
    np.testing.assert_allclose(sectors.bearings[opened], expected, rtol=0, atol=1e-12)
    import re

    html = page.read_text()
    data = re.search(r'<script id="forage-data" type="application/json">(.*?)</script>', html, re.S)
    meta = json.loads(data.group(1))["runs"][0]["meta"]
    half = result.scenario.arena.nest_size / 2
    assert meta["robotNests"] == [0, 1, 0, 1] and meta["nests"] == [
        [x, y, half] for x, y in L_NESTS
    ]


def test_video_frames_draw_the_obstacles_and_nothing_outside_the_boundary(l_run):
    from forage.presentation.video import FrameRenderer
    from forage.presentation.viewer import style
    from support.replay import rgb

    result, _ = l_run
    renderer = FrameRenderer(result, width=640, speed=30)
    frame = renderer.render(250.0)[:, :, :3].astype(int)
    height = frame.shape[0]

    def near(point, colour):
        px, py = renderer.ax.transData.transform(point)
        column, row = round(px), round(height - py)
        window = frame[row - 2 : row + 3, column - 2 : column + 3]
        return np.count_nonzero(np.abs(window - rgb(colour)).sum(axis=-1) < 40)

    for box in L_BOXES:
        assert near(np.mean(box, axis=0), style.OBSTACLE_FILL) >= 20
    for nest in L_NESTS:
        assert near(nest, style.NEST_FILL) >= 10
    assert near(OUTSIDE_THE_L, style.PAGE) >= 20  # no floor, no sector drawn there


# ------------------------------------------------------------------------ studies and shipped files
@pytest.mark.parametrize(
    ("campaign", "parameter", "levels"),
    [
        ("future_nests", "arena.nests", [0, 2, 4]),
        ("future_capacity", "handling.capacity", [1, 2, 4, 8]),
        ("future_arenas", "robots.count", [3, 3, 3, 6]),
    ],
)
def test_each_study_is_a_shipped_campaign_of_the_three_algorithms(campaign, parameter, levels):
    from forage.campaign import CampaignSpec

    spec = CampaignSpec.load(campaign)
    assert spec.algorithms == ("mmdf", "ddsa", "cpfa") and spec.paired and spec.replicates == 10
    seen = []
    for point, scenario in spec.points():
        if scenario.targets.distribution == "uniform":
            value = point[parameter]
            seen.append(value if isinstance(value, int) else len(value))
            shape_of(scenario)  # its arena reads (the shipped worlds, by name)
    assert seen == levels


def test_the_arenas_study_has_the_l_shape_and_both_obstacle_maps():
    from forage.campaign import CampaignSpec

    points = CampaignSpec.load("future_arenas").points()
    scenarios = [s for _, s in points if s.targets.distribution == "uniform"]
    shapes = [shape_of(s) for s in scenarios]
    assert [s.boundary is not None for s in shapes] == [False, True, False, False]
    assert [len(s.obstacles) for s in shapes] == [0, 0, 7, 12]


def test_a_study_table_gives_the_mean_and_95_percent_interval():
    import pandas as pd

    from forage.studies.base import markdown
    from forage.studies.future import STUDIES, study_table

    runs = pd.DataFrame(
        {
            "status": ["ok", "ok", "ok", "failed"],
            "algorithm": ["mmdf"] * 4,
            "targets.distribution": ["uniform"] * 4,
            "handling.capacity": [2, 2, 2, 2],
            "percent_collected_900s": [10.0, 20.0, 30.0, 99.0],
            "percent_collected_1800s": [50.0, 50.0, 50.0, 99.0],
            "percent_collected_3600s": [100.0, 100.0, 100.0, 99.0],
            "time_to_deliver_all_s": [3000.0, 3600.0, np.nan, 1.0],
            "trip_length_mean_m": [8.0, 10.0, 12.0, 1.0],
            "trip_targets_mean": [2.0, 2.0, 2.0, 1.0],
        }
    )
    table = study_table(runs, STUDIES["capacity"])
    assert len(table) == 1
    row = table.iloc[0]
    assert row["capacity"] == "capacity 2" and row["runs"] == 3 and row["algorithm"] == "MMDF"
    assert row["% by 15 min"] == "20.0 ± 24.8"  # t(0.975, 2) * 10 / sqrt(3)
    assert row["% by 30 min"] == "50.0 ± 0.0"
    assert row["all delivered: runs, min"] == "2, 55.0 ± 63.5"  # 50 and 60 min: t(0.975, 1) * 5
    assert row["trip length (m)"] == "10.0 ± 5.0"
    assert markdown(table).splitlines()[0].startswith("| distribution | capacity | algorithm |")


def test_forage_study_runs_its_campaign_and_writes_the_table_and_figure(tmp_path, capsys):
    out = tmp_path / "capacity"
    assert main(["study", "capacity", "--out", str(out), "--replicates", "2", "--workers", "1",
                 "--quiet"]) == 0  # fmt: skip
    table = (out / "capacity.md").read_text()
    rows = [line for line in table.splitlines() if line.startswith("| uniform") or
            line.startswith("| clustered")]  # fmt: skip
    assert len(rows) == 4 * 2 * 3  # capacities x distributions x algorithms
    assert all("±" in row for row in rows)
    assert (out / "capacity.png").stat().st_size > 10_000
    assert "capacity.md" in capsys.readouterr().out


@pytest.mark.parametrize("arguments", [["nowhere"], ["nests", "--replicates", "1"]])
def test_forage_study_refuses_bad_input_with_one_error_line(arguments, tmp_path, capsys):
    try:
        status = main(["study", *arguments, "--out", str(tmp_path / "x"), "--quiet"])
    except SystemExit as stop:  # the argument parser's refusal
        status = stop.code
    assert status == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: ")


def test_shipped_arenas_load_by_name(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # no file of those names here
    l_arena = Scenario.load("l_arena")
    assert shape_of(l_arena).boundary is not None
    obstacles = Scenario.load("swarmathon_obstacles")
    assert len(shape_of(obstacles).obstacles) == 7
    assert main(["run", "--config", "swarmathon_obstacles", "--duration", "5", "--quiet",
                 "--out", str(tmp_path / "run")]) == 0  # fmt: skip
