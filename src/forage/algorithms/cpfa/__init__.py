"""CPFA, the Central-Place Foraging Algorithm: the package is the algorithm module of the contract
(``forage.algorithms.cpfa``), its names those of ``algorithm`` (the entry points, and the docstring
that describes CPFA), loaded on their first use. So importing ``state`` alone (as the
compiled-code cache does to read the type of CPFA's shared state, whichever algorithm a run uses)
imports nothing more of CPFA.
"""

from __future__ import annotations

from importlib import import_module
from typing import Any


def __getattr__(name: str) -> Any:
    """The algorithm's names, from ``.algorithm``, imported on first use."""
    module = import_module(".algorithm", __name__)
    try:
        return getattr(module, name)
    except AttributeError:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}") from None


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(dir(import_module(".algorithm", __name__))))
