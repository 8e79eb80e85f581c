"""U-space zones in 3D over the DEM, and whether a leg passes over (or under) a zone or around it.

A zone's vertical limits are heights above its own references (:class:`~uav_planner.airspace.
model.Layer`): AGL limits follow the ground under the zone, AMSL ones are flat, WGS84 ellipsoid
ones are AMSL less the geoid undulation there. :func:`zone_bands` gives each volume's band in
metres AMSL, the ground under it taken from the DEM (its lowest and highest post under the zone
± the DEM's margin), the floor at its lowest and the ceiling at its highest.

:func:`over_or_around` is the decision for one leg that a zone blocks. The route may pass over
the zone when its ceiling plus a vertical margin lies below the highest altitude the band allows
there; under it (``allow_under``) when its floor less the margin lies above the lowest; otherwise
around (the planner's detour, whose length the caller gives). It fits the over (under) profile
with the climb and descent limits (:mod:`.profile`), times every piece of it at the slower of its
horizontal and vertical speeds, and takes whichever option is shortest in flight time.

For :func:`uav_planner.planning.missions.route_mission` (wired by its caller): for a leg that a
zone blocks, plan the detour, call :func:`over_or_around` with its length, and on ``"over"`` or
``"under"`` insert :attr:`Crossing.waypoints` instead of the detour, the zone left out of that
leg's workspace; :attr:`Crossing.reason` is the line to report.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np
import shapely
from numpy.typing import NDArray
from shapely.geometry import Polygon

from ..airspace.model import Layer, Reference, UasZone, Volume
from ..airspace.rules import DEFAULT_VERTICAL_MARGIN_M
from ..geometry.frames import LocalFrame
from ..geometry.sphere import circle_ring
from ..mission import GeoCircle, LatLon, Ring
from .dem import post_geo
from .geoid import GRID_ERROR_M, undulation_m
from .model import Terrain
from .options import TerrainOptions
from .profile import Infeasible, altitudes, feasible, fit, node_band

STEEPEST_GRADIENT = 1.0
"""Steepest climb or descent path over a zone, metres per metre (45°): a multicopter climbs
steeper, but a profile this steep is already timed by its vertical speed, not its horizontal."""


@dataclass(frozen=True)
class ZoneBand:
    """One volume of a zone, its band above mean sea level over the DEM.

    Attributes
    ----------
    zone, volume
        The zone and the volume.
    floor_m, ceiling_m
        Its lowest floor and highest ceiling, metres AMSL (``-inf``/``inf``: none).
    ground_m
        ``(lowest, highest)`` ground under it, metres AMSL, the DEM's margin included.
    """

    zone: UasZone
    volume: Volume
    floor_m: float
    ceiling_m: float
    ground_m: tuple[float, float]


@dataclass(frozen=True)
class Crossing:
    """How a leg passes a zone.

    Attributes
    ----------
    choice
        ``"over"``, ``"under"`` or ``"around"``.
    time_s
        ``{"over": s, "under": s, "around": s}``: each option's flight time, seconds (``inf``:
        not possible).
    waypoints
        For over or under: the profile's inner vertices ``(lat, lon, altitude AMSL)``; ``()``
        for around.
    reason
        One line: what was chosen and why.
    """

    choice: str
    time_s: dict[str, float]
    waypoints: tuple[tuple[float, float, float], ...]
    reason: str


def _shape_polygon(shape: Ring | GeoCircle, frame: LocalFrame) -> Polygon:
    ring = circle_ring(shape.center, shape.radius_m) if isinstance(shape, GeoCircle) else shape
    return Polygon(frame.to_local(np.asarray(ring, dtype=np.float64)))


def ground_under(terrain: Terrain, shapes: tuple[Ring | GeoCircle, ...]) -> tuple[float, float]:
    """Lowest and highest ground under ``shapes``, metres AMSL, the DEM's margin included.

    The shapes are widened by a post diagonal (and the terrain's lateral margin) so that every
    cell they touch has all its posts inside: the bilinear surface then lies within the bounds.
    ``(nan, nan)`` when the DEM does not cover them.
    """
    lo, hi = math.inf, -math.inf
    for shape in shapes:
        centre = shape.center if isinstance(shape, GeoCircle) else shape[0]
        frame = LocalFrame(centre[0], centre[1])
        poly = _shape_polygon(shape, frame)
        for g in terrain.grids:
            minx, miny, maxx, maxy = poly.bounds
            corners = frame.to_geo(
                np.array([[minx, miny], [minx, maxy], [maxx, miny], [maxx, maxy]])
            )
            col, row = g.from_geo(corners[:, 0], corners[:, 1])
            pad = 2
            c0, c1 = int(np.floor(col.min())) - pad, int(np.ceil(col.max())) + pad
            r0, r1 = int(np.floor(row.min())) - pad, int(np.ceil(row.max())) + pad
            rows, cols = g.heights.shape
            if c0 < 0 or r0 < 0 or c1 > cols - 1 or r1 > rows - 1:
                return math.nan, math.nan
            rr, cc = np.mgrid[r0 : r1 + 1, c0 : c1 + 1]
            lat, lon = post_geo(g, cc.ravel().astype(float), rr.ravel().astype(float))
            xy = frame.to_local(np.stack([lat, lon], axis=-1))
            dc, dr = g.post_spacing_m(centre[0])
            wide = poly.buffer(math.hypot(dc, dr) + terrain.lateral_m)
            inside = shapely.contains_xy(wide, xy[:, 0], xy[:, 1])
            h = g.heights[rr.ravel()[inside], cc.ravel()[inside]]
            if not len(h) or bool(np.isnan(h).any()):
                return math.nan, math.nan
            lo = min(lo, float(h.min()) - g.margin_m)
            hi = max(hi, float(h.max()) + g.margin_m)
    return lo, hi


def layer_amsl(layer: Layer, ground_m: tuple[float, float], where: LatLon) -> tuple[float, float]:
    """A layer's lowest floor and highest ceiling over ground ``(lowest, highest)``, metres AMSL.

    AGL limits stand on the ground (the floor on the lowest, the ceiling on the highest); WGS84
    ellipsoid limits are converted with EGM96's undulation at ``where``, widened by the grid's
    error.
    """
    n = float(undulation_m(where[0], where[1]))

    def amsl(v: float | None, ref: Reference, lower: bool) -> float:
        if v is None:
            return -math.inf if lower else math.inf
        if ref is Reference.AGL:
            return v + (ground_m[0] if lower else ground_m[1])
        if ref is Reference.AMSL:
            return v
        return v - n + (-GRID_ERROR_M if lower else GRID_ERROR_M)

    return amsl(layer.lower_m, layer.lower_ref, True), amsl(layer.upper_m, layer.upper_ref, False)


def zone_bands(zone: UasZone, terrain: Terrain) -> list[ZoneBand]:
    """Each volume of ``zone`` as a band above mean sea level over the DEM under it.

    Raises
    ------
    ValueError
        A volume with an AGL limit lies off the DEM.
    """
    out = []
    for v in zone.volumes:
        ground = ground_under(terrain, v.shapes)
        agl = Reference.AGL in (v.layer.lower_ref, v.layer.upper_ref)
        if agl and not math.isfinite(ground[0]):
            raise ValueError(f"zone {zone.identifier}: its AGL band lies off the DEM")
        floor, ceiling = layer_amsl(v.layer, ground, zone.location)
        out.append(ZoneBand(zone, v, floor, ceiling, ground))
    return out


def crossed(
    a: LatLon,
    b: LatLon,
    t: NDArray[np.float64],
    shapes: tuple[Ring | GeoCircle, ...],
    wide_m: float,
) -> NDArray[np.bool_]:
    """Which chords of the leg ``a`` → ``b`` (ends at ``t``) meet the shapes widened by ``wide_m``."""
    frame = LocalFrame(a[0], a[1])
    pts = frame.to_local(np.stack([a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])], axis=-1))
    chords = shapely.linestrings(np.stack([pts[:-1], pts[1:]], axis=1))
    hit = np.zeros(len(t) - 1, dtype=bool)
    for shape in shapes:
        hit |= shapely.intersects(_shape_polygon(shape, frame).buffer(wide_m), chords)
    return hit


def over_or_around(
    a: LatLon,
    b: LatLon,
    z_a: float,
    z_b: float,
    band: ZoneBand,
    terrain: Terrain,
    around_m: float,
    options: TerrainOptions,
    *,
    speed_m_s: float,
    clearance_m: float = 0.0,
    margin_m: float = DEFAULT_VERTICAL_MARGIN_M,
    allow_under: bool = False,
    vehicle_type: int | None = None,
) -> Crossing:
    """Whether the leg ``a`` → ``b`` passes over (or under) a zone's volume, or around it.

    Parameters
    ----------
    a, b
        The leg's ends ``(lat, lon)``, degrees.
    z_a, z_b
        Its ends' altitudes, metres AMSL.
    band
        The volume that blocks it (:func:`zone_bands`).
    terrain
        The DEM.
    around_m
        The length of the planner's detour around the zone, metres (``inf``: none found).
    options
        The height band and the climb and descent rates.
    speed_m_s
        Horizontal speed, m/s.
    clearance_m
        The horizontal clearance kept from zones: the route is above (below) the zone from this
        far before it to this far after, metres.
    margin_m
        Vertical margin above the ceiling (below the floor), metres.
    allow_under
        Whether passing under the zone's floor is allowed (``--allow-under``).
    vehicle_type
        The mission's MAV_TYPE, for the default climb and descent rates
        (:meth:`TerrainOptions.rates`).

    Returns
    -------
    Crossing
        The choice, each option's time, the over (under) profile's waypoints and the reason.
    """
    climb_m_s, descent_m_s = options.rates(vehicle_type)
    ground = terrain.bounds(a, b)
    s = ground.t * ground.length_m
    lo, hi = node_band(ground, options.min_agl_m, options.max_agl_m)
    inside = crossed(a, b, ground.t, band.volume.shapes, clearance_m)
    node_in = np.append(inside, False) | np.insert(inside, 0, False)
    times = {"over": math.inf, "around": around_m / speed_m_s}
    profiles: dict[str, tuple[tuple[float, float, float], ...]] = {}
    why: dict[str, str] = {}
    tries = [("over", np.where(node_in, np.maximum(lo, band.ceiling_m + margin_m), lo), hi)]
    if allow_under:
        times["under"] = math.inf
        tries.append(("under", lo, np.where(node_in, np.minimum(hi, band.floor_m - margin_m), hi)))
    for name, lo_k, hi_k in tries:
        if not math.isfinite(band.ceiling_m if name == "over" else band.floor_m):
            why[name] = "the zone has no " + ("ceiling" if name == "over" else "floor")
            continue
        f = feasible(s, lo_k, hi_k, z_a, z_b, STEEPEST_GRADIENT, STEEPEST_GRADIENT)
        if isinstance(f, Infeasible):
            why[name] = f.what
            continue
        vertices = fit(s, *f, z_a, z_b, STEEPEST_GRADIENT, STEEPEST_GRADIENT)
        zs = altitudes(s, z_a, z_b, vertices)
        ks = [0, *(k for k, _ in vertices), len(s) - 1]
        times[name] = sum(
            max(
                (s[j] - s[i]) / speed_m_s,
                max(zs[j] - zs[i], 0.0) / max(climb_m_s, 1e-9),
                max(zs[i] - zs[j], 0.0) / max(descent_m_s, 1e-9),
            )
            for i, j in itertools.pairwise(ks)
        )
        profiles[name] = tuple(
            (
                float(a[0] + ground.t[k] * (b[0] - a[0])),
                float(a[1] + ground.t[k] * (b[1] - a[1])),
                float(z),
            )
            for k, z in vertices
        )
    choice = min(times, key=lambda k: times[k])
    zone = band.zone.identifier
    if not math.isfinite(times[choice]):
        return Crossing("around", times, (), f"zone {zone}: no way over, under or around it")
    others = ", ".join(
        f"{k} {times[k]:.0f} s"
        if math.isfinite(times[k])
        else f"{k} impossible ({why.get(k, 'no detour')})"
        for k in times
        if k != choice
    )
    reason = f"zone {zone}: {choice} ({times[choice]:.0f} s; {others})"
    return Crossing(choice, times, profiles.get(choice, ()), reason)
