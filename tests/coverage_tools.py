"""An independent reference for search coverage: the ground a camera sweeps along a planned path."""

from __future__ import annotations

import itertools
import math

import numpy as np


def _footprint_mask(points, x, y, theta, near=0.25, far=0.85, near_half=0.2, far_half=0.4):
    rel_x = points[:, 0] - x
    rel_y = points[:, 1] - y
    ahead = rel_x * math.cos(theta) + rel_y * math.sin(theta)
    left = -rel_x * math.sin(theta) + rel_y * math.cos(theta)
    half = near_half + (ahead - near) * (far_half - near_half) / (far - near)
    return (ahead >= near) & (ahead <= far) & (np.abs(left) <= half)


def swept(points, path, start_heading=None, step=0.04, turn_step=0.04):
    """Which ``points`` (k, 2) the camera sees along ``path`` ((n, 2) waypoints): driving straight
    between waypoints, pivoting in place at each one to face the next (the rotation pivot
    controller). Returns a (k,) bool mask."""
    seen = np.zeros(len(points), dtype=bool)
    heading = start_heading
    for a, b in itertools.pairwise(path):
        direction = math.atan2(b[1] - a[1], b[0] - a[0])
        if heading is not None:  # pivot at a
            turn = (direction - heading + math.pi) % (2 * math.pi) - math.pi
            for k in range(int(abs(turn) / turn_step) + 1):
                _mark(seen, points, a[0], a[1], heading + math.copysign(k * turn_step, turn))
        length = math.hypot(b[0] - a[0], b[1] - a[1])
        for s in np.arange(0.0, length + 1e-9, step):
            _mark(
                seen,
                points,
                a[0] + s * math.cos(direction),
                a[1] + s * math.sin(direction),
                direction,
            )
        heading = direction
    return seen


def _mark(seen, points, x, y, theta):
    window = (np.abs(points[:, 0] - x) <= 0.9) & (np.abs(points[:, 1] - y) <= 0.9)
    idx = np.flatnonzero(window & ~seen)
    if len(idx):
        seen[idx[_footprint_mask(points[idx], x, y, theta)]] = True


def grid_points(region, spacing=0.05):
    """Points of a square grid over the Region (forage.layouts.Region) where targets may lie."""
    xs = np.arange(-region.outer, region.outer + 1e-9, spacing)
    pts = np.stack(np.meshgrid(xs, xs), -1).reshape(-1, 2)
    return pts[region.contains(pts)]
