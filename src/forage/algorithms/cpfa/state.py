"""CPFA's shared state: its type alone, so that reading it (as the compiled-code cache does)
imports nothing more of CPFA."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

TALLY = np.dtype([("pheromones", np.int64), ("first_active", np.int64)], align=True)


class Shared(NamedTuple):
    """What CPFA's robots share: the index of pheromone messages, and survey scratch."""

    pheromones: np.ndarray  # (P,) int64: bus indices of pheromone messages, in publication order
    tally: np.recarray  # (1,) TALLY: how many, and the first that may still be active
    surveyed: np.ndarray  # (N, S) int64: the targets each surveying robot has seen so far
    n_surveyed: np.ndarray  # (N,) int64
