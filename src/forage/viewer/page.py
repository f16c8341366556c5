"""The replay page: one self-contained HTML file with the run's data embedded compactly.

The page is the template ``replay.html`` with ``replay.css``, ``replay.js`` and the run's data
inlined. Every array travels as zlib-compressed little-endian bytes in base64 (the browser inflates
them with its built-in ``DecompressionStream``); positions are int16 multiples of
``position_scale`` metres, headings int16 multiples of 2 pi / 65536 rad, and trajectories are stored
robot by robot as differences between consecutive samples, which compress well.
"""

from __future__ import annotations

import base64
import html
import json
import math
import re
import zlib
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from ..engine import codes
from ..errors import ResultError
from ..results import Result
from . import style
from .timeline import TARGET_STATE_NAMES, SectorTimeline, TargetTimeline, Trajectory

INT16_LEVELS = 32767
ANGLE_UNITS_PER_TURN = 65536
_MARKERS = ("<!--FORAGE:TITLE-->", "/*FORAGE:STYLE*/", "/*FORAGE:SCRIPT*/", "/*FORAGE:DATA*/")
_MARKER_PATTERN = re.compile("|".join(re.escape(marker) for marker in _MARKERS))


def position_scale(arena_size: float) -> float:
    """Metres per int16 unit of a position: the arena (and a 1 % margin) spans the int16 range."""
    return 1.01 * arena_size / 2 / INT16_LEVELS


def quantize_positions(values: np.ndarray, scale: float) -> np.ndarray:
    """Positions in m as int16 multiples of ``scale`` m."""
    return np.clip(np.round(np.asarray(values) / scale), -INT16_LEVELS, INT16_LEVELS).astype("<i2")


def quantize_angles(values: np.ndarray) -> np.ndarray:
    """Angles in rad as int16 multiples of 2 pi / 65536 rad (wrapped to a turn)."""
    units = np.round(np.asarray(values) * (ANGLE_UNITS_PER_TURN / (2 * math.pi))).astype(np.int64)
    return units.astype("<i2")  # wraps modulo 65536, i.e. modulo one turn


def robot_major_deltas(samples: np.ndarray) -> np.ndarray:
    """(k, n) int16 samples as (n, k) differences from the previous sample of the same robot (the
    first from 0), in wrapping int16 arithmetic; a running sum restores them exactly."""
    by_robot = np.ascontiguousarray(samples.T)
    return np.diff(by_robot, axis=1, prepend=np.zeros((by_robot.shape[0], 1), by_robot.dtype))


def pack(array: np.ndarray) -> dict[str, str]:
    """A numeric array as {"dtype", "data": base64 of its zlib-compressed little-endian bytes}."""
    dtype = np.dtype(array.dtype).newbyteorder("<")
    raw = np.ascontiguousarray(array, dtype=dtype).tobytes()
    return {"dtype": dtype.name, "data": base64.b64encode(zlib.compress(raw, 9)).decode("ascii")}


def _plan_arrays(result: Result, scale: float) -> dict[str, np.ndarray]:
    waypoints = result.plan.waypoints
    points = np.concatenate(waypoints) if waypoints else np.zeros((0, 2))
    offsets = np.concatenate([[0], np.cumsum([len(w) for w in waypoints])]).astype(np.int32)
    return {
        "planX": quantize_positions(points[:, 0], scale),
        "planY": quantize_positions(points[:, 1], scale),
        "planOffsets": offsets,
    }


