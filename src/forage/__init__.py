"""forage: a fast, faithful simulator and experiment toolkit for multi-robot central place foraging.

>>> import forage
>>> result = forage.simulate(algorithm="mmdf", seed=1)      # doctest: +SKIP
>>> result.metrics["percent_collected"]                      # doctest: +SKIP
"""

from .errors import ConfigError, ExecutionError, ForageError, LayoutError, ResultError
from .results import Result
from .scenario import Scenario
from .simulation import simulate

__version__ = "0.1.0"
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
