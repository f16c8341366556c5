"""Colours and sizes of the HTML replay, the video and the static figures.

The replay and the video share one dark palette, so that a robot, a target state or a sector looks
the same in both (the replay receives :func:`style_dict` inside its embedded data). The static
figures use a light palette for print, with the same meanings.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

PAGE = "#0e1218"
FLOOR = "#161c25"
GRID = "#222b38"
WALL = "#c5cedb"
NEST_FILL = "#4a3a12"
NEST_EDGE = "#f0b84a"
TEXT = "#e6ebf2"
MUTED_TEXT = "#8d98a8"
HEADING = "#0b0f14"

# Target states, indexed like timeline.TARGET_STATE_NAMES; opaque, so that a target painted again
# in its new state covers the old one.
TARGET_STATE_COLOURS = ("#6f7b8c", "#f2c94c", "#f2844a", "#ff4f8b", "#2e8b57")

# Robot identities (trails, regions, sectors, and robot bodies when coloured by robot).
ROBOT_COLOURS = (
    "#38bdf8",
    "#f472b6",
    "#a3e635",
    "#a78bfa",
    "#2dd4bf",
    "#fb7185",
    "#818cf8",
    "#34d399",
    "#e879f9",
    "#22d3ee",
)
# State-machine modes, indexed by mode code (robot bodies when coloured by mode).
MODE_COLOURS = (
    "#4e79a7",
    "#f28e2b",
    "#e15759",
    "#76b7b2",
    "#59a14f",
    "#edc948",
    "#b07aa1",
    "#ff9da7",
    "#9c755f",
    "#bab0ac",
)
# Roles, indexed like engine.codes.ROLE_NAMES (forager, searcher, collector): the ring of a robot.
ROLE_COLOURS = ("#d1d5db", "#7dd3fc", "#fca5a5")


@dataclass(frozen=True)
class ArenaColours:
    """How the arena is painted: floor, grid lines, walls and the home nest."""

    floor: str
    grid: str
    wall: str
    nest_fill: str
    nest_edge: str


REPLAY_ARENA = ArenaColours(FLOOR, GRID, WALL, NEST_FILL, NEST_EDGE)
FIGURE_ARENA = ArenaColours("#ffffff", "#ececec", "#222222", "#f6e3b4", "#c48a1a")
FIGURE_TARGET_STATE_COLOURS = ("#b8bec7", "#e0a800", "#e8702a", "#d6336c", "#1e7b45")
FIGURE_ROBOT_COLOURS = (
    "#1f77b4",
    "#d62728",
    "#2ca02c",
    "#9467bd",
    "#ff7f0e",
    "#8c564b",
    "#e377c2",
    "#17becf",
    "#bcbd22",
    "#7f7f7f",
)

TARGET_SIZE_M = 0.07  # drawn side of a target square (a 5 cm cube, enlarged a little to be seen)
MIN_ROBOT_RADIUS_PX = 2.5
MIN_TARGET_SIZE_PX = 2.0
MAX_IDENTITY_COLOURED_ROBOTS = 10  # more robots than this are coloured by mode by default


def pick(palette: tuple[str, ...], index: int) -> str:
    """Colour ``index`` of ``palette``, cycling when there are more items than colours."""
    return palette[index % len(palette)]


def default_colour_key(robot_count: int) -> str:
    """``"robot"`` for a few robots (each its own colour), ``"mode"`` for a swarm."""
    return "robot" if robot_count <= MAX_IDENTITY_COLOURED_ROBOTS else "mode"


def style_dict() -> dict[str, Any]:
    """The palette and sizes as a JSON-ready dict for the replay."""
    return {
        "page": PAGE,
        "floor": FLOOR,
        "grid": GRID,
        "wall": WALL,
        "nestFill": NEST_FILL,
        "nestEdge": NEST_EDGE,
        "text": TEXT,
        "mutedText": MUTED_TEXT,
        "heading": HEADING,
        "targetStateColours": list(TARGET_STATE_COLOURS),
        "robotColours": list(ROBOT_COLOURS),
        "modeColours": list(MODE_COLOURS),
        "roleColours": list(ROLE_COLOURS),
        "targetSizeM": TARGET_SIZE_M,
        "minRobotRadiusPx": MIN_ROBOT_RADIUS_PX,
        "minTargetSizePx": MIN_TARGET_SIZE_PX,
    }
