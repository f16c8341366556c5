"""Claims that lock sectors about a nest, read from the bus's records (the engine's side of a
claim-based division of labour, MMDF's: docs/mmdf.md). A claim (``claimed``) or a pick-up
(``picked_up``) of robot j locks the sector of half-angle ``sector_half`` about the bearing of its
target from j's nest, for the robots of that nest, until j's release (``unclaimed``) or drop-off
(``dropped_off``) reaches them; the nearest target a robot's table has DETECTED outside every
sector locked by another is found in the bus's polar index of reports about the nest (rings a
quarter metre wide, each cut into ~0.5 m arcs), scanning only the free arcs within the angle the
best distance so far allows.

The algorithm keeps the scratch space (its shared state: :class:`Scratch`'s members) and its
parameters (``ap``: sector_half rad, takeover, routes, share_views); the decision asks through
the queries of ``o`` at the end (:func:`nearest_claimable_for`, :func:`news_since`,
:func:`nearest_reported_since`), which read the log, the reports' index (pruning reports that can
never matter again) and the robots' claim chains, none of which a decision reads itself.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from .bus import pick_up_known_to_all, target_view, unlink_report, visible
from .codes import (
    CLAIMED,
    DETECTED,
    DROPPED_OFF,
    MARK_LOST,
    PICKED_UP,
    T_CLAIMED,
    T_DETECTED,
)
from .heartbeats import presumed_dead
from .jit import jit


class Board(NamedTuple):
    """The bus's records and the algorithm's scratch space, passed down a query's call tree."""

    messages: np.recarray  # (K,) MESSAGE: the bus log
    reports: tuple  # (report_heads, report_rings): the bus's polar index of located reports
    claimers: np.ndarray  # (N,) int64: robots that have published sector messages
    sectors: np.ndarray  # (N C, 2) float64: locked sectors (owner, bearing) shared within a step
    listed: np.ndarray  # (N,) int64: the step at which the robot's sector was last in ``sectors``
    locked: np.ndarray  # (N C,) float64: bearings of the sectors locked for one robot
    arcs: np.ndarray  # (4 N C + 4, 2) float64: locked and free bearing intervals
    best: np.ndarray  # (5,) float64: [d2, target, x, y, exists] of a search
    tally: np.recarray  # (1,) the counts and validity of the above (MMDF's TALLY)
    route: np.ndarray  # (N, C) int64: each collector's route (its claimed targets, in order)
    route_xy: np.ndarray  # (N, C, 2) float64: where it believes they are
    route_seen: np.ndarray  # (8 C + 8,) int64: targets met reading a robot's claims


@jit
def _shares_sector_list(p, ap):
    """True if every robot sees another's sector alike (perfect communication: only latency
    matters; no takeover: no robot's own presumption of deaths), so the list of locked sectors is
    built once per step and shared."""
    return p.perfect_comms and not ap.takeover


@jit
def _list_sectors(p, ap, board, robots, step):
    """Build the shared list of locked sectors (owner, bearing from the owner's nest) for ``step``
    in ``sectors``, as any robot sees them, and mark their owners in ``listed``; once a step."""
    tally = board.tally[0]
    if tally.sectors_step == step:
        return
    sectors = board.sectors
    tally.n_sectors = 0
    for k in range(tally.claimers):
        j = board.claimers[k]
        if ap.routes:  # every standing claim of its route, as any other robot knows it
            first = tally.n_sectors
            last = route_sectors(p, board, robots, j, -1, step, board.locked, 0)
            for q in range(last):
                sectors[first + q, 0] = j
                sectors[first + q, 1] = board.locked[q]
            if last > 0:
                board.listed[j] = step
            tally.n_sectors += last
            continue
        is_locked, bearing = sector_view(p, board.messages, robots, j, -1, step)
        if is_locked:
            sectors[tally.n_sectors, 0] = j
            sectors[tally.n_sectors, 1] = bearing
            board.listed[j] = step
            tally.n_sectors += 1
    tally.sectors_step = step


