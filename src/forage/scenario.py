"""The scenario: the one source of configuration of a run.

A :class:`Scenario` is a frozen, validated tree of parameter sections, one per concern (arena,
targets, robots, controller, camera, sonar, avoidance, handling, comms, recording) plus one section
per algorithm, named after it (``[ddsa]``, ``[mmdf]``). Every parameter has its default (the
Swarmathon 2017 preliminary round of SPEC section 1), its unit and its allowed range in the field
metadata; a bad value raises :class:`~forage.errors.ConfigError` naming the parameter and the range.

Scenarios load from and save to TOML; the TOML tables are the sections, and dotted names
(``robots.count``) address single parameters for overrides from the command line or a campaign grid.

Units are SI (metres, seconds, radians) except where a name says otherwise (``*_deg``, ``rate`` in Hz).
"""

from __future__ import annotations

import json
import math
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any, ClassVar, TypeVar, overload

import tomli_w

from .arena import check_arena
from .errors import ConfigError
from .layouts import check_capacity

DISTRIBUTIONS = ("uniform", "clustered", "powerlaw", "file")


def param(
    default: Any,
    unit: str = "",
    doc: str = "",
    *,
    ge: float | None = None,
    gt: float | None = None,
    le: float | None = None,
    lt: float | None = None,
    choices: tuple[str, ...] | None = None,
) -> Any:
    """A scenario parameter: its default, unit, one-line description and allowed range."""
    metadata = {
        "unit": unit,
        "doc": doc,
        "ge": ge,
        "gt": gt,
        "le": le,
        "lt": lt,
        "choices": choices,
    }
    return field(default=default, metadata=metadata)


def _bound(value: float) -> str:
    """A range bound as written: integers in full (2**63 as 9223372036854775808), else ``:g``."""
    return str(value) if isinstance(value, int) else f"{value:g}"


def _range_text(meta: Mapping[str, Any]) -> str:
    parts = []
    for key, sign in (("ge", ">="), ("gt", ">"), ("le", "<="), ("lt", "<")):
        if meta[key] is not None:
            parts.append(f"{sign} {_bound(meta[key])}")
    return " and ".join(parts)


def _check_value(name: str, value: Any, kind: type, meta: Mapping[str, Any]) -> Any:
    """Type-check and range-check one parameter value; return it normalised (int -> float)."""
    unit = f" {meta['unit']}" if meta["unit"] and meta["unit"] not in ("Hz",) else ""
    if kind is float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ConfigError(f"{name} must be a number, got {value!r}")
        value = float(value)
        if not math.isfinite(value):
            raise ConfigError(f"{name} must be finite, got {value!r}")
    elif kind is int:
        if isinstance(value, bool) or not isinstance(value, int):
            if isinstance(value, float) and value.is_integer():
                value = int(value)
            else:
                raise ConfigError(f"{name} must be an integer, got {value!r}")
    elif kind is str:
        if not isinstance(value, str):
            raise ConfigError(f"{name} must be a string, got {value!r}")
    elif kind is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{name} must be true or false, got {value!r}")
    elif kind is tuple:
        if not isinstance(value, list | tuple):
            raise ConfigError(f"{name} must be a list, got {value!r}")
        value = tuple(value)
    elif kind is NumberOrWord:
        if isinstance(value, str):
            if value not in meta["choices"]:
                raise ConfigError(
                    f"{name} must be a number or one of {', '.join(meta['choices'])}; got {value!r}"
                )
            return value
        return _check_value(name, value, float, {**meta, "choices": None})
    choices = meta["choices"]
    if choices is not None and value not in choices:
        raise ConfigError(f"{name} must be one of {', '.join(choices)}; got {value!r}")
    if kind in (int, float):
        ok = (
            (meta["ge"] is None or value >= meta["ge"])
            and (meta["gt"] is None or value > meta["gt"])
            and (meta["le"] is None or value <= meta["le"])
            and (meta["lt"] is None or value < meta["lt"])
        )
        if not ok:
            raise ConfigError(f"{name} must be {_range_text(meta)}{unit}, got {value!r}")
    return value


class NumberOrWord:
    """The kind of a parameter that is a number (range-checked) or one of its ``choices`` (words
    resolved when a run is set up, such as ``mmdf.search_spacing = "swath"``)."""


_KINDS = {
    "float": float,
    "int": int,
    "str": str,
    "bool": bool,
    "tuple": tuple,
    "float | str": NumberOrWord,
}
_RANGE_GE1 = {"unit": "", "doc": "", "ge": 1, "gt": None, "le": None, "lt": None, "choices": None}
_RANGE_GE0 = {"unit": "s", "doc": "", "ge": 0, "gt": None, "le": None, "lt": None, "choices": None}
_ANY = {"unit": "m", "doc": "", "ge": None, "gt": None, "le": None, "lt": None, "choices": None}


