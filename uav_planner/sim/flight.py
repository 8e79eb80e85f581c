"""Check a flown mission: against its environment, the ground, and the area its photos cover."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import shapely
from numpy.typing import NDArray
from shapely.geometry.base import BaseGeometry

from ..planning.photos import covered_by

if TYPE_CHECKING:
    from ..geometry.frames import LocalFrame
    from ..geometry.workspace import Workspace
    from ..mavlink.client import FlightLog
    from ..planning.camera import CameraCalc
    from ..terrain.model import Terrain
    from .camera import Photo


@dataclass(frozen=True)
class FlightCheck:
    """Where a vehicle flew, and whether every leg of it stayed in free space.

    Attributes
    ----------
    track
        ``(N, 2)`` streamed positions in the workspace's local frame, metres (x east, y north).
    flown_m
        Length of the track, metres.
    reached
        Mission item numbers from MISSION_ITEM_REACHED, in the order received.
    violations
        Indices of the legs of ``track`` (leg ``i`` joins positions ``i`` and ``i + 1``) that
        leave the fence or enter a buffered no-fly zone.
    """

    track: NDArray[np.float64]
    flown_m: float
    reached: tuple[int, ...]
    violations: tuple[int, ...]

    @property
    def ok(self) -> bool:
        """True when no leg of the track leaves free space."""
        return not self.violations


def check_flight(flight: FlightLog, ws: Workspace) -> FlightCheck:
    """Check every leg between consecutive streamed positions against the free space.

    Parameters
    ----------
    flight
        What the vehicle streamed (latitude and longitude in degrees; altitude is not checked).
    ws
        The environment the route was planned in; its frame converts degrees to local metres.

    Returns
    -------
    FlightCheck
        The track in local metres, its length, the items reached and the legs that left free
        space (checked exactly, with shapely, by :meth:`Workspace.path_violations`).
    """
    track = ws.frame.to_local(flight.positions[:, :2]).reshape(-1, 2)
    flown = float(np.hypot(*np.diff(track, axis=0).T).sum())
    bad = ws.path_violations(track) if len(track) else []
    return FlightCheck(track, flown, tuple(flight.reached), tuple(bad))


GROUND_CONTACT_M = 0.5
"""How far below the DEM's surface a position must be to count as a ground strike, metres: a
vehicle standing on the ground reads about 0 m, give or take its barometer's noise."""

SAMPLES_PER_SEGMENT = 8
"""Points checked between two streamed positions (the ground may rise between them)."""


@dataclass(frozen=True)
class GroundCheck:
    """Where a flight met the ground, or left the height band, over a DEM.

    Attributes
    ----------
    strikes
        Indices of the segments of the track (segment ``i`` joins positions ``i`` and
        ``i + 1``) that pass more than :data:`GROUND_CONTACT_M` below the DEM's surface.
    breaches
        Indices of the segments, between the first position at ``min_agl_m`` and the last, that
        leave the band ``min_agl_m``–``max_agl_m`` above the surface (take-off and landing
        climb and descend through it on purpose).
    lowest_agl_m, highest_agl_m
        Lowest and highest height above the surface in that part of the flight, metres.
    """

    strikes: tuple[int, ...]
    breaches: tuple[int, ...]
    lowest_agl_m: float
    highest_agl_m: float

    @property
    def ok(self) -> bool:
        """True with no ground strike and no band breach."""
        return not self.strikes and not self.breaches


