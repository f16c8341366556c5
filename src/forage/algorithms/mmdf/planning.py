"""MMDF's searchers' planning (plain Python, before the run): equal-area regions, and in each an
inward counter-clockwise square spiral whose passes are the camera's swath apart. See docs/mmdf.md
for the printed formulas, why they cannot be taken literally, and this reading of them."""

from __future__ import annotations

import math

import numpy as np

from ...engine.setup import start_poses
from ...scenario import CameraParams, Scenario
from ..contract import Plan
from .state import Params


def partition_sides(arena_size: float, n_robots: int) -> np.ndarray:
    """Sides l(0..N) of the nested equal-area squares: l(k) = S sqrt(k / N), (N + 1,) metres."""
    return arena_size * np.sqrt(np.arange(n_robots + 1) / n_robots)


def pass_half_widths(
    outer: float,
    inner: float,
    spacing: float,
    band_outer: float,
    band_inner: float,
    inner_inset: float | None = None,
) -> np.ndarray:
    """Half-widths (descending) of the square passes that search the ring between half-widths
    ``inner`` and ``outer``, where targets may lie only between ``band_inner`` and ``band_outer``.

    The first pass is half a spacing inside the outer edge (but never beyond ``band_outer``: paths
    keep the wall margin), the last ``inner_inset`` (default half a spacing) outside the inner edge
    (or outside ``band_inner``, the edge of the nest's empty zone), passes equally spaced and at
    most a spacing apart. A ring whose target band is narrower than that gets one pass along the
    middle of its band; a ring with no target band (wholly in a margin) gets none.
    """
    if inner_inset is None:
        inner_inset = spacing / 2
    low = max(inner, band_inner)
    high = min(outer, band_outer)
    if high <= low:
        return np.zeros(0)
    top = min(outer - spacing / 2, band_outer)
    bottom = low + inner_inset
    if top < bottom:
        return np.array([(low + high) / 2])
    count = math.ceil((top - bottom) / spacing - 1e-9) + 1
    return np.linspace(top, bottom, count) if count > 1 else np.array([top])


def _first_ahead(camera: CameraParams, offset: float) -> float:
    """The least distance ahead (m) at which the camera sees ground ``offset`` to the side."""
    near_half, far_half = camera.near_half_width, camera.far_half_width
    if offset <= near_half or far_half <= near_half:
        return camera.near
    return camera.near + (offset - near_half) * (camera.far - camera.near) / (far_half - near_half)


def camera_swath(camera: CameraParams) -> float:
    """The widest pass spacing (m) at which the camera sweeps a square spiral without a gap, pivots
    included: the paper's passes "one field of view apart" (its waypoints' first pass F = half a
    field of view inside the edge), made exact for a trapezoid footprint seen frame by frame.

    Driving straight, the footprint sweeps a band as wide as its widest edge (2 ``far_half_width``),
    but ground at the band's very edge is in view only at the footprint's far corner. At a corner
    of the spiral, the ground just outside the next leg near its start is seen neither by that leg
    (ground offset u to the side comes into view only a_min(u) ahead, where the trapezoid is wide
    enough) nor by the previous leg (beyond its half-width): only the pivot sweeps it. The pivot
    sees it reliably while it lies within ``far`` of the corner, where the footprint's axis can
    point at it (tens of degrees of headings, many frames); beyond, only the far corners graze it,
    for a few hundredths of a radian, which a pivot turning 0.1-0.4 rad a frame skips. So ground
    beside every leg is seen up to an offset u when a_min(u)^2 + u^2 <= far^2, and the region's
    outermost pass, with no pass outside it, needs that up to half a spacing: the swath is 2 u* for
    the largest such u* (bisection: the left side grows with u). For the SPEC camera (0.25-0.85 m
    ahead, half-widths 0.20-0.40 m) it is 0.743 m, 93% of the footprint's 0.80 m.
    """
    widest = max(camera.near_half_width, camera.far_half_width)

    def covered(u: float) -> bool:
        return _first_ahead(camera, u) ** 2 + u * u <= camera.far**2

    if covered(widest):
        return 2.0 * widest
    low, high = 0.0, widest
    for _ in range(60):
        middle = 0.5 * (low + high)
        if covered(middle):
            low = middle
        else:
            high = middle
    return 2.0 * low


