"""MMDF's routes (``handling.capacity`` above 1): a collector that sets out empty claims up to a
capacity of targets and plans the order it collects them in before it goes home. This module
holds the geometry (the route's length, 2-opt); ``collector`` the protocol (``plan_route``,
``next_in_route``, ``drop_route``).

**The heuristic.** Nearest neighbour, then 2-opt: from where the collector is, it claims the
claimable target nearest to it (the same rule, sector locking included, as a single claim), then
the claimable target nearest to that one, and so on until it has ``capacity`` claims or none is
left claimable; every claim is broadcast and locks its sector (``engine.claims.route_sectors``). The
path from the collector through the claims to its nest is then improved by 2-opt: any two of its
legs whose swap (reversing the stretch between them) shortens the path are swapped, until no swap
does. The route is thus never longer than the claims in the order they were made.

**Along the route.** It drives to each claim in turn. A claim that no longer holds when its turn
comes (an earlier claim of another robot took it, or someone picked it up) is released and passed
over; a claim it cannot find, or must give up for a conflict on the way, is released as a single
claim is. A target in view on the way is picked up instead of the claim it is after (Algorithm 1),
which is released. With its route done, or full, it goes home, releasing any claim left.
"""

from __future__ import annotations

import math

from ..contract import jit


@jit
def route_metres(xy, k, sx, sy, ex, ey):
    """Length (m) of the path from (sx, sy) through the first ``k`` points of ``xy`` (C, 2), in
    order, to (ex, ey)."""
    total = 0.0
    px = sx
    py = sy
    for i in range(k):
        total += math.hypot(xy[i, 0] - px, xy[i, 1] - py)
        px = xy[i, 0]
        py = xy[i, 1]
    return total + math.hypot(ex - px, ey - py)


@jit
def _point(xy, k, i, sx, sy, ex, ey):
    """Point ``i`` of the path start, xy[0], ..., xy[k - 1], end (i = -1 is the start, k the end)."""
    if i < 0:
        return sx, sy
    if i >= k:
        return ex, ey
    return xy[i, 0], xy[i, 1]


@jit
def improve_route(route, xy, k, sx, sy, ex, ey):
    """2-opt on the open path (sx, sy) -> xy[0 .. k-1] -> (ex, ey) with fixed ends: reverse any
    stretch xy[i .. j] whose reversal shortens the path, until none does (``route``, the target
    of each point, is reordered alike). Returns the number of reversals made."""
    swaps = 0
    improved = True
    while improved and swaps < 64 * k + 64:
        improved = False
        for i in range(k - 1):
            for j in range(i + 1, k):
                ax, ay = _point(xy, k, i - 1, sx, sy, ex, ey)
                bx, by = _point(xy, k, i, sx, sy, ex, ey)
                cx, cy = _point(xy, k, j, sx, sy, ex, ey)
                dx, dy = _point(xy, k, j + 1, sx, sy, ex, ey)
                before = math.hypot(bx - ax, by - ay) + math.hypot(dx - cx, dy - cy)
                after = math.hypot(cx - ax, cy - ay) + math.hypot(dx - bx, dy - by)
                if after < before - 1e-12:
                    lo = i
                    hi = j
                    while lo < hi:
                        route[lo], route[hi] = route[hi], route[lo]
                        for axis in range(2):
                            xy[lo, axis], xy[hi, axis] = xy[hi, axis], xy[lo, axis]
                        lo += 1
                        hi -= 1
                    swaps += 1
                    improved = True
    return swaps
