"""CPFA's shared state: its type alone, so that reading it (as the compiled-code cache does)
imports nothing more of CPFA."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

TALLY = np.dtype([("pheromones", np.int64), ("first_active", np.int64)], align=True)


class Shared(NamedTuple):
    """What CPFA's robots share: the index of pheromone messages, survey scratch, and the arena's
    boundary (the map a robot departs to the edge of)."""

    pheromones: np.ndarray  # (P,) int64: bus indices of pheromone messages, in publication order
    laid: np.ndarray  # (P,) int64: the step each was laid (its layer's own record)
    tally: np.recarray  # (1,) TALLY: how many, and the first that may still be active
    surveyed_x: np.ndarray  # (N, S) float64: m, each surveying robot's detections so far, as
    surveyed_y: np.ndarray  # offsets from where it believes it is
    n_surveyed: np.ndarray  # (N,) int64
    boundary: np.ndarray  # (B, 4) float64: the boundary's walls (x0, y0, x1, y1); none if square
