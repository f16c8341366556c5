"""MMDF, the Multimodal Distributed Foraging algorithm: the package is the algorithm module of the
contract (``forage.algorithms.mmdf``), its names those of ``algorithm`` (the entry points, and the
docstring that describes MMDF), loaded on their first use. So importing one of its parts alone,
``state`` (as the compiled-code cache does to read the type of MMDF's shared state, whichever
algorithm a run uses), imports nothing more of MMDF.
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
