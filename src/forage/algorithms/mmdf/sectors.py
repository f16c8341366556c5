"""MMDF's sector locking: a claim locks the sector of angle beta about the bearing of the claimed
target (apex at the nest) for the other robots, until the claimer's drop-off or release reaches
them. Here: the sectors a robot knows to be locked, the circle of bearings split into locked and
free arcs, and the tests on them."""

from __future__ import annotations

import math

from ...engine.bus import visible
from ...engine.codes import CLAIMED, DROPPED_OFF, PICKED_UP
from ...engine.heartbeats import presumed_dead
from ...engine.jit import jit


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
