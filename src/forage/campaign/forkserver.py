"""Imported by the fork server that starts local worker processes (see ``ProcessExecutor``).

Importing this module loads the compiled engine of the algorithms the campaign runs (named by
``warmup.WARM_UP_VARIABLE``; every registered one if unset), from the disk cache or compiling them
side by side (:mod:`forage.campaign.warmup`). Every worker forked from the server then starts with
that code in memory, ready for its first run, instead of loading it (about half a second) itself.
Meanwhile the server dies with the campaign's process.
"""

from __future__ import annotations

import contextlib

from . import lifeline

# Killed with the campaign while it loads or compiles (later it exits once the campaign and its
# workers are gone: see forage.campaign.lifeline), armed before anything heavy is imported. A
# failure here would stop the server; left to the runs, it is reported as each run's error.
lifeline.arm_helper()
try:
    from . import runner  # noqa: F401  (the workers' entry point, imported once here)
    from .warmup import warm_up_all, warm_up_list

    with contextlib.suppress(Exception):
        warm_up_all(warm_up_list())
finally:
    lifeline.die_with_parent(False)