def replay_payload(result: Result) -> dict[str, Any]:
    """Everything the replay page needs: ``meta`` (JSON values), ``style`` and packed ``arrays``."""
    scenario = result.scenario
    trajectory = Trajectory.from_result(result)
    targets = TargetTimeline.from_result(result)
    sectors = SectorTimeline.from_result(result)
    scale = position_scale(scenario.arena.size)
    sector_times, sector_bearings, sector_offsets = sectors.by_robot()
    arrays: dict[str, np.ndarray] = {
        "times": trajectory.times.astype(np.float32),
        "x": robot_major_deltas(quantize_positions(trajectory.x, scale)),
        "y": robot_major_deltas(quantize_positions(trajectory.y, scale)),
        "theta": robot_major_deltas(quantize_angles(trajectory.theta)),
        "mode": np.ascontiguousarray(trajectory.mode.T).astype(np.uint8),
        "role": np.ascontiguousarray(trajectory.role.T).astype(np.uint8),
        "carried": np.ascontiguousarray(np.minimum(trajectory.carried, 255).T).astype(np.uint8),
        "targetX": quantize_positions(result.targets["x"].to_numpy(np.float64), scale),
        "targetY": quantize_positions(result.targets["y"].to_numpy(np.float64), scale),
        "eventTime": targets.times,  # float64: exactly the times the tables hold
        "eventTarget": targets.targets.astype(np.int32),
        "eventState": targets.states,
        "eventRobot": targets.robots.astype(np.int32),
        "sectorTime": sector_times,
        "sectorBearing": sector_bearings.astype(np.float32),
        "sectorOffsets": sector_offsets.astype(np.int32),
        **_plan_arrays(result, scale),
    }
    regions = result.plan.regions
    camera = scenario.camera
    layout_name = result.metrics.get("layout", scenario.targets.distribution)
    meta = {
        "title": f"{scenario.algorithm.upper()} · {layout_name}",
        "subtitle": (
            f"{scenario.robots.count} robots · {len(result.targets)} targets · "
            f"{scenario.arena.size:g} m arena · seed {scenario.seed}"
        ),
        "algorithm": scenario.algorithm,
        "robots": scenario.robots.count,
        "targets": len(result.targets),
        "samples": len(trajectory.times),
        "endTime": trajectory.end_time,
        "rate": scenario.recording.rate,
        "arenaSize": scenario.arena.size,
        "nestSize": scenario.arena.nest_size,
        "robotRadius": scenario.robots.radius,
        "gripperOffset": scenario.handling.gripper_offset,
        "camera": {
            "near": camera.near,
            "far": camera.far,
            "nearHalfWidth": camera.near_half_width,
            "farHalfWidth": camera.far_half_width,
        },
        "hasSectors": scenario.algorithm == "mmdf",
        "sectorHalfAngle": sectors.half_angle,
        "regions": None if regions is None else [list(region) for region in regions],
        "positionScale": scale,
        "angleScale": 2 * math.pi / ANGLE_UNITS_PER_TURN,
        "modeNames": list(result.mode_names()),
        "roleNames": list(codes.ROLE_NAMES),
        "stateNames": list(TARGET_STATE_NAMES),
        "defaultColourKey": style.default_colour_key(scenario.robots.count),
        "distanceByRobot": result.robots["distance_m"].round(2).tolist(),
    }
    packed = {name: pack(values) for name, values in arrays.items()}
    return {"meta": meta, "style": style.style_dict(), "arrays": packed}


def _template(name: str) -> str:
    return resources.files(__package__).joinpath(name).read_text(encoding="utf-8")


def replay_html(result: Result) -> str:
    """The replay page of ``result`` as one HTML document (no external resources)."""
    payload = json.dumps(replay_payload(result), separators=(",", ":"), allow_nan=False)
    scenario = result.scenario
    title = f"forage replay: {scenario.algorithm.upper()}, seed {scenario.seed}"
    contents = {
        "<!--FORAGE:TITLE-->": html.escape(title),
        "/*FORAGE:STYLE*/": _template("replay.css"),
        "/*FORAGE:SCRIPT*/": _template("replay.js"),
        # "</" inside a <script> element would end it early; JSON allows the escaped form "<\/".
        "/*FORAGE:DATA*/": payload.replace("</", "<\\/"),
    }
    page = _template("replay.html")
    for marker in _MARKERS:
        if page.count(marker) != 1:
            raise RuntimeError(f"replay.html must hold the marker {marker} exactly once")
    return _MARKER_PATTERN.sub(lambda match: contents[match.group(0)], page)


def write_replay(result: Result, path: str | Path) -> Path:
    """Write the replay page of ``result`` to ``path`` (an .html file) and return the path."""
    path = Path(path)
    text = replay_html(result)
    try:
        path.write_text(text, encoding="utf-8")
    except OSError as exc:
        raise ResultError(f"cannot write {path}: {exc.strerror or exc}") from None
    return path
