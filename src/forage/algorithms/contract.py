"""The algorithm contract: what a module provides for forage's engine to run it at compiled speed.

An algorithm is one module (or package) that owns everything of its own. Its attributes:

==================  ==========================================================================
``NAME``            its name: the registry's (``forage run --algorithm NAME``) and its scenario
                    section's (``[NAME]`` in TOML, ``NAME.x`` as a dotted name)
``SUMMARY``         one line for ``forage algorithms``
``Params``          its scenario section: a frozen :class:`~forage.configuration.params.Section` subclass
                    whose ``name`` is ``NAME``, each field a :func:`~forage.configuration.params.param` with
                    its unit, range and meaning; its ``check(scenario)`` may refuse values
                    that depend on other sections (``forage.configuration.limits.check_search_passes``)
``USES_BUS``        whether it publishes messages (if not, its runs get no message log)
``HEARS``           optional (``decide(o, i)``): its observations list the messages received
                    this step (``o.me.heard_*``; default False)
``TOPICS``          optional: its own message topics, a tuple of :class:`Topic` (the engine's
                    are the paper's: detected, claimed, unclaimed, picked_up, dropped_off); the
                    i-th is published with code :func:`topic_codes` ``[i]``
``LAYERS``          optional: what the replay and video draw of it beyond every algorithm's
                    robots, targets and messages, a set of :data:`LAYER_NAMES` (``"sectors"``:
                    the sectors its claims lock, from ``sector_half_angle(scenario)`` in rad)
``COLOUR``          optional: its colour in figures that compare algorithms (``#rrggbb``)
``MODE_NAMES``      the names of its state-machine states (``robots.mode`` indexes them)
``MODE_ACTIVITY``   (len(MODE_NAMES),) int8: what each mode counts as (``engine.codes.ACT_*``)
``PARAMS``          the NumPy record type of its compiled parameters, or None
``parameters``      ``(scenario) -> (1,) PARAMS``: its section in loop units (steps, radians)
``MEMORY``          the NumPy record type of its per-robot memory, or None
``memory``          ``(scenario, plan) -> (N,) MEMORY`` at the start of a run
``shared``          optional ``(scenario, plan) -> tuple``: what its robots share (a NamedTuple
                    of arrays, allocated once before the run; default: nothing)
``plan``            ``(scenario) -> Plan``: every robot's waypoints (plain Python, before the run)
``initial_state``   optional ``(scenario, plan) -> (modes, roles)``, (N,) int8 each: the robots'
                    mode and role before their first decision (the step-0 trajectory sample);
                    default 0 and 0
``decide``          compiled ``decide(o, i)``: robot r's decision for one step, from its
                    observation ``o`` into its intent ``i`` (``engine.intents``); its first call
                    is its start, ``finish(i)`` ends the robot
``start``           an engine-level algorithm's (its ``decide`` takes :data:`DECIDE_ARGUMENTS`):
                    compiled ``(p, ap, robots, waypoints, memory, shared)``, initial modes, goals
``finished``        an engine-level algorithm's: compiled ``(rob) -> bool``, the robot will never
                    act again
==================  ==========================================================================

In the compiled functions ``p`` is the engine's parameter record (``engine.state.PARAMS``), ``ap``
the algorithm's own (``PARAMS``; a placeholder record if it has none), ``memory`` its per-robot
records (a placeholder array if it has none) and ``shared`` what :func:`shared` built. The engine
compiles its loop once per algorithm: the World of a run carries the algorithm's module name in the
record type of ``World.algorithm`` (``engine.state.algorithm_tag``), an explicit identity, so two
algorithms whose records look alike never run each other's code.

:func:`check_module` checks a module against this contract; the registry runs it when an algorithm
is first loaded. Behaviours an algorithm may reuse (goals, waypoint stack, obstacle handling, the
pick-up approach, bringing cargo home) are in ``forage.engine.behaviours``; the world's rules
(taking a target, and the timed actions and the release the engine runs) are in
``forage.engine.rules``.
"""

from __future__ import annotations

import inspect
from dataclasses import dataclass, field
from types import ModuleType
from typing import Any, NoReturn, Protocol

import numpy as np

from ..configuration.params import Section, param
from ..engine.claims import nearest_claimable_for, nearest_reported_since, news_since

