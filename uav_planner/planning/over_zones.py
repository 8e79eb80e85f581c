"""Over or around: a leg that a zone with a ceiling blocks may pass over it instead.

:func:`~.missions.route_mission` plans the detour around a blocking zone as ever. When
every zone that blocks the leg is one of :class:`VerticalZones`'s (a U-space zone's volume with a
ceiling, or a floor with ``allow_under``) and the fence does not, it weighs the detour against
the way over (under) with :func:`uav_planner.terrain.zones.over_or_around`: the ceiling plus the
margin must lie inside the height band (``max_agl_m`` over the DEM, or over flat ground at home
without one), the climb and descent at the vehicle's limits, and the option shortest in flight
time is taken. An over-flight keeps the straight leg and gets the profile's waypoints, their
altitudes in the leg's frame; the zone then leaves the routed mission's no-fly zones (an
autopilot's geofence is 2D: it would breach over the zone) and every leg is checked against it
in 3D instead (:func:`~uav_planner.terrain.zones.check_zones`).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray
from shapely.geometry import LineString

from ..airspace.rules import DEFAULT_VERTICAL_MARGIN_M
from ..errors import PlanningError
from ..geometry.workspace import PLANNING_MARGIN_M, Workspace
from ..mission import Entry, GeoZone, Mission
from ..terrain.check import leg_ends
from ..terrain.model import Terrain
from ..terrain.options import DEFAULT_SPEED_M_S, TERRAIN_FRAMES, TerrainOptions
from ..terrain.zones import Crossing, ZoneBand, check_zones, over_or_around
from ..track import Leg
from ..vocabulary import Frame
from .route_report import LegReport


@dataclass(frozen=True)
class VerticalZones:
    """The zones a route may pass over (or under) instead of around, and what decides it.

    Attributes
    ----------
    bands
        Workspace zone id (the index into ``[*mission.no_fly, *mission.no_fly_circles]``) →
        the volumes that shape belongs to (:func:`vertical_zones`).
    terrain
        The DEM, or flat ground at home (:func:`uav_planner.terrain.zones.flat_terrain`).
    home_m
        The ground at home, metres AMSL (what relative altitudes count from).
    options
        The height band (``max_agl_m``: the highest a route may pass over a zone), the climb
        and descent limits and the speed.
    allow_under
        Whether a leg may pass under a zone's floor (``--allow-under``).
    margin_m
        Vertical margin kept above a ceiling (below a floor), metres.
    """

    bands: Mapping[int, tuple[ZoneBand, ...]]
    terrain: Terrain
    home_m: float
    options: TerrainOptions
    allow_under: bool = False
    margin_m: float = DEFAULT_VERTICAL_MARGIN_M


def vertical_zones(
    mission: Mission,
    bands: Sequence[ZoneBand],
    terrain: Terrain,
    home_m: float,
    options: TerrainOptions,
    *,
    allow_under: bool = False,
    margin_m: float = DEFAULT_VERTICAL_MARGIN_M,
) -> VerticalZones:
    """Match ``bands`` to ``mission``'s no-fly zones (the shapes the airspace report added).

    A volume is kept when the route could pass it: it has a ceiling, or a floor and
    ``allow_under``.
    """
    shapes: list[GeoZone] = [*mission.no_fly, *mission.no_fly_circles]
    out: dict[int, tuple[ZoneBand, ...]] = {}
    for b in bands:
        if not (math.isfinite(b.ceiling_m) or (allow_under and math.isfinite(b.floor_m))):
            continue
        for shape in b.volume.shapes:
            for k, s in enumerate(shapes):
                if s == shape:
                    out[k] = (*out.get(k, ()), b)
    return VerticalZones(out, terrain, home_m, options, allow_under, margin_m)


def pass_vertically(
    vertical: VerticalZones,
    mission: Mission,
    ws: Workspace,
    leg: Leg,
    around: tuple[LegReport, list[Entry]],
    waypoints: Callable[[NDArray[np.float64], NDArray[np.float64]], list[Entry]],
) -> tuple[tuple[LegReport, list[Entry]], tuple[int, ...]]:
    """Over, under or around for a leg that is not free: the report, its waypoints, zones passed.

    Parameters
    ----------
    vertical
        The passable zones.
    mission, ws
        The mission and its workspace.
    leg
        The leg.
    around
        The detour's report and waypoints (``"impossible"``: no detour).
    waypoints
        Makes waypoint entries at local points (metres) along the local polyline it is given
        (the router's, in the leg's frame and radius); their altitudes are set here.

    Returns
    -------
    tuple
        ``(report, entries)`` and the workspace ids of the zones passed over or under (none:
        around, the detour's report noting why).
    """
    report, entries = around
    a, b = (np.asarray(ws.frame.point_to_local(p), dtype=np.float64) for p in (leg.a, leg.b))
    seg = LineString([a, b])
    reach = ws.clearance_m + PLANNING_MARGIN_M
    ids = sorted(k for k, z in ws.zones.items() if z.distance(seg) <= reach)
    in_fence = ws.fence.covers(seg) and ws.fence.boundary.distance(seg) >= reach
    if not ids or not in_fence or any(k not in vertical.bands for k in ids):
        return around, ()
    if report.status == "impossible" and leg.kind == "jump":
        return around, ()  # a last jump leaves no room for waypoints (the detour's reason)
    bands = [band for k in ids for band in vertical.bands[k]]
    z_a, z_b, _ = leg_ends(mission, leg, vertical.terrain, vertical.home_m)
    opts = vertical.options
    speed = opts.speed_m_s or mission.info.cruise_speed_m_s or DEFAULT_SPEED_M_S
    around_m = report.new_length_m if report.status == "rerouted" else math.inf
    crossing = over_or_around(
        leg.a, leg.b, z_a, z_b, bands, vertical.terrain, around_m, opts,
        speed_m_s=speed, clearance_m=ws.clearance_m, margin_m=vertical.margin_m,
        allow_under=vertical.allow_under, vehicle_type=mission.info.vehicle_type,
        gradients=opts.gradients(mission),
    )  # fmt: skip
    if crossing.choice == "around":
        times = tuple((k, float(t)) for k, t in crossing.time_s.items())
        return (replace(report, vertical=crossing.reason, times_s=times), entries), ()
    new = _entries(vertical, crossing, ws, a, b, waypoints)
    passed = LegReport(
        leg.kind, report.start, report.end, crossing.choice, report.length_m, report.length_m,
        len(new), reason=f"the straight leg crosses {_names(bands)}", vertical=crossing.reason,
        times_s=tuple((k, float(t)) for k, t in crossing.time_s.items()),
    )  # fmt: skip
    return (passed, new), tuple(ids)


def _names(bands: Sequence[ZoneBand]) -> str:
    ids = list(dict.fromkeys(b.zone.identifier for b in bands))
    return f"zone{'s' if len(ids) > 1 else ''} {', '.join(ids)}"


def _entries(
    vertical: VerticalZones,
    crossing: Crossing,
    ws: Workspace,
    a: NDArray[np.float64],
    b: NDArray[np.float64],
    waypoints: Callable[[NDArray[np.float64], NDArray[np.float64]], list[Entry]],
) -> list[Entry]:
    """The profile's waypoints as entries in the leg's frame, at their altitudes."""
    if not crossing.waypoints:
        return []
    geo = np.array([(lat, lon) for lat, lon, _ in crossing.waypoints], dtype=np.float64)
    points = ws.frame.to_local(geo)
    out = []
    made = waypoints(points, np.vstack([a, *points, b]))
    for e, (lat, lon, z) in zip(made, crossing.waypoints, strict=True):
        ground = vertical.terrain.height_at(lat, lon)
        frame = e.item.frame
        if frame in TERRAIN_FRAMES:
            value = z - ground
        elif frame in (Frame.GLOBAL, Frame.GLOBAL_INT):
            value = z
        else:
            value = z - vertical.home_m
        altitude = None
        if e.altitude_mode is not None:
            altitude = {1: z - vertical.home_m, 2: z}.get(e.altitude_mode, z - ground)
        out.append(replace(e, item=replace(e.item, z=round(value, 3)), altitude=altitude))
    return out


def check_passed(
    routed: Mission, vertical: VerticalZones, bands: Sequence[ZoneBand], clearance_m: float
) -> None:
    """Raise unless every leg of ``routed`` clears the zones it passes (3D, independently)."""
    bad = [
        c
        for c in check_zones(
            routed,
            bands,
            vertical.terrain,
            vertical.home_m,
            clearance_m=clearance_m,
            margin_m=vertical.margin_m,
        )
        if c.margin_m < -1e-3
    ]
    if bad:
        more = f" (and {len(bad) - 1} more)" if len(bad) > 1 else ""
        raise PlanningError(f"safety check failed: {bad[0].line()}{more}; nothing was written")


def leave_out(
    routed: Mission, ws: Workspace, passed: set[int], vertical: VerticalZones
) -> tuple[Mission, tuple[ZoneBand, ...], str]:
    """``routed`` without the no-fly zones passed over or under, ``ws`` likewise; the bands.

    Returns the mission, the volumes passed (each once) and the warning that says so.
    """
    rings = len(routed.no_fly)
    mission = replace(
        routed,
        no_fly=tuple(r for k, r in enumerate(routed.no_fly) if k not in passed),
        no_fly_circles=tuple(
            c for k, c in enumerate(routed.no_fly_circles, start=rings) if k not in passed
        ),
    )
    for k in sorted(passed):
        ws.remove_zone(k)
    bands = tuple(dict.fromkeys(b for k in sorted(passed) for b in vertical.bands[k]))
    warning = (
        f"{_names(bands)}: passed over or under, so left out of the written fence (an "
        "autopilot's geofence is 2D); every leg is checked against them in 3D instead"
    )
    return mission, bands, warning
