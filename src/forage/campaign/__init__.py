"""Campaigns: grids of runs, executed locally or on a Dask cluster, kept in a resumable store.

    >>> from forage.campaign import run_campaign, mean_ci
    >>> result = run_campaign("sweep_robots", "out/sweep", workers=2)    # doctest: +SKIP
    >>> result.summary.head()                                             # doctest: +SKIP

* :mod:`~forage.campaign.spec`: the campaign file, its grid, run seeds and run ids;
* :mod:`~forage.campaign.store`: one atomically written, checksummed file per finished run;
* :mod:`~forage.campaign.executors`: in-process, local processes, Dask;
* :mod:`~forage.campaign.tables`: run rows, :func:`mean_ci` and :func:`summarize`;
* :mod:`~forage.campaign.runner`: :func:`run_scenarios` (any list of runs) and :func:`run_campaign`;
* :mod:`~forage.campaign.lifeline`: worker processes die with the campaign that started them.

The file format is documented in ``docs/campaigns.md``.
"""

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from .executors import (
        DaskExecutor,
        Executor,
        InProcessExecutor,
        ProcessExecutor,
        make_executor,
    )
    from .runner import CampaignResult, RunTables, execute_run, run_campaign, run_scenarios
    from .spec import CampaignSpec, RunSpec, run_id, run_seed
    from .store import DamagedRunError, RunRecord, RunStore
    from .tables import (
        NONDETERMINISTIC_COLUMNS,
        RUN_METRICS,
        SUMMARY_METRICS,
        MeanCI,
        mean_ci,
        summarize,
    )

# name -> its module, imported when first used: helper processes import forage.campaign.lifeline
# first, before anything heavy (see lifeline).
_LAZY = {
    **dict.fromkeys(
        ("DaskExecutor", "Executor", "InProcessExecutor", "ProcessExecutor", "make_executor"),
        "executors",
    ),
    **dict.fromkeys(
        ("CampaignResult", "RunTables", "execute_run", "run_campaign", "run_scenarios"), "runner"
    ),
    **dict.fromkeys(("CampaignSpec", "RunSpec", "run_id", "run_seed"), "spec"),
    **dict.fromkeys(("DamagedRunError", "RunRecord", "RunStore"), "store"),
    **dict.fromkeys(
        (
            "NONDETERMINISTIC_COLUMNS",
            "RUN_METRICS",
            "SUMMARY_METRICS",
            "MeanCI",
            "mean_ci",
            "summarize",
        ),
        "tables",
    ),
}


def __getattr__(name: str) -> Any:
    if name not in _LAZY:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f".{_LAZY[name]}", __name__), name)
    globals()[name] = value
    return value


__all__ = [
    "NONDETERMINISTIC_COLUMNS",
    "RUN_METRICS",
    "SUMMARY_METRICS",
    "CampaignResult",
    "CampaignSpec",
    "DamagedRunError",
    "DaskExecutor",
    "Executor",
    "InProcessExecutor",
    "MeanCI",
    "ProcessExecutor",
    "RunRecord",
    "RunSpec",
    "RunStore",
    "RunTables",
    "execute_run",
    "make_executor",
    "mean_ci",
    "run_campaign",
    "run_id",
    "run_scenarios",
    "run_seed",
    "summarize",
]
