"""Static figures of one run: trajectories (paper Figures 5 and 6) and the delivery curve."""

from __future__ import annotations

import imageio.v3 as iio
import numpy as np
import pytest
from matplotlib.collections import LineCollection

import forage
from forage.cli import main
from forage.errors import ConfigError, ResultError
from forage.plots import plot_delivery_curve, plot_trajectories
from forage.viewer.timeline import Trajectory


@pytest.fixture(scope="session")
def runs(tmp_path_factory):
    results = {
        "ddsa": forage.simulate(algorithm="ddsa", seed=5, duration=150),
        "mmdf": forage.simulate(algorithm="mmdf", seed=5, duration=150),
    }
    root = tmp_path_factory.mktemp("plot-runs")
    return {name: (result, result.save(root / name)) for name, result in results.items()}


def path_collection(ax) -> LineCollection:
    (paths,) = [c for c in ax.collections if isinstance(c, LineCollection) and c.get_zorder() == 3]
    return paths


@pytest.mark.parametrize("algorithm", ["ddsa", "mmdf"])
def test_trajectories_figure_is_titled_labelled_and_square(runs, algorithm):
    result, _ = runs[algorithm]
    ax = plot_trajectories(result, until=100)
    assert ax.get_title().startswith(f"{algorithm.upper()}: trajectories over the first 100 s")
    assert (ax.get_xlabel(), ax.get_ylabel()) == ("x (m)", "y (m)")
    assert ax.get_aspect() == 1.0
    labels = [text.get_text() for text in ax.get_legend().get_texts()]
    assert {"robot 1", "robot 2", "robot 3", "start", "home nest"} <= set(labels)
    half = result.scenario.arena.size / 2
    assert ax.get_xlim()[0] < -half and ax.get_xlim()[1] > half


def test_paths_end_where_the_robots_are_at_until(runs):
    result, _ = runs["ddsa"]
    ax = plot_trajectories(result, until=75.25)
    x, y, _ = Trajectory.from_result(result).poses_at(75.25)
    ends = np.array([segment[-1] for segment in path_collection(ax).get_segments()])
    assert np.allclose(ends, np.column_stack([x, y]))


def test_delivered_targets_are_marked_with_their_count(runs):
    result, _ = runs["ddsa"]
    ax = plot_trajectories(result, until=150)
    labels = [text.get_text() for text in ax.get_legend().get_texts()]
    delivered = result.delivered_by(150)
    assert delivered > 0
    assert f"delivered by 150 s ({delivered})" in labels


def test_until_beyond_the_run_means_the_whole_run(runs):
    result, _ = runs["mmdf"]
    assert "first 150 s" in plot_trajectories(result, until=10_000).get_title()
    assert "first 150 s" in plot_trajectories(result).get_title()
    with pytest.raises(ConfigError):
        plot_trajectories(result, until=0)


def test_draws_on_a_given_axes(runs):
    from matplotlib.figure import Figure

    result, _ = runs["mmdf"]
    left, right = Figure().subplots(1, 2)
    assert plot_trajectories(result, ax=left, until=50) is left
    assert plot_delivery_curve(result, ax=right) is right


def test_delivery_curve_counts_every_delivery(runs):
    result, _ = runs["ddsa"]
    ax = plot_delivery_curve(result)
    (curve,) = [line for line in ax.get_lines() if line.get_label() == "delivered"]
    assert curve.get_ydata()[-1] == result.metrics["delivered"]
    assert np.all(np.diff(curve.get_ydata()) >= 0)
    assert (ax.get_xlabel(), ax.get_ylabel()) == ("time (min)", "targets delivered")
    assert "targets delivered over time" in ax.get_title()
    assert ax.get_legend() is not None


def test_plot_command_writes_two_pngs(runs, tmp_path, capsys):
    _, folder = runs["mmdf"]
    assert main(["plot", str(folder), "--out", str(tmp_path), "--until", "120"]) == 0
    for name in ("trajectories.png", "delivery_curve.png"):
        image = iio.imread(tmp_path / name)
        assert image.shape[0] > 400 and image.shape[1] > 600
        assert image[..., :3].std() > 10
    assert capsys.readouterr().out.count("figure written to") == 2


@pytest.mark.parametrize("arguments", [["--until", "0"], ["--until", "-5"]])
def test_plot_command_rejects_bad_numbers(runs, tmp_path, capsys, arguments):
    _, folder = runs["mmdf"]
    assert main(["plot", str(folder), "--out", str(tmp_path), *arguments]) == 2
    assert capsys.readouterr().err.startswith("error:")


def test_plot_command_reports_a_damaged_result(runs, tmp_path, capsys):
    result, _ = runs["ddsa"]
    folder = result.save(tmp_path / "run")
    (folder / "scenario.json").write_text("{not json")
    assert main(["plot", str(folder)]) == 2
    assert capsys.readouterr().err.startswith("error:")


def test_no_trajectory_is_a_result_error(tmp_path):
    result = forage.simulate(duration=5, **{"recording.rate": 0})
    with pytest.raises(ResultError, match=r"recording\.rate"):
        plot_trajectories(result)
    plot_delivery_curve(result)  # the delivery curve needs none
