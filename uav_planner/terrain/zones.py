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

:mod:`uav_planner.planning.over_zones` wires it into ``route_mission``: for a leg that zones
block, the detour is planned, :func:`over_or_around` weighs it, and on ``"over"`` or ``"under"``
:attr:`Crossing.waypoints` go in instead; the zones passed leave the 2D fence, and
:func:`check_zones` checks every leg against them in 3D. :func:`lift` makes
:func:`~.heights.apply_terrain` keep the ceilings (floors) as it fits the legs over the DEM, and
:func:`flat_terrain` stands in for a DEM at home's height when there is none.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np
import shapely
from numpy.typing import NDArray
from shapely.geometry import Polygon

from ..airspace.model import Layer, Reference, UasZone, Volume
from ..airspace.rules import DEFAULT_VERTICAL_MARGIN_M
from ..geometry.frames import LocalFrame
from ..geometry.sphere import circle_ring
from ..mission import GeoCircle, LatLon, Mission, Ring
from ..track import legs
from .check import SAMPLES_PER_POST, leg_ends, leg_name
from .dem import Grid, post_geo
from .geoid import GRID_ERROR_M, undulation_m
from .model import GroundBounds, Terrain
from .options import TerrainOptions
from .profile import Infeasible, altitudes, feasible, fit, node_band

STEEPEST_GRADIENT = 1.0
"""Steepest climb or descent path over a zone by default, metres per metre (45°)."""

HUG_M = 2.0
"""How far above the lowest feasible altitudes an over-flight's profile may run (below the
highest, under), metres: it climbs just before the zone and descends just after it, in a few
straight runs rather than one per DEM post."""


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
    band: ZoneBand | Sequence[ZoneBand],
    terrain: Terrain,
    around_m: float,
    options: TerrainOptions,
    *,
    speed_m_s: float,
    clearance_m: float = 0.0,
    margin_m: float = DEFAULT_VERTICAL_MARGIN_M,
    allow_under: bool = False,
    vehicle_type: int | None = None,
    gradients: tuple[float, float] = (STEEPEST_GRADIENT, STEEPEST_GRADIENT),
) -> Crossing:
    """Whether the leg ``a`` → ``b`` passes over (or under) a zone's volume, or around it.

    Parameters
    ----------
    a, b
        The leg's ends ``(lat, lon)``, degrees.
    z_a, z_b
        Its ends' altitudes, metres AMSL; an end outside the band is taken at the band's nearer
        edge, where :func:`~.heights.apply_terrain` moves it.
    band
        The volume that blocks it (:func:`zone_bands`), or every volume that does: the route
        then passes over (under) all of them.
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
    gradients
        The steepest climb and descent of the profile, metres per metre
        (:meth:`TerrainOptions.gradients`: a multicopter's all but vertical).

    Returns
    -------
    Crossing
        The choice, each option's time, the over (under) profile's waypoints and the reason.
    """
    climb_m_s, descent_m_s = options.rates(vehicle_type)
    bands = (band,) if isinstance(band, ZoneBand) else tuple(band)
    up, down = gradients
    ground = terrain.bounds(a, b)
    s = ground.t * ground.length_m
    lo, hi = node_band(ground, options.min_agl_m, options.max_agl_m)
    # The ends where apply_terrain puts them: inside the band.
    z_a = min(max(z_a, float(lo[0])), float(hi[0]))
    z_b = min(max(z_b, float(lo[-1])), float(hi[-1]))
    ceiling = np.full(len(s), -math.inf)
    floor = np.full(len(s), math.inf)
    for v in bands:
        inside = crossed(a, b, ground.t, v.volume.shapes, clearance_m)
        node_in = np.append(inside, False) | np.insert(inside, 0, False)
        ceiling = np.where(node_in, np.maximum(ceiling, v.ceiling_m + margin_m), ceiling)
        floor = np.where(node_in, np.minimum(floor, v.floor_m - margin_m), floor)
    times = {"over": math.inf, "around": around_m / speed_m_s}
    profiles: dict[str, tuple[tuple[float, float, float], ...]] = {}
    why: dict[str, str] = {}
    # Off the straight line between the ends only where the zone needs it.
    line = z_a + (z_b - z_a) * s / max(float(s[-1]), 1e-9)
    tries = [("over", np.maximum.reduce([lo, ceiling, np.minimum(line, hi)]), hi)]
    if allow_under:
        times["under"] = math.inf
        tries.append(("under", lo, np.minimum.reduce([hi, floor, np.maximum(line, lo)])))
    limits = {
        "over": max(v.ceiling_m for v in bands),
        "under": min(v.floor_m for v in bands),
    }
    for name, lo_k, hi_k in tries:
        if not math.isfinite(limits[name]):
            why[name] = "the zone has no " + ("ceiling" if name == "over" else "floor")
            continue
        beyond = _beyond(name == "over", ceiling, floor, lo, hi, margin_m, options)
        if beyond:
            why[name] = beyond
            continue
        rates = (speed_m_s, climb_m_s, descent_m_s)
        found = _profile(name == "over", s, lo_k, hi_k, z_a, z_b, (up, down), rates)
        if isinstance(found, Infeasible):
            why[name] = found.what
            continue
        times[name], vertices = found
        profiles[name] = tuple(
            (
                float(a[0] + ground.t[k] * (b[0] - a[0])),
                float(a[1] + ground.t[k] * (b[1] - a[1])),
                float(z),
            )
            for k, z in vertices
        )
    choice = min(times, key=lambda k: times[k])
    zone = ", ".join(dict.fromkeys(v.zone.identifier for v in bands))
    if not math.isfinite(times[choice]):
        return Crossing("around", times, (), f"zone {zone}: no way over, under or around it")
    others = ", ".join(
        f"{k} {times[k]:.0f} s"
        if math.isfinite(times[k])
        else f"{k} impossible ({why.get(k, 'no detour')})"
        for k in times
        if k != choice
    )
    waypoints = profiles.get(choice, ())
    where = ""
    if waypoints:
        z = max(w[2] for w in waypoints) if choice == "over" else min(w[2] for w in waypoints)
        where = f" at {z:.0f} m AMSL"
    elif choice in ("over", "under"):  # straight, the lower (higher) end the nearest
        where = f" at {(min if choice == 'over' else max)(z_a, z_b):.0f} m AMSL"
    reason = f"{choice} zone {zone}{where} ({times[choice]:.0f} s; {others})"
    return Crossing(choice, times, waypoints, reason)


