"""forage as a learning environment: PettingZoo and Gymnasium interfaces over the compiled world.

* :class:`WorldBatch` (``forage.env.batch``): many worlds of one scenario stepped in one compiled
  call; NumPy and Numba only.
* :class:`ForageParallelEnv` (``forage.env.parallel``): a PettingZoo ``ParallelEnv``, agents are
  the policy robots.
* :class:`ForageEnv` and :class:`ForageVectorEnv` (``forage.env.gym``): a Gymnasium ``Env`` (one
  agent driving every policy robot) and its batched ``VectorEnv``.
* :class:`EnvOptions`: the interface's options (who is scripted, pick-up, rewards, observations).

Gymnasium and PettingZoo are optional: ``pip install 'forage[learn]'``. See docs/learning.md.
"""

from __future__ import annotations

import importlib
from typing import Any

from .batch import WorldBatch
from .controlled import Params as EnvOptions

_LAZY = {
    "ForageParallelEnv": "parallel",
    "ForageEnv": "gym",
    "ForageVectorEnv": "gym",
}

__all__ = ["EnvOptions", "ForageEnv", "ForageParallelEnv", "ForageVectorEnv", "WorldBatch"]


def __getattr__(name: str) -> Any:
    """The Gymnasium and PettingZoo classes, imported when first asked for."""
    if name in _LAZY:
        return getattr(importlib.import_module(f".{_LAZY[name]}", __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
