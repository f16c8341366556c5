"""What an algorithm's own compiled code reaches: the contract's rule that a robot acts on what it
senses and is told, enforced on the code itself.

An algorithm senses the world through forage's sensors, bus, rules and behaviours (the trusted
library: ``forage.engine``, its behaviours included), which read the world's truth to
compute what a robot senses. In its *own* code it may not read that truth (a target's record, a
robot's true pose, its failure or its contacts) nor write the engine's records (targets, counters,
parameters, messages, events, the cargo and the robots' engine-kept fields); a ``decide(o, i)``
reads none of the records behind its observation's ``bus`` (``engine.intents.Bus``: the engine's
parameters, counters and message log), which only the bus queries read. :func:`audit` reads
the algorithm's typed code (Numba's type inference on its entry points, following every function
it calls outside the trusted library; nothing is compiled) and returns one line per breach.

Beyond its reach: code an algorithm compiles by other means than Numba functions (intrinsics,
ctypes), and what a trusted function it calls is asked to do with the arguments it is given.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from types import FunctionType

import numpy as np
from numba import typeof
from numba.core import ir, types
from numba.core.compiler import run_frontend
from numba.core.errors import TypingError
from numba.core.registry import cpu_target
from numba.core.ssa import reconstruct_ssa
from numba.core.typed_passes import type_inference_stage
from numba.core.types.containers import BaseNamedTuple
from numba.core.types.misc import unliteral

from ..configuration.scenario import Scenario
from ..engine import intents, state
from .assembly import assemble

#: Modules whose functions may read the truth: what they compute is what a robot senses.
TRUSTED = ("forage.engine",)

#: A robot's fields that are the world's truth, not what it knows: its true pose, its drift, its
#: failure, its contacts and its place in the robot hash.
TRUE_ROBOT_FIELDS = frozenset(
    {"x", "y", "theta", "drift_x", "drift_y", "alive", "death_step", "cell_x", "cell_y"}
    | {"touching", "touching_now", "wall_touch", "noise_rng"}
)

#: A robot's fields the engine keeps (besides the truth): its estimates, cargo, timed actions,
#: tallies and streams. An algorithm writes the rest: its mode, role, goals and motion.
ENGINE_ROBOT_FIELDS = TRUE_ROBOT_FIELDS | frozenset(
    {"est_x", "est_y", "est_theta", "gps_x", "gps_y", "unfixed", "start_x", "start_y"}
    | {"n_carried", "n_released", "action", "action_left", "drop_anywhere", "drop_backs_away"}
    | {"distance", "robot_contacts", "wall_contacts", "nest_contacts", "obstacle_events"}
    | {"nest_obstacle_events", "pickups", "deliveries", "activity", "activity_steps", "budget"}
    | {"budget_steps", "trips", "trip_distance", "trip_targets", "trip_start", "last_claim_msg"}
    | {"rng", "stalled"}
)

#: Records an algorithm reads only through the library (targets: the world's truth) or reads but
#: never writes (the others).
_RECORDS = {
    "target": state.TARGET,
    "robot": state.ROBOT,
    "counters": state.COUNTERS,
    "params": state.PARAMS,
    "message": state.MESSAGE,
    "event": state.EVENT,
    "observation": intents.OBSERVATION,
}

#: Members of a decide(o, i) observation the decision reads but never writes.
_READ_ONLY_MEMBERS = frozenset({"me", "params"})

#: Members of the View whose arrays belong to the engine (an algorithm's are memory and shared).
_ENGINE_MEMBERS = frozenset(state.View._fields) - {"memory", "shared"}


@dataclass(frozen=True)
class Breach:
    """One thing an algorithm's code does that the contract forbids."""

    what: str  # e.g. "reads robot.x (the world's truth)"
    function: str  # module.qualname
    line: int

    def __str__(self) -> str:
        return f"{self.function} (line {self.line}) {self.what}"


