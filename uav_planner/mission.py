"""Mission value types (WGS84) and the mission items a route becomes.

No I/O here: readers live in :mod:`uav_planner.io`, the MAVLink client in
:mod:`uav_planner.mavlink`.

Coordinates are ``(lat, lon)`` pairs in degrees (WGS84); heights are metres. Item positions are
integer degrees·1e7 (``x`` = latitude, ``y`` = longitude), as MISSION_ITEM_INT carries them.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum
from typing import TYPE_CHECKING

from .vocabulary import GLOBAL_FRAMES, LOCATION_COMMANDS, Autopilot, MissionType

if TYPE_CHECKING:
    from .autopilots import Conventions

LatLon = tuple[float, float]
"""A ``(latitude, longitude)`` pair in degrees."""

Ring = tuple[LatLon, ...]
"""A polygon ring of ``(lat, lon)`` vertices, not closed (first vertex not repeated)."""

DEFAULT_ALTITUDE_M = 30.0
"""Flight altitude above home when a mission or file gives none, metres."""

DEFAULT_CLEARANCE_M = 5.0
"""Clearance from every zone and the fence's edge when neither the file nor the caller gives one,
metres: ArduPilot's ``OA_MARGIN_MAX`` default (``AP_OAPathPlanner``), so that no route touches a
zone by default."""


@dataclass(frozen=True)
class GeoCircle:
    """A circle on the ground.

    Attributes
    ----------
    center
        Centre ``(lat, lon)`` in degrees.
    radius_m
        Radius in metres.
    """

    center: LatLon
    radius_m: float


GeoZone = Ring | GeoCircle
"""A zone in WGS84: a polygon ring of ``(lat, lon)`` or a circle (the local-metres one is
:data:`uav_planner.geometry.zones.Zone`)."""


@dataclass(frozen=True)
class Entry:
    """One item of the user's mission, as the file gave it.

    Attributes
    ----------
    item
        The item as it is uploaded (MISSION_ITEM_INT content). A DO_JUMP's ``param1`` is the
        0-based index of its target in :attr:`Mission.entries` (each format's numbering is
        converted on reading and writing).
    label
        Where the file holds it, for messages (``"mission.items[3]"``, ``"line 5"``); ``""`` for
        a waypoint the planner inserted.
    raw
        The file's own text of the item (the JSON of a ``.plan`` SimpleItem, a WPL row), written
        back as it was when the item is kept; ``None`` when there is none.
    altitude_mode
        QGroundControl's ``AltitudeMode`` (1 relative, 2 AMSL, 3 calculated above terrain,
        4 terrain frame), where a ``.plan`` gave it.
    altitude
        QGroundControl's ``Altitude``: the height in that mode, metres (with mode 3 the item's
        ``z`` may be unset: QGC computes it from terrain data).
    group
        Index into :attr:`Mission.complex_items` of the survey or scan the item was generated
        by; ``None`` for a simple item.
    """

    item: MissionItem
    label: str = ""
    raw: str | None = None
    altitude_mode: int | None = None
    altitude: float | None = None
    group: int | None = None


@dataclass(frozen=True)
class ComplexItem:
    """A QGroundControl complex item (survey, corridor scan, structure scan, landing pattern).

    Attributes
    ----------
    kind
        Its ``complexItemType`` (``"survey"``, ``"CorridorScan"``, ``"StructureScan"``,
        ``"fwLandingPattern"``, ``"vtolLandingPattern"``).
    label
        Where the file holds it (``"mission.items[4]"``).
    raw
        Its JSON text, written back as it was while none of its items changed.
    replanned
        Whether its items are not its own ``Items`` but the simple items this package planned
        in its place around the zones (a ``.plan``'s ``uavPlanner.surveys``, read back): it is
        then always written as those simple items, its ``raw`` kept in that key again.
    """

    kind: str
    label: str
    raw: str
    replanned: bool = False


@dataclass(frozen=True)
class MissionInfo:
    """What a mission file says of the vehicle and of itself.

    Attributes
    ----------
    format
        ``"plan"``, ``"wpl"``, ``"geojson"``, ``"local"`` (``""``: made in code).
    firmware_type
        MAV_AUTOPILOT the file was made for (``.plan`` ``firmwareType``: 3 ArduPilot, 12 PX4).
    vehicle_type
        MAV_TYPE (``.plan`` ``vehicleType``: 1 fixed wing, 2 quadrotor, 19–22 VTOL …).
    cruise_speed_m_s, hover_speed_m_s
        The file's cruise and hover speeds, metres per second.
    doc
        The input ``.plan``'s JSON text, so that a written plan keeps the keys this package does
        not use; ``None`` for other formats.
    home_row
        A WPL file's home row (row 0) as written, ``None`` when it had none.
    notes
        What the reader changed in reading, one line each (items read in file order despite
        their numbers, a home row added …): reported with the plan, never silent.
    """

    format: str = ""
    firmware_type: int | None = None
    vehicle_type: int | None = None
    cruise_speed_m_s: float | None = None
    hover_speed_m_s: float | None = None
    doc: str | None = None
    home_row: str | None = None
    notes: tuple[str, ...] = ()


@dataclass(frozen=True)
class Mission:
    """A planning request in WGS84.

    Attributes
    ----------
    name
        A short human name.
    home
        Start and home position ``(lat, lon)``, degrees.
    goal
        Goal position ``(lat, lon)``, degrees.
    altitude_m
        Flight altitude above home, metres.
    clearance_m
        Minimum distance kept from every no-fly zone and from the fence, metres.
    fence
        Inclusion polygons; the flyable area is their union (with :attr:`fence_circles`).
    no_fly
        Exclusion polygons, convex or concave.
    fence_circles, no_fly_circles
        Inclusion and exclusion circles.
    origin
        ``(lat, lon, h)`` of the local ENU frame's origin (degrees, metres). For files from a
        ground station this is home; a local-frame map keeps its nominal origin so that its
        metres survive the round trip unchanged.
    home_amsl_m
        Home altitude above mean sea level, metres (from ``plannedHomePosition``; 0 if unknown).
    rally
        Rally points ``(lat, lon, alt_m above home)``.
    category
        Benchmark category (``"sparse"``, ``"medium"``, ``"dense"``) when known, else ``""``.
    local_frame
        Whether the mission came in local metres (a local map): messages then name points in
        metres rather than latitude/longitude.
    entries
        The user's mission items in order (home is :attr:`home`, never an entry). Empty for a
        start-and-goal request (a local map, GeoJSON, a ``.plan`` with this package's
        ``uavPlanner`` key, or ``--goal``): that is a two-position mission from home to
        :attr:`goal`.
    complex_items
        The complex items that :attr:`entries` name by ``group``.
    info
        The file's format, firmware and vehicle type and speeds.
    clearance_source
        Where :attr:`clearance_m` came from: ``"file"``, ``"caller"`` or ``"default"`` (the
        :data:`DEFAULT_CLEARANCE_M`).
    """

    name: str
    home: LatLon
    goal: LatLon
    altitude_m: float = DEFAULT_ALTITUDE_M
    clearance_m: float = 0.0
    fence: tuple[Ring, ...] = ()
    no_fly: tuple[Ring, ...] = ()
    fence_circles: tuple[GeoCircle, ...] = ()
    no_fly_circles: tuple[GeoCircle, ...] = ()
    origin: tuple[float, float, float] | None = None
    home_amsl_m: float = 0.0
    rally: tuple[tuple[float, float, float], ...] = field(default=())
    category: str = ""
    local_frame: bool = False
    entries: tuple[Entry, ...] = ()
    complex_items: tuple[ComplexItem, ...] = ()
    info: MissionInfo = field(default=MissionInfo())
    clearance_source: str = "file"

    @property
    def items(self) -> tuple[MissionItem, ...]:
        """The mission items of :attr:`entries`, in order."""
        return tuple(e.item for e in self.entries)

    @property
    def frame_origin(self) -> tuple[float, float, float]:
        """The local frame's origin ``(lat, lon, h)``: :attr:`origin`, else home at 0 m."""
        if self.origin is not None:
            return self.origin
        return (self.home[0], self.home[1], 0.0)


class Flavour(Enum):
    """An autopilot, by its conventions (:attr:`conventions`): ArduPilot or PX4."""

    PX4 = "px4"
    ARDUPILOT = "ardupilot"

    @property
    def conventions(self) -> Conventions:
        """The autopilot's item layout, storage, read-back rules and failed-upload state."""
        from .autopilots import conventions

        return conventions(self)

    @property
    def autopilot(self) -> Autopilot:
        """The MAV_AUTOPILOT a vehicle of this flavour sends in its heartbeat."""
        return self.conventions.autopilot

    @classmethod
    def of_autopilot(cls, autopilot: int) -> Flavour:
        """The flavour of a heartbeat's MAV_AUTOPILOT: ArduPilot, else PX4's conventions."""
        return cls.ARDUPILOT if autopilot == cls.ARDUPILOT.autopilot else cls.PX4


DEFAULT_FLAVOUR = Flavour.ARDUPILOT
"""The conventions used where none is given, by the API, the command line and the simulator alike:
ArduPilot's. A written ``.waypoints`` (QGC WPL 110) then has home at row 0 as that format means,
and the simulator checks the stricter conventions (item 0 home, the take-off AUTO needs). Uploads
follow the vehicle's heartbeat, whatever this is."""


class FinalAction(Enum):
    """What the vehicle does at the end of the route."""

    LAND = "land"
    RTL = "rtl"
    LOITER = "loiter"


@dataclass(frozen=True)
class MissionItem:
    """One mission item, as carried by MISSION_ITEM_INT.

    The ids are ints: a :class:`~uav_planner.vocabulary.Command`,
    :class:`~uav_planner.vocabulary.Frame` or :class:`~uav_planner.vocabulary.MissionType` member
    where this package made the item, any value where a vehicle or a file gave it.

    Attributes
    ----------
    command
        MAV_CMD id.
    frame
        MAV_FRAME id.
    x, y
        Latitude and longitude in degrees·1e7 (positions), else as the command defines.
    z
        Altitude in metres in ``frame`` (relative to home for ``GLOBAL_RELATIVE_ALT_INT``).
    param1, param2, param3, param4
        Command parameters (NaN where unused).
    autocontinue
        Whether the vehicle goes on to the next item by itself.
    mission_type
        MAV_MISSION_TYPE: mission, fence or rally.
    """

    command: int
    frame: int
    x: int = 0
    y: int = 0
    z: float = 0.0
    param1: float = 0.0
    param2: float = 0.0
    param3: float = 0.0
    param4: float = 0.0
    autocontinue: bool = True
    mission_type: int = MissionType.MISSION

    @property
    def lat(self) -> float:
        """Latitude, degrees."""
        return self.x / 1e7

    @property
    def lon(self) -> float:
        """Longitude, degrees."""
        return self.y / 1e7

    @property
    def has_position(self) -> bool:
        """Whether x/y are a latitude and longitude the vehicle flies to: the one definition.

        A NAV command with a location (:data:`~uav_planner.vocabulary.LOCATION_COMMANDS`:
        waypoints, loiters, take-off and landing, VTOL's, splines …) in a global frame, the INT
        ones or the float ones ArduPilot reads items back in. ``(0, 0)`` means "no position"
        (how ``null``/NaN coordinates are stored, and a LAND "here").
        """
        return (
            self.command in LOCATION_COMMANDS
            and self.frame in GLOBAL_FRAMES
            and not (self.x == 0 and self.y == 0)
        )


def deg_e7(value: float) -> int:
    """Degrees to the int32 degrees·1e7 of MISSION_ITEM_INT (rounded to nearest)."""
    return round(value * 1e7)
