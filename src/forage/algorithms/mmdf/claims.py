"""MMDF's claim index: the nearest target a collector may claim, found in the bus's polar index of
reports about the nest (rings a quarter metre wide, each cut into ~0.5 m arcs), scanning only the
free arcs within the angle the best distance so far allows."""

from __future__ import annotations

import math

from ...engine.bus import pick_up_known_to_all, target_view, unlink_report, visible
from ...engine.codes import T_CLAIMED, T_DETECTED
from ...engine.heartbeats import presumed_dead
from ...engine.jit import jit
from .sectors import free_arcs, in_locked_arc, locked_arcs


@jit
def claimable_view(p, ap, messages, targets, robots, t, r, step):
    """Robot ``r``'s table entry of target ``t`` as a claim candidate: (is it DETECTED, believed x,
    believed y, defining report). With the failure takeover on, a target claimed by a robot
    presumed dead counts as DETECTED again."""
    view, bx, by, report, holder = target_view(p, messages, targets, t, r, step)
    claimable = view == T_DETECTED
    if ap.takeover and view == T_CLAIMED and presumed_dead(p, robots, holder, r, step):
        claimable = True
    return claimable, bx, by, report


@jit
def bearing_from_nest(p, rob, x, y):
    """Bearing (rad) of the point (x, y) from the centre of robot ``rob``'s nest (the apex of the
    sectors it claims and respects)."""
    return math.atan2(y - p.nests[rob.nest, 1], x - p.nests[rob.nest, 0])


@jit
def _scan_cell(p, ap, board, targets, robots, r, step, cell, px, py, n_merged, only_exists):
    """Examine the reports in one polar cell. ``best`` = [d2, target, x, y, exists] is updated with
    the nearest claimable target and whether any DETECTED target was met (claimable or not).

    With perfect communication, a report whose target was picked up more than a latency ago can
    never be DETECTED in any table again (the pick-up has reached everyone): it is unlinked from
    the cell on the way, so stale reports cost one visit."""
    messages, heads, best = board.messages, board.reports[0], board.best
    previous = -1
    m = heads[cell]
    while m != -1:
        following = messages[m].report_next
        t = messages[m].target
        if pick_up_known_to_all(p, targets, t, step):
            unlink_report(messages, heads, cell, previous, m)
            m = following
            continue
        previous = m
        if visible(p, messages, m, r, step):
            claimable, bx, by, report = claimable_view(p, ap, messages, targets, robots, t, r, step)
            if claimable and report == m:
                best[4] = 1.0
                if only_exists:
                    return
                if not in_locked_arc(board.arcs, n_merged, bearing_from_nest(p, robots[r], bx, by)):
                    d2 = (bx - px) ** 2 + (by - py) ** 2
                    if d2 < best[0] or (d2 == best[0] and t < best[1]):
                        best[0] = d2
                        best[1] = t
                        best[2] = bx
                        best[3] = by
        m = following


@jit
def _scan_arc(p, ap, board, targets, robots, r, step, ring, lo, hi, px, py, n_merged, only_exists):
    """Scan the cells of one ring whose bearings meet [lo, hi] (within [-pi, pi])."""
    heads, rings = board.reports
    first = rings[ring]
    buckets = rings[ring + 1] - first
    width = 2.0 * math.pi / buckets
    b_lo = min(max(int((lo + math.pi) / width), 0), buckets - 1)
    b_hi = min(max(int((hi + math.pi) / width), 0), buckets - 1)
    for b in range(b_lo, b_hi + 1):
        if heads[first + b] != -1:
            _scan_cell(
                p, ap, board, targets, robots, r, step, first + b, px, py, n_merged, only_exists
            )
            if only_exists and board.best[4] > 0.0:
                return


@jit
def _ring_window(rho, d2, r_lo, r_hi):
    """Largest angle from the robot's bearing (about the nest) at which a point of the ring between
    radii ``r_lo`` and ``r_hi`` can be nearer than sqrt(``d2``) to the robot at range ``rho``: by
    the law of cosines, d^2 = rho^2 + R^2 - 2 rho R cos(delta). pi if any angle will do, -1 if none."""
    if d2 == math.inf or rho < 1e-9:
        return math.pi
    least = math.inf  # least of (rho^2 + R^2 - d2) / (2 rho R) over R in [r_lo, r_hi]
    for radius in (r_lo, r_hi):
        if radius > 0.0:
            least = min(least, (rho * rho + radius * radius - d2) / (2.0 * rho * radius))
    critical2 = rho * rho - d2  # where the ratio has its minimum, sqrt(1 - d2 / rho^2)
    if critical2 > 0.0:
        critical = math.sqrt(critical2)
        if r_lo < critical < r_hi:
            least = min(least, critical / rho)
    if least <= -1.0:
        return math.pi
    if least >= 1.0:
        return -1.0
    return math.acos(least)