@jit
def locked_sectors(p, ap, board, robots, r, step):
    """Bearings (from its nest) of the sectors robot ``r`` knows to be claimed by other robots of
    its nest, in ``locked``; returns how many. With several nests a claim locks a sector of its
    claimer's nest only: sector locking keeps collectors' paths to one nest apart. When the list
    is shared (:func:`_shares_sector_list`) it is built once per step in ``sectors`` (owner,
    bearing), its owners marked in ``listed``. With the failure takeover on, the sectors of robots
    presumed dead are free."""
    messages, claimers, sectors, locked = (
        board.messages,
        board.claimers,
        board.sectors,
        board.locked,
    )
    tally = board.tally[0]
    n = 0
    nest = robots[r].nest  # sectors lock paths to a nest: only those of its own nest count
    if not _shares_sector_list(p, ap):
        for k in range(tally.claimers):
            j = claimers[k]
            if robots[j].nest != nest:
                continue
            if j != r and not (ap.takeover and presumed_dead(p, robots, j, r, step)):
                if ap.routes:
                    n = route_sectors(p, board, robots, j, r, step, locked, n)
                    continue
                is_locked, bearing = sector_view(p, messages, robots, j, r, step)
                if is_locked:
                    locked[n] = bearing
                    n += 1
        return n
    _list_sectors(p, ap, board, robots, step)
    for k in range(tally.n_sectors):
        j = int(sectors[k, 0])
        if j != r and robots[j].nest == nest:
            locked[n] = sectors[k, 1]
            n += 1
    return n


@jit
def locked_arcs(p, ap, board, robots, r, step):
    """The circle of bearings split by the sectors robot ``r`` knows to be claimed by others
    (:func:`locked_sectors`, :func:`sector_arcs`), in ``board.arcs``; returns (n_merged, n_free).

    When the sector list is shared and ``mmdf.share_views`` is on, every robot of a nest owning
    none of its sectors sees the same arcs: they are computed for the first such robot of a step
    and kept (a sort of thousands of sectors, once a step instead of once a claim). A robot owning
    one of them, or of another nest, gets its own arcs, which replace the kept ones."""
    tally = board.tally[0]
    generic = False
    nest = robots[r].nest
    if ap.share_views and _shares_sector_list(p, ap):
        _list_sectors(p, ap, board, robots, step)
        generic = board.listed[r] != step
        if generic and tally.arcs_step == step and tally.arcs_nest == nest:
            return tally.n_merged, tally.n_free
    n_locked = locked_sectors(p, ap, board, robots, r, step)
    n_merged, n_free = sector_arcs(board.locked, n_locked, ap.sector_half, board.arcs)
    tally.arcs_step = step if generic else -1
    tally.arcs_nest = nest
    tally.n_merged = n_merged
    tally.n_free = n_free
    return n_merged, n_free


@jit
def free_arcs(board):
    """Split the circle of bearings by no sector at all (every bearing free), in ``board.arcs``;
    returns (n_merged, n_free) = (0, 1). Replaces any arcs kept by :func:`locked_arcs`."""
    board.tally[0].arcs_step = -1
    return sector_arcs(board.locked, 0, 0.0, board.arcs)


@jit
def route_sectors(p, board, robots, j, r, step, locked, n):
    """With routes (capacity > 1), robot ``j`` may hold several claims at once, and every one of
    them locks its sector: append to ``locked`` (from ``n``) the bearings, from j's nest, of the
    targets whose latest sector message of j that reached robot ``r`` is a claim or a pick-up,
    reading j's sector messages back to its last drop-off (which settles everything before it);
    returns the new count (at most the room ``locked`` has: with lost messages a robot may believe
    more claims stand than can)."""
    messages, seen = board.messages, board.route_seen
    n_seen = 0
    home = robots[j].nest
    m = robots[j].last_claim_msg
    while m != -1 and n_seen < seen.shape[0]:
        msg = messages[m]
        if visible(p, messages, m, r, step):
            if msg.topic == DROPPED_OFF:
                break
            newer = False  # a later message about the same target decided it already
            for q in range(n_seen):
                newer = newer or seen[q] == msg.target
            if not newer:
                seen[n_seen] = msg.target
                n_seen += 1
                if (msg.topic == CLAIMED or msg.topic == PICKED_UP) and n < locked.shape[0]:
                    locked[n] = math.atan2(msg.y - p.nests[home, 1], msg.x - p.nests[home, 0])
                    n += 1
        m = msg.prev_same_sender
    return n


