"""Progress bars for long work: on stderr, only when it is a terminal, never under ``--quiet``."""

from __future__ import annotations

import sys

from tqdm import tqdm


def progress_bar(total: float, unit: str, description: str, quiet: bool = False) -> tqdm:
    """A tqdm bar counting ``total`` ``unit``; silent when ``quiet`` or stderr is not a terminal."""
    return tqdm(
        total=total,
        unit=unit,
        desc=description,
        disable=quiet or not sys.stderr.isatty(),
        file=sys.stderr,
        dynamic_ncols=True,
        unit_scale=True,
        leave=False,
    )
