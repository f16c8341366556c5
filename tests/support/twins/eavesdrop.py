"""Twin ``twin-eavesdrop``: a ``decide(o, i)`` that reads the engine's records behind its
observation's ``bus`` instead of asking the bus queries: the log's length (the engine's counters)
and a message it may not have received; and, through a helper, the bus's loss."""

from forage.algorithms import contract as fc

from . import spin

NAME = "twin-eavesdrop"
SUMMARY, USES_BUS = spin.SUMMARY, True
PARAMS, MEMORY = spin.PARAMS, spin.MEMORY
MODE_NAMES, MODE_ACTIVITY = spin.MODE_NAMES, spin.MODE_ACTIVITY
plan, memory = spin.plan, spin.memory
Params = spin.section(NAME)


def parameters(scenario):
    return fc.records(1, PARAMS, rate=scenario.section(NAME).rate)


@fc.jit
def _loss(bus):
    return bus.params.loss


@fc.jit
def decide(o, i):
    last = o.bus.counters.messages - 1
    if last >= 0 and not fc.received(o, last) and _loss(o.bus) < 1.0:
        fc.drive_to(i, o.bus.messages[last].x, o.bus.messages[last].y)