@jit
def in_locked_arc(arcs, n_merged, bearing):
    """Whether ``bearing`` (rad, in [-pi, pi]) lies strictly inside one of the merged locked
    intervals ``arcs[:n_merged]`` written by :func:`_arcs` (sorted, disjoint): a binary search
    for the first interval ending at or after it. The ends +-pi are interior points of a sector
    that wraps around them."""
    lo = 0
    hi = n_merged
    while lo < hi:
        mid = (lo + hi) // 2
        if arcs[mid, 1] < bearing:
            lo = mid + 1
        else:
            hi = mid
    if lo == n_merged:
        return False
    a, b = arcs[lo, 0], arcs[lo, 1]
    return (a < bearing or a == -math.pi) and (bearing < b or b == math.pi)


@jit
def _sift_down(arcs, root, end):
    while True:
        child = 2 * root + 1
        if child >= end:
            return
        if child + 1 < end and arcs[child + 1, 0] > arcs[child, 0]:
            child += 1
        if arcs[root, 0] >= arcs[child, 0]:
            return
        for column in range(2):
            arcs[root, column], arcs[child, column] = arcs[child, column], arcs[root, column]
        root = child


@jit
def _sort_by_start(arcs, n):
    """Sort the rows ``arcs[:n]`` (lo, hi) by lo, in place: a heapsort, O(n log n) however many
    sectors are locked (thousands, in a large swarm)."""
    for root in range(n // 2 - 1, -1, -1):
        _sift_down(arcs, root, n)
    for end in range(n - 1, 0, -1):
        for column in range(2):
            arcs[0, column], arcs[end, column] = arcs[end, column], arcs[0, column]
        _sift_down(arcs, 0, end)


@jit
def sector_arcs(locked, n_locked, half, arcs):
    """Split the circle of bearings by the locked sectors (centres ``locked[:n_locked]``, half-angle
    ``half``). Writes the merged locked intervals to ``arcs[:n_merged]`` and the free ones to
    ``arcs[split:split + n_free]`` (split = half the rows), each [lo, hi] within [-pi, pi] and
    sorted; returns (n_merged, n_free)."""
    n = 0
    for k in range(n_locked):  # pieces that do not wrap around +-pi
        lo = locked[k] - half
        hi = locked[k] + half
        if lo < -math.pi:
            arcs[n, 0] = lo + 2.0 * math.pi
            arcs[n, 1] = math.pi
            n += 1
            lo = -math.pi
        if hi > math.pi:
            arcs[n, 0] = -math.pi
            arcs[n, 1] = hi - 2.0 * math.pi
            n += 1
            hi = math.pi
        arcs[n, 0] = lo
        arcs[n, 1] = hi
        n += 1
    _sort_by_start(arcs, n)
    merged = 0
    for i in range(n):
        if merged > 0 and arcs[i, 0] <= arcs[merged - 1, 1]:
            arcs[merged - 1, 1] = max(arcs[merged - 1, 1], arcs[i, 1])
        else:
            arcs[merged, 0] = arcs[i, 0]
            arcs[merged, 1] = arcs[i, 1]
            merged += 1
    split = arcs.shape[0] // 2
    free = 0
    cursor = -math.pi
    for i in range(merged):
        if arcs[i, 0] > cursor:
            arcs[split + free, 0] = cursor
            arcs[split + free, 1] = arcs[i, 0]
            free += 1
        cursor = max(cursor, arcs[i, 1])
    if cursor < math.pi:
        arcs[split + free, 0] = cursor
        arcs[split + free, 1] = math.pi
        free += 1
    return merged, free


@jit
def unlocks(p, messages, m, r, step):
    """True if sector message ``m`` may free bearings for robot ``r``: its sender's previous sector
    message that reached r held a lock (a release frees it, a new claim or pick-up moves it)."""
    k = messages[m].prev_same_sender
    while k != -1:
        if visible(p, messages, k, r, step):
            return messages[k].topic == CLAIMED or messages[k].topic == PICKED_UP
        k = messages[k].prev_same_sender
    return False


@jit
def sector_view(p, messages, robots, j, r, step):
    """Robot ``r``'s knowledge of robot ``j``'s sector at ``step``: (locked, bearing of its centre
    from j's nest).

    A sector is locked from j's claim (or pick-up) until its drop-off (or release) reaches r.
    """
    m = robots[j].last_claim_msg
    while m != -1:
        msg = messages[m]
        if visible(p, messages, m, r, step):
            if msg.topic == CLAIMED or msg.topic == PICKED_UP:
                home = robots[j].nest  # the sector's apex is the claimer's nest
                return True, math.atan2(msg.y - p.nests[home, 1], msg.x - p.nests[home, 0])
            return False, 0.0
        m = msg.prev_same_sender
    return False, 0.0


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


@jit
def _first_published_after(c, messages, step):
    """Index of the first message published after ``step`` (the log is in publication order)."""
    lo = 0
    hi = c.messages
    while lo < hi:
        mid = (lo + hi) // 2
        if messages[mid].step <= step:
            lo = mid + 1
        else:
            hi = mid
    return lo


@jit
def _note_latest(messages, tally_last, tally_other, m):
    """(latest, latest from another sender) after message ``m``, given them before it."""
    if tally_last == -1 or messages[tally_last].sender == messages[m].sender:
        return m, tally_other
    return m, tally_last


@jit
def _classify_log(p, c, board, step):
    """Classify the log's messages that every robot but their senders has at ``step`` (perfect
    communication: those published at or before step - latency): note the latest report
    (``detected``) and the latest sector message that unlocks a sector, with the latest of each from
    another sender. A sector message unlocks when its sender's previous one held a lock (claimed or
    picked up): under perfect communication that previous one has reached whoever has this one, so
    it is what :func:`sectors.unlocks` finds for every robot."""
    messages = board.messages
    tally = board.tally[0]
    due = step - p.latency_steps
    m = tally.classified
    while m < c.messages and messages[m].step <= due:
        msg = messages[m]
        previous = msg.prev_same_sender
        if msg.topic == DETECTED:
            tally.report_last, tally.report_other = _note_latest(
                messages, tally.report_last, tally.report_other, m
            )
        elif previous != -1 and (
            messages[previous].topic == CLAIMED or messages[previous].topic == PICKED_UP
        ):
            tally.unlock_last, tally.unlock_other = _note_latest(
                messages, tally.unlock_last, tally.unlock_other, m
            )
        m += 1
    tally.classified = m


@jit
def _one_from_another(messages, last, other, first, r):
    """True if a classified message of a kind whose latest is ``last`` (and latest from another
    sender ``other``) lies at or after ``first`` and was sent by a robot other than ``r``."""
    return last >= first and (messages[last].sender != r or other >= first)


@jit
def _news_since(p, ap, c, board, failed_at, reported_at, r, step, first):
    """What reached waiting robot ``r`` among the messages from ``first`` on, beyond what its last
    attempt (at ``failed_at``) knew (``reported_at``: the step of its own latest report): (a
    sector message that may free a sector, new reports).

    With perfect communication and ``mmdf.share_views``, every waiter has the same messages of
    others, so the log is classified once for all of them (:func:`_classify_log`) and each asks
    two questions in constant time (its own new reports: ``reported_at``). Otherwise each reads
    the messages itself."""
    messages = board.messages
    if p.perfect_comms and ap.share_views:
        _classify_log(p, c, board, step)
        tally = board.tally[0]
        unlocked = _one_from_another(messages, tally.unlock_last, tally.unlock_other, first, r)
        fresh = reported_at > failed_at or _one_from_another(
            messages, tally.report_last, tally.report_other, first, r
        )
        return unlocked, fresh
    fresh = False
    for m in range(first, c.messages):
        msg = messages[m]
        if not visible(p, messages, m, r, step) or (msg.sender == r and msg.step <= failed_at):
            continue
        if msg.topic == DETECTED:
            fresh = True
        elif msg.topic != MARK_LOST and msg.sender != r and unlocks(p, messages, m, r, step):
            return True, fresh
    return False, fresh


# ------------------------------------------------------------------------- the queries, for decide
@jit
def board_of(o, s):
    """The board of robot ``o``'s queries: the bus's records and the scratch space ``s`` (the
    algorithm's shared state, with Board's members from ``claimers`` on)."""
    bus = o.bus
    return Board(
        bus.messages,
        bus.reports,
        s.claimers,
        s.sectors,
        s.listed,
        s.locked,
        s.arcs,
        s.best,
        s.tally,
        s.route,
        s.route_xy,
        s.route_seen,
    )


@jit
def nearest_claimable_for(o, ap, s, px, py, respect_sectors):
    """:func:`nearest_claimable` for the deciding robot: the DETECTED target of its table nearest
    to (px, py), m, outside every sector another robot claimed (anywhere, if not
    ``respect_sectors``), into ``s.best`` = [d2 m^2, target (-1: none), x m, y m, exists]."""
    bus = o.bus
    nearest_claimable(
        bus.params,
        ap,
        board_of(o, s),
        bus.targets,
        bus.robots,
        o.me.robot,
        o.me.step,
        px,
        py,
        respect_sectors,
    )


@jit
def news_since(o, ap, s, failed_at, reported_at):
    """What reached the deciding robot since its last claim attempt, at step ``failed_at``, found
    nothing claimable (its own reports since: ``reported_at`` the step of its latest): (a sector
    message of another robot that may free a sector, new reports, the first message to read)."""
    bus = o.bus
    p, c = bus.params, bus.counters
    board = board_of(o, s)
    first = _first_published_after(c, bus.messages, failed_at - p.latency_steps)
    unlocked, fresh = _news_since(
        p, ap, c, board, failed_at, reported_at, o.me.robot, o.me.step, first
    )
    return unlocked, fresh, first


@jit
def nearest_reported_since(o, ap, s, first):
    """The nearest target to the deciding robot among the reports from message ``first`` on that
    its table has DETECTED (their defining reports) outside every sector another robot claimed,
    into ``s.best`` (best[1] -1: none)."""
    bus = o.bus
    p, c, messages, targets, robots = (
        bus.params,
        bus.counters,
        bus.messages,
        bus.targets,
        bus.robots,
    )
    board = board_of(o, s)
    best = board.best
    r = o.me.robot
    step = o.me.step
    rob = robots[r]
    n_merged = -1  # the locked arcs, computed once a new report passes the table check
    best[0] = math.inf
    best[1] = -1.0
    for m in range(first, c.messages):
        msg = messages[m]
        if msg.topic != DETECTED or not visible(p, messages, m, r, step):
            continue
        claimable, bx, by, report = claimable_view(
            p, ap, messages, targets, robots, msg.target, r, step
        )
        if not claimable or report != m:
            continue
        if n_merged < 0:
            n_merged, _ = locked_arcs(p, ap, board, robots, r, step)
        if not in_locked_arc(board.arcs, n_merged, bearing_from_nest(p, rob, bx, by)):
            d2 = (bx - rob.est_x) ** 2 + (by - rob.est_y) ** 2
            if d2 < best[0] or (d2 == best[0] and msg.target < best[1]):
                best[0] = d2
                best[1] = msg.target
                best[2] = bx
                best[3] = by
