"""``forage campaign``: run a grid of scenarios x algorithms x seeds into a resumable store."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from .options import (
    add_execution_options,
    add_force_option,
    add_repair_option,
    prepare_execution,
)

if TYPE_CHECKING:
    from ..campaign.runner import CampaignResult


def register(commands: argparse._SubParsersAction) -> None:
    campaign = commands.add_parser(
        "campaign",
        help="run a grid of scenarios x algorithms x seeds (resumable)",
        description="Run every run of a campaign file that the output folder lacks, then write its "
        "tables (runs, targets, summary with 95% confidence intervals). Run it again to resume. "
        "The file format is in docs/campaigns.md.",
    )
    campaign.add_argument(
        "--config",
        required=True,
        metavar="FILE.toml",
        help="campaign file, or the name of a shipped campaign (e.g. sweep_robots)",
    )
    campaign.add_argument(
        "--out", metavar="DIR", help="store and tables folder (default: out/NAME)"
    )
    add_execution_options(campaign)
    campaign.add_argument(
        "--retry-failed", action="store_true", help="run again the runs stored as failed"
    )
    add_repair_option(campaign)
    add_force_option(campaign)
    campaign.add_argument("--quiet", action="store_true", help="no progress bar and no notes")
    campaign.set_defaults(handler=cmd_campaign)


def cmd_campaign(args: argparse.Namespace) -> int:
    from ..campaign import CampaignSpec, run_campaign
    from ..campaign.executors import make_executor

    prepare_execution(args)
    spec = CampaignSpec.load(args.config)
    executor = make_executor(args.executor, args.workers, args.scheduler)
    out = Path(args.out) if args.out else Path("out") / spec.name
    result = run_campaign(
        spec,
        out,
        executor=executor,
        progress=not args.quiet,
        retry_failed=args.retry_failed,
        repair=args.repair,
        force=args.force,
    )
    if not args.quiet:
        print_notes(result)
    print(report(result))
    return 0


def print_notes(result: CampaignResult) -> None:
    """What the user should know about the store, on stderr."""
    tables = result.tables
    if tables.failed:
        errors = tables.runs.loc[tables.runs["status"] == "failed", "error"]
        print(
            f"note: {tables.failed} run(s) failed (status and error in runs.parquet); first: "
            f"{errors.iloc[0]}",
            file=sys.stderr,
        )
    if tables.other_stored:
        print(
            f"note: {result.folder} also holds {tables.other_stored} run(s) that are not part of "
            "this campaign; they are left out of its tables",
            file=sys.stderr,
        )


def report(result: CampaignResult) -> str:
    """The campaign in a few lines: what ran, where the tables are, the final percent collected."""
    from ..campaign.runner import TABLE_FILES

    tables = result.tables
    lines = [
        f"{result.spec.name}: {len(tables.runs)} runs ({tables.executed} run now, "
        f"{tables.already_stored} already stored, {tables.failed} failed) in {result.folder}",
        f"tables: {', '.join(TABLE_FILES)}",
    ]
    final = result.summary[result.summary["metric"] == "percent_collected_final"]
    table = final[[*result.spec.grid_parameters, "algorithm", "runs", "failed"]].copy()
    table["percent collected (mean +- 95% CI)"] = [
        f"{mean:5.1f} +- {half_width:.1f}" if n > 1 else (f"{mean:5.1f}" if n else "-")
        for mean, half_width, n in zip(
            final["mean"], final["ci_half_width"], final["n"], strict=True
        )
    ]
    lines.append(table.to_string(index=False))
    return "\n".join(lines)
