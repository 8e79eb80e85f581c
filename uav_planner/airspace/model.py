"""UAS geographical zones as values: restriction, volumes with vertical limits, applicability.

What EUROCAE ED-318 (GeoJSON) and ED-269 (JSON) describe, read by :mod:`uav_planner.io.zones`:
a zone has an identifier, a restriction type, one or more volumes (a horizontal shape and a
vertical layer each) and the periods in which it applies. No I/O and no rules here; which zones
apply to a flight is :mod:`uav_planner.airspace.rules`.

Heights are metres (feet converted when read); instants are timezone-aware datetimes.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from datetime import datetime, time, tzinfo
from enum import Enum
from typing import Any

from ..mission import GeoZone, LatLon

FEET_M = 0.3048
"""One international foot, metres."""


class Restriction(Enum):
    """ED-318 CodeZoneType (ED-269 ``restriction``, spelt REQ_AUTHORISATION there)."""

    USPACE = "USPACE"
    PROHIBITED = "PROHIBITED"
    REQ_AUTHORIZATION = "REQ_AUTHORIZATION"
    CONDITIONAL = "CONDITIONAL"
    NO_RESTRICTION = "NO_RESTRICTION"


class Reference(Enum):
    """ED-318 CodeVerticalReferenceType: what a vertical limit is measured from."""

    AGL = "AGL"
    """Above ground (or water) level."""
    AMSL = "AMSL"
    """Above mean sea level (EGM96 unless the data set names another geoid)."""
    WGS84 = "WGS84"
    """Above the WGS84 ellipsoid."""


class Event(Enum):
    """ED-318 CodeDaylightEventType: a schedule bound at a sun event on the zone's location."""

    BMCT = "BMCT"
    """Beginning of morning civil twilight (sun 6° below the horizon)."""
    SR = "SR"
    """Sunrise."""
    SS = "SS"
    """Sunset."""
    EECT = "EECT"
    """End of evening civil twilight (sun 6° below the horizon)."""


@dataclass(frozen=True)
class Layer:
    """A volume's vertical limits, metres, each with its reference.

    Attributes
    ----------
    lower_m, upper_m
        Lower and upper limit in metres above their reference; ``None`` is no limit (from the
        surface up, or without a ceiling).
    lower_ref, upper_ref
        What each limit is measured from.
    uom
        The unit the file gave (``"m"`` or ``"ft"``), for the report.
    """

    lower_m: float | None
    lower_ref: Reference
    upper_m: float | None
    upper_ref: Reference
    uom: str = "m"

    def describe(self) -> str:
        """The limits as the file gave them, e.g. ``"0–400 ft AMSL"`` or ``"50 m AGL–unlimited"``."""
        scale = FEET_M if self.uom == "ft" else 1.0

        def limit(v: float | None, ref: Reference, none: str) -> str:
            return none if v is None else f"{v / scale:g} {self.uom} {ref.value}"

        lo = limit(self.lower_m, self.lower_ref, "surface")
        hi = limit(self.upper_m, self.upper_ref, "unlimited")
        if (
            self.lower_m is not None
            and self.upper_m is not None
            and self.lower_ref is self.upper_ref
        ):
            lo = f"{self.lower_m / scale:g}"
        return f"{lo}–{hi}"


@dataclass(frozen=True)
class Volume:
    """One horizontal shape (or several, for a MultiPolygon) with one vertical layer.

    Attributes
    ----------
    shapes
        Polygons as rings of ``(lat, lon)`` (without holes: a polygon with holes is read as
        hole-free pieces whose union is it) and circles.
    layer
        The vertical limits.
    """

    shapes: tuple[GeoZone, ...]
    layer: Layer


@dataclass(frozen=True)
class DailyPeriod:
    """One entry of a weekly schedule.

    Attributes
    ----------
    days
        Weekdays it applies on, 0 = Monday … 6 = Sunday (``ANY`` is all seven).
    start, end
        A clock time (with its own UTC offset, or none: the zone's local time), a sun event, or
        ``None`` (the start or the end of the day).
    """

    days: frozenset[int]
    start: time | Event | None
    end: time | Event | None


@dataclass(frozen=True)
class Period:
    """A period of applicability: from ``start`` to ``end``, on a schedule if one is given.

    Attributes
    ----------
    start, end
        Timezone-aware bounds; ``None`` is unbounded.
    schedule
        Daily periods within the bounds; empty: all the time between them.
    """

    start: datetime | None = None
    end: datetime | None = None
    schedule: tuple[DailyPeriod, ...] = ()


@dataclass(frozen=True)
class UasZone:
    """A UAS geographical zone.

    Attributes
    ----------
    identifier
        The zone's identifier (unique within its data set).
    restriction
        Its restriction type.
    volumes
        Its volumes: one per geometry (a GeometryCollection gives several bands).
    periods
        When it applies; empty: permanently.
    local_tz
        The time zone that clock times without a UTC offset, and the days of sun-event
        schedules, are read in.
    location
        A point of the zone ``(lat, lon)``: where sun events are computed.
    name, country, variant
        As published (``name`` in its first language).
    reasons
        ED-318 CodeZoneReasonType values.
    source
        The file it was read from and its format, e.g. ``"zones.geojson (ED-318)"``.
    extra
        Members of the zone this package does not use, kept as read.
    """

    identifier: str
    restriction: Restriction
    volumes: tuple[Volume, ...]
    periods: tuple[Period, ...]
    local_tz: tzinfo
    location: LatLon
    name: str = ""
    country: str = ""
    variant: str = "COMMON"
    reasons: tuple[str, ...] = ()
    source: str = ""
    extra: Mapping[str, Any] = field(default_factory=dict, compare=False)