def _beyond(
    over: bool,
    ceiling: NDArray[np.float64],
    floor: NDArray[np.float64],
    lo: NDArray[np.float64],
    hi: NDArray[np.float64],
    margin_m: float,
    options: TerrainOptions,
) -> str:
    """Why the zone's ceiling (floor) with the margin lies outside the band, or ``""``."""
    if over:
        k = int(np.argmax(ceiling - hi))
        if ceiling[k] > hi[k] + 1e-6:
            return (
                f"its ceiling + {margin_m:g} m, {ceiling[k]:.0f} m AMSL, lies above the "
                f"{options.max_agl_m:g} m AGL allowed there, {hi[k]:.0f} m AMSL"
            )
        return ""
    k = int(np.argmax(lo - floor))
    if floor[k] < lo[k] - 1e-6:
        return (
            f"its floor − {margin_m:g} m, {floor[k]:.0f} m AMSL, lies below the "
            f"{options.min_agl_m:g} m AGL kept there, {lo[k]:.0f} m AMSL"
        )
    return ""


def _profile(
    over: bool,
    s: NDArray[np.float64],
    lo: NDArray[np.float64],
    hi: NDArray[np.float64],
    z_a: float,
    z_b: float,
    gradients: tuple[float, float],
    rates: tuple[float, float, float],
) -> tuple[float, list[tuple[int, float]]] | Infeasible:
    """The over (under) profile in the band ``lo``–``hi``: its flight time and inner vertices.

    Tried first at the gradients of full speed both ways (climb rate / horizontal speed: the
    quickest), then as steep as ``gradients`` allow. Every piece is timed at the slower of its
    horizontal and vertical speeds (``rates``: horizontal, climb, descent, m/s).
    """
    speed, climb, descent = rates
    timed = (min(gradients[0], climb / speed), min(gradients[1], descent / speed))
    f = feasible(s, lo, hi, z_a, z_b, *timed)
    if isinstance(f, Infeasible):
        timed = gradients
        f = feasible(s, lo, hi, z_a, z_b, *timed)
    if isinstance(f, Infeasible):
        return f
    vertices = _least(over, s, f, z_a, z_b, *timed)
    zs = altitudes(s, z_a, z_b, vertices)
    ks = [0, *(k for k, _ in vertices), len(s) - 1]
    seconds = sum(
        max(
            (s[j] - s[i]) / speed,
            max(zs[j] - zs[i], 0.0) / max(climb, 1e-9),
            max(zs[i] - zs[j], 0.0) / max(descent, 1e-9),
        )
        for i, j in itertools.pairwise(ks)
    )
    return float(seconds), vertices


