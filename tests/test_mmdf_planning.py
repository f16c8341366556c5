"""MMDF searcher planning (SPEC section 3): equal-area partitions and inward CCW square spirals."""

from __future__ import annotations

import numpy as np
import pytest

from coverage_tools import grid_points, swept
from forage import Scenario
from forage.algorithms import mmdf
from forage.layouts import Region


@pytest.mark.parametrize("arena", [10.0, 15.0, 23.1, 40.0])
@pytest.mark.parametrize("n", range(1, 9))
def test_partitions_have_equal_area_and_nest(arena, n):
    plan = mmdf.plan(Scenario().replace({"arena.size": arena, "robots.count": n}))
    areas = [(2 * outer) ** 2 - (2 * inner) ** 2 for outer, inner in plan.regions]
    assert np.allclose(areas, arena**2 / n, rtol=0, atol=1e-9 * arena**2)
    assert plan.regions[0][1] == 0.0 and np.isclose(plan.regions[-1][0], arena / 2)
    for (outer, _), (_, inner) in zip(plan.regions[:-1], plan.regions[1:], strict=True):
        assert outer == inner  # consecutive rings share an edge: disjoint, no gap
    assert all(outer > inner for outer, inner in plan.regions)


@pytest.mark.parametrize("n", [1, 2, 3, 5, 8])
def test_paths_stay_in_their_regions_and_clear_of_walls(n):
    scenario = Scenario().replace({"robots.count": n})
    plan = mmdf.plan(scenario)
    for points, (outer, inner) in zip(plan.waypoints, plan.regions, strict=True):
        ring = np.abs(points).max(axis=1)  # each waypoint's square (Chebyshev) half-width
        assert np.all(ring <= outer + 1e-9) and np.all(ring >= inner - 1e-9)
        assert np.all(np.abs(points) <= 7.5 - 0.5 + 1e-9)


def test_spiral_starts_upper_left_runs_counter_clockwise_and_steps_inward():
    points = mmdf.plan(Scenario()).waypoints[1]
    h = np.abs(points[0]).max()
    assert points[0][0] == -h and points[0][1] == h  # the region's upper-left corner
    moves = np.diff(points, axis=0)
    assert moves[0][1] < 0 and moves[0][0] == 0  # first down the left side
    cross = moves[:-1, 0] * moves[1:, 1] - moves[:-1, 1] * moves[1:, 0]
    assert np.all(cross > 0)  # every corner turns left: counter-clockwise
    rings = np.abs(points).max(axis=1)
    assert np.all(np.diff(rings) <= 1e-12)  # never steps outward


@pytest.mark.parametrize("spacing", [0.5, 0.4])
def test_passes_are_at_most_a_spacing_apart(spacing):
    for outer, inner in ((4.33, 0.0), (6.12, 4.33), (7.5, 6.12), (7.5, 6.9), (1.2, 0.0)):
        passes = mmdf.pass_half_widths(outer, inner, spacing, band_outer=7.0, band_inner=1.008)
        assert len(passes) >= 1
        assert np.all(-np.diff(passes) <= spacing + 1e-12) and np.all(np.diff(passes) < 0)
        assert passes[0] <= min(outer - spacing / 2, 7.0) + 1e-12 or len(passes) == 1
        assert np.all((passes >= inner) & (passes <= min(outer, 7.0)))
    assert len(mmdf.pass_half_widths(7.5, 7.4, spacing, band_outer=7.0, band_inner=1.008)) == 0


@pytest.mark.parametrize("n", [1, 3, 4])
def test_every_point_of_each_region_is_in_view_of_its_robot(n):
    scenario = Scenario().replace({"robots.count": n})
    region = Region.of(scenario)
    points = grid_points(region, spacing=0.06)
    plan = mmdf.plan(scenario)
    ring = np.abs(points).max(axis=1)
    for path, (outer, inner) in zip(plan.waypoints, plan.regions, strict=True):
        mine = points[(ring >= inner) & (ring <= outer)]
        seen = swept(mine, path)
        assert seen.all(), f"{(~seen).sum()} points of region {inner:.2f}-{outer:.2f} never in view"


def test_a_fine_grid_of_targets_is_all_detected_by_the_end_of_the_search_phase(tmp_path):
    from forage import simulate

    scenario = Scenario().replace({"arena.size": 10.0, "algorithm": "mmdf", "duration": 1200.0})
    grid = grid_points(Region.of(scenario), spacing=0.3)
    layout = tmp_path / "grid.csv"
    layout.write_text("x,y\n" + "\n".join(f"{x:.4f},{y:.4f}" for x, y in grid))
    result = simulate(
        scenario.replace({"targets.distribution": "file", "targets.layout_file": str(layout)})
    )
    traj = result.trajectory
    became_collector = traj[traj.role == 2].groupby("robot").time.min()
    assert len(became_collector) == 3  # every searcher finished its region
    end_of_search = became_collector.max()
    detected = result.targets.detected_time
    assert detected.notna().all(), f"{detected.isna().sum()} of {len(grid)} targets never seen"
    assert (detected <= end_of_search).all()
    # Each reported once, but for the odd target two robots saw in the same step (neither report
    # had arrived yet).
    assert len(grid) <= result.metrics["messages"]["detected"] <= len(grid) + 10