# What a ``decide(o, i)`` algorithm needs, in one place: the compiler, the codes it reads and
# writes, and the intent's orders (``engine.intents``).
from ..engine.codes import (
    ACT_COLLECTING,
    ACT_IDLE,
    ACT_SEARCHING,
    ACT_WAITING,
    AVOID_NAMES,
    AVOID_ROTATE,
    AVOID_SIDESTEP,
    BACKED_AWAY,
    CLAIMED,
    DELIVERED_CARGO,
    DETECTED,
    DROP_AT_EDGE,
    DROP_ON_SIGHT,
    DROP_PASS_OVER,
    DROPOFF_NAMES,
    DROPPED_CARGO,
    DROPPED_OFF,
    EV_CLAIMED,
    EV_MARKED_LOST,
    EV_UNCLAIMED,
    FIRST_ALGORITHM_TOPIC,
    GRASPED,
    MARK_LOST,
    MAX_TOPICS,
    N_ACTIVITIES,
    NOTHING_ENDED,
    PICKED_UP,
    T_CARRIED,
    T_CLAIMED,
    T_DELIVERED,
    T_DETECTED,
    T_LOST,
    T_UNKNOWN,
    TOPIC_ABOUT_NAMES,
    TOPIC_NAMES,
    UNCLAIMED,
)
from ..engine.geometry import wrap_angle
from ..engine.intents import (
    AFTER_APPROACH,
    AFTER_OBSTACLES,
    APPROACHING,
    CALL_AFTER_APPROACH,
    CALL_AFTER_OBSTACLES,
    CALL_WHEN_SWEPT,
    DECIDING,
    NOT_APPROACHING,
    NOT_THERE,
    PICKED,
    RELEASE,
    RELEASE_OVER_NEST,
    SWEEP,
    SWEPT,
    TAKE,
    approach,
    approach_known,
    approach_or_resume,
    begin_only,
    call_back,
    clear_waypoints,
    count_takeover,
    drive,
    drive_to,
    finish,
    follow,
    follow_from,
    go_home,
    go_home_nearest,
    grip,
    halt,
    lead_in_done,
    message_sender,
    message_step,
    message_target,
    message_topic,
    message_x,
    message_y,
    my_nest_nearest,
    nest_of,
    normal,
    note_event,
    note_now,
    park,
    plan_size,
    presumed_dead_robot,
    publish,
    publish_about,
    publish_message,
    publish_message_about,
    publish_now,
    random,
    received,
    released_target,
    search_near,
    sweep,
    sweep_plan_of,
    takes_intent,
    target_entry,
    target_known,
    turn_to,
)
from ..engine.jit import inlined, jit
from ..engine.state import NO_RECORD, Parts, algorithm_tag, records
from ..errors import ConfigError

#: The arguments of ``decide``, in order, with what they are. The World's arrays come as one value,
#: ``view`` (``engine.state.View``: robots, cargo, waypoints, targets, target_grid, messages,
#: reports, events, memory, shared, seen, near, n_near).
DECIDE_ARGUMENTS: tuple[tuple[str, str], ...] = (
    ("p", "the engine's parameters (a PARAMS record)"),
    ("ap", "the algorithm's parameters (its PARAMS record)"),
    ("c", "the running counters (a COUNTERS record)"),
    ("view", "the World as the decision sees it (engine.state.View)"),
    ("r", "the deciding robot's index"),
    ("step", "the step being decided"),
    ("n_seen", "how many of view.seen are valid (targets in the robot's camera view)"),
    (
        "completed",
        "what ended this step: engine.codes GRASPED, DELIVERED_CARGO, ... or NOTHING_ENDED",
    ),
)
START_ARGUMENTS = ("p", "ap", "robots", "waypoints", "memory", "shared")
#: The arguments of ``decide`` by the intent contract (``engine.intents``): the observation, the
#: intent.
INTENT_ARGUMENTS = ("o", "i")
#: What the replay and the video can draw of an algorithm beyond what every run has.
LAYER_NAMES = ("sectors",)
#: Roles (``robots.role``, the trajectory's ``role``): every algorithm's robots start as foragers;
#: one that splits the work names the share each robot has taken.
ROLE_FORAGER = 0  # searches and collects (DDSA, CPFA)
ROLE_SEARCHER = 1  # searches a region of its own (MMDF)
ROLE_COLLECTOR = 2  # collects what searchers reported (MMDF)
ROLE_NAMES = ("forager", "searcher", "collector")
FINISHED_ARGUMENTS = ("rob",)