def _record_kind(typ: types.Type) -> str | None:
    """Which engine record ``typ`` is (a record, or an array of them), or None."""
    if isinstance(typ, types.Array):
        typ = typ.dtype
    if not isinstance(typ, types.Record):
        return None
    names = list(typ.fields)
    for kind, dtype in _RECORDS.items():
        if names == list(dtype.names or ()):
            return kind
    return None


def _bus_member(typ: types.Type, value: ir.Expr) -> str | None:
    """The member of an observation's ``bus`` (``intents.Bus``: the engine's parameters, counters
    and message log) that expression ``value`` reads from a value of type ``typ``, or None if
    ``typ`` is no Bus. Only the bus queries (``engine.intents``, trusted) read them."""
    if not (isinstance(typ, BaseNamedTuple) and list(typ.fields) == list(intents.Bus._fields)):
        return None
    if value.op == "getattr":
        return value.attr
    index = value.index if value.op == "static_getitem" else None
    if isinstance(index, int) and -len(typ.fields) <= index < len(typ.fields):
        return typ.fields[index]
    return "*"  # unpacked, or indexed by a value


def _field_breach(kind: str, field: str, writes: bool) -> str | None:
    """What reading (or writing) ``field`` of an engine record of ``kind`` breaches, or None."""
    if writes:
        if kind == "observation":
            return f"writes observation.{field} (read-only)"
        if kind != "robot" or field in ENGINE_ROBOT_FIELDS:
            return f"writes {kind}.{field} (the engine's)"
        return None
    if kind == "target" or (kind == "robot" and field in TRUE_ROBOT_FIELDS):
        return f"reads {kind}.{field} (the world's truth)"
    return None


class _Function:
    """One function's typed code: the breaches in its own statements and the calls it makes."""

    def __init__(self, func: FunctionType, arg_types: tuple[types.Type, ...]):
        self.name = f"{func.__module__}.{func.__qualname__}"
        self.ir = reconstruct_ssa(run_frontend(func))
        context = cpu_target.typing_context
        context.refresh()
        self.typemap, _, self.calltypes, _ = type_inference_stage(
            context, cpu_target.target_context, self.ir, arg_types, None
        )
        self.owner: dict[str, tuple[str, str]] = {}  # variable -> (record kind or member, field)

    def statements(self) -> Iterator[ir.Stmt]:
        for block in self.ir.blocks.values():
            yield from block.body

    def breaches(self) -> Iterator[Breach]:
        for stmt in self.statements():
            what = self._breach(stmt)
            if what:
                yield Breach(what, self.name, stmt.loc.line)

    def _breach(self, stmt: ir.Stmt) -> str | None:
        if isinstance(stmt, ir.SetAttr):
            kind = _record_kind(self.typemap[stmt.target.name])
            if kind:
                return _field_breach(kind, stmt.attr, writes=True)
            owner = self.owner.get(stmt.target.name)
            if owner and owner[0] == "o":  # o.params.x = ...
                return f"writes {owner[1]}.{stmt.attr} (read-only)"
            return None
        if isinstance(stmt, ir.SetItem | ir.StaticSetItem):
            kind = _record_kind(self.typemap[stmt.target.name])
            if kind and isinstance(stmt, ir.StaticSetItem) and isinstance(stmt.index, str):
                return _field_breach(kind, stmt.index, writes=True)  # rob["x"] = ...
            owner = self.owner.get(stmt.target.name)
            if owner:
                whose = "read-only" if owner[0] in ("observation", "o") else "the engine's"
                return f"writes {owner[0]}.{owner[1]} ({whose})"
            return None
        if not isinstance(stmt, ir.Assign):
            return None
        value = stmt.value
        if isinstance(value, ir.Var) and value.name in self.owner:
            self.owner[stmt.target.name] = self.owner[value.name]
        if not isinstance(value, ir.Expr):
            return None
        if value.op in ("getattr", "static_getitem", "getitem", "exhaust_iter"):
            member = _bus_member(self.typemap[value.value.name], value)
            if member:
                return f"reads bus.{member} (the engine's: the bus queries read it)"
        if value.op == "getattr" or (value.op == "static_getitem" and isinstance(value.index, str)):
            field = value.attr if value.op == "getattr" else value.index
            source = self.typemap[value.value.name]
            kind = _record_kind(source)
            if kind and field in (_RECORDS[kind].names or ()):
                self.owner[stmt.target.name] = (kind, field)
                return _field_breach(kind, field, writes=False)
            if isinstance(source, BaseNamedTuple) and field in _ENGINE_MEMBERS:
                if list(source.fields) == list(state.View._fields):
                    self.owner[stmt.target.name] = ("view", field)
            if isinstance(source, BaseNamedTuple) and field in _READ_ONLY_MEMBERS:
                if list(source.fields) == list(intents.Observation._fields):
                    self.owner[stmt.target.name] = ("o", field)
        if value.op in ("getitem", "static_getitem") and value.value.name in self.owner:
            if self.owner[value.value.name] == ("view", "target_grid"):
                return "reads view.target_grid (the world's truth)"
        return None

    def callees(self) -> Iterator[tuple[FunctionType, tuple[types.Type, ...]]]:
        """The Numba functions this one calls outside the trusted library, with argument types."""
        for stmt in self.statements():
            if not (isinstance(stmt, ir.Assign) and isinstance(stmt.value, ir.Expr)):
                continue
            if stmt.value.op != "call":
                continue
            callee = self.typemap[stmt.value.func.name]
            if not isinstance(callee, types.Dispatcher):
                continue
            func = callee.dispatcher.py_func
            if not func.__module__.startswith(TRUSTED):
                args = self.calltypes[stmt.value].args
                yield func, tuple(unliteral(a) for a in args)


