"""Twin ``twin-listen``: a ``decide(o, i)`` algorithm that stands still, publishes five messages
of its own topic at its first decision (the intent takes four), remembers when and from whom it
first heard one, counts what it hears, and finishes at step 30."""

import numpy as np

from forage.algorithms.contract import Topic, finish, halt, jit, publish, records, topic_codes

from . import spin

NAME = "twin-listen"
SUMMARY, USES_BUS, HEARS = "a test twin: stands, speaks, listens", True, True
TOPICS = (Topic("hello", "place", "a robot says hello"),)
(HELLO,) = topic_codes(TOPICS)
PARAMS = spin.PARAMS
MEMORY = np.dtype(
    [("first_heard", np.int64), ("sender", np.int64), ("heard", np.int64), ("refused", np.bool_)],
    align=True,
)
MODE_NAMES, MODE_ACTIVITY = spin.MODE_NAMES, spin.MODE_ACTIVITY
plan = spin.plan
Params = spin.section(NAME)
LAST_STEP = 30


def parameters(scenario):
    return records(1, PARAMS, rate=scenario.section(NAME).rate)


def memory(scenario, plan):
    return records(scenario.robots.count, MEMORY, first_heard=-1, sender=-1)


@jit
def decide(o, i):
    me, mem = o.me, o.memory
    if me.step == 0:
        halt(i)
        for k in range(5):
            if not publish(i, HELLO, float(me.robot), float(k)):
                mem.refused = True
    for k in range(me.n_heard):
        if me.heard_topic[k] == HELLO:
            if mem.first_heard < 0:
                mem.first_heard = me.step
                mem.sender = me.heard_sender[k]
            mem.heard += 1
    if me.step == LAST_STEP:
        finish(i)