def _polygon_value(name: str, value: Any) -> tuple[tuple[float, float], ...]:
    """A polygon parameter, [[x, y], ...] with at least three vertices, as a tuple of (x, y) pairs
    (metres). Its shape (simple, inside the arena) is checked by ``forage.arena``."""
    if not isinstance(value, list | tuple) or len(value) < 3:
        raise ConfigError(
            f"{name} must be a polygon [[x, y], ...] of at least 3 vertices, got {value!r}"
        )
    vertices = []
    for vertex in value:
        if not isinstance(vertex, list | tuple) or len(vertex) != 2:
            raise ConfigError(f"{name}: a vertex must be [x, y], got {vertex!r}")
        vertices.append(tuple(_check_value(f"{name} vertex", v, float, _ANY) for v in vertex))
    return tuple(vertices)


@dataclass(frozen=True)
class Section:
    """Base of every parameter section: strict, typed, range-checked, frozen."""

    name: ClassVar[str] = ""

    def __post_init__(self) -> None:
        for f in fields(self):
            kind = _KINDS[f.type] if isinstance(f.type, str) else f.type
            value = _check_value(f"{self.name}.{f.name}", getattr(self, f.name), kind, f.metadata)
            object.__setattr__(self, f.name, value)

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> Section:
        if not isinstance(data, Mapping):
            raise ConfigError(f"[{cls.name}] must be a table of parameters, got {data!r}")
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(data) - known)
        if unknown:
            raise ConfigError(
                f"unknown parameter {cls.name}.{unknown[0]} "
                f"(known in [{cls.name}]: {', '.join(sorted(known))})"
            )
        return cls(**data)

    def to_dict(self) -> dict[str, Any]:
        return {f.name: getattr(self, f.name) for f in fields(self)}

    def check(self, scenario: Scenario) -> None:
        """Check this section against the rest of ``scenario`` (what its own ranges cannot say,
        such as a limit that depends on the arena); raise ConfigError. Called for the selected
        algorithm's section; nothing to check by default."""


@dataclass(frozen=True)
class ArenaParams(Section):
    """The walled arena and its nests. By default a square centred on the origin with one home
    nest at its centre; a polygonal boundary (inside that square), polygonal obstacles and several
    nests are options (``forage.arena``, docs/future-work.md)."""

    name: ClassVar[str] = "arena"
    size: float = param(
        15.0,
        "m",
        "side of the square arena (walls on all four sides; a boundary lies inside it)",
        gt=0,
        le=100_000,
    )
    nest_size: float = param(
        1.016, "m", "side of the square home nest (of every nest whose side is not given)", gt=0
    )
    nests: tuple = param(
        (),
        "m",
        "nests [[x, y] or [x, y, side], ...]; robot i belongs to nest (i - 1) mod K "
        "(empty: one nest at (0, 0))",
    )
    boundary: tuple = param(
        (), "m", "arena boundary polygon [[x, y], ...] (empty: the square of side arena.size)"
    )
    obstacles: tuple = param((), "m", "obstacle polygons [[[x, y], ...], ...], seen and solid")
    obstacles_file: str = param(
        "", "", "Gazebo .world file whose static boxes and cylinders are obstacles as well"
    )

    def __post_init__(self) -> None:
        super().__post_init__()
        nests = []
        for number, entry in enumerate(self.nests, start=1):
            if not isinstance(entry, list | tuple) or len(entry) not in (2, 3):
                raise ConfigError(
                    f"arena.nests entry {number} must be [x, y] or [x, y, side], got {entry!r}"
                )
            values = [_check_value(f"arena.nests entry {number}", v, float, _ANY) for v in entry]
            if len(values) == 3 and values[2] <= 0:
                raise ConfigError(
                    f"arena.nests entry {number}: side must be > 0 m, got {values[2]:g}"
                )
            nests.append(tuple(values))
        object.__setattr__(self, "nests", tuple(nests))
        boundary = _polygon_value("arena.boundary", self.boundary) if self.boundary else ()
        object.__setattr__(self, "boundary", boundary)
        obstacles = tuple(
            _polygon_value(f"arena.obstacles entry {number}", polygon)
            for number, polygon in enumerate(self.obstacles, start=1)
        )
        object.__setattr__(self, "obstacles", obstacles)


@dataclass(frozen=True)
class TargetParams(Section):
    """The resources and how they are laid out."""

    name: ClassVar[str] = "targets"
    count: int = param(
        256, "", "number of targets (ignored for a layout file: the file decides)", ge=0
    )
    distribution: str = param("uniform", "", "layout generator", choices=DISTRIBUTIONS)
    layout_file: str = param(
        "",
        "",
        "CSV (columns x, y) or Gazebo .world file, or a packaged map such as swarmathon2017/round3, "
        "when distribution = file",
    )
    wall_margin: float = param(0.5, "m", "no generated target closer than this to a wall", ge=0)
    nest_margin: float = param(
        0.5, "m", "no generated target closer than this to the nest edge", ge=0
    )
    min_spacing: float = param(0.1, "m", "uniform layout: minimum distance between targets", ge=0)
    clusters: int = param(4, "", "clustered layout: number of square clusters", ge=1)
    cluster_pitch: float = param(0.1, "m", "grid pitch inside clusters (clustered, powerlaw)", gt=0)


