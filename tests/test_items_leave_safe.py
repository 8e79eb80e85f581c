"""Every item list that leaves the program is inside the fence and out of every zone (WGS84).

Random missions and zones go through each front end that sends or writes items: the CLI's
writers (``write_mission`` to ``.plan`` and ``.waypoints``, read back), the API's upload
(``upload_plan`` to a vehicle that records what it is sent) and the replanner (``Replan.items``,
as the MAVProxy module uploads them). An oracle that shares no code with the package judges
what came out: the items and zones converted by :mod:`wgs84_oracle` into a tangent frame at the
fence's centre (not the mission's origin), and shapely on each leg. A front end may refuse (a
typed error, nothing leaves); whatever does leave must pass.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import hypothesis.strategies as st
import numpy as np
import pytest
from hypothesis import HealthCheck, assume, event, given, settings
from shapely.geometry import LineString, Point, Polygon
from wgs84_oracle import enu

import uav_planner as up
from uav_planner.errors import MissionError, PlanningError
from uav_planner.geometry.frames import LocalFrame
from uav_planner.io.qgc_plan import read_plan_items
from uav_planner.io.wpl import read_wpl
from uav_planner.mavlink.upload import upload_plan
from uav_planner.mission import FinalAction, Flavour, GeoCircle, LatLon, Mission, MissionItem, Ring
from uav_planner.vocabulary import Command, MissionType

TOL_M = 0.02
"""What the oracle forgives, metres: the 1e-7° rounding of MISSION_ITEM_INT (about 1 cm)."""

PLANNER = up.Planner("shortest", seed=0)


def _oracle(
    mission: Mission,
    items: Sequence[MissionItem],
    *,
    zones: Sequence[Ring | GeoCircle] = (),
    start: LatLon | None = None,
    current: int = 0,
) -> None:
    """Assert that each leg ``items`` fly keeps the clearance inside the fence and off each zone."""
    ring0 = np.asarray(mission.fence[0], dtype=np.float64)
    # The fence's middle, its longitudes unwrapped from its first vertex's: a fence across 180°
    # must not put the tangent plane on the far side of the Earth (a mean longitude near 0).
    lat0 = float(np.mean(ring0[:, 0]))
    lon0 = ring0[0, 1] + float(np.mean((ring0[:, 1] - ring0[0, 1] + 180.0) % 360.0 - 180.0))

    def xy(points: Any) -> np.ndarray:
        ll = np.asarray(points, dtype=np.float64).reshape(-1, 2)
        return enu(ll[:, 0], ll[:, 1], float(lat0), float(lon0), 0.0)

    positioned = [(it.lat, it.lon) for it in items if it.has_position]
    track = ([start] if start is not None else []) + [
        (it.lat, it.lon) for it in items[current:] if it.has_position
    ]
    if any(it.command == Command.NAV_RETURN_TO_LAUNCH for it in items):
        track.append(positioned[0])  # home, where the take-off is
    path = xy(track)
    legs = [LineString(path[i : i + 2]) for i in range(len(path) - 1)] or [Point(path[0])]
    c = mission.clearance_m
    fence = Polygon(xy(mission.fence[0]))
    rings = [Polygon(xy(r)) for r in (*mission.no_fly, *(z for z in zones if isinstance(z, tuple)))]
    circles = [*mission.no_fly_circles, *(z for z in zones if isinstance(z, GeoCircle))]
    for k, leg in enumerate(legs):
        assert fence.covers(leg), f"leg {k} leaves the fence"
        assert fence.exterior.distance(leg) >= c - TOL_M, f"leg {k} within the fence's clearance"
        for ring in rings:
            assert ring.distance(leg) >= c - TOL_M, f"leg {k} within a zone's clearance"
        for circle in circles:
            centre = Point(xy(circle.center)[0])
            assert centre.distance(leg) >= circle.radius_m + c - TOL_M, f"leg {k}: a circle"


@st.composite
def missions(draw: st.DrawFn) -> Mission:
    """A fence of 300 m to 1.5 km anywhere on Earth, 1 to 4 zones in it, home and goal.

    The local frame's origin is home, or (as a local map's may be) up to 700 km east and north
    of the fence, where the readers still take it: a frame error there shows in the items.
    """
    lat0 = draw(st.floats(-85.0, 85.0))
    lon0 = draw(st.floats(-180.0, 180.0, exclude_max=True))
    frame = LocalFrame(lat0, lon0)
    w, h = draw(st.floats(300.0, 1500.0)), draw(st.floats(300.0, 1500.0))

    def geo(x: float, y: float) -> LatLon:
        lat, lon = frame.to_geo(np.array([x, y]))
        return float(lat), float((lon + 180.0) % 360.0 - 180.0)

    def inside() -> tuple[float, float]:
        return draw(st.floats(0.05, 0.95)) * w, draw(st.floats(0.05, 0.95)) * h

    rings: list[Ring] = []
    circles: list[GeoCircle] = []
    for _ in range(draw(st.integers(1, 4))):
        x, y = inside()
        size = draw(st.floats(10.0, 0.15 * min(w, h)))
        if draw(st.booleans()):
            circles.append(GeoCircle(geo(x, y), size))
        else:
            rings.append(tuple(geo(x + dx, y + dy) for dx, dy in _square(size)))
    far = st.floats(-700_000.0, 700_000.0)
    dx, dy = draw(st.one_of(st.tuples(st.just(0.0), st.just(0.0)), st.tuples(far, far)))
    return Mission(
        origin=None if dx == dy == 0 else (*geo(dx, dy), 0.0),
        name="property",
        home=geo(*inside()),
        goal=geo(*inside()),
        clearance_m=draw(st.sampled_from([0.0, 2.0, 7.5])),
        fence=(tuple(geo(x, y) for x, y in [(0, 0), (w, 0), (w, h), (0, h)]),),
        no_fly=tuple(rings),
        no_fly_circles=tuple(circles),
    )


def _square(size: float) -> list[tuple[float, float]]:
    return [(-size, -size), (size, -size), (size, size), (-size, size)]


def _plan(mission: Mission) -> up.PlanResult:
    """The exact planner's route for ``mission``; examples whose home or goal is blocked are skipped."""
    try:
        result = PLANNER.plan(mission)
    except MissionError:
        assume(False)
        raise
    assert result.success, "the exact planner finds a route whenever home and goal are free"
    return result


