"""forage: a fast, faithful simulator and experiment toolkit for multi-robot central place foraging.

>>> import forage
>>> result = forage.simulate(algorithm="mmdf", seed=1)      # doctest: +SKIP
>>> result.metrics["percent_collected"]                      # doctest: +SKIP
"""

import importlib
from typing import TYPE_CHECKING, Any

from .errors import ConfigError, ExecutionError, ForageError, LayoutError, ResultError

if TYPE_CHECKING:
    from .results import Result
    from .scenario import Scenario
    from .simulation import simulate

__version__ = "0.1.0"
# Imported when first used: importing a light module of the package (forage.campaign.lifeline,
# which helper processes import first) imports no NumPy, pandas or Numba.
_LAZY = {"Result": "results", "Scenario": "scenario", "simulate": "simulation"}


def __getattr__(name: str) -> Any:
    if name not in _LAZY:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f".{_LAZY[name]}", __name__), name)
    globals()[name] = value
    return value


__all__ = [
    "ConfigError",
    "ExecutionError",
    "ForageError",
    "LayoutError",
    "Result",
    "ResultError",
    "Scenario",
    "simulate",
]
