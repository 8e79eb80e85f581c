"""Which zones apply to a flight: restriction type, time window and vertical band.

A zone in the mission area applies when all three say so:

- restriction: PROHIBITED always; REQ_AUTHORIZATION unless the flight is authorised for it (its
  identifier); CONDITIONAL unless its conditions are accepted; NO_RESTRICTION never; USPACE is
  reported (a U-space airspace asks for U-space services, not for avoidance) and never blocks;
- time: one of its applicability windows overlaps the flight window (:mod:`.schedule`);
- vertical: one of its volumes' bands overlaps the flight band, the mission altitude ± a margin.
  Heights are compared above the home's ground: AGL limits as they are without a terrain model
  (the ground is then taken to be at the home's height everywhere), and with one
  (``assess(..., terrain=)``) over the DEM under the volume, the floor over its lowest ground and
  the ceiling over its highest, the DEM's margin included (the bound that makes the zone larger);
  AMSL limits less the home's altitude above mean sea level (the DEM's at home, with one), and WGS84 ellipsoid heights with the geoid undulation N
  unknown but within EGM96's global range (:data:`GEOID_UNDULATION_M`), each limit moved to the
  end of that range that makes the zone larger.

An applied zone keeps only the volumes whose band overlaps; their shapes become no-fly zones of
the mission (:meth:`AirspaceReport.mission`), so the route avoids them with the clearance and a
written ``.plan`` carries them as exclusion polygons and circles.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace
from datetime import UTC, datetime, timedelta
from typing import TYPE_CHECKING, Any

import numpy as np
import shapely
from shapely.geometry import Point, Polygon
from shapely.geometry.base import BaseGeometry

from ..errors import MissionError
from ..geometry import sphere
from ..geometry.frames import LocalFrame
from ..geometry.freespace import circle
from ..geometry.workspace import Workspace
from ..mission import GeoCircle, GeoZone, LatLon, Mission, Ring
from .model import Layer, Reference, Restriction, UasZone, Volume
from .schedule import Window, active_window, describe, summary

if TYPE_CHECKING:
    from ..terrain.model import Terrain

DEFAULT_VERTICAL_MARGIN_M = 10.0
"""Margin around the mission altitude, metres: GNSS and barometric height errors of a small UAS
are a few metres each, and a multicopter overshoots a commanded altitude by a few more."""

CRUISE_SPEED_M_S = 15.0
"""Horizontal speed the flight duration is estimated with, m/s (the ``cruiseSpeed`` the written
``.plan`` files declare)."""

CLIMB_SPEED_M_S = 3.0
"""Vertical speed of the take-off climb and the landing descent in the estimate, m/s (PX4's
default MPC_Z_VEL_MAX_UP)."""

GEOID_UNDULATION_M = (-107.0, 86.0)
"""Lowest and highest geoid undulation N of EGM96 over the globe, metres (ellipsoid height =
AMSL height + N)."""

FLIGHT_YEARS = (1900, 2199)
"""First and last year a flight may take place in: the calendar arithmetic of schedules (the
day before, the next midnight) and the sun's ephemeris stay well inside what they handle."""

AGL_NOTE = "AGL limits are taken against the home's ground: there is no terrain model"
"""Said with every report that holds an AGL limit, without a terrain model."""

AGL_DEM_NOTE = (
    "AGL limits are taken against the DEM under each zone: its floor over the lowest ground, "
    "its ceiling over the highest, the DEM's margin included; home's ground from the DEM"
)
"""Said with every report that holds an AGL limit, with a terrain model."""

WGS84_NOTE = (
    f"WGS84 ellipsoid heights: geoid undulation taken anywhere in "
    f"[{GEOID_UNDULATION_M[0]:g}, {GEOID_UNDULATION_M[1]:g}] m (EGM96's range), zones widened to match"
)
"""Said with every report that holds a WGS84 limit."""