@dataclass(frozen=True)
class RobotParams(Section):
    """The rovers: rigid discs with unicycle kinematics (paper eq. 1)."""

    name: ClassVar[str] = "robots"
    count: int = param(3, "", "number of robots N", ge=1, le=100_000)
    radius: float = param(0.17, "m", "collision disc radius", gt=0)
    start_radius: float = param(
        1.308, "m", "distance of the first ring of start poses from (0, 0)", gt=0
    )
    start_spacing: float = param(
        0.5, "m", "spacing of further start rings and of robots on them", gt=0
    )
    speed: float = param(0.3, "m/s", "cruise speed (plausible 0.15-0.5)", gt=0)
    turn_rate: float = param(1.0, "rad/s", "maximum |omega| (plausible 0.5-3)", gt=0)


@dataclass(frozen=True)
class ControllerParams(Section):
    """The waypoint controller u = g(x_c, x_g) (paper eq. 2) and the rotation pivot controller."""

    name: ClassVar[str] = "controller"
    heading_tolerance: float = param(
        0.4, "rad", "turn in place while |heading error| exceeds this", gt=0, le=math.pi
    )
    heading_gain: float = param(1.0, "1/s", "omega = gain * heading error while driving", gt=0)
    goal_tolerance: float = param(0.15, "m", "a goal is reached within this distance", gt=0)
    pivot_tolerance: float = param(
        0.05, "rad", "a pivot ends when facing the next waypoint within this", gt=0
    )


@dataclass(frozen=True)
class CameraParams(Section):
    """The target camera: a forward trapezoid footprint on the ground, measured from the robot centre."""

    name: ClassVar[str] = "camera"
    near: float = param(0.25, "m", "distance ahead of the near edge", ge=0)
    far: float = param(0.85, "m", "distance ahead of the far edge", gt=0)
    near_half_width: float = param(0.20, "m", "half-width of the near edge", gt=0)
    far_half_width: float = param(0.40, "m", "half-width of the far edge", gt=0)
    max_targets: int = param(
        64, "", "most targets reported in one frame (nearest first)", ge=1, le=1024
    )


@dataclass(frozen=True)
class SonarParams(Section):
    """The three-ray obstacle sonar and its Obstacle Detection rule."""

    name: ClassVar[str] = "sonar"
    side_angle_deg: float = param(
        25.0, "deg", "angle of the left and right rays from straight ahead", gt=0, lt=90
    )
    range: float = param(3.0, "m", "maximum range of each ray", gt=0)
    trigger_distance: float = param(
        0.6, "m", "an obstacle nearer than this (and than the goal) fires an event", gt=0
    )


@dataclass(frozen=True)
class AvoidanceParams(Section):
    """Obstacle handling shared by every algorithm: goal stack, side step, resume the oldest goal."""

    name: ClassVar[str] = "avoidance"
    sidestep_distance: float = param(0.5, "m", "distance of the alternate location", gt=0)
    sidestep_angle_deg: float = param(
        60.0, "deg", "bearing of the alternate location away from the obstacle", gt=0, le=135
    )
    sidestep_timeout: float = param(5.0, "s", "a side step not reached by then is abandoned", gt=0)
    give_up_after: int = param(
        10, "", "obstacle episodes after which a search goal is skipped (0 = never)", ge=0
    )
    stall_timeout: float = param(
        2.0,
        "s",
        "driving but held in place by contacts this long counts as an obstacle (0 = never)",
        ge=0,
    )
    nest_is_obstacle: bool = param(
        True,
        "",
        "robots not carrying treat the nest as an obstacle when its tags are in view (Swarmathon)",
    )