FINALS = st.sampled_from(list(FinalAction))
FLAVOURS = st.sampled_from(list(Flavour))
SLOW = settings(max_examples=25, suppress_health_check=[HealthCheck.filter_too_much])


@SLOW
@given(mission=missions(), final=FINALS, flavour=FLAVOURS)
def test_what_the_writers_write_is_inside_the_fence_and_out_of_every_zone(
    tmp_path_factory: pytest.TempPathFactory, mission: Mission, final: FinalAction, flavour: Flavour
) -> None:
    result = _plan(mission)
    out = tmp_path_factory.mktemp("w")
    for suffix in (".waypoints", ".plan"):
        path = out / f"route{suffix}"
        try:
            up.write_mission(path, result, style=up.RouteStyle(final_action=final, flavour=flavour))
        except PlanningError:
            # Refused, and nothing written: only an RTL whose straight way home crosses a zone.
            assert final is FinalAction.RTL and not path.exists()
            event("write refused: RTL through a zone")
            continue
        event(f"{suffix} written")
        items = read_wpl(path) if suffix == ".waypoints" else read_plan_items(path)[0]
        _oracle(mission, items)


class _Recorder:
    """A vehicle that takes every upload and records it."""

    def __init__(self, flavour: Flavour) -> None:
        self.flavour = flavour
        self.target = (1, 1)
        self.sent: dict[int, list[MissionItem]] = {}

    def upload(self, batch: Sequence[MissionItem], mission_type: int, **_: Any) -> None:
        self.sent[mission_type] = list(batch)

    def texts_since(self, since: float) -> list[str]:
        return []


@SLOW
@given(mission=missions(), final=FINALS, flavour=FLAVOURS)
def test_what_the_api_uploads_is_inside_the_fence_and_out_of_every_zone(
    mission: Mission, final: FinalAction, flavour: Flavour
) -> None:
    result = _plan(mission)
    vehicle = _Recorder(flavour)
    try:
        upload_plan(vehicle, result, style=up.RouteStyle(final))  # type: ignore[arg-type]
    except PlanningError:
        assert final is FinalAction.RTL and not vehicle.sent
        event("upload refused: RTL through a zone")
        return
    event("uploaded")
    _oracle(mission, vehicle.sent[MissionType.MISSION])


@SLOW
@given(
    mission=missions(),
    flavour=FLAVOURS,
    along=st.floats(0.1, 0.9),
    ahead=st.floats(0.0, 0.5),
    radius=st.floats(3.0, 40.0),
)
def test_what_the_replanner_sends_is_inside_the_fence_and_out_of_every_zone(
    mission: Mission, flavour: Flavour, along: float, ahead: float, radius: float
) -> None:
    # In flight, `along` of the way along its route, the vehicle meets a new zone `ahead`
    # further on: the replanner's items (what the MAVProxy module uploads) must avoid it too.
    r = up.Replanner(mission, PLANNER, style=up.RouteStyle(FinalAction.LAND))
    first = r.replan(mission.home, airborne=False, flavour=flavour)
    assume(isinstance(first, up.Replan))
    assert isinstance(first, up.Replan)
    _oracle(mission, first.items)
    path = first.path
    cum = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(path, axis=0).T))])
    here_xy = np.array([np.interp(along * cum[-1], cum, path[:, k]) for k in range(2)])
    zone_xy = np.array(
        [np.interp(min(along + ahead, 1.0) * cum[-1], cum, path[:, k]) for k in range(2)]
    )
    frame = r.workspace.frame
    here = tuple(float(v) for v in frame.to_geo(here_xy))
    zone = GeoCircle(tuple(float(v) for v in frame.to_geo(zone_xy)), radius)  # type: ignore[arg-type]
    try:
        r.add_zone(zone)
    except MissionError:
        assume(False)
    out = r.replan(here, airborne=True, flavour=flavour)  # type: ignore[arg-type]
    if isinstance(out, up.NoRoute):
        event("no route: the safe action")
        return  # nothing is sent
    event("replanned" if out.exit is None else "replanned out of a clearance")
    # The exit leg out of a clearance is the one leg allowed inside it (check_exit's terms).
    start = None if out.exit is not None else here
    _oracle(mission, out.items, zones=[zone], start=start, current=out.current)  # type: ignore[arg-type]
    assert math.isfinite(out.length_m)


def test_the_oracle_sees_a_leg_through_a_zone() -> None:
    fence = ((47.3970, 8.5440), (47.3970, 8.5480), (47.3990, 8.5480), (47.3990, 8.5440))
    zone = GeoCircle((47.3980, 8.5460), 20.0)
    mission = Mission("m", (47.3980, 8.5445), (47.3980, 8.5475), fence=(fence,))
    straight = up.route_items(
        [mission.home, mission.goal], mission, style=up.RouteStyle(flavour=up.Flavour.PX4)
    )
    _oracle(mission, straight)
    with pytest.raises(AssertionError, match="leg 0: a circle"):
        _oracle(mission, straight, zones=[zone])
    with pytest.raises(AssertionError, match="leaves the fence"):
        _oracle(mission, straight, start=(47.3960, 8.5445), current=1)