@dataclass(frozen=True)
class Flight:
    """The flight the zones are weighed against.

    Attributes
    ----------
    start
        Take-off time, timezone-aware.
    duration_s
        Flight duration, seconds.
    altitude_m
        Mission altitude above home, metres.
    margin_m
        Vertical margin around it, metres.
    home_amsl_m
        The home's altitude above mean sea level, metres.
    authorised
        Identifiers of the REQ_AUTHORIZATION zones the flight is authorised for.
    accept_conditional
        Whether the flight meets the conditions of CONDITIONAL zones.
    """

    start: datetime
    duration_s: float
    altitude_m: float
    margin_m: float = DEFAULT_VERTICAL_MARGIN_M
    home_amsl_m: float = 0.0
    authorised: frozenset[str] = frozenset()
    accept_conditional: bool = False

    def __post_init__(self) -> None:
        if self.start.tzinfo is None:
            raise ValueError("Flight.start must be timezone-aware")
        if not (math.isfinite(self.duration_s) and self.duration_s > 0):
            raise ValueError(f"Flight.duration_s must be > 0, got {self.duration_s}")
        if not (math.isfinite(self.margin_m) and self.margin_m >= 0):
            raise ValueError(f"Flight.margin_m must be ≥ 0, got {self.margin_m}")
        first, last = FLIGHT_YEARS
        try:
            start = self.start.astimezone(UTC)
            inside = (
                first <= start.year <= (start + timedelta(seconds=self.duration_s)).year <= last
            )
        except OverflowError:  # past year 9999 or before year 1
            inside = False
        if not inside:
            raise ValueError(
                f"Flight.start must lie in the years {first}–{last}, got {self.start.isoformat()}"
            )

    @property
    def window(self) -> Window:
        """Take-off and landing times."""
        return self.start, self.start + timedelta(seconds=self.duration_s)

    @property
    def band_m(self) -> tuple[float, float]:
        """The flight band above the home's ground, metres."""
        return self.altitude_m - self.margin_m, self.altitude_m + self.margin_m


def estimate_duration_s(route_m: float, altitude_m: float) -> float:
    """A flight's duration: the route at cruise speed, the climb and descent, in whole minutes.

    Parameters
    ----------
    route_m
        Horizontal route length, metres.
    altitude_m
        Altitude above home, metres.

    Returns
    -------
    float
        Seconds, rounded up to a whole minute (at least one).
    """
    seconds = route_m / CRUISE_SPEED_M_S + 2.0 * altitude_m / CLIMB_SPEED_M_S
    return 60.0 * max(1, math.ceil(seconds / 60.0 - 1e-9))


@dataclass(frozen=True)
class ZoneDecision:
    """Whether one zone applies to the flight, and why.

    Attributes
    ----------
    zone
        The zone.
    applied
        Whether the route must avoid it.
    reason
        Why, in words (restriction type, time, band).
    volumes
        The volumes that apply (empty when the zone does not).
    """

    zone: UasZone
    applied: bool
    reason: str
    volumes: tuple[Volume, ...] = ()

    def to_dict(self) -> dict[str, Any]:
        """``{"identifier", "applied", "reason"}``, as ``plan --json`` lists it."""
        return {"identifier": self.zone.identifier, "applied": self.applied, "reason": self.reason}

    def shapes(self, frame: LocalFrame) -> list[tuple[bool, Polygon]]:
        """Every shape of the zone in local metres, each with whether its volume applies."""
        return [(v in self.volumes, _local(s, frame)) for v in self.zone.volumes for s in v.shapes]