@dataclass(frozen=True)
class HandlingParams(Section):
    """Picking targets up and dropping them off in the nest. Defaults are the Swarmathon base code's
    pick-up and drop-off controllers (SwarmBaseCode-ROS @8e74349; speeds are its commands through
    the motor bridge, 0.72 m/s per unit): see docs/behaviour.md."""

    name: ClassVar[str] = "handling"
    capacity: int = param(1, "", "targets a robot can carry at once", ge=1, le=64)
    gripper_offset: float = param(
        0.2, "m", "distance of the gripper point ahead of the centre", ge=0
    )
    pickup_radius: float = param(
        0.25, "m", "a target within this of the gripper point can be picked up", gt=0
    )
    approach_speed: float = param(
        0.144,
        "m/s",
        "final approach to a target in view: this per metre of distance, at most this",
        gt=0,
    )
    approach_min_speed: float = param(
        0.072, "m/s", "final approach to a target in view: at least this", gt=0
    )
    pickup_duration: float = param(
        3.8, "s", "the grasp: the robot stands still this long to pick up", ge=0
    )
    dropoff_duration: float = param(
        4.0, "s", "the drop-off, from its start until the robot has backed away", ge=0
    )
    dropoff_release: float = param(
        1.0, "s", "the gripper opens this long after the drop-off starts", ge=0
    )
    dropoff_reverse_speed: float = param(
        0.216, "m/s", "backing away after the gripper opened", gt=0
    )
    dropoff_inset: float = param(
        0.05, "m", "drop at the edge: the gripper goes this far inside the nest edge", ge=0
    )
    dropoff_drive_speed: float = param(
        0.108, "m/s", "drop by passing over: speed of the drive into the nest", gt=0
    )
    dropoff_pass_time: float = param(
        1.0, "s", "drop by passing over: home tags out of view this long means passed over", gt=0
    )
    home_search_radius: float = param(
        1.0, "m", "random goals about the nest centre when home tags are not in view", gt=0
    )


@dataclass(frozen=True)
class CommsParams(Section):
    """The message bus (the paper's ROS topics)."""

    name: ClassVar[str] = "comms"
    latency: float = param(0.0, "s", "delay before a message can arrive (at least one step)", ge=0)
    loss: float = param(
        0.0, "", "probability that a message is lost for a given receiver", ge=0, lt=1
    )


@dataclass(frozen=True)
class RecordingParams(Section):
    """What a run records beyond the per-target and per-robot tables."""

    name: ClassVar[str] = "recording"
    rate: float = param(2.0, "Hz", "trajectory samples per simulated second (0 = none)", ge=0)
    nest_area_radius: float = param(
        2.0, "m", "contacts and obstacle events within this of (0, 0) count as nest area", gt=0
    )


@dataclass(frozen=True)
class NoiseParams(Section):
    """Error models, all off by default (the paper's world is exact). See docs/robustness.md."""

    name: ClassVar[str] = "noise"
    gps_std: float = param(
        0.0, "m", "std of the GPS-like error of each pose estimate (Swarmathon: about 0.45)", ge=0
    )
    gps_correlation_time: float = param(
        30.0, "s", "correlation time of that error (first-order Gauss-Markov)", gt=0
    )
    odometry_drift: float = param(
        0.0, "m/m^0.5", "random-walk drift of the estimate, per square root of metre driven", ge=0
    )
    detection_probability: float = param(
        1.0, "", "chance that a target in the camera footprint is seen in a frame", gt=0, le=1
    )
    false_detection_rate: float = param(
        0.0, "1/frame", "expected false detections per camera frame", ge=0, le=1
    )
    blackout_fraction: float = param(
        0.0, "", "share of time each robot is out of contact, in bursts", ge=0, lt=1
    )
    blackout_duration: float = param(30.0, "s", "length of one burst out of contact", gt=0)


@dataclass(frozen=True)
class FailureParams(Section):
    """Robot failures: a dead robot stops where it is and stays an obstacle. See docs/robustness.md."""

    name: ClassVar[str] = "failures"
    rate: float = param(0.0, "1/h", "failures per robot-hour (exponential lifetimes)", ge=0)
    schedule: tuple = param(
        (), "", "robots that die at given times: [[robot (1..N), seconds], ...]"
    )
    drop_cargo: bool = param(True, "", "a dying robot drops what it carries (else keeps it)")
    takeover: bool = param(False, "", "MMDF: robots that notice a dead searcher search its region")
    heartbeat_interval: float = param(
        2.0, "s", "how often every robot signals it is alive (with takeover)", gt=0
    )
    heartbeat_timeout: float = param(
        20.0, "s", "silence after which a robot is presumed dead", gt=0
    )

    def __post_init__(self) -> None:
        super().__post_init__()
        entries = []
        for entry in self.schedule:
            if not isinstance(entry, list | tuple) or len(entry) != 2:
                raise ConfigError(
                    f"failures.schedule entries must be [robot, seconds], got {entry!r}"
                )
            robot, seconds = entry
            robot = _check_value("failures.schedule robot", robot, int, _RANGE_GE1)
            seconds = _check_value("failures.schedule time", seconds, float, _RANGE_GE0)
            entries.append((robot, seconds))
        object.__setattr__(self, "schedule", tuple(entries))


SECTIONS: tuple[type[Section], ...] = (
    ArenaParams,
    TargetParams,
    RobotParams,
    ControllerParams,
    CameraParams,
    SonarParams,
    AvoidanceParams,
    HandlingParams,
    CommsParams,
    RecordingParams,
    NoiseParams,
    FailureParams,
)
_SECTION_BY_NAME = {s.name: s for s in SECTIONS}


def algorithm_sections() -> dict[str, type[Section]]:
    """The scenario section of every registered algorithm (its module's ``Params``), by name."""
    from .algorithms.registry import algorithm_names, get_algorithm

    return {name: get_algorithm(name).load().Params for name in algorithm_names()}