def _least(
    over: bool,
    s: NDArray[np.float64],
    f: tuple[NDArray[np.float64], NDArray[np.float64]],
    z_a: float,
    z_b: float,
    up: float,
    down: float,
) -> list[tuple[int, float]]:
    """The profile of least climb over (least descent under): its inner vertices.

    It runs within :data:`HUG_M` of the lowest (highest) feasible altitudes ``f``
    (:func:`~.profile.feasible`), in the few straight runs :func:`~.profile.fit` draws.
    """
    if over:
        near = (f[0], np.minimum(f[1], f[0] + HUG_M))
    else:
        near = (np.maximum(f[0], f[1] - HUG_M), f[1])
    hug = feasible(s, *near, z_a, z_b, up, down)
    return fit(s, *(f if isinstance(hug, Infeasible) else hug), z_a, z_b, up, down)


def lift(
    ground: GroundBounds,
    a: LatLon,
    b: LatLon,
    bands: Sequence[ZoneBand],
    options: TerrainOptions,
    *,
    under: bool,
    clearance_m: float = 0.0,
    margin_m: float = DEFAULT_VERTICAL_MARGIN_M,
) -> GroundBounds:
    """The ground under a leg with the zones it passes over (under) standing on it.

    On every chord within ``clearance_m`` of a volume, the ground's upper bound is raised so
    that the band's lowest altitude is the volume's ceiling plus ``margin_m`` (with ``under``,
    its lower bound is lowered so that the highest is the floor less the margin): every fit of
    :mod:`.profile` over the result then clears the zone, as :func:`check_zones` checks.
    """
    upper, lower = ground.upper.copy(), ground.lower.copy()
    for v in bands:
        hit = crossed(a, b, ground.t, v.volume.shapes, clearance_m)
        if under:
            lower = np.where(
                hit, np.minimum(lower, v.floor_m - margin_m - options.max_agl_m), lower
            )
        else:
            upper = np.where(
                hit, np.maximum(upper, v.ceiling_m + margin_m - options.min_agl_m), upper
            )
    return replace(ground, upper=upper, lower=lower)


@dataclass(frozen=True)
class ZoneCheck:
    """One leg weighed against the zones it passes over or under.

    Attributes
    ----------
    leg
        The leg's name (:func:`~.check.leg_name`).
    zone
        The zone's identifier.
    margin_m
        Least vertical distance beyond the zone's ceiling plus the margin (over) or below its
        floor less the margin (under) where the leg is within the clearance of it, metres
        (negative: it enters the zone's band, or its margin).
    worst
        Where, ``(lat, lon)`` degrees.
    """

    leg: str
    zone: str
    margin_m: float
    worst: LatLon

    def line(self) -> str:
        """One line of text."""
        side = "clears" if self.margin_m >= 0 else "enters"
        return (
            f"{self.leg} {side} zone {self.zone} by {self.margin_m:.1f} m at "
            f"({self.worst[0]:.6f}, {self.worst[1]:.6f})"
        )