@jit
def _first_arc_ending_after(arcs, split, n_free, angle):
    """Index of the first free arc (sorted, disjoint) whose end is at or after ``angle``."""
    lo = 0
    hi = n_free
    while lo < hi:
        mid = (lo + hi) // 2
        if arcs[split + mid, 1] < angle:
            lo = mid + 1
        else:
            hi = mid
    return lo


@jit
def nearest_claimable(p, ap, board, targets, robots, r, step, px, py, respect_sectors):
    """The DETECTED target of robot ``r``'s table nearest to (px, py) outside every sector claimed
    by another robot (anywhere, if not ``respect_sectors``). Fills ``best`` = [d2, target (-1 if
    none), x, y, exists], where exists tells whether any DETECTED target is left at all (claimable
    or in a locked sector).

    Reports are indexed in polar cells about the nest. Rings are visited outward and inward from
    the robot's range until their radial gap exceeds the best distance found; in each ring only
    the free arcs within the angle that distance allows (:func:`_ring_window`) are scanned. Without
    a claimable target, the locked arcs are scanned for any target at all, stopping at the first.
    """
    best, arcs = board.best, board.arcs
    best[0] = math.inf
    best[1] = -1.0
    best[4] = 0.0
    if respect_sectors:
        n_merged, n_free = locked_arcs(p, ap, board, robots, r, step)
    else:
        n_merged, n_free = free_arcs(board)
    split = arcs.shape[0] // 2
    nest = robots[r].nest
    centred = p.nests[nest, 0] == 0.0 and p.nests[nest, 1] == 0.0
    if not centred and n_free > 0:
        # Sectors about a nest off the origin (the reports' polar index is about the origin): scan
        # every bearing of the index, each report tested against the locked arcs about the nest.
        arcs[split, 0] = -math.pi
        arcs[split, 1] = math.pi
        n_free = 1
    rho = math.hypot(px, py)
    phi = math.atan2(py, px)
    ring0 = min(int(rho / p.ring_width), p.n_rings - 1)
    for direction in range(2 if n_free > 0 else 0):  # nothing to search if every bearing is locked
        ring = ring0 - direction
        while 0 <= ring < p.n_rings:
            if direction == 0:
                gap = max(0.0, ring * p.ring_width - rho)
            else:
                gap = max(0.0, rho - (ring + 1) * p.ring_width)
            if gap * gap > best[0]:
                break
            window = _ring_window(rho, best[0], ring * p.ring_width, (ring + 1) * p.ring_width)
            if window < 0.0:
                ring += 1 - 2 * direction
                continue
            for turn in range(-1, 2):  # the window, unwrapped into [-pi, pi]
                if window >= math.pi:  # any bearing will do: every free arc, once
                    if turn != 0:
                        continue
                    a, b = -math.pi, math.pi
                else:
                    a = max(-math.pi, phi - window + 2.0 * math.pi * turn)
                    b = min(math.pi, phi + window + 2.0 * math.pi * turn)
                    if a > b:
                        continue
                k = _first_arc_ending_after(arcs, split, n_free, a)
                while k < n_free and arcs[split + k, 0] <= b:
                    lo, hi = max(a, arcs[split + k, 0]), min(b, arcs[split + k, 1])
                    _scan_arc(
                        p,
                        ap,
                        board,
                        targets,
                        robots,
                        r,
                        step,
                        ring,
                        lo,
                        hi,
                        px,
                        py,
                        n_merged,
                        False,
                    )
                    k += 1
            ring += 1 - 2 * direction
    if best[1] < 0 and best[4] == 0.0:
        for ring in range(p.n_rings):
            for k in range(n_merged if centred else 1):
                lo, hi = (arcs[k, 0], arcs[k, 1]) if centred else (-math.pi, math.pi)
                _scan_arc(
                    p, ap, board, targets, robots, r, step, ring, lo, hi, px, py, n_merged, True
                )
                if best[4] > 0.0:
                    return