@dataclass(frozen=True)
class AirspaceReport:
    """The zones of a mission's area weighed against a flight.

    Attributes
    ----------
    flight
        The flight.
    decisions
        One per zone in the mission area, in file order.
    outside
        How many zones lie outside the mission area (not listed).
    notes
        What the comparison assumed (no terrain model, geoid treatment).
    base
        The mission without the zones.
    """

    flight: Flight
    decisions: tuple[ZoneDecision, ...]
    outside: int
    notes: tuple[str, ...]
    base: Mission

    @property
    def applied(self) -> list[ZoneDecision]:
        """The decisions of the zones that apply."""
        return [d for d in self.decisions if d.applied]

    def applied_ids(self) -> tuple[str, ...]:
        """The identifiers of the zones that apply, in order."""
        return tuple(d.zone.identifier for d in self.applied)

    def mission(self) -> Mission:
        """The mission with every applied volume's shapes added as no-fly polygons and circles.

        Raises
        ------
        MissionError
            The home or the goal lies in an applied zone (or within the clearance of one).
        """
        frame = LocalFrame(*self.base.frame_origin)
        ends = [
            ("start", Point(frame.point_to_local(self.base.home))),
            ("goal", Point(frame.point_to_local(self.base.goal))),
        ]
        rings: list[Ring] = []
        circles: list[GeoCircle] = []
        for d in self.applied:
            for v in d.volumes:
                for s in v.shapes:
                    local = _local(s, frame)
                    for name, p in ends:
                        if local.distance(p) <= self.base.clearance_m:
                            raise MissionError(
                                name,
                                f"the {name} lies in applied zone {d.zone.identifier} "
                                f"({d.reason}) or within the {self.base.clearance_m:g} m "
                                "clearance of it",
                                f"move the {name}, fly at another time or height, or pass "
                                "--authorised / --accept-conditional if that applies",
                            )
                    if isinstance(s, GeoCircle):
                        circles.append(s)
                    else:
                        rings.append(s)
        return replace(
            self.base,
            no_fly=(*self.base.no_fly, *rings),
            no_fly_circles=(*self.base.no_fly_circles, *circles),
        )

    def to_dict(self) -> dict[str, Any]:
        """The flight window and band, the notes, and ``zones``: one object per listed zone."""
        a, b = self.flight.window
        return {
            "flight_window": [_iso(a), _iso(b)],
            "flight_band_m": [round(x, 3) for x in self.flight.band_m],
            "home_amsl_m": self.flight.home_amsl_m,
            "zones_outside_area": self.outside,
            "notes": list(self.notes),
            "zones": [d.to_dict() for d in self.decisions],
        }

    def lines(self) -> list[str]:
        """The report as text, one line per zone after a heading."""
        lo, hi = self.flight.band_m
        head = (
            f"airspace: {len(self.decisions)} zones in the mission area "
            f"({len(self.applied)} applied, {self.outside} outside the area not listed); "
            f"flight {describe(self.flight.window)} at {lo:g}–{hi:g} m above home "
            f"(home {self.flight.home_amsl_m:g} m AMSL)"
        )
        rows = [
            _cut(
                f"  {'APPLIED' if d.applied else 'ignored'} {d.zone.identifier}"
                + (f" ({d.zone.name})" if d.zone.name else "")
                + f": {d.reason}"
            )
            for d in self.decisions
        ]
        return [head, *rows, *(f"  note: {n}" for n in self.notes)]


MAX_LINE_CHARS = 400
"""Longest line of a report, characters; the rest of a longer one is counted."""


def _cut(line: str) -> str:
    """``line``, or its start and how many characters were left out."""
    if len(line) <= MAX_LINE_CHARS:
        return line
    keep = MAX_LINE_CHARS - 40
    return f"{line[:keep]}… ({len(line) - keep} more characters)"