def check_ground(
    flight: FlightLog,
    terrain: Terrain,
    home_amsl_m: float,
    min_agl_m: float = 0.0,
    max_agl_m: float = float("inf"),
) -> GroundCheck:
    """Check a flown track against the ground: strikes, and the height band in cruise.

    Parameters
    ----------
    flight
        What the vehicle streamed: latitude, longitude (degrees) and altitude above home (m).
    terrain
        The DEM.
    home_amsl_m
        The ground at home, metres AMSL (what the altitudes above home are counted from).
    min_agl_m, max_agl_m
        The height band above the surface, metres.

    Returns
    -------
    GroundCheck
        The segments that hit the ground or left the band. Positions off the DEM count as
        breaches (nothing says they are clear).
    """
    pos = flight.positions
    if len(pos) < 2:
        return GroundCheck((), (), float("nan"), float("nan"))
    f = np.linspace(0.0, 1.0, SAMPLES_PER_SEGMENT + 1)
    a, b = pos[:-1, None, :], pos[1:, None, :]
    pts = a + f[None, :, None] * (b - a)  # (segments, samples, 3)
    ground = terrain.heights_at(pts[..., 0], pts[..., 1])
    agl = home_amsl_m + pts[..., 2] - ground
    strikes = np.flatnonzero(np.any(agl < -GROUND_CONTACT_M, axis=1))
    up = np.flatnonzero(
        home_amsl_m + pos[:, 2] - terrain.heights_at(pos[:, 0], pos[:, 1]) >= min_agl_m
    )
    if not len(up):
        return GroundCheck(tuple(int(i) for i in strikes), (), float("nan"), float("nan"))
    cruise = agl[up[0] : up[-1]]
    bad = ~np.isfinite(cruise) | (cruise < min_agl_m - 1e-6) | (cruise > max_agl_m + 1e-6)
    breaches = up[0] + np.flatnonzero(np.any(bad, axis=1))
    finite = cruise[np.isfinite(cruise)]
    return GroundCheck(
        tuple(int(i) for i in strikes),
        tuple(int(i) for i in breaches),
        float(finite.min()) if len(finite) else float("nan"),
        float(finite.max()) if len(finite) else float("nan"),
    )


@dataclass(frozen=True)
class PhotoCheck:
    """How much of a survey's free area the photos a flight took cover.

    Attributes
    ----------
    count
        Photos taken.
    coverage
        Fraction of the free area inside the union of their footprints.
    covered
        That union, local metres of the frame checked in.
    """

    count: int
    coverage: float
    covered: BaseGeometry


def check_photos(
    photos: Sequence[Photo], camera: CameraCalc, free: BaseGeometry, frame: LocalFrame
) -> PhotoCheck:
    """The coverage of ``free`` by the footprints of the photos taken, as a survey's is measured.

    Each photo sees the camera's footprint (:class:`~uav_planner.planning.camera.CameraCalc`:
    side across, frontal along the heading) scaled to the height it was taken at, over flat
    ground; all are taken as at the lowest height of any (the smallest footprint), so the
    figure never overstates. The union is that of
    :func:`~uav_planner.planning.photos.covered_by`, the planner's own measure, with every photo
    a rectangle of its own.

    Parameters
    ----------
    photos
        What the vehicle took (:meth:`~uav_planner.sim.vehicle.SimVehicle.photos`).
    camera
        The survey's camera; its ``distance_to_surface_m`` is the height its footprint is for.
    free
        The free survey area (:attr:`~uav_planner.planning.survey.SurveyResult.free`), metres
        of ``frame``.
    frame
        The local frame of ``free``.

    Returns
    -------
    PhotoCheck
        Count, coverage (0 without photos or below the ground) and the covered area.
    """
    if not photos or free.area <= 0:
        return PhotoCheck(len(photos), 0.0, shapely.Polygon())
    scale = min(p.alt_m for p in photos) / camera.distance_to_surface_m
    if scale <= 0:
        return PhotoCheck(len(photos), 0.0, shapely.Polygon())
    xy = frame.to_local(np.asarray([(p.lat, p.lon) for p in photos], dtype=np.float64))
    shots = [(xy[k], math.radians(90.0 - p.heading_deg), -1) for k, p in enumerate(photos)]
    covered = covered_by(
        shots, [], camera.footprint_side_m * scale, camera.footprint_frontal_m * scale
    )
    share = float(shapely.intersection(covered, free).area / free.area)
    return PhotoCheck(len(photos), share, covered)