SectionT = TypeVar("SectionT", bound=Section)


def section_class(name: str) -> type[Section] | None:
    """The section called ``name``: a common one or a registered algorithm's; None if neither."""
    if name in _SECTION_BY_NAME:
        return _SECTION_BY_NAME[name]
    if name in _TOP_LEVEL:
        return None
    return algorithm_sections().get(name)


_TOP_LEVEL = {
    "algorithm": param("ddsa", "", "algorithm name (see `forage algorithms`)"),
    "seed": param(0, "", "seed of the run: layout, start and every random draw", ge=0, lt=2**63),
    "duration": param(
        3600.0, "s", "simulated time (the run also ends when every target is delivered)", gt=0
    ),
    "dt": param(0.1, "s", "time step of the control loop", gt=0),
}


@dataclass(frozen=True)
class Scenario:
    """Every parameter of a run, resolved and validated. Frozen: use :meth:`replace`.

    Example:
        >>> s = Scenario().replace({"robots.count": 6, "algorithm": "mmdf"})
        >>> s.robots.count
        6
    """

    algorithm: str = _TOP_LEVEL["algorithm"]
    seed: int = _TOP_LEVEL["seed"]
    duration: float = _TOP_LEVEL["duration"]
    dt: float = _TOP_LEVEL["dt"]
    arena: ArenaParams = field(default_factory=ArenaParams)
    targets: TargetParams = field(default_factory=TargetParams)
    robots: RobotParams = field(default_factory=RobotParams)
    controller: ControllerParams = field(default_factory=ControllerParams)
    camera: CameraParams = field(default_factory=CameraParams)
    sonar: SonarParams = field(default_factory=SonarParams)
    avoidance: AvoidanceParams = field(default_factory=AvoidanceParams)
    handling: HandlingParams = field(default_factory=HandlingParams)
    comms: CommsParams = field(default_factory=CommsParams)
    recording: RecordingParams = field(default_factory=RecordingParams)
    noise: NoiseParams = field(default_factory=NoiseParams)
    failures: FailureParams = field(default_factory=FailureParams)
    #: Every registered algorithm's section, as (name, section) pairs sorted by name; read one as
    #: ``scenario.section("mmdf")`` or ``scenario.mmdf``. Missing ones get their defaults.
    algorithm_sections: tuple[tuple[str, Section], ...] = ()

    def __post_init__(self) -> None:
        for key, meta_field in _TOP_LEVEL.items():
            kind = type(meta_field.default)
            value = _check_value(key, getattr(self, key), kind, meta_field.metadata)
            object.__setattr__(self, key, value)
        for section in SECTIONS:
            if not isinstance(getattr(self, section.name), section):
                raise ConfigError(f"[{section.name}] must be a {section.__name__}")
        given = dict(self.algorithm_sections)
        registered = algorithm_sections()
        for name, given_section in given.items():
            if name not in registered:
                raise ConfigError(f"[{name}]: no algorithm {name!r} is registered")
            if not isinstance(given_section, registered[name]):
                raise ConfigError(f"[{name}] must be a {registered[name].__name__}")
        sections = tuple(
            (name, given.get(name) or registered[name]()) for name in sorted(registered)
        )
        object.__setattr__(self, "algorithm_sections", sections)
        self._check_consistency()

    def __getattr__(self, name: str) -> Section:
        """An algorithm's section as an attribute (``scenario.mmdf``)."""
        if not name.startswith("_"):
            for key, section in self.__dict__.get("algorithm_sections", ()):
                if key == name:
                    return section
        raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")

    @overload
    def section(self, name: str) -> Section: ...
    @overload
    def section(self, name: type[SectionT]) -> SectionT: ...
    def section(self, name: str | type[Section]) -> Section:
        """The section called ``name`` (common or an algorithm's); given a section class (an
        algorithm's ``Params``), this scenario's instance of it, typed as such."""
        kind = name if isinstance(name, type) else None
        key = name.name if isinstance(name, type) else name
        found: Section | None = None
        if key in _SECTION_BY_NAME:
            found = getattr(self, key)
        for given, section in self.algorithm_sections:
            if given == key:
                found = section
        if found is None or (kind is not None and not isinstance(found, kind)):
            raise ConfigError(f"no section [{key}]")
        return found

    # ----------------------------------------------------------------------------------------- checks
    def _check_consistency(self) -> None:
        from .algorithms.registry import algorithm_names

        if self.algorithm not in algorithm_names():
            raise ConfigError(
                f"unknown algorithm {self.algorithm!r} (known: {', '.join(algorithm_names())})"
            )
        # ------------------------------------------- what a run would cost (see forage.limits)
        from .limits import check_memory, check_scenario

        check_scenario(self)
        self.algorithm_params.check(self)
        # ------------------------------------------------------------- consistency of the values
        half = self.arena.size / 2
        nest_half = self.arena.nest_size / 2
        if nest_half + self.robots.radius >= half:
            raise ConfigError(
                f"arena.size must be > {2 * (nest_half + self.robots.radius):g} m "
                f"(the nest plus a robot), got {self.arena.size:g}"
            )
        if self.targets.distribution != "file":
            inner = nest_half + self.targets.nest_margin
            outer = half - self.targets.wall_margin
            if outer <= inner:
                raise ConfigError(
                    f"arena.size must be > {2 * inner + 2 * self.targets.wall_margin:g} m for the nest "
                    f"({self.arena.nest_size:g} m) plus targets.nest_margin and targets.wall_margin, "
                    f"got {self.arena.size:g}"
                )
        if self.targets.distribution == "file" and not self.targets.layout_file:
            raise ConfigError(
                "targets.layout_file must name a CSV or .world file when distribution = file"
            )
        if self.targets.distribution != "file" and self.targets.layout_file:
            raise ConfigError("targets.layout_file is set but targets.distribution is not 'file'")
        for robot, _ in self.failures.schedule:
            if robot > self.robots.count:
                raise ConfigError(
                    f"failures.schedule names robot {robot}, but robots.count = {self.robots.count}"
                )
        check_arena(self)
        check_capacity(self)
        if self.dt > self.duration:
            raise ConfigError(f"dt must be <= duration ({self.duration:g} s), got {self.dt:g}")
        # Contacts are resolved per step: a robot must not move more than a quarter of its radius in
        # one step (so it cannot tunnel through another robot), nor turn more than 0.5 rad.
        max_dt = min(0.25 * self.robots.radius / self.top_speed, 0.5 / self.robots.turn_rate)
        if self.dt > max_dt + 1e-12:
            raise ConfigError(
                f"dt must be <= {max_dt:.4g} s for a top speed of {self.top_speed:g} m/s "
                f"(robots.speed and the handling speeds) and robots.turn_rate = "
                f"{self.robots.turn_rate:g} rad/s (contact handling needs small steps), got {self.dt:g}"
            )
        h = self.handling
        if h.dropoff_release > h.dropoff_duration:
            raise ConfigError(
                f"handling.dropoff_release must be <= handling.dropoff_duration "
                f"({h.dropoff_duration:g} s), got {h.dropoff_release:g}"
            )
        if h.approach_min_speed > h.approach_speed:
            raise ConfigError(
                f"handling.approach_min_speed must be <= handling.approach_speed "
                f"({h.approach_speed:g} m/s), got {h.approach_min_speed:g}"
            )
        if h.dropoff_inset >= self.arena.nest_size / 2:
            raise ConfigError(
                f"handling.dropoff_inset must be < half the nest ({self.arena.nest_size / 2:g} m), "
                f"got {h.dropoff_inset:g}"
            )
        samples = 0 if self.recording.rate == 0 else self.duration * self.recording.rate + 2
        trajectory_bytes = 20 * samples * self.robots.count
        if trajectory_bytes > 4e9:
            raise ConfigError(
                f"recording.rate = {self.recording.rate:g} Hz would record {trajectory_bytes / 1e9:.0f} GB of "
                f"trajectory for {self.robots.count} robots over {self.duration:g} s: lower recording.rate "
                "(0 records none)"
            )
        if self.controller.goal_tolerance <= self.robots.speed * self.dt / 2:
            raise ConfigError(
                f"controller.goal_tolerance must be > {self.robots.speed * self.dt / 2:g} m "
                f"(half a step at cruise speed), got {self.controller.goal_tolerance:g}"
            )
        cam = self.camera
        if cam.far <= cam.near:
            raise ConfigError(f"camera.far must be > camera.near ({cam.near:g} m), got {cam.far:g}")
        if self.sonar.trigger_distance > self.sonar.range:
            raise ConfigError(
                f"sonar.trigger_distance must be <= sonar.range ({self.sonar.range:g} m), "
                f"got {self.sonar.trigger_distance:g}"
            )
        if self.robots.start_spacing < 2 * self.robots.radius:
            raise ConfigError(
                f"robots.start_spacing must be >= {2 * self.robots.radius:g} m (two radii), "
                f"got {self.robots.start_spacing:g}"
            )
        # ------------------------------------------- the memory a run would take (forage.limits)
        check_memory(self)

    # --------------------------------------------------------------------------------- derived values
    @property
    def top_speed(self) -> float:
        """The fastest a robot ever drives (m/s): cruising, or in a handling routine."""
        h = self.handling
        return max(
            self.robots.speed, h.approach_speed, h.dropoff_drive_speed, h.dropoff_reverse_speed
        )

    @property
    def steps(self) -> int:
        """Number of control steps of the full duration."""
        return max(1, math.ceil(self.duration / self.dt - 1e-9))

    def duration_steps(self, seconds: float) -> int:
        """A duration in whole steps, rounded up (0 stays 0)."""
        return max(0, math.ceil(seconds / self.dt - 1e-9))

    @property
    def algorithm_params(self) -> Section:
        """The parameter section of the selected algorithm."""
        return self.section(self.algorithm)

    # ----------------------------------------------------------------------------------- conversions
    def to_dict(self) -> dict[str, Any]:
        """Nested plain dict (TOML/JSON-ready) of every parameter, every algorithm's included."""
        out: dict[str, Any] = {key: getattr(self, key) for key in _TOP_LEVEL}
        for section in SECTIONS:
            out[section.name] = getattr(self, section.name).to_dict()
        for name, algorithm_section in self.algorithm_sections:
            out[name] = algorithm_section.to_dict()
        return out

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], base_dir: Path | None = None) -> Scenario:
        """Build from a nested dict; unknown keys are errors. Relative layout paths resolve against
        ``base_dir`` (the folder of the file the dict came from)."""
        if not isinstance(data, Mapping):
            raise ConfigError("a scenario must be a table of parameters")
        registered = algorithm_sections()
        known = set(_TOP_LEVEL) | set(_SECTION_BY_NAME) | set(registered)
        unknown = sorted(set(data) - known)
        if unknown:
            raise ConfigError(
                f"unknown parameter {unknown[0]!r} (known: {', '.join(sorted(known))})"
            )
        kwargs: dict[str, Any] = {k: data[k] for k in _TOP_LEVEL if k in data}
        for name, section in _SECTION_BY_NAME.items():
            if name in data:
                values = dict(data[name]) if isinstance(data[name], Mapping) else data[name]
                if name == "targets" and isinstance(values, dict) and values.get("layout_file"):
                    values["layout_file"] = _resolve_path(values["layout_file"], base_dir)
                if name == "arena" and isinstance(values, dict) and values.get("obstacles_file"):
                    # Relative to the file, if it is there; else a world shipped with forage
                    # (``forage.arena.obstacles_path``), kept by its name.
                    found = _resolve_path(values["obstacles_file"], base_dir)
                    if isinstance(found, str) and Path(found).is_file():
                        values["obstacles_file"] = found
                kwargs[name] = section.from_dict(values)
        kwargs["algorithm_sections"] = tuple(
            (name, registered[name].from_dict(data[name]))
            for name in sorted(registered)
            if name in data
        )
        return cls(**kwargs)

    def replace(self, overrides: Mapping[str, Any]) -> Scenario:
        """A copy with parameters replaced, addressed by dotted names (``"robots.count"``)."""
        data = self.to_dict()
        for key, value in overrides.items():
            set_dotted(data, key, value)
        return Scenario.from_dict(data)

    def to_toml(self, comments: bool = False) -> str:
        """The scenario as TOML; with ``comments``, each parameter's line ends with its unit,
        meaning and allowed range (``forage params --toml``), as a file to edit."""
        return _commented_toml(self) if comments else tomli_w.dumps(self.to_dict())

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), indent=2)

    def save(self, path: str | Path) -> None:
        """Write as TOML (``.toml``) or JSON (any other suffix)."""
        from .io import write_text  # whole or not at all

        path = Path(path)
        write_text(path, self.to_toml() if path.suffix == ".toml" else self.to_json() + "\n")

    @classmethod
    def load(cls, path: str | Path) -> Scenario:
        """Read a scenario from a TOML or JSON file, or one shipped with forage by name
        (``l_arena``, ``swarmathon_obstacles``: ``forage/scenarios/*.toml``); every error names
        the file."""
        path = Path(path)
        if not path.exists() and path.suffix == "":  # a scenario shipped with forage, by name
            shipped = Path(__file__).resolve().parent / "scenarios" / f"{path.name}.toml"
            path = shipped if shipped.is_file() else path
        data = read_table(path)
        try:
            return cls.from_dict(data, base_dir=path.parent)
        except ConfigError as exc:
            raise ConfigError(f"{path}: {exc}") from None

    def describe(self) -> str:
        """One line per parameter: dotted name, value, unit and meaning."""
        rows: list[tuple[str, Any, str, str]] = []
        for key, meta_field in _TOP_LEVEL.items():
            rows.append(
                (key, getattr(self, key), meta_field.metadata["unit"], meta_field.metadata["doc"])
            )
        every = [getattr(self, section.name) for section in SECTIONS]
        for sec in [*every, *(section for _, section in self.algorithm_sections)]:
            for f in fields(sec):
                rows.append(
                    (
                        f"{sec.name}.{f.name}",
                        getattr(sec, f.name),
                        f.metadata["unit"],
                        f.metadata["doc"],
                    )
                )
        width = max(len(r[0]) for r in rows)
        return "\n".join(f"{k:<{width}}  {v!r:>10} {u:<6} {d}" for k, v, u, d in rows)


