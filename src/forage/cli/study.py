"""``forage study``: the paper's future work, one study at a time (docs/future-work.md)."""

from __future__ import annotations

import argparse

from .options import add_execution_options, add_figure_options, add_force_option

STUDY_NAMES = ("nests", "capacity", "arenas")  # forage.studies.STUDIES (not imported: quick start)


def register(commands: argparse._SubParsersAction) -> None:
    study = commands.add_parser(
        "study",
        help="a study of the paper's future work: several nests, capacity, arenas with obstacles",
        description="Run one of the studies of the paper's future work (docs/future-work.md): its "
        "shipped campaign (MMDF, DDSA and CPFA, paired runs) into OUT, resuming what OUT holds, then "
        "write OUT/NAME.md (percent collected by 15, 30 and 60 min, mean and 95%% confidence "
        "interval) and its figure. Studies: nests (1, 2, 4 nests), capacity (1, 2, 4, 8), arenas "
        "(square, L-shaped, two obstacle maps).",
    )
    study.add_argument("name", choices=STUDY_NAMES, help="the study")
    study.add_argument("--out", metavar="DIR", help="output folder (default ./future/NAME)")
    study.add_argument(
        "--replicates",
        type=int,
        metavar="N",
        help="paired runs per point (default: the campaign's, 10)",
    )
    add_execution_options(study)
    add_figure_options(study)
    add_force_option(study)
    study.add_argument("--quiet", action="store_true", help="no progress bar")
    study.set_defaults(handler=cmd_study)


def cmd_study(args: argparse.Namespace) -> int:
    from pathlib import Path

    from ..errors import ConfigError
    from ..studies import run_study

    if args.workers is not None and args.workers < 1:
        raise ConfigError(f"--workers must be >= 1, got {args.workers}")
    out = Path(args.out) if args.out else Path("future") / args.name
    written = run_study(
        args.name,
        out,
        replicates=args.replicates,
        executor=args.executor,
        workers=args.workers,
        scheduler=args.scheduler,
        progress=not args.quiet,
        fmt=args.format,
        dpi=args.dpi,
        force=args.force,
    )
    print(written["table"].read_text())
    print("written: " + ", ".join(str(path) for path in written.values()))
    return 0
