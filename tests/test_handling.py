"""Pick-up and drop-off (SPEC section 1): durations, delivery, capacity; and the conformance
checks on every registered algorithm."""

from __future__ import annotations

import numpy as np
import pytest

from forage import Scenario, simulate
from forage.algorithms.registry import algorithm_names
from forage.conformance import check_algorithm


@pytest.fixture(scope="module", params=["ddsa", "mmdf"])
def fine_run(request):
    """A run recorded at every step (10 Hz)."""
    return simulate(
        Scenario().replace(
            {"algorithm": request.param, "seed": 2, "duration": 1500, "recording.rate": 10.0}
        )
    )


def _track(result, robot):
    mine = result.trajectory[result.trajectory.robot == robot].sort_values("time")
    return mine.time.to_numpy(), mine[["x", "y", "theta"]].to_numpy()


def test_pick_up_stands_still_for_its_duration(fine_run):
    picked = fine_run.events[fine_run.events.event == "picked_up"]
    assert len(picked) >= 5
    for _, event in picked.iterrows():
        times, xy = _track(fine_run, int(event.robot))
        k = int(np.argmin(np.abs(times - event.time)))
        if k + 46 >= len(times):
            continue
        still = xy[k : k + 46]  # from the step it begins through the 45 standing steps
        assert np.allclose(still, still[0], rtol=0, atol=1e-9), (
            f"moved while picking up at {event.time}"
        )


def test_drop_off_stands_still_for_its_duration_and_delivers_at_its_end(fine_run):
    delivered = fine_run.events[fine_run.events.event == "delivered"]
    assert len(delivered) >= 5
    for _, event in delivered.iterrows():
        times, xy = _track(fine_run, int(event.robot))
        k = int(np.argmin(np.abs(times - event.time)))
        still = xy[k - 40 : k + 1]  # 4.0 s standing, delivered as the drop-off completes
        assert np.allclose(still, still[0], rtol=0, atol=1e-9)
        assert not np.allclose(xy[k - 41], xy[k - 40], rtol=0, atol=1e-9), (
            "stood longer than the drop-off"
        )
        assert max(abs(xy[k, 0]), abs(xy[k, 1])) < 0.508 + 0.2 + 1e-6  # gripper over the nest
        assert result_has_home_tags_in_view(xy[k])


def result_has_home_tags_in_view(pose):
    from forage.engine import sensors
    from forage.engine.setup import make_params

    p = make_params(Scenario(), 0, np.zeros(3, dtype=np.uint64))[0]
    return sensors.sees_home(p, *map(float, pose))


def test_every_target_is_delivered_at_most_once_and_the_count_only_grows(fine_run):
    delivered = fine_run.events[fine_run.events.event == "delivered"]
    assert delivered.target.is_unique
    times = fine_run.targets.delivered_time.dropna().sort_values()
    assert len(times) == len(delivered) == fine_run.metrics["delivered"]
    assert fine_run.percent_collected(900) <= fine_run.percent_collected(1500)


def test_capacity_limits_what_a_robot_carries():
    result = simulate(Scenario().replace({"handling.capacity": 3, "duration": 1200, "seed": 1}))
    assert result.trajectory.carried.max() == 3
    one = simulate(Scenario().replace({"duration": 1200, "seed": 1}))
    assert one.trajectory.carried.max() == 1


@pytest.mark.parametrize("name", algorithm_names())
def test_conformance(name):
    check_algorithm(name)