def assess(
    zones: Sequence[UasZone], mission: Mission, flight: Flight, *, terrain: Terrain | None = None
) -> AirspaceReport:
    """Weigh every zone that meets the mission area against the flight.

    Parameters
    ----------
    zones
        The zones (e.g. from :func:`uav_planner.io.zones.load_zones`).
    mission
        The mission: its fence (grown by the clearance) is the area; without a fence, the area
        its workspace would fly in.
    flight
        When and how high it flies, and what it is authorised for.
    terrain
        The DEM (:class:`uav_planner.terrain.Terrain`): AGL limits then stand on the ground
        under each volume and home's altitude is the DEM's there (the report says so); a volume
        off the DEM is judged at home's ground, and a note names it. ``None``: flat ground.

    Returns
    -------
    AirspaceReport
        A decision for every zone in the area (decided on the sphere, :func:`_nearby`).

    Raises
    ------
    MissionError
        A zone in the area has a band upside down at the home's ground.
    """
    notes: list[str] = []
    grounds: dict[int, tuple[float, float]] = {}
    if terrain is not None:
        from ..terrain.check import home_ground

        home_m = home_ground(mission, terrain)
        flight = replace(flight, home_amsl_m=round(home_m, 3))
    frame = LocalFrame(*mission.frame_origin)
    area = _area(mission, frame).buffer(mission.clearance_m)
    shapely.prepare(area)
    # How far the area reaches from the origin, with a margin for the plane's scale error.
    reach_m = 1.01 * float(np.max(np.hypot(*shapely.get_coordinates(area).T))) + 1000.0
    decisions: list[ZoneDecision] = []
    refs: set[Reference] = set()
    for given in zones:
        zone = _nearby(given, (frame.lat0, frame.lon0), reach_m)
        if zone is None or not any(
            area.intersects(_local(s, frame)) for v in zone.volumes for s in v.shapes
        ):
            continue
        if terrain is not None:
            _grounds(zone, terrain, flight.home_amsl_m, grounds, notes)
        _check_bands(zone, flight, grounds)
        decisions.append(_decide(zone, flight, grounds))
        for v in zone.volumes:
            refs.update((v.layer.lower_ref, v.layer.upper_ref))
    agl = AGL_NOTE if terrain is None else AGL_DEM_NOTE
    notes[:0] = [
        n for ref, n in ((Reference.AGL, agl), (Reference.WGS84, WGS84_NOTE)) if ref in refs
    ]
    return AirspaceReport(
        flight=flight,
        decisions=tuple(decisions),
        outside=len(zones) - len(decisions),
        notes=tuple(notes),
        base=mission,
    )


LOCAL_REACH_M = 100_000.0
"""A zone that lies within this distance of the mission's origin, metres, is taken into its
tangent plane as it is; the part of a larger or farther one within reach of the mission is cut
out on the sphere first (:func:`~uav_planner.geometry.sphere.local_part`)."""


def _nearby(zone: UasZone, origin: LatLon, reach_m: float) -> UasZone | None:
    """``zone`` with only the shapes within ``reach_m`` of ``origin`` (on the sphere), or ``None``.

    A shape entirely within :data:`LOCAL_REACH_M` is kept as it is; of one beyond, the part
    within reach is kept. A circle or ring is first bounded by a spherical cap around its centre:
    a cap farther than the reach is the geodesic distance test that keeps a zone on the other
    side of the earth out of the mission's plane.
    """
    volumes = []
    for volume in zone.volumes:
        shapes: list[GeoZone] = []
        for shape in volume.shapes:
            if isinstance(shape, GeoCircle):
                centre, radius_m = shape.center, shape.radius_m
            else:
                centre = sphere.centroid(shape)
                radius_m = sphere.spread_m(centre, shape)
            away_m = sphere.distance_m(origin, centre)
            if radius_m < _QUARTER_M and away_m - radius_m > reach_m:
                continue  # the cap holds the zone (the smaller region) and lies out of reach
            if away_m + radius_m <= LOCAL_REACH_M:
                shapes.append(shape)
                continue
            ring = sphere.circle_ring(centre, radius_m) if isinstance(shape, GeoCircle) else shape
            shapes += sphere.local_part(ring, origin, reach_m)
        if shapes:
            volumes.append(replace(volume, shapes=tuple(shapes)))
    return replace(zone, volumes=tuple(volumes)) if volumes else None


_QUARTER_M = 0.5 * math.pi * sphere.EARTH_RADIUS_M
"""A quarter of a great circle, metres: a cap narrower than this holds the shortest arcs between
its points."""


