"""CPFA, the Central-Place Foraging Algorithm: the package is the algorithm module of the contract
(``forage.algorithms.cpfa``), its names those of ``algorithm`` (the entry points, and the docstring
that describes CPFA), loaded on their first use. So importing ``state`` alone (as the
compiled-code cache does to read the type of CPFA's shared state, whichever algorithm a run uses)
imports nothing more of CPFA.
"""

from __future__ import annotations

from ..lazy import names_of

__getattr__, __dir__ = names_of(__name__)
