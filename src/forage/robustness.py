"""The robustness experiment: how MMDF, DDSA and CPFA degrade with realistic error (issue 6).

Each algorithm on the paper's scenario (calibrated platform, uniform layout), at increasing levels
of one error model at a time, the others off: localisation error, missed detections, false
detections, message loss, blackouts and robot failures (where MMDF is also run with the takeover
of orphaned regions). Every level uses the same seeds, hence the same layouts (common random
numbers): the curves differ by the error alone. The figure shows the percent collected by the end of
the run (60 min in the paper's scenario) against each error level, with 95% confidence bands.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from .campaign import RunSpec, RunStore, mean_ci, run_scenarios, run_seed
from .errors import ConfigError
from .io import atomic_write, claim_folder, output_set, remove_outputs, write_text
from .limits import check_run_count
from .scenario import Scenario

ROBUSTNESS_SEED = 6
OUTPUT_TABLES = ("robustness.csv", "robustness.md")  # written by robustness(), beside the figure


@dataclass(frozen=True)
class ErrorAxis:
    """One error model swept over levels. ``values`` turn a level into the parameter's value."""

    key: str  # short name, used in tables
    title: str  # axis label, with units
    parameter: str  # dotted scenario parameter
    levels: tuple[float, ...]
    complement: bool = False  # the parameter is 1 - level (detection probability)

    def value(self, level: float) -> float:
        return 1.0 - level if self.complement else level


AXES = (
    ErrorAxis(
        "localisation",
        "localisation error, GPS-like std (m)",
        "noise.gps_std",
        (0.0, 0.15, 0.3, 0.45, 0.75),
    ),
    ErrorAxis(
        "missed_detections",
        "missed detections (1 - detection probability)",
        "noise.detection_probability",
        (0.0, 0.1, 0.25, 0.5, 0.75),
        complement=True,
    ),
    ErrorAxis(
        "false_detections",
        "false detections per camera frame",
        "noise.false_detection_rate",
        (0.0, 0.001, 0.003, 0.01, 0.03),
    ),
    ErrorAxis(
        "message_loss", "message loss probability", "comms.loss", (0.0, 0.1, 0.25, 0.5, 0.75)
    ),
    ErrorAxis(
        "blackouts",
        "share of time out of contact",
        "noise.blackout_fraction",
        (0.0, 0.1, 0.25, 0.5, 0.75),
    ),
    ErrorAxis(
        "failures", "robot failures per robot-hour", "failures.rate", (0.0, 0.25, 0.5, 1.0, 2.0)
    ),
)
# What runs at each level: (label, algorithm, extra overrides); takeover only where failures are swept.
Variant = tuple[str, str, dict[str, Any]]
VARIANTS: tuple[Variant, ...] = (("MMDF", "mmdf", {}), ("DDSA", "ddsa", {}), ("CPFA", "cpfa", {}))
TAKEOVER_VARIANT: Variant = ("MMDF + takeover", "mmdf", {"failures.takeover": True})


@dataclass
class Robustness:
    """The experiment's summary (one row per axis, level and variant), its run table and files."""

    summary: pd.DataFrame
    runs: pd.DataFrame
    files: list[Path]


def _variants(axis: ErrorAxis) -> tuple:
    return (*VARIANTS, TAKEOVER_VARIANT) if axis.key == "failures" else VARIANTS


def robustness_runs(
    base: Scenario, runs: int, seed: int = ROBUSTNESS_SEED
) -> tuple[list[RunSpec], pd.DataFrame]:
    """The distinct runs to do, and a plan table (axis, level, variant, replicate, run_id) that
    maps every point of every curve to its run (the error-free level is one run per replicate and
    variant, shared by every axis)."""
    if runs < 2:
        raise ConfigError(f"--runs must be >= 2 (a confidence interval needs two runs), got {runs}")
    points = sum(len(axis.levels) * len(_variants(axis)) for axis in AXES)
    check_run_count(runs * points, f"--runs {runs} x {points} error levels and variants")
    seeds = [
        run_seed(seed, {"experiment": "robustness"}, replicate, None) for replicate in range(runs)
    ]
    distinct: dict[str, RunSpec] = {}
    plan = []
    for axis in AXES:
        for level in axis.levels:
            for label, algorithm, extra in _variants(axis):
                for replicate, run_seed_value in enumerate(seeds):
                    scenario = base.replace(
                        {
                            "algorithm": algorithm,
                            "seed": run_seed_value,
                            "recording.rate": 0.0,
                            axis.parameter: axis.value(level),
                            **extra,
                        }
                    )
                    spec = RunSpec(scenario)
                    distinct.setdefault(spec.run_id, spec)
                    plan.append(
                        {
                            "axis": axis.key,
                            "level": level,
                            "variant": label,
                            "replicate": replicate,
                            "run_id": spec.run_id,
                        }
                    )
    return list(distinct.values()), pd.DataFrame(plan)


