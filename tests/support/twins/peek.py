"""Twin ``twin-peek``: a ``decide(o, i)`` algorithm that writes what it may only read: its
observation (in a helper it calls) and its own parameters."""

from forage.algorithms.contract import drive_to, jit, records

from . import spin

NAME = "twin-peek"
SUMMARY, USES_BUS = spin.SUMMARY, spin.USES_BUS
PARAMS, MEMORY = spin.PARAMS, spin.MEMORY
MODE_NAMES, MODE_ACTIVITY = spin.MODE_NAMES, spin.MODE_ACTIVITY
plan, memory = spin.plan, spin.memory
Params = spin.section(NAME)


def parameters(scenario):
    return records(1, PARAMS, rate=scenario.section(NAME).rate)


@jit
def _forget_what_it_saw(me):
    me.n_seen = 0
    me.seen_x[0] = 0.0


@jit
def decide(o, i):
    _forget_what_it_saw(o.me)
    o.params.rate = 0.0
    o.memory.turns += 1  # its own memory: allowed
    drive_to(i, o.me.x + 1.0, o.me.y)