def _grounds(
    zone: UasZone,
    terrain: Terrain,
    home_m: float,
    grounds: dict[int, tuple[float, float]],
    notes: list[str],
) -> None:
    """The ground under each of ``zone``'s volumes with an AGL limit, metres above home.

    Keyed by the volume's ``id`` in ``grounds``; a volume off the DEM gets none, and a note.
    """
    from ..terrain.zones import ground_under

    for v in zone.volumes:
        if Reference.AGL not in (v.layer.lower_ref, v.layer.upper_ref):
            continue
        lo, hi = ground_under(terrain, v.shapes)
        if math.isfinite(lo) and math.isfinite(hi):
            grounds[id(v)] = (lo - home_m, hi - home_m)
        else:
            notes.append(
                f"zone {zone.identifier}: off the DEM, its AGL limits taken at home's ground"
            )


def _check_bands(zone: UasZone, flight: Flight, grounds: dict[int, tuple[float, float]]) -> None:
    """Refuse a volume whose upper limit lies below its lower one at the home's ground.

    With both limits from one reference the reader refuses that already; an upper limit AGL
    below a lower one AMSL shows only against the ground's height.
    """
    for v in zone.volumes:
        lo, hi = band_above_home(v.layer, flight.home_amsl_m, grounds.get(id(v)))
        if hi < lo:
            raise MissionError(
                f"zone {zone.identifier}" + (f" ({zone.source})" if zone.source else ""),
                f"its band {v.layer.describe()} is upside down at the home's ground "
                f"({flight.home_amsl_m:g} m AMSL): {hi:g} m above home at the top, {lo:g} m at "
                "the bottom",
                "correct the zone's limits or its references",
            )


def _decide(zone: UasZone, flight: Flight, grounds: dict[int, tuple[float, float]]) -> ZoneDecision:
    kind = zone.restriction.value
    if zone.restriction is Restriction.NO_RESTRICTION:
        return ZoneDecision(zone, False, f"{kind}: never blocks")
    if zone.restriction is Restriction.USPACE:
        return ZoneDecision(zone, False, f"{kind}: U-space airspace, reported, not blocked")
    if zone.restriction is Restriction.REQ_AUTHORIZATION and zone.identifier in flight.authorised:
        return ZoneDecision(zone, False, f"{kind}: authorised (--authorised)")
    if zone.restriction is Restriction.CONDITIONAL and flight.accept_conditional:
        return ZoneDecision(zone, False, f"{kind}: conditions accepted (--accept-conditional)")
    active = active_window(zone, flight.window)
    if active is None:
        return ZoneDecision(zone, False, f"{kind}: not active during the flight ({summary(zone)})")
    when = "permanent" if not zone.periods else f"active {describe(active)}"
    lo, hi = flight.band_m
    hits = [v for v in zone.volumes if _overlaps(v.layer, flight, grounds.get(id(v)))]
    bands = ", ".join(_band(v.layer, flight, grounds.get(id(v))) for v in zone.volumes)
    if not hits:
        return ZoneDecision(
            zone,
            False,
            f"{kind}, {when}, but its band {bands} misses the flight band {lo:g}–{hi:g} m above home",
        )
    shown = ", ".join(
        v.layer.describe() if id(v) not in grounds else _band(v.layer, flight, grounds[id(v)])
        for v in hits
    )
    missed = [_band(v.layer, flight, grounds.get(id(v))) for v in zone.volumes if v not in hits]
    rest = f" (band {', '.join(missed)} does not)" if missed else ""
    return ZoneDecision(
        zone, True, f"{kind}, {when}, band {shown} meets the flight band{rest}", tuple(hits)
    )


