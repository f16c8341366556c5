"""Progress bars for long work: on stderr, only when it is a terminal, never under ``--quiet``."""

from __future__ import annotations

import sys

from tqdm import tqdm


def progress_bar(
    total: float, unit: str, description: str, quiet: bool = False, unit_scale: bool = True
) -> tqdm:
    """A tqdm bar counting ``total`` ``unit``; silent when ``quiet`` or stderr is not a terminal.
    ``unit_scale`` abbreviates counts (3.6k); without it they show as whole numbers (12/40)."""
    return tqdm(
        total=total,
        unit=unit,
        desc=description,
        disable=quiet or not sys.stderr.isatty(),
        file=sys.stderr,
        dynamic_ncols=True,
        unit_scale=unit_scale,
        leave=False,
    )


def show_note(bar: tqdm, note: str) -> None:
    """Show ``note`` and the time elapsed instead of the bar, its rate and time left (for work
    before the first item, such as compiling, that would make the estimate meaningless)."""
    bar.bar_format = f"{{desc}}: {note} [{{elapsed}}]"
    bar.refresh()


def restart_estimate(bar: tqdm) -> None:
    """Back to the bar after :func:`show_note`, the rate and time left measured from now on."""
    done = bar.n
    bar.bar_format = None
    bar.reset(total=bar.total)
    bar.update(done)
