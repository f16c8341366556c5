"""The paper's future work as studies (docs/future-work.md): each a shipped campaign, run into a
resumable store, then summarised as a table (means with 95% confidence intervals) and a figure.

======== ==================== ==========================================================
study    campaign             question
======== ==================== ==========================================================
nests    ``future_nests``     MMDF, DDSA and CPFA with 1, 2 and 4 nests (8 robots, 23.1 m)
capacity ``future_capacity``  carrying 1, 2, 4 or 8 targets (MMDF plans routes)
arenas   ``future_arenas``    the paper's square, an L-shaped arena, two obstacle maps
======== ==================== ==========================================================

``forage study NAME`` runs one (``--replicates`` to change the campaign's 10 runs per cell).
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from .campaign import CampaignSpec, mean_ci, run_campaign
from .errors import ConfigError
from .io import output_set, write_text

ALGORITHMS = ("mmdf", "ddsa", "cpfa")
DISTRIBUTIONS = ("uniform", "clustered")


def _nests(row: pd.Series) -> str:
    count = len(json.loads(row["arena.nests"])) or 1
    return f"{count} nest" + ("s" if count > 1 else "")


def _capacity(row: pd.Series) -> str:
    return f"capacity {int(row['handling.capacity'])}"


def _arena(row: pd.Series) -> str:
    if json.loads(row["arena.boundary"]):
        return "L-shaped"
    if row["arena.obstacles_file"]:
        return f"{row['arena.size']:g} m, obstacles"
    return f"{row['arena.size']:g} m square"


@dataclass(frozen=True)
class Study:
    """A study: its shipped campaign, how a run's grid point reads (its level), and the extra
    metrics its table shows (column name -> runs-table metric)."""

    name: str
    campaign: str
    title: str
    level: Callable[[pd.Series], str]
    extra: tuple[tuple[str, str], ...] = ()


STUDIES = {
    "nests": Study(
        "nests",
        "future_nests",
        "Several nests: 8 robots in the 23.1 m arena, 256 targets",
        _nests,
        (("contacts", "contacts_total"),),
    ),
    "capacity": Study(
        "capacity",
        "future_capacity",
        "Carrying more than one target: the paper's scenario (3 robots, 15 m, 256 targets)",
        _capacity,
        (("trip length (m)", "trip_length_mean_m"), ("targets per trip", "trip_targets_mean")),
    ),
    "arenas": Study(
        "arenas",
        "future_arenas",
        "Arenas of other shapes, with obstacles: 256 targets",
        _arena,
        (("obstacle events", "obstacle_events_total"), ("spiral skipped (m)", "plan_skipped_m")),
    ),
}
CHECKPOINTS = (
    ("15 min", "percent_collected_900s"),
    ("30 min", "percent_collected_1800s"),
    ("60 min", "percent_collected_3600s"),
)


def study(name: str) -> Study:
    if name not in STUDIES:
        raise ConfigError(f"unknown study {name!r} (known: {', '.join(STUDIES)})")
    return STUDIES[name]


def _cell(values: pd.Series, digits: int = 1) -> str:
    ci = mean_ci(values.to_numpy(dtype=float, na_value=np.nan))
    if ci.n == 0:
        return "-"
    if ci.n == 1 or not np.isfinite(ci.half_width):
        return f"{ci.mean:.{digits}f}"
    return f"{ci.mean:.{digits}f} ± {ci.half_width:.{digits}f}"


def study_table(runs: pd.DataFrame, which: Study) -> pd.DataFrame:
    """One row per distribution, level and algorithm: percent collected at 15, 30 and 60 min and
    the study's extra metrics, each the mean ± the half-width of its 95% confidence interval
    (Student t), and how many runs delivered every target (with their mean time)."""
    ok = runs[runs["status"] == "ok"].copy()
    ok["level"] = ok.apply(which.level, axis=1)
    levels = list(dict.fromkeys(ok["level"]))
    rows = []
    for distribution in DISTRIBUTIONS:
        for level in levels:
            for algorithm in ALGORITHMS:
                group = ok[
                    (ok["targets.distribution"] == distribution)
                    & (ok["level"] == level)
                    & (ok["algorithm"] == algorithm)
                ]
                if group.empty:
                    continue
                row: dict[str, Any] = {
                    "distribution": distribution,
                    which.name: level,
                    "algorithm": algorithm.upper(),
                    "runs": len(group),
                }
                for label, metric in CHECKPOINTS:
                    row[f"% by {label}"] = _cell(group[metric])
                done = group["time_to_deliver_all_s"].dropna()
                row["all delivered: runs, min"] = (
                    f"{len(done)}, {_cell(done / 60)}" if len(done) else "0"
                )
                for label, metric in which.extra:
                    row[label] = _cell(group[metric])
                rows.append(row)
    return pd.DataFrame(rows)


def markdown(table: pd.DataFrame) -> str:
    """``table`` as a Markdown table."""
    head = "| " + " | ".join(table.columns) + " |"
    rule = "| " + " | ".join("---" for _ in table.columns) + " |"
    body = ["| " + " | ".join(str(v) for v in row) + " |" for row in table.itertuples(index=False)]
    return "\n".join([head, rule, *body])


def run_study(
    name: str,
    out: str | Path,
    *,
    replicates: int | None = None,
    executor: str = "local",
    workers: int | None = None,
    scheduler: str | None = None,
    progress: bool = True,
    fmt: str = "png",
    dpi: int = 150,
    force: bool = False,
) -> dict[str, Path]:
    """Run study ``name`` into ``out`` (its campaign's store and tables), then write
    ``NAME.md`` (its table) and its figures; returns the paths written. A folder of another kind
    (:func:`forage.io.claim_folder`) is refused, or with ``force`` emptied first."""
    from .plots import check_figure_options, save_figure

    check_figure_options(fmt, dpi)
    which = study(name)
    spec = CampaignSpec.load(which.campaign)
    if replicates is not None:
        if replicates < 2:
            raise ConfigError(
                f"--replicates must be >= 2 (for confidence intervals), got {replicates}"
            )
        spec = replace(spec, replicates=replicates)
    folder = Path(out)
    result = run_campaign(
        spec,
        folder,
        executor=executor,
        workers=workers,
        scheduler=scheduler,
        progress=progress,
        force=force,
        kind=f"study {name}",
    )
    table = study_table(result.runs, which)
    written = {"table": folder / f"{name}.md"}
    runs_per_cell = int(table["runs"].max()) if len(table) else 0
    with output_set():  # the table and its figures: all or none
        write_text(  # atomically: never a torn table
            written["table"],
            f"{which.title}. Mean ± 95% confidence interval over {runs_per_cell} paired runs per "
            f"row (Student t).\n\n{markdown(table)}\n",
        )
        figure = plot_study(result.runs, which)
        written["figure"] = save_figure(
            figure, folder / f"{name}.{fmt}", dpi, f"forage study {name}"
        )
        if name == "arenas":
            arenas = plot_arenas(spec)
            written["arenas"] = save_figure(
                arenas, folder / f"arenas_plans.{fmt}", dpi, "forage study arenas: plans"
            )
    return written


def plot_study(runs: pd.DataFrame, which: Study):
    """Percent collected by 30 and 60 min against the study's levels, one line per algorithm with
    its 95% confidence interval, a panel per distribution and checkpoint."""
    from matplotlib.figure import Figure

    from .plots import ALGORITHM_COLOURS

    ok = runs[runs["status"] == "ok"].copy()
    ok["level"] = ok.apply(which.level, axis=1)
    levels = list(dict.fromkeys(ok["level"]))
    figure = Figure(figsize=(9.6, 6.4), layout="constrained")
    panels = figure.subplots(2, 2, sharex=True, squeeze=False)
    x = np.arange(len(levels))
    for col, distribution in enumerate(DISTRIBUTIONS):
        for row, (label, metric) in enumerate(CHECKPOINTS[1:]):
            ax = panels[row, col]
            for k, algorithm in enumerate(ALGORITHMS):
                means, halves = [], []
                for level in levels:
                    group = ok[
                        (ok["targets.distribution"] == distribution)
                        & (ok["level"] == level)
                        & (ok["algorithm"] == algorithm)
                    ]
                    ci = mean_ci(group[metric].to_numpy(dtype=float, na_value=np.nan))
                    means.append(ci.mean)
                    halves.append(ci.half_width if np.isfinite(ci.half_width) else 0.0)
                ax.errorbar(
                    x + (k - 1) * 0.12,
                    means,
                    yerr=halves,
                    color=ALGORITHM_COLOURS[algorithm],
                    marker="o",
                    markersize=4,
                    linewidth=1.4,
                    capsize=3,
                    label=algorithm.upper(),
                )
            ax.set_title(f"{distribution}: collected by {label}", fontsize=10)
            ax.set_ylabel("targets collected (%)")
            ax.grid(color="#e5e5e5", linewidth=0.6)
            ax.set_xticks(x, levels, fontsize=8)
            ax.set_ylim(0, 105)
    panels[0, 0].legend(fontsize=8, frameon=False, loc="lower right")
    runs_per_cell = int(ok.groupby(["level", "algorithm", "targets.distribution"]).size().min())
    figure.suptitle(
        f"{which.title}\nmean of {runs_per_cell} paired runs per point, 95% confidence intervals",
        fontsize=11,
    )
    return figure


def plot_arenas(spec: CampaignSpec):
    """The arenas of a campaign side by side (one grid point each, the first distribution): walls,
    obstacles and nest, MMDF's regions and search paths, and DDSA's spiral where it could not
    search left out."""
    from matplotlib.collections import LineCollection
    from matplotlib.figure import Figure

    from .algorithms import ddsa, mmdf
    from .plots import draw_arena, draw_regions
    from .viewer import style

    points = [
        scenario
        for point, scenario in spec.points()
        if scenario.targets.distribution == DISTRIBUTIONS[0]
    ]
    figure = Figure(figsize=(4.0 * len(points), 4.4), layout="constrained")
    axes = figure.subplots(1, len(points), squeeze=False)[0]
    for ax, scenario in zip(axes, points, strict=True):
        draw_arena(ax, scenario)
        plan = mmdf.plan(scenario)
        colours = [style.pick(style.FIGURE_ROBOT_COLOURS, r) for r in range(scenario.robots.count)]
        draw_regions(ax, plan, colours)
        ax.add_collection(
            LineCollection(plan.waypoints, colors=colours, linewidths=0.6, alpha=0.8, zorder=3)
        )
        skipped = ddsa.plan(scenario).skipped_m
        label = _arena(
            pd.Series(
                {
                    "arena.boundary": json.dumps(scenario.arena.boundary),
                    "arena.obstacles_file": scenario.arena.obstacles_file,
                    "arena.size": scenario.arena.size,
                }
            )
        )
        extra = f"; DDSA skips {sum(skipped):.0f} m of spiral" if skipped else ""
        ax.set_title(
            f"{label}, {scenario.robots.count} robots\nMMDF regions and paths{extra}", fontsize=9
        )
    figure.suptitle(
        "The arenas of the study: MMDF's equal-area regions and their search paths", fontsize=11
    )
    return figure