def band_above_home(
    layer: Layer, home_amsl_m: float, ground_m: tuple[float, float] | None = None
) -> tuple[float, float]:
    """A layer's limits as heights above the home's ground, metres, widened where unsure.

    Parameters
    ----------
    layer
        The limits and their references.
    home_amsl_m
        The home's altitude above mean sea level, metres.
    ground_m
        The lowest and highest ground under the volume, metres above home (from a DEM): an
        AGL floor stands on the lowest, an AGL ceiling on the highest. ``None``: at home's.

    Returns
    -------
    tuple of float
        ``(lower, upper)``; ``-inf`` / ``inf`` where there is no limit.
    """
    n_low, n_high = GEOID_UNDULATION_M

    def height(v: float | None, ref: Reference, lower: bool) -> float:
        if v is None:
            return -math.inf if lower else math.inf
        if ref is Reference.AGL:
            return v + (0.0 if ground_m is None else ground_m[0 if lower else 1])
        if ref is Reference.AMSL:
            return v - home_amsl_m
        # Ellipsoid height h = H + N: the lowest H for a lower limit, the highest for an upper.
        return v - (n_high if lower else n_low) - home_amsl_m

    return height(layer.lower_m, layer.lower_ref, True), height(
        layer.upper_m, layer.upper_ref, False
    )


def _band(layer: Layer, flight: Flight, ground_m: tuple[float, float] | None) -> str:
    """A layer as given, and as metres above home where its reference is not AGL in metres."""
    text = layer.describe()
    agl = layer.lower_ref is layer.upper_ref is Reference.AGL
    if layer.uom == "m" and agl and ground_m is None:
        return text
    lo, hi = band_above_home(layer, flight.home_amsl_m, ground_m)
    return f"{text} = {lo:.0f}–{hi:.0f} m above home"


def _overlaps(layer: Layer, flight: Flight, ground_m: tuple[float, float] | None) -> bool:
    lo, hi = band_above_home(layer, flight.home_amsl_m, ground_m)
    f_lo, f_hi = flight.band_m
    return lo <= f_hi and f_lo <= hi


def _local(shape: GeoZone, frame: LocalFrame) -> Polygon:
    if isinstance(shape, GeoCircle):
        return circle(frame.point_to_local(shape.center), shape.radius_m, outside=True)
    return Polygon(frame.to_local(np.asarray(shape, dtype=np.float64)))


def _area(mission: Mission, frame: LocalFrame) -> BaseGeometry:
    parts = [_local(r, frame) for r in mission.fence]
    parts += [_local(c, frame) for c in mission.fence_circles]
    if parts:
        return shapely.union_all(parts)
    return Workspace.from_mission(mission).fence


def _iso(t: datetime) -> str:
    return t.astimezone(UTC).isoformat().replace("+00:00", "Z")


def flight_for(
    mission: Mission,
    *,
    start: datetime | None = None,
    duration_s: float | None = None,
    margin_m: float = DEFAULT_VERTICAL_MARGIN_M,
    authorised: Sequence[str] = (),
    accept_conditional: bool = False,
) -> Flight:
    """The flight of a mission: now (UTC) unless ``start`` says, for a duration estimated first.

    Parameters
    ----------
    mission
        Gives the altitude, the home's altitude AMSL, and the straight line home → goal that
        the duration is first estimated from (:func:`estimate_duration_s`).
    start
        Take-off time (aware; default: now, UTC).
    duration_s
        Flight duration, seconds (default: estimated).
    margin_m, authorised, accept_conditional
        As :class:`Flight` has them.

    Returns
    -------
    Flight
        The flight.
    """
    if duration_s is None:
        frame = LocalFrame(*mission.frame_origin)
        straight = math.dist(frame.point_to_local(mission.home), frame.point_to_local(mission.goal))
        duration_s = estimate_duration_s(straight, mission.altitude_m)
    return Flight(
        start=datetime.now(UTC) if start is None else start,
        duration_s=duration_s,
        altitude_m=mission.altitude_m,
        margin_m=margin_m,
        home_amsl_m=mission.home_amsl_m,
        authorised=frozenset(authorised),
        accept_conditional=accept_conditional,
    )