_TOML_HEADER = """\
# A forage scenario: every parameter, its value, and after it: unit; meaning; allowed range.
# Units are SI (m, s, rad) unless a name says otherwise (*_deg, Hz). Edit, then run it with
# `forage run --config FILE`. Besides these ranges, what a run may cost is limited (at most
# 100,000,000 steps, durations within them, lengths up to 100 km): docs/behaviour.md, "Limits".
"""


def _inline_toml(value: Any) -> str:
    """A TOML value on one line (tomli_w writes nested arrays over several)."""
    if isinstance(value, list | tuple):
        return f"[{', '.join(_inline_toml(item) for item in value)}]"
    return tomli_w.dumps({"v": value}).removeprefix("v = ").strip()


def _commented_toml(scenario: Scenario) -> str:
    """:meth:`Scenario.to_toml` with comments (see there)."""
    from .algorithms.registry import algorithm_names

    def line(name: str, value: Any, meta: Mapping[str, Any]) -> str:
        choices = meta["choices"] or (algorithm_names() if name == "algorithm" else None)
        notes = [meta["unit"], meta["doc"], _range_text(meta)]
        if choices:
            notes.append(f"one of: {', '.join(choices)}")
        return f"{name} = {_inline_toml(value)}  # {'; '.join(n for n in notes if n)}"

    lines = [_TOML_HEADER]
    for key, meta_field in _TOP_LEVEL.items():
        lines.append(line(key, getattr(scenario, key), meta_field.metadata))
    sections = [getattr(scenario, section.name) for section in SECTIONS]
    for values in (*sections, *(section for _, section in scenario.algorithm_sections)):
        lines.append(f"\n[{values.name}]  # {(type(values).__doc__ or '').splitlines()[0]}")
        for f in fields(values):
            lines.append(line(f.name, getattr(values, f.name), f.metadata))
    return "\n".join(lines) + "\n"


