"""Mission value types (WGS84). No I/O here: readers live in :mod:`uav_planner.io`.

Coordinates are ``(lat, lon)`` pairs in degrees (WGS84); heights are metres.
"""

from __future__ import annotations

from dataclasses import dataclass, field

LatLon = tuple[float, float]
"""A ``(latitude, longitude)`` pair in degrees."""

Ring = tuple[LatLon, ...]
"""A polygon ring of ``(lat, lon)`` vertices, not closed (first vertex not repeated)."""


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
    """

    name: str
    home: LatLon
    goal: LatLon
    altitude_m: float = 30.0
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

    @property
    def frame_origin(self) -> tuple[float, float, float]:
        """The local frame's origin ``(lat, lon, h)``: :attr:`origin`, else home at 0 m."""
        if self.origin is not None:
            return self.origin
        return (self.home[0], self.home[1], 0.0)