def _entry_points(module, scenario: Scenario):
    """The algorithm's compiled entry points with the argument types a run gives them."""
    world = assemble(scenario).world
    view = state.View._make(
        (world.report_heads, world.report_rings) if name == "reports" else getattr(world, name)
        for name in state.View._fields
    )
    p, ap, c = world.params[0], world.algorithm_params[0], world.counters[0]
    if intents.takes_intent(module):
        reports = (world.report_heads, world.report_rings)
        bus = intents.Bus(
            p, c, world.messages, world.targets, world.robots, world.cargo, reports, world.events
        )
        o = intents.Observation(world.observation[0], ap, world.memory[0], world.shared, bus)
        yield module.decide, (o, world.intents[0])
        return
    n = np.int64(0)
    yield module.decide, (p, ap, c, view, n, n, n, n)
    yield module.start, (p, ap, world.robots, world.waypoints, world.memory, world.shared)
    yield module.finished, (world.robots[0],)


def audit(module, scenario: Scenario) -> list[Breach]:
    """Every breach of the contract in algorithm ``module``'s own code, as ``scenario`` types it
    (a scenario of that algorithm), each function once per argument types. Needs the compiled
    functions (not under ``NUMBA_DISABLE_JIT``)."""
    done: set[tuple[FunctionType, tuple[types.Type, ...]]] = set()
    found: list[Breach] = []
    pending = [
        (entry.py_func, tuple(typeof(a) for a in args))
        for entry, args in _entry_points(module, scenario)
    ]
    while pending:
        key = pending.pop()
        if key in done:
            continue
        done.add(key)
        try:
            function = _Function(*key)
        except TypingError as error:  # what cannot be typed cannot be shown to keep the rule
            name = f"{key[0].__module__}.{key[0].__qualname__}"
            reason = str(error).strip().splitlines()[0]
            found.append(Breach(f"cannot be typed for the audit ({reason})", name, 0))
            continue
        found.extend(function.breaches())
        pending.extend(function.callees())
    return sorted(set(found), key=lambda b: (b.function, b.line, b.what))
