"""Calling a World's algorithm: its module, chosen while compiling, and its entry points by the
contract it keeps.

An algorithm decides either by ``decide(o, i)`` (sensors in, intent out: ``engine.intents``) or
by the engine-level ``decide(p, ap, c, view, r, step, n_seen, completed)``. The functions here
take anything with the World's ``algorithm``, ``algorithm_params``, ``memory`` and ``shared``
members (a World, or ``env.controlled``'s ``Shared`` for its scripted robots) and call the
algorithm the right way; compiled, each is inlined, so the choice costs nothing at run time.
"""

from __future__ import annotations

import functools
import importlib

from numba.core import types
from numba.extending import overload

from .execution import avoidance_of, carry_out_from, observe, observe_again
from .intents import DECIDING, Bus, Observation, takes_intent
from .jit import copy_of, inlined, jit
from .state import module_of_tag


def algorithm_of(w):
    """The module of the algorithm ``w`` runs: the one the record type of ``w.algorithm`` names
    (``state.algorithm_tag``).

    Compiled code resolves it while compiling (see the overload below): a loop compiled for one
    algorithm holds none of the others' code, so a DDSA run never waits for MMDF to compile. Plain
    Python (``NUMBA_DISABLE_JIT=1``) looks it up at each call.
    """
    return importlib.import_module(module_of_tag(w.algorithm.dtype))


def _module_of_type(w):
    """The algorithm module a compiled ``w``'s type names, or None."""
    if not isinstance(w, types.BaseNamedTuple) or "algorithm" not in w.fields:
        return None
    names = list(w.types[w.fields.index("algorithm")].dtype.fields)
    return importlib.import_module(names[0]) if len(names) == 1 else None


@overload(algorithm_of)
def _algorithm_of_compiled(w):
    module = _module_of_type(w)
    if module is None:
        return None
    return lambda w: module  # a compile-time constant: calls through it are direct calls


def hears_messages(module):
    """Whether a ``decide(o, i)`` algorithm's observations list the messages received
    (``o.me.heard_*``): its ``HEARS`` (default False; filling them scans the step's new messages
    for every robot, a cost that grows with the swarm)."""
    return bool(getattr(module, "HEARS", False))


def _engine_level(w, p, c, view, r, step, n_seen, completed):
    """One engine-level decision (a copy's global ``_decide`` is the algorithm's)."""
    _decide(p, w.algorithm_params[0], c, view, r, step, n_seen, completed)  # noqa: F821


def _by_intent(w, p, c, view, r, step, n_seen, completed):
    """Observe, decide, carry out: one step of ``decide(o, i)`` (a copy's globals ``_decide`` and
    ``_hears`` are the algorithm's decide and whether it hears messages)."""
    ap = w.algorithm_params[0]
    me = view.observation[0]
    i = view.intents[r]
    observe(p, c, view, me, i, r, step, n_seen, completed, _hears)  # noqa: F821
    bus = Bus(p, c, view.messages, view.targets, view.robots, view.cargo, view.reports, view.events)
    o = Observation(me, ap, w.memory[r], w.shared, bus)
    phase = DECIDING
    while True:  # one call of each: a call-back comes round again
        if phase != DECIDING:
            observe_again(p, view, me, i, r, phase)
        _decide(o, i)  # noqa: F821
        phase = carry_out_from(p, c, view, me, i, r, step, avoidance_of(ap), phase)
        if phase == DECIDING:
            break


@functools.cache
def _decision_of(module, inline=False):
    """Robot r's decision for one step, the way algorithm ``module`` takes it, as a function of
    (w, p, c, view, r, step, n_seen, completed) (``completed``: what ended, ``codes.*``; ``view``:
    the engine's ``state.View`` of the World). A ``decide(o, i)`` gets the message log in
    ``o.bus``, for the bus queries (``intents.received``, ...).

    ``inline``: the decision, the algorithm's ``decide`` and the engine's side of an intent
    inlined at Numba's IR level, for a loop of the algorithm's own (``loop.steps_for``). Else the
    function the overloads below inline, with Numba's typed inlining, into ``loop.run_steps``:
    that inlining's dead-code elimination drops writes to arrays of a NamedTuple built in the
    caller (the View), so there everything that writes is called, not inlined."""
    suffix = module.__name__.replace(".", "_") + ("_inlined" if inline else "")
    decide = inlined(copy_of(module.decide, "inlined")) if inline else module.decide
    if not takes_intent(module):
        decision = copy_of(_engine_level, suffix, _decide=decide)
    else:
        called = {} if inline else {"observe": _OBSERVE_CALLED, "carry_out_from": _CARRY_OUT_CALLED}
        decision = copy_of(
            _by_intent, suffix, _decide=decide, _hears=hears_messages(module), **called
        )
    return inlined(decision) if inline else decision


_OBSERVE_CALLED = jit(copy_of(observe, "called"))
_CARRY_OUT_CALLED = jit(copy_of(carry_out_from, "called"))


def inlined_decision(module):
    """The decision of ``module``, all of it inlined (see :func:`_decision_of`), itself to be
    inlined into a loop of the algorithm's own (``loop.steps_for``)."""
    return _decision_of(module, inline=True)


def _start_of(module):
    """The algorithm's start, a function of (w, p, robots, waypoints): its ``start``
    (engine-level), or nothing for ``decide(o, i)``, whose first decision (``o.me.step == 0``) is
    its start."""
    if takes_intent(module):
        return lambda w, p, robots, waypoints: None
    start = module.start
    return lambda w, p, robots, waypoints: start(
        p, w.algorithm_params[0], robots, waypoints, w.memory, w.shared
    )


def _finished_of(module):
    """Whether robot r will never act again, a function of (w, robots, intents, r): its
    algorithm's ``finished`` (engine-level), or its intent said so (``intents.finish``)."""
    if takes_intent(module):
        return lambda w, robots, intents, r: intents[r].done
    finished = module.finished
    return lambda w, robots, intents, r: finished(robots[r])


def decide_robot(w, p, c, view, r, step, n_seen, completed):
    """Robot ``r``'s decision for this step, by its algorithm's contract (see ``_decision_of``)."""
    _decision_of(algorithm_of(w))(w, p, c, view, r, step, n_seen, completed)


def start_robots(w, p, robots, waypoints):
    """Initial modes and goals, by the algorithm's contract (see ``_start_of``)."""
    _start_of(algorithm_of(w))(w, p, robots, waypoints)


def finished_robot(w, robots, intents, r):
    """Robot ``r`` will never act again, by its algorithm's contract (see ``_finished_of``)."""
    return _finished_of(algorithm_of(w))(w, robots, intents, r)


# Compiled, each resolves its module while compiling (Numba checks that a typing function's
# arguments are the implementation's, hence one each).
@overload(decide_robot, inline="always")
def _decide_robot_compiled(w, p, c, view, r, step, n_seen, completed):
    module = _module_of_type(w)
    return None if module is None else _decision_of(module)


@overload(start_robots, inline="always")
def _start_robots_compiled(w, p, robots, waypoints):
    module = _module_of_type(w)
    return None if module is None else _start_of(module)


@overload(finished_robot, inline="always")
def _finished_robot_compiled(w, robots, intents, r):
    module = _module_of_type(w)
    return None if module is None else _finished_of(module)
