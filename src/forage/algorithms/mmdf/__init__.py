"""MMDF, the Multimodal Distributed Foraging algorithm: the package is the algorithm module of the
contract (``forage.algorithms.mmdf``), its names those of ``algorithm`` (the entry points, and the
docstring that describes MMDF), loaded on their first use. So importing one of its parts alone,
``state`` (as the compiled-code cache does to read the type of MMDF's shared state, whichever
algorithm a run uses), imports nothing more of MMDF.
"""

from __future__ import annotations

from ..lazy import names_of

__getattr__, __dir__ = names_of(__name__)