def check_zones(
    mission: Mission,
    bands: Sequence[ZoneBand],
    terrain: Terrain,
    home_m: float,
    *,
    clearance_m: float = 0.0,
    margin_m: float = DEFAULT_VERTICAL_MARGIN_M,
) -> list[ZoneCheck]:
    """The independent check of the zones passed over or under: every leg, every band.

    Every leg is sampled as :func:`~.check.check_mission` samples it (16 per post spacing, the
    altitude flown read from the items' frames; in ArduPilot's terrain frame, above the DEM's
    surface less its margin). Where a sample lies within the clearance of a volume's shape, it
    must be at least ``margin_m`` above the volume's ceiling or below its floor. The clearance
    is that of the 2D check (:func:`~uav_planner.geometry.safety.check_items`): the least of
    ``clearance_m`` and half the gap of any positioned item to the shape, so that a leg from a
    user's waypoint kept within the clearance is weighed where it is, not before it.

    Returns
    -------
    list of ZoneCheck
        One per leg and zone that the leg comes within that distance of, in leg order.
    """
    out: list[ZoneCheck] = []
    if not bands:
        return out
    track = legs(mission)
    points = [mission.home] + [
        (e.item.lat, e.item.lon) for e in mission.entries if e.item.has_position
    ]
    frame = LocalFrame(*mission.home)
    xy = frame.to_local(np.asarray(points, dtype=np.float64))
    polys = []
    for v in bands:
        poly = shapely.union_all([_shape_polygon(s, frame) for s in v.volume.shapes])
        gap = float(np.min(shapely.distance(poly, shapely.points(xy))))
        polys.append(poly.buffer(max(min(clearance_m, gap / 2), 0.0)))
    margin = max(g.margin_m for g in terrain.grids)
    for n, leg in enumerate(track):
        z0, z1, follows = leg_ends(mission, leg, terrain, home_m)
        count = 2
        for g in terrain.grids:
            c, r = g.from_geo(np.array([leg.a[0], leg.b[0]]), np.array([leg.a[1], leg.b[1]]))
            count = max(
                count, math.ceil(math.hypot(c[1] - c[0], r[1] - r[0]) * SAMPLES_PER_POST) + 1
            )
        t = np.linspace(0.0, 1.0, count)
        lat = leg.a[0] + t * (leg.b[0] - leg.a[0])
        lon = leg.a[1] + t * (leg.b[1] - leg.a[1])
        if follows:
            ground = terrain.heights_at(lat, lon)
            alt = ground + (z0 - ground[0]) + t * ((z1 - ground[-1]) - (z0 - ground[0]))
            low, high = alt - margin, alt + margin
        else:
            low = high = z0 + t * (z1 - z0)
        pts = frame.to_local(np.stack([lat, lon], axis=-1))
        for v, poly in zip(bands, polys, strict=True):
            near = shapely.contains_xy(poly, pts[:, 0], pts[:, 1])
            if not near.any():
                continue
            over = low - (v.ceiling_m + margin_m)
            under = (v.floor_m - margin_m) - high
            each = np.where(near, np.maximum(over, under), np.inf)
            k = int(np.argmin(each))
            out.append(
                ZoneCheck(
                    leg_name(mission, n, leg),
                    v.zone.identifier,
                    float(each[k]),
                    (float(lat[k]), float(lon[k])),
                )
            )
    return out


def flat_terrain(height_m: float, points: Sequence[LatLon], pad_m: float = 2_000.0) -> Terrain:
    """Flat ground at ``height_m`` AMSL around ``points``: the terrain of a mission without a DEM.

    One WGS84 grid, exact (margin 0), ``pad_m`` beyond the points' box on every side, its posts
    :data:`FLAT_POST_M` apart or more (at most :data:`FLAT_POSTS` a side): a profile over it
    changes altitude where the zones need it, not the ground.
    """
    lat = np.array([p[0] for p in points], dtype=np.float64)
    lon = np.array([p[1] for p in points], dtype=np.float64)
    east = 111_320.0 * math.cos(math.radians(float(lat.mean())))
    south, north = float(lat.min()) - pad_m / 111_320.0, float(lat.max()) + pad_m / 111_320.0
    west, east_lon = float(lon.min()) - pad_m / east, float(lon.max()) + pad_m / east
    span_m = max((north - south) * 111_320.0, (east_lon - west) * east)
    posts = int(min(FLAT_POSTS, max(2, math.ceil(span_m / FLAT_POST_M) + 1)))
    d_lat, d_lon = (north - south) / (posts - 1), (east_lon - west) / (posts - 1)
    grid = Grid(
        np.full((posts, posts), float(height_m)),
        (d_lon, 0.0, west, 0.0, -d_lat, north),
        None,
        "flat ground at home",
        0.0,
    )
    return Terrain([grid], lateral_m=0.0)


FLAT_POST_M = 10.0
"""Post spacing of :func:`flat_terrain`, metres: the over-flight's climb starts within a few
metres of where the zone needs it."""

FLAT_POSTS = 1_000
"""Most posts a side of :func:`flat_terrain` (a 10 km box at 10 m)."""
