"""Twin ``twin-right``: spins clockwise."""

from forage.engine.jit import jit
from forage.engine.state import records

from . import spin

NAME = "twin-right"
SUMMARY, USES_BUS = spin.SUMMARY, spin.USES_BUS
PARAMS, MEMORY = spin.PARAMS, spin.MEMORY
MODE_NAMES, MODE_ACTIVITY = spin.MODE_NAMES, spin.MODE_ACTIVITY
plan, memory, start, finished = spin.plan, spin.memory, spin.start, spin.finished
Params = spin.section(NAME)


def parameters(scenario):
    return records(1, PARAMS, rate=scenario.section(NAME).rate)


@jit
def decide(p, ap, c, view, r, step, n_seen, completed):
    robots, memory = view.robots, view.memory
    robots[r].theta += spin.spin(robots[r], memory[r], ap.rate, -1.0) * p.dt