@dataclass(frozen=True)
class Topic:
    """A message topic of an algorithm's own, as its module's ``TOPICS`` declares it.

    Attributes:
        name: its name in the messages table, the metrics and the campaign tables (``messages_NAME``);
            unlike the engine's topics (engine.codes.TOPIC_NAMES).
        about: what a message's ``target`` field names, and so how the bus indexes it: ``"target"``
            (a target's index: the message joins that target's chain, walked by whoever reads the
            target's messages; the target tables ignore it), ``"robot"`` (a robot's index, 1-based
            in the messages table) or ``"place"`` (none: its x and y are the subject); the last
            two are in the log only, read from it in publication order.
        meaning: one line for the docs.
    """

    name: str
    about: str
    meaning: str = ""

    @property
    def about_code(self) -> int:
        """The engine's code of ``about`` (engine.codes.TOPIC_ABOUT_*)."""
        return TOPIC_ABOUT_NAMES.index(self.about)


def topic_codes(topics: tuple[Topic, ...]) -> tuple[int, ...]:
    """The codes an algorithm publishes its ``topics`` with, in order."""
    return tuple(FIRST_ALGORITHM_TOPIC + i for i in range(len(topics)))


def topic_names_by_code(module: ModuleType) -> list[str | None]:
    """(MAX_TOPICS,) the name of every topic code in runs of ``module`` (None: no topic)."""
    names: list[str | None] = [None] * MAX_TOPICS
    names[: len(TOPIC_NAMES)] = TOPIC_NAMES
    for code, topic in zip(topic_codes(topics_of(module)), topics_of(module), strict=True):
        names[code] = topic.name
    return names


def topics_of(module: ModuleType) -> tuple[Topic, ...]:
    """The algorithm's own topics (none if it declares none)."""
    return tuple(getattr(module, "TOPICS", ()))


def layers_of(module: ModuleType) -> frozenset[str]:
    """What the replay and the video draw of the algorithm beyond every run's layers."""
    return frozenset(getattr(module, "LAYERS", ()))


def obstacle_response_param(default: str, source: str) -> Any:
    """An algorithm's ``obstacle_response`` parameter (``behaviours.handle_obstacles_sensed``): the
    paper's side step or the Swarmathon base code's rotation, ``default`` as ``source`` reads."""
    return param(
        default,
        "",
        f"response to an obstacle: sidestep (the paper's section II) or rotate (the Swarmathon "
        f"base code's ObstacleController); default: {source}",
        choices=AVOID_NAMES,
    )


@dataclass(frozen=True)
class Plan:
    """What planning produces for every robot (robots numbered 1..N in outputs, 0..N-1 here).

    Attributes:
        waypoints: per robot, its search waypoints in order, (k, 2) float64 metres.
        regions: per robot, its search region as (outer_half_width, inner_half_width) in metres
            (square rings about the centre: MMDF in the paper's arena), or None.
        shapes: per robot, its search region as polygons, each a list of rings (the outer one,
            then its holes), each a list of [x, y] in metres (MMDF in any other arena), or None.
        skipped_m: per robot, metres of its planned pattern left out because a robot cannot drive
            or search there (DDSA's spiral in an arena with obstacles or a polygonal boundary), or
            None.
    """

    waypoints: list[np.ndarray]
    regions: list[tuple[float, float]] | None = field(default=None)
    shapes: list[list] | None = field(default=None)
    skipped_m: list[float] | None = field(default=None)

    def to_dict(self) -> dict[str, Any]:
        robots = []
        for r, points in enumerate(self.waypoints):
            entry: dict[str, Any] = {"id": r + 1, "waypoints": np.round(points, 6).tolist()}
            if self.regions is not None:
                outer, inner = self.regions[r]
                entry["region"] = {"outer_half_width": outer, "inner_half_width": inner}
            if self.shapes is not None:
                entry["region_shape"] = self.shapes[r]
            if self.skipped_m is not None:
                entry["skipped_m"] = self.skipped_m[r]
            robots.append(entry)
        return {"robots": robots}

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Plan:
        robots = data["robots"]
        waypoints = [np.asarray(r["waypoints"], dtype=np.float64).reshape(-1, 2) for r in robots]
        regions = None
        if robots and "region" in robots[0]:
            regions = [
                (r["region"]["outer_half_width"], r["region"]["inner_half_width"]) for r in robots
            ]
        shapes = (
            [r["region_shape"] for r in robots] if robots and "region_shape" in robots[0] else None
        )
        skipped = [r["skipped_m"] for r in robots] if robots and "skipped_m" in robots[0] else None
        return cls(waypoints, regions, shapes, skipped)


