"""The independent check: every leg of a mission keeps the band on a fine resampling of the DEM.

It shares no bound with the fit (:mod:`.model`'s cell bounds): it samples the DEM's bilinear
surface along each leg, on the centre line and :attr:`~.model.Terrain.lateral_m` to either side,
16 samples per post spacing, and weighs the altitude the vehicle flies there (straight between
the leg's ends, read from each item's frame) against ``min_agl_m`` and ``max_agl_m`` above that
surface ± the DEM's margin. A leg in ArduPilot's terrain frame is flown at a height above
ArduPilot's own terrain data, interpolated between its ends: it is weighed by those heights less
the margin (the two terrain data sets may differ by up to it).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import MissionError
from ..mission import Entry, LatLon, Mission
from ..track import TAKEOFF_COMMANDS, Leg, legs
from ..vocabulary import Autopilot, Command, Frame
from .model import Terrain

SAMPLES_PER_POST = 16
"""Samples per post spacing along a leg in the check (the fit's chords are 4 per post)."""

_TERRAIN = frozenset({Frame.GLOBAL_TERRAIN_ALT, Frame.GLOBAL_TERRAIN_ALT_INT})
_AMSL = frozenset({Frame.GLOBAL, Frame.GLOBAL_INT})
LANDINGS = frozenset({Command.NAV_LAND, 85})
"""Landings: NAV_LAND and NAV_VTOL_LAND (85), flown to at altitude, then straight down."""


@dataclass(frozen=True)
class LegCheck:
    """One leg weighed against the band.

    Attributes
    ----------
    index
        The leg's number in the track, from 0.
    name
        ``"leg 3 mission.items[1] → mission.items[2]"``.
    length_m
        Its length, metres.
    follows
        Whether it is flown in the terrain frame (ArduPilot follows the ground).
    margin_m
        Smallest distance to the band's nearer edge along it, metres (negative: it leaves the
        band; ``-inf``: it leaves the DEM).
    worst
        Where that is, ``(lat, lon)`` degrees.
    lowest_agl_m, highest_agl_m
        Lowest and highest height above the DEM's surface along it, metres (no margin).
    """

    index: int
    name: str
    length_m: float
    follows: bool
    margin_m: float
    worst: LatLon
    lowest_agl_m: float
    highest_agl_m: float

    def line(self) -> str:
        """One line of text."""
        return (
            f"{self.name}: {self.length_m:.0f} m, {self.lowest_agl_m:.1f}–{self.highest_agl_m:.1f} m "
            f"AGL, margin {self.margin_m:.1f} m at ({self.worst[0]:.6f}, {self.worst[1]:.6f})"
        )

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready values."""
        return {
            "name": self.name,
            "length_m": round(self.length_m, 2),
            "terrain_frame": self.follows,
            "margin_m": round(self.margin_m, 3),
            "worst": [round(self.worst[0], 7), round(self.worst[1], 7)],
            "lowest_agl_m": round(self.lowest_agl_m, 2),
            "highest_agl_m": round(self.highest_agl_m, 2),
        }


def home_ground(mission: Mission, terrain: Terrain) -> float:
    """The DEM's height at home, metres AMSL.

    Raises
    ------
    MissionError
        Home lies off the DEM.
    """
    h = float(terrain.heights_at(np.array([mission.home[0]]), np.array([mission.home[1]]))[0])
    if not math.isfinite(h):
        raise MissionError(
            "home", f"{mission.home} lies off the DEM", "give DEM files that cover the mission"
        )
    return h


def item_amsl(
    entry: Entry, terrain: Terrain, home_m: float, *, resolve: bool = False
) -> float | None:
    """The altitude an item is flown at, metres AMSL, from its frame; ``None`` if it has none.

    Parameters
    ----------
    entry
        The item.
    terrain
        The DEM (for terrain-frame items; one without a position is at home).
    home_m
        The ground at home, metres AMSL (for items relative to home).
    resolve
        Resolve QGroundControl's ``AltitudeMode`` 3 from the DEM (its height under the item plus
        ``Altitude``) rather than take the item's ``z``.
    """
    item = entry.item
    if item.has_position:
        ground = float(terrain.heights_at(np.array([item.lat]), np.array([item.lon]))[0])
    else:
        ground = home_m
    if resolve and entry.altitude_mode == 3 and entry.altitude is not None:
        return ground + entry.altitude
    if not math.isfinite(item.z):
        return None
    if item.frame in _TERRAIN:
        return ground + item.z
    if item.frame in _AMSL:
        return item.z
    return home_m + item.z


def takeoff_before(mission: Mission, leg: Leg) -> int | None:
    """The first take-off before a leg from home ends (the vehicle climbs to it there), if any."""
    stop = len(mission.entries) if leg.end is None else leg.end
    return next(
        (i for i in range(stop) if mission.entries[i].item.command in TAKEOFF_COMMANDS), None
    )


def leg_ends(
    mission: Mission, leg: Leg, terrain: Terrain, home_m: float
) -> tuple[float, float, bool]:
    """The altitudes a leg starts and ends at, metres AMSL, and whether it follows the ground.

    From home the vehicle starts at its take-off's altitude (it climbs in place; the first
    take-off before the leg's end), else at the end's. A leg to a landing or home (RTL) is flown
    at its start's altitude, the descent is vertical. It follows the ground on ArduPilot when its
    end (an RTL's start) is in the terrain frame.
    """
    entries = mission.entries

    def amsl(i: int) -> float:
        z = item_amsl(entries[i], terrain, home_m)
        if z is None:
            raise MissionError(entries[i].label or f"entry {i}", "has no altitude", "give it one")
        return z

    if leg.start is None:
        takeoff = takeoff_before(mission, leg)
        first = takeoff if takeoff is not None else leg.end
        z0 = amsl(first) if first is not None else home_m
    else:
        z0 = amsl(leg.start)
    ends_level = leg.kind == "rtl" or leg.end is None or entries[leg.end].item.command in LANDINGS
    z1 = z0 if ends_level else amsl(leg.end or 0)
    decides = leg.start if leg.kind == "rtl" else leg.end
    follows = (
        mission.info.firmware_type != Autopilot.PX4
        and decides is not None
        and entries[decides].item.frame in _TERRAIN
    )
    return z0, z1, follows


def check_mission(
    mission: Mission, terrain: Terrain, min_agl_m: float, max_agl_m: float, home_m: float
) -> list[LegCheck]:
    """Weigh every leg of ``mission`` against the band on a fine resampling of the DEM.

    Parameters
    ----------
    mission
        The mission as it will be flown (its items' frames and altitudes).
    terrain
        The DEM.
    min_agl_m, max_agl_m
        The band above the ground, metres.
    home_m
        The ground at home, metres AMSL.

    Returns
    -------
    list of LegCheck
        One per leg of :func:`uav_planner.track.legs`, in order.
    """
    out = []
    for n, leg in enumerate(legs(mission)):
        z0, z1, follows = leg_ends(mission, leg, terrain, home_m)
        out.append(_check_leg(mission, n, leg, terrain, z0, z1, follows, min_agl_m, max_agl_m))
    return out


def _check_leg(
    mission: Mission,
    n: int,
    leg: Leg,
    terrain: Terrain,
    z0: float,
    z1: float,
    follows: bool,
    min_agl_m: float,
    max_agl_m: float,
) -> LegCheck:
    (lat0, lon0), (lat1, lon1) = leg.a, leg.b
    count = 2
    for g in terrain.grids:
        c, r = g.from_geo(np.array([lat0, lat1]), np.array([lon0, lon1]))
        count = max(count, math.ceil(math.hypot(c[1] - c[0], r[1] - r[0]) * SAMPLES_PER_POST) + 1)
    t = np.linspace(0.0, 1.0, count)
    lat = lat0 + t * (lat1 - lat0)
    lon = lon0 + t * (lon1 - lon0)
    east = 111_320.0 * math.cos(math.radians((lat0 + lat1) / 2))
    dx, dy = (lon1 - lon0) * east, (lat1 - lat0) * 111_320.0
    length = math.hypot(dx, dy)
    ux, uy = (-dy / length, dx / length) if length > 0 else (0.0, 0.0)
    margin = max(g.margin_m for g in terrain.grids)
    side = terrain.lateral_m
    lines = [
        terrain.heights_at(lat + k * side * uy / 111_320.0, lon + k * side * ux / east)
        for k in (-1, 0, 1)
    ]
    high = np.max(lines, axis=0)
    low = np.min(lines, axis=0)
    centre = lines[1]
    if follows:
        g0, g1 = centre[0], centre[-1]
        agl = (z0 - g0) + t * ((z1 - g1) - (z0 - g0))
        alt = centre + agl
        worst_each = np.minimum(agl - margin - min_agl_m, max_agl_m - margin - agl)
    else:
        alt = z0 + t * (z1 - z0)
        worst_each = np.minimum(alt - high - margin - min_agl_m, max_agl_m - (alt - low + margin))
    if not bool(np.all(np.isfinite(worst_each))):
        worst_each = np.where(np.isfinite(worst_each), worst_each, -np.inf)
    k = int(np.argmin(worst_each))
    return LegCheck(
        n,
        leg_name(mission, n, leg),
        length,
        follows,
        float(worst_each[k]),
        (float(lat[k]), float(lon[k])),
        float(np.nanmin(alt - high)),
        float(np.nanmax(alt - low)),
    )


def leg_name(mission: Mission, n: int, leg: Leg) -> str:
    """A leg for messages: ``"leg 3 mission.items[1] → mission.items[2]"``."""

    def name(i: int | None) -> str:
        return "home" if i is None else (mission.entries[i].label or f"new waypoint {i}")

    what = {"leg": "", "rtl": " (return home)", "jump": " (jump)"}[leg.kind]
    return f"leg {n + 1} {name(leg.start)} → {name(leg.end)}{what}"
