"""Twin ``twin-orders``: a ``decide(o, i)`` algorithm that tries the orders and queries of targets
known by message, of sweeping a plan and of takeovers. Robot 0 reports target 3 (a ``detected``
message about it that notes a claim event), counts a takeover, then approaches target 0 at the
place its parameters give (known, not in view). Robot 1 sweeps its plan (two waypoints), then
searches randomly about the origin; it keeps what the target-table, heartbeat, nest and plan
queries answer once the report has reached it."""

import numpy as np

from forage.algorithms.contract import (
    NOT_APPROACHING,
    Plan,
    approach_known,
    count_takeover,
    halt,
    jit,
    message_target,
    nest_of,
    note_event,
    plan_size,
    presumed_dead_robot,
    publish_about,
    received,
    records,
    search_near,
    sweep,
    target_entry,
    target_known,
)
from forage.engine.codes import DETECTED, EV_CLAIMED

from . import spin

NAME = "twin-orders"
SUMMARY, USES_BUS = "a test twin: tries the orders of known targets, sweeps and takeovers", True
PARAMS = np.dtype(
    [("rate", np.float64), ("target_x", np.float64), ("target_y", np.float64)], align=True
)
MEMORY = np.dtype(
    [
        ("state", np.int64),  # target_entry(o, 3): state, report, holder
        ("report", np.int64),
        ("holder", np.int64),
        ("x", np.float64),
        ("known", np.bool_),
        ("dead", np.bool_),
        ("nest", np.int64),
        ("plan", np.int64),  # plan_size(o, 1)
        ("swept_at", np.int64),  # the step robot 1 found its stack swept
        ("approached", np.int64),  # steps robot 0's observation read an approach going on
        ("heard_at", np.int64),  # the step the report reached robot 1 (heard_first .. heard_end)
    ],
    align=True,
)
MODE_NAMES, MODE_ACTIVITY = spin.MODE_NAMES, spin.MODE_ACTIVITY
Params = spin.section(NAME)
WAYPOINTS = np.array([[1.0, 1.0], [1.0, -1.0]])
REPORT_X, REPORT_Y = 2.0, 3.0


def plan(scenario):
    return Plan([np.zeros((0, 2)), WAYPOINTS] + [np.zeros((0, 2))] * (scenario.robots.count - 2))


def parameters(scenario):
    return records(1, PARAMS, rate=scenario.section(NAME).rate)


def memory(scenario, plan):
    return records(scenario.robots.count, MEMORY, state=-1, swept_at=-1, plan=-1, heard_at=-1)


@jit
def decide(o, i):
    me, mem, ap = o.me, o.memory, o.params
    if me.robot == 0:
        if me.step == 0:
            halt(i)
            publish_about(i, DETECTED, 3, REPORT_X, REPORT_Y)
            note_event(i, EV_CLAIMED)
            count_takeover(i)
            mem.plan = plan_size(o, 1)
        elif me.step == 1:
            approach_known(i, 0, ap.target_x, ap.target_y)
        elif me.approach != NOT_APPROACHING:
            mem.approached += 1
        return
    for m in range(me.heard_first, me.heard_end):
        if received(o, m) and message_target(o, m) == 3:
            mem.heard_at = me.step
    if me.step == 0:
        sweep(i)
    elif me.waypoints_left == 0 and mem.swept_at < 0:
        mem.swept_at = me.step
        search_near(i, 0.0, 0.0, 1.0)
    if me.step == 20:
        state, x, _, report, holder = target_entry(o, 3)
        mem.state = state
        mem.x = x
        mem.report = report
        mem.holder = holder
        mem.known = target_known(o, 3)
        mem.dead = presumed_dead_robot(o, 0)
        mem.nest = nest_of(o, 0)