# Short names for the most used parameters (keyword arguments of ``simulate`` and CLI flags).
ALIASES = {
    "robots": "robots.count",
    "targets": "targets.count",
    "arena_size": "arena.size",
    "distribution": "targets.distribution",
    "layout": "targets.layout_file",
}


def parameter_names() -> list[str]:
    """Every dotted parameter name a scenario knows, every registered algorithm's included."""
    names = list(_TOP_LEVEL)
    for section in (*SECTIONS, *algorithm_sections().values()):
        names.extend(f"{section.name}.{f.name}" for f in fields(section))
    return names


def set_dotted(data: dict[str, Any], key: str, value: Any) -> None:
    """Set ``data[section][name] = value`` for ``key = "section.name"`` (or a top-level key)."""
    if key in _TOP_LEVEL:
        data[key] = value
        return
    section, _, name = key.partition(".")
    kind = section_class(section) if name else None
    if kind is None:
        raise ConfigError(f"unknown parameter {key!r} (see `forage params` for the list)")
    known = {f.name for f in fields(kind)}
    if name not in known:
        raise ConfigError(
            f"unknown parameter {key!r} (known in [{section}]: {', '.join(sorted(known))})"
        )
    data.setdefault(section, {})[name] = value


def read_table(path: Path) -> dict[str, Any]:
    """Parse a TOML or JSON file into a dict, with file-named errors. Files larger than
    :data:`~forage.limits.MAX_CONFIG_FILE_BYTES` or nested deeper than
    :data:`~forage.limits.MAX_NESTING` levels are errors."""
    from .io import read_at_most
    from .limits import MAX_CONFIG_FILE_BYTES, check_nesting

    try:
        raw = read_at_most(path, MAX_CONFIG_FILE_BYTES)
        text = raw.decode()
    except FileNotFoundError:
        raise ConfigError(f"{path}: no such file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(f"{path}: cannot read ({exc.__class__.__name__})") from None
    if len(raw) > MAX_CONFIG_FILE_BYTES:
        raise ConfigError(
            f"{path}: larger than the limit of {MAX_CONFIG_FILE_BYTES // 2**20} MiB for a "
            "scenario or campaign file"
        )
    kind = "JSON" if path.suffix == ".json" else "TOML"
    try:
        data = json.loads(text) if kind == "JSON" else tomllib.loads(text)
    except (tomllib.TOMLDecodeError, json.JSONDecodeError) as exc:
        raise ConfigError(f"{path}: malformed {kind}: {exc}") from None
    except RecursionError:
        raise ConfigError(f"{path}: malformed {kind}: nested too deeply") from None
    check_nesting(data, str(path))
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: must contain a table of parameters")
    return data


def _resolve_path(value: Any, base_dir: Path | None) -> Any:
    """A layout path relative to ``base_dir`` made absolute; a packaged layout's name (such as
    ``swarmathon2017/round3``) stays a name."""
    from .layouts import is_packaged_name

    if not isinstance(value, str) or base_dir is None or is_packaged_name(value):
        return value
    path = Path(value)
    return str(path if path.is_absolute() else (base_dir / path).resolve())
