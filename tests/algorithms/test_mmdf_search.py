"""MMDF's search leaves no hole (docs/mmdf.md, "Obstacles on a search path"): a searcher taken off
its leg by an obstacle drives back to where its camera's coverage stopped, one that cannot get
past a blockage passes it by a camera depth, and what that leaves unseen is reported."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from forage import Scenario, simulate
from forage.algorithms import mmdf


def _searchers_finished(result) -> bool:
    """True if every robot's search ended before the run did."""
    return bool((result.robots["searching_s"] < result.metrics["duration_s"] - 1).all())


# The seeds at which searchers skipped waypoints and left targets unseen before the fix (main
# 4772790: 7 targets in 5 of 20 seeds with 4 robots in a 12 m arena, 2 in 2 of 20 with 6 in 23.1 m).
@pytest.mark.parametrize(
    ("robots", "arena", "seeds"), [(4, 12.0, (3, 4, 11, 15, 17)), (6, 23.1, (3, 9))]
)
def test_no_target_stays_unseen_when_every_searcher_finished(robots, arena, seeds):
    for seed in seeds:
        result = simulate(
            algorithm="mmdf", robots=robots, arena_size=arena, duration=7200.0, seed=seed
        )
        assert _searchers_finished(result)
        unseen = int(result.targets["detected_time"].isna().sum())
        assert unseen == 0, f"seed {seed}: {unseen} targets never seen"


@pytest.mark.parametrize("config", ["swarmathon_obstacles", "l_arena"])
def test_no_target_stays_unseen_in_an_arena_with_obstacles(config):
    base = Scenario.load(config).replace({"algorithm": "mmdf", "duration": 7200.0})
    for seed in (0, 1):
        result = simulate(base.replace({"seed": seed}))
        assert _searchers_finished(result)
        assert result.targets["detected_time"].notna().all()


def test_no_target_stays_unseen_in_a_crowd():
    s = Scenario().replace({"algorithm": "mmdf", "robots.count": 16, "duration": 3600.0, "seed": 5})
    result = simulate(s)
    assert _searchers_finished(result)
    assert result.metrics["obstacle_events"]["total"] > 50  # it was a crowd
    assert result.targets["detected_time"].notna().all()


def test_a_searcher_passes_a_blockage_that_lasts_and_reports_what_it_left_unseen():
    """Robot 2 dies at the start, standing on one of robot 1's legs (the first ring's +y point
    lies on a pass of robot 1's spiral). Robot 1 cannot sweep through it: it passes it, finishes
    its region, and the metres it passed over are reported; nothing farther than a camera's
    reach from the dead robot is missed."""
    base = Scenario().replace({"algorithm": "mmdf", "robots.count": 2, "duration": 3600.0})
    plan = mmdf.plan(base)
    legs = plan.waypoints[0]
    # A pass of robot 1 running east-west across x = 0 above the nest: put robot 2 on it.
    y_pass = next(
        a[1] + (b[1] - a[1]) * (0.0 - a[0]) / (b[0] - a[0])
        for a, b in itertools.pairwise(legs)
        if abs(b[0] - a[0]) > 1.0 and a[1] > 1.5 and min(a[0], b[0]) < 0.0 < max(a[0], b[0])
    )
    s = base.replace(
        {"robots.start_radius": float(y_pass), "failures.schedule": [[2, 0.0]], "seed": 1}
    )
    result = simulate(s)
    first = result.robots.iloc[0]
    assert first["searching_s"] < 3000  # it finished its region
    assert 0.0 < first["search_skipped_m"] < 3.0  # and says what it passed over
    assert result.metrics["search_skipped_m"] == pytest.approx(first["search_skipped_m"])
    # Robot 1's region is the central square (robot 2's, the ring about it, is nobody's now).
    outer_half = plan.regions[0][0]
    targets = result.targets
    in_region = np.maximum(np.abs(targets["x"]), np.abs(targets["y"])) <= outer_half
    far = np.hypot(targets["x"], targets["y"] - y_pass) > 1.5
    assert (in_region & far).sum() > 50
    assert targets.loc[in_region & far, "detected_time"].notna().all()