def arena_boundary(scenario: Any) -> np.ndarray:
    """The walls of ``scenario``'s arena boundary, (S, 4) float64 segments (x0, y0, x1, y1) m
    counter-clockwise, as the engine's walls hold them; none, (0, 4), for the square arena. What
    a robot knows of its arena's map, for an algorithm's plain-Python setup (its ``parameters``
    or ``shared``)."""
    from ..world.arena import shape_of

    boundary = shape_of(scenario).boundary
    if boundary is None:
        return np.zeros((0, 4))
    vertices = list(boundary)
    return np.array(
        [(*a, *b) for a, b in zip(vertices, vertices[1:] + vertices[:1], strict=True)],
        dtype=np.float64,
    ).reshape(-1, 4)


def shape_rings(geometry: Any) -> list:
    """A shapely (Multi)Polygon as :attr:`Plan.shapes` holds one: a list of polygons, each a list
    of rings (exterior, then holes), each a list of [x, y] rounded to the nanometre."""
    parts = getattr(geometry, "geoms", [geometry])
    return [
        [np.round(np.asarray(ring.coords), 9).tolist() for ring in [part.exterior, *part.interiors]]
        for part in parts
        if not part.is_empty
    ]


def shape_geometry(rings: list) -> Any:
    """The shapely geometry of one entry of :attr:`Plan.shapes`."""
    from shapely.geometry import MultiPolygon, Polygon

    return MultiPolygon([Polygon(polygon[0], polygon[1:]) for polygon in rings])


class Algorithm(Protocol):
    """The attributes of an algorithm module (see the module docstring). A typing aid: modules
    are checked by :func:`check_module`, not by isinstance."""

    NAME: str
    SUMMARY: str
    USES_BUS: bool
    MODE_NAMES: tuple[str, ...]
    MODE_ACTIVITY: np.ndarray
    PARAMS: np.dtype | None
    MEMORY: np.dtype | None
    Params: type

    def plan(self, scenario: Any) -> Plan: ...

    def start(self, *args: Any) -> None: ...

    def decide(self, *args: Any) -> None: ...

    def finished(self, rob: Any) -> bool: ...


def parts_of(module: ModuleType, scenario: Any, plan: Plan) -> Parts:
    """What the engine needs of algorithm ``module`` for a run of ``scenario`` following ``plan``."""
    n = scenario.robots.count
    params = module.parameters(scenario) if module.PARAMS is not None else records(1, NO_RECORD)
    memory = module.memory(scenario, plan) if module.MEMORY is not None else records(n, NO_RECORD)
    shared = module.shared(scenario, plan) if hasattr(module, "shared") else ()
    initial = module.initial_state(scenario, plan) if hasattr(module, "initial_state") else None
    topic_about = np.full(MAX_TOPICS, -1, dtype=np.int8)
    for code, topic in zip(topic_codes(topics_of(module)), topics_of(module), strict=True):
        topic_about[code] = topic.about_code
    return Parts(
        tag=np.zeros(0, dtype=algorithm_tag(module.__name__)),
        params=params,
        memory=memory,
        shared=shared,
        uses_bus=module.USES_BUS,
        topic_about=topic_about,
        initial=initial,
    )


def _arguments(function: Any) -> tuple[str, ...] | None:
    """The parameter names of a plain or compiled function (None if it has no signature)."""
    target = getattr(function, "py_func", function)
    try:
        return tuple(inspect.signature(target).parameters)
    except (TypeError, ValueError):
        return None


def _check_topics(module: ModuleType, fail: Any) -> None:
    """Fail unless the module's ``TOPICS`` are :class:`Topic` values with new, distinct names and
    known subjects, few enough for the bus, and the module uses the bus if it has any."""
    topics = getattr(module, "TOPICS", ())
    if not (isinstance(topics, tuple) and all(isinstance(t, Topic) for t in topics)):
        fail("TOPICS must be a tuple of forage.algorithms.contract.Topic")
    most = MAX_TOPICS - FIRST_ALGORITHM_TOPIC
    if len(topics) > most:
        fail(f"TOPICS has {len(topics)} topics; the bus takes at most {most} of an algorithm's own")
    names = [t.name for t in topics]
    for topic in topics:
        if topic.name in TOPIC_NAMES or names.count(topic.name) > 1:
            fail(f"topic {topic.name!r} is the engine's or declared twice")
        if topic.about not in TOPIC_ABOUT_NAMES:
            fail(
                f"topic {topic.name!r} is about {topic.about!r}: one of {', '.join(TOPIC_ABOUT_NAMES)}"
            )
    if topics and not module.USES_BUS:
        fail("TOPICS are declared, so USES_BUS must be True")
    hears = getattr(module, "HEARS", False)
    if not isinstance(hears, bool):
        fail("HEARS must be a bool")
    if hears and not module.USES_BUS:
        fail("HEARS is True, so USES_BUS must be True")