def inner_corner_inset(camera: CameraParams) -> float:
    """The farthest (m) a region's innermost pass may lie outside its inner edge without a gap.

    Just inside a corner of the innermost pass, ground more than ``far_half_width`` beside the
    arriving leg is seen by the departing leg only once it lies a_min(offset) ahead, and the pivot
    turns away from it; with no pass further in, that ground is seen only if a_min(inset) <=
    ``far_half_width``. For the SPEC camera this is 0.25 m, so 0.5 m passes (half a spacing
    inside) just meet it; wider passes keep their innermost pass this close to the inner edge.
    """
    far_half = camera.far_half_width
    if far_half <= camera.near:
        return 0.0
    if far_half <= camera.near_half_width:
        return camera.near_half_width
    slope = (far_half - camera.near_half_width) / (camera.far - camera.near)
    return camera.near_half_width + (far_half - camera.near) * slope


def search_spacing(scenario: Scenario) -> float:
    """``mmdf.search_spacing`` in metres: the camera's swath (:func:`camera_swath`) by default."""
    spacing = scenario.section(Params).search_spacing
    return camera_swath(scenario.camera) if spacing == "swath" else float(spacing)


def turning_waypoints(corners: np.ndarray, start: np.ndarray, tolerance: float) -> np.ndarray:
    """Waypoints (k, 2) that make a robot turn at ``corners`` (k, 2), its path's corners.

    A robot counts a waypoint reached within ``tolerance`` (``controller.goal_tolerance``) and
    pivots there to face the next; given the corners themselves it would turn that much short of
    every corner and cut it, skewing the next leg. So each waypoint lies ``tolerance`` beyond its
    corner along the leg arriving at it (the first along the line from ``start``, (2,), the
    robot's start position): arriving straight, the robot turns at the corner."""
    if len(corners) == 0:
        return corners
    previous = np.vstack([start, corners[:-1]])
    legs = corners - previous
    lengths = np.hypot(legs[:, 0], legs[:, 1])[:, None]
    return corners + tolerance * np.divide(
        legs, lengths, out=np.zeros_like(legs), where=lengths > 0
    )


def spiral_through(half_widths: np.ndarray) -> np.ndarray:
    """Waypoints (k, 2) of an inward counter-clockwise square spiral through the given passes,
    starting at the upper-left corner of the outermost: down the left side, east along the bottom,
    up the right side, west along the top to the next pass's left side, and so on."""
    points: list[tuple[float, float]] = []
    for k, h in enumerate(half_widths):
        top = h if k == 0 else half_widths[k - 1]
        points += [(-h, top), (-h, -h), (h, -h), (h, h)]
    if len(half_widths):
        h = half_widths[-1]
        points.append((-h, h))
    return np.asarray(points, dtype=np.float64).reshape(-1, 2)


def plan(scenario: Scenario) -> Plan:
    """Each robot's region and spiral (its corners as :func:`turning_waypoints`). The search band
    excludes ``targets.wall_margin`` next to the walls and ``targets.nest_margin`` around the nest,
    where no target lies."""
    n = scenario.robots.count
    sides = partition_sides(scenario.arena.size, n)
    band_outer = scenario.arena.size / 2 - scenario.targets.wall_margin
    # Targets keep nest_margin from the nest square: nearest (in square half-width) at its corners.
    band_inner = scenario.arena.nest_size / 2 + scenario.targets.nest_margin / math.sqrt(2)
    spacing = search_spacing(scenario)
    inner_inset = min(spacing / 2, inner_corner_inset(scenario.camera))
    starts = start_poses(scenario)[:, :2]
    waypoints, regions = [], []
    for k in range(1, n + 1):
        outer, inner = sides[k] / 2, sides[k - 1] / 2
        passes = pass_half_widths(outer, inner, spacing, band_outer, band_inner, inner_inset)
        corners = spiral_through(passes)
        waypoints.append(
            turning_waypoints(corners, starts[k - 1], scenario.controller.goal_tolerance)
        )
        regions.append((float(outer), float(inner)))
    return Plan(waypoints, regions)
