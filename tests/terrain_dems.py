"""Synthetic DEMs and missions with known answers, for the terrain tests.

Grids are WGS84 lat/lon at 3″ (1/1200°) with their north-west post at (47.2, 8.0); a post
``(col, row)`` lies at ``(47.2 - row/1200, 8.0 + col/1200)``.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from uav_planner.mission import Entry, Mission, MissionInfo, MissionItem, deg_e7
from uav_planner.terrain.dem import Grid
from uav_planner.terrain.model import Terrain
from uav_planner.vocabulary import Autopilot, Command, Frame

STEP = 1 / 1200
TOP, LEFT = 47.2, 8.0
SIZE = 241


def post(col: float, row: float) -> tuple[float, float]:
    """The ``(lat, lon)`` of post ``(col, row)``."""
    return TOP - row * STEP, LEFT + col * STEP


def grid(heights: NDArray[np.float64], accuracy_m: float = 0.0) -> Grid:
    return Grid(heights, (STEP, 0.0, LEFT, 0.0, -STEP, TOP), None, "synthetic", accuracy_m)


def terrain(
    heights: NDArray[np.float64], accuracy_m: float = 0.0, lateral_m: float = 0.0
) -> Terrain:
    return Terrain([grid(heights, accuracy_m)], lateral_m=lateral_m)


def flat(h: float = 300.0) -> NDArray[np.float64]:
    return np.full((SIZE, SIZE), h)


def ridge(col: int = 120, height: float = 500.0, base: float = 300.0) -> NDArray[np.float64]:
    """One column of posts at ``height`` (a knife-edge ridge, north–south), the rest ``base``."""
    h = flat(base)
    h[:, col] = height
    return h


def cliff(col: int = 120, low: float = 100.0, high: float = 300.0) -> NDArray[np.float64]:
    """``low`` west of column ``col``, ``high`` from it on."""
    h = flat(low)
    h[:, col:] = high
    return h


def valley(
    centre: int = 120, half: int = 30, depth: float = 200.0, top: float = 500.0
) -> NDArray[np.float64]:
    """A V valley ``depth`` deep, ``2 × half`` posts wide, running north–south."""
    cols = np.arange(SIZE)
    v = top - depth * np.clip(1 - np.abs(cols - centre) / half, 0, None)
    return np.tile(v, (SIZE, 1))


def waypoint(
    at: tuple[float, float], z: float, frame: int = Frame.GLOBAL_INT, label: str = "wp"
) -> Entry:
    item = MissionItem(Command.NAV_WAYPOINT, frame, deg_e7(at[0]), deg_e7(at[1]), z)
    return Entry(item, label=label)


def mission(
    home: tuple[float, float],
    entries: list[Entry],
    firmware: int = Autopilot.ARDUPILOTMEGA,
) -> Mission:
    return Mission(
        "terrain test", home, home, entries=tuple(entries), info=MissionInfo(firmware_type=firmware)
    )