def check_module(name: str, module: ModuleType) -> None:
    """Raise ConfigError naming the first way ``module`` breaks the contract for algorithm
    ``name``."""

    def fail(what: str) -> NoReturn:
        raise ConfigError(f"algorithm {name!r} ({module.__name__}): {what}")

    for attribute, kind in (("NAME", str), ("SUMMARY", str), ("USES_BUS", bool)):
        if not isinstance(getattr(module, attribute, None), kind):
            fail(f"{attribute} must be a {kind.__name__}")
    if name != module.NAME:
        fail(f"NAME is {module.NAME!r}, but it is registered as {name!r}")
    params_class = getattr(module, "Params", None)
    if not (isinstance(params_class, type) and issubclass(params_class, Section)):
        fail(
            "Params must be its scenario section, a subclass of forage.configuration.params.Section"
        )
    if params_class.name != name:
        fail(f"Params.name is {params_class.name!r}; it must be {name!r}")
    modes = getattr(module, "MODE_NAMES", None)
    if not (isinstance(modes, tuple) and modes and all(isinstance(m, str) for m in modes)):
        fail("MODE_NAMES must be a non-empty tuple of names")
    activity = getattr(module, "MODE_ACTIVITY", None)
    if not (isinstance(activity, np.ndarray) and activity.dtype == np.int8):
        fail("MODE_ACTIVITY must be an int8 NumPy array")
    if activity.shape != (len(modes),):
        fail(f"MODE_ACTIVITY must have one entry per mode ({len(modes)}), has {activity.shape}")
    if activity.size and (activity.min() < 0 or activity.max() >= N_ACTIVITIES):
        fail(f"MODE_ACTIVITY values must be engine.codes activities (0..{N_ACTIVITIES - 1})")
    for record, builder in (("PARAMS", "parameters"), ("MEMORY", "memory")):
        if not hasattr(module, record):
            fail(f"{record} is missing: its NumPy record type, or None")
        dtype = getattr(module, record)
        if dtype is not None and not (isinstance(dtype, np.dtype) and dtype.names):
            fail(f"{record} must be a NumPy record type (with fields), or None")
        if dtype is not None and not callable(getattr(module, builder, None)):
            fail(f"{record} is set, so {builder}(...) must build its records")
    _check_topics(module, fail)
    unknown = layers_of(module) - set(LAYER_NAMES)
    if unknown:
        fail(f"LAYERS names {', '.join(sorted(unknown))}; the layers are {', '.join(LAYER_NAMES)}")
    if "sectors" in layers_of(module) and not callable(getattr(module, "sector_half_angle", None)):
        fail("LAYERS has sectors, so sector_half_angle(scenario) must give their half-angle (rad)")
    colour = getattr(module, "COLOUR", "#000000")
    if not (isinstance(colour, str) and len(colour) == 7 and colour.startswith("#")):
        fail(f"COLOUR must be a colour as #rrggbb, got {colour!r}")
    if not callable(getattr(module, "plan", None)):
        fail("plan(scenario) is missing")
    if hasattr(module, "shared") and not callable(module.shared):
        fail("shared must be a function (scenario, plan) -> tuple")
    entry_points: tuple[tuple[str, tuple[str, ...]], ...] = (
        ("start", START_ARGUMENTS),
        ("decide", tuple(arg for arg, _ in DECIDE_ARGUMENTS)),
        ("finished", FINISHED_ARGUMENTS),
    )
    if takes_intent(module):
        entry_points = (("decide", INTENT_ARGUMENTS),)
        for extra in ("start", "finished"):
            if hasattr(module, extra):
                fail(
                    f"decide(o, i) is its start and its end: drop {extra} (the first decision has "
                    "o.me.step == 0; finish(i) ends a robot)"
                )
    for function, expected in entry_points:
        found = getattr(module, function, None)
        if not callable(found):
            fail(f"{function}(...) is missing")
        arguments = _arguments(found)
        if arguments is not None and arguments != expected:
            fail(
                f"{function} takes {len(arguments)} arguments ({', '.join(arguments)}); the contract "
                f"passes {len(expected)}, named and in this order: {', '.join(expected)}"
            )