def summarize_robustness(plan: pd.DataFrame, runs: pd.DataFrame) -> pd.DataFrame:
    """Mean and 95% interval of percent collected by the end of the run per axis, level and variant."""
    joined = plan.merge(runs[["run_id", "status", "percent_collected_final"]], on="run_id")
    rows = []
    for (axis, level, variant), group in joined.groupby(["axis", "level", "variant"], sort=False):
        ok = group[group["status"] == "ok"]["percent_collected_final"].to_numpy(dtype=float)
        ci = mean_ci(ok)
        rows.append(
            {
                "axis": axis,
                "level": level,
                "variant": variant,
                "runs": len(ok),
                "failed": len(group) - len(ok),
                "mean": ci.mean,
                "half_width": ci.half_width,
            }
        )
    return pd.DataFrame(rows)


def robustness(
    out: str | Path = "robustness",
    runs: int = 10,
    *,
    base: Scenario | None = None,
    executor: str = "local",
    workers: int | None = None,
    scheduler: str | None = None,
    progress: bool = True,
    figure_format: str = "png",
    dpi: int = 150,
    repair: bool = False,
    force: bool = False,
) -> Robustness:
    """Run the experiment into ``out`` (resumable), write ``robustness.csv``, ``robustness.md`` and
    the figure ``robustness.<figure_format>`` (png, pdf or svg) atomically, under the store's lock,
    and return the summary. ``repair`` runs again the stored runs whose files are damaged;
    ``force`` empties a folder of another kind (:func:`forage.io.claim_folder`) first."""
    from .paper import paper_scenario
    from .plots import FIGURE_FORMATS, check_figure_options, plot_robustness, save_figure

    check_figure_options(figure_format, dpi)

    base = (base if base is not None else paper_scenario()).replace(
        {"targets.distribution": "uniform"}
    )
    specs, plan = robustness_runs(base, runs)
    out = claim_folder(out, "robustness", force=force)
    with RunStore(out / "store").open() as store:
        tables = run_scenarios(
            specs,
            store,
            executor=executor,
            workers=workers,
            scheduler=scheduler,
            progress=progress,
            repair=repair,
            description="robustness runs",
        )
        summary = summarize_robustness(plan, tables.runs)
        earlier = [f"robustness.{fmt}" for fmt in FIGURE_FORMATS]
        remove_outputs(out, (*OUTPUT_TABLES, *earlier))  # an earlier run's
        with output_set():  # complete or absent
            files = [
                atomic_write(out / "robustness.csv", lambda s: summary.to_csv(s, index=False)),
                write_text(out / "robustness.md", robustness_markdown(summary)),
                save_figure(
                    plot_robustness(summary, AXES),
                    out / f"robustness.{figure_format}",
                    dpi,
                    f"forage robustness study, {runs} runs per level",
                ),
            ]
    return Robustness(summary, tables.runs, files)


def robustness_markdown(summary: pd.DataFrame) -> str:
    """One Markdown table per error model: percent collected by the end, mean ± 95% CI."""
    parts = []
    for axis in AXES:
        rows = summary[summary["axis"] == axis.key]
        variants = list(dict.fromkeys(rows["variant"]))
        lines = [
            f"**{axis.title}**",
            "",
            "| level | " + " | ".join(variants) + " |",
            "| --- |" + " --- |" * len(variants),
        ]
        for level in axis.levels:
            cells = []
            for variant in variants:
                row = rows[(rows["level"] == level) & (rows["variant"] == variant)].iloc[0]
                cells.append(
                    f"{row['mean']:.1f} ± {row['half_width']:.1f}"
                    if np.isfinite(row["half_width"])
                    else f"{row['mean']:.1f}"
                )
            lines.append(f"| {level:g} | " + " | ".join(cells) + " |")
        parts.append("\n".join(lines))
    return "\n\n".join(parts) + "\n"
