"""``forage study``: the paper's future work, one study at a time (docs/future-work.md)."""

from __future__ import annotations

import argparse

from .options import add_execution_options, add_figure_options, add_force_option

# forage.studies.STUDIES and the swarm-size study (forage.scaling); not imported: a quick start
STUDY_NAMES = ("nests", "capacity", "arenas", "swarm")


def register(commands: argparse._SubParsersAction) -> None:
    study = commands.add_parser(
        "study",
        help="a study: several nests, capacity, arenas with obstacles, the swarm's size",
        description="Run one of the studies of the paper's future work (docs/future-work.md): its "
        "shipped campaign (MMDF, DDSA and CPFA, paired runs) into OUT, resuming what OUT holds, then "
        "write OUT/NAME.md (percent collected by 15, 30 and 60 min, mean and 95% confidence "
        "interval) and its figure. Studies: nests (1, 2, 4 nests), capacity (1, 2, 4, 8), arenas "
        "(square, L-shaped, two obstacle maps); swarm (3 to 768 robots at the paper's density: "
        "delivered per robot-hour on log axes against the nest's limit, and the time budget per "
        "size; docs/scaling.md).",
    )
    study.add_argument("name", choices=STUDY_NAMES, help="the study")
    study.add_argument("--out", metavar="DIR", help="output folder (default ./future/NAME)")
    study.add_argument(
        "--replicates",
        type=int,
        metavar="N",
        help="paired runs per point (default: the campaign's, 10; swarm: 10 down to 2 at "
        "the largest sizes)",
    )
    study.add_argument(
        "--sizes",
        metavar="N,N,...",
        help="swarm only: the swarm sizes to run (default 3,6,12,...,768)",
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
    if args.sizes is not None and args.name != "swarm":
        raise ConfigError("--sizes is for the swarm study only")
    out = Path(args.out) if args.out else Path("future") / args.name
    options = {
        "replicates": args.replicates,
        "executor": args.executor,
        "workers": args.workers,
        "scheduler": args.scheduler,
        "progress": not args.quiet,
        "fmt": args.format,
        "dpi": args.dpi,
        "force": args.force,
    }
    if args.name == "swarm":
        from ..scaling import run_swarm_study

        written = run_swarm_study(out, sizes=_sizes(args.sizes), **options)
    else:
        written = run_study(args.name, out, **options)
    print(written["table"].read_text())
    print("written: " + ", ".join(str(path) for path in written.values()))
    return 0


def _sizes(text: str | None) -> tuple[int, ...]:
    """``--sizes 3,6,12`` as a tuple (the study's default for None)."""
    from ..errors import ConfigError
    from ..scaling import SIZES

    if text is None:
        return SIZES
    try:
        return tuple(int(part) for part in text.split(","))
    except ValueError:
        raise ConfigError(
            f"--sizes takes whole numbers separated by commas, got {text!r}"
        ) from None
