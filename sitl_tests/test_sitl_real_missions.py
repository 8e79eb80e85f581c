"""Real users' missions, zones laid across their legs, routed and flown in the simulator: 0 breaches.

Each mission is read from the corpus (``tests/data/real/``), planned for the vehicle's autopilot
(its firmware type set to the personality's, as ``--flavour`` does: where a take-off climbs, which
count repeats a jump forever), gets square no-fly zones across its longest legs
(:func:`~uav_planner.bench.corpus.zones_across`), is routed around them with the shortest
planner, uploaded with :func:`~uav_planner.mavlink.upload.upload_mission` (mission, fence,
rally, each verified) to a simulated ArduPilot or PX4 vehicle, and flown to its end (or for two
passes of a loop that repeats forever). The streamed track must enter no zone and stay inside
the planning area (the route's workspace at clearance 0; touching is ruled out by the strictly
positive distance asserted after), keep at least the clearance less the acceptance radius the
vehicle turns within, and reach the user's items in the order their jumps fly them.
"""

from __future__ import annotations

from dataclasses import replace
from functools import cache

import numpy as np
import pytest
import shapely
from shapely.geometry import LineString
from sitl_helpers import ROOT, MakeSim, fly_mission

from uav_planner.bench.corpus import zones_across
from uav_planner.geometry.frames import LocalFrame
from uav_planner.geometry.workspace import RouteError, Workspace
from uav_planner.io import read_mission
from uav_planner.mavlink.discovery import connect
from uav_planner.mavlink.upload import upload_mission
from uav_planner.mission import Entry, Flavour, Mission
from uav_planner.planning.missions import MissionRoute, route_mission
from uav_planner.planning.planners import Planner
from uav_planner.sim.flight import check_flight
from uav_planner.track import jump_target, repeats_forever
from uav_planner.vocabulary import NAV_LAST, Command

REAL = ROOT / "tests" / "data" / "real"
MISSIONS = {
    # QGC plan (ArduPilot), camera trigger distance items, RTL.
    "camera-rtl": "plan/flypaw__aerpaw_corridor.plan",
    # Mission Planner file: four speed changes, RTL.
    "speeds-rtl": "wpl/ardupilot__DO_CHANGE_SPEED_mission.txt",
    # Splines (flown straight), a DO_JUMP repeated twice, a landing.
    "splines-jump-2": "wpl/ardupilot__copter_spline_mission.txt",
    # CONDITION_YAW, LOITER_TIME where it stands, a DO_JUMP repeated once, RTL.
    "yaw-loiter-jump-1": "wpl/ardupilot__copter_mission.txt",
    # A jump that repeats forever mid-mission (the rest is never reached), LOITER_TURNS.
    "forever-loop": "wpl/qgc__MissionPlanner.waypoints.txt",
    # PX4 VTOL plan (vehicleType 20): VTOL_TAKEOFF 155 m from home, VTOL_LAND.
    "px4-vtol": "plan/PX4__vtol_mission_allmend.plan",
    # QuadPlane: VTOL_TAKEOFF, a jump back to it repeated once, DO_LAND_START, VTOL_LAND.
    "quadplane-jump": "wpl/ardupilot__CMAC-VTOL-ccw.txt",
    # WPL numbered from 1 with no home row: DO_SET_HOME, a speed, LOITER_TO_ALT, a landing.
    "wpl-from-1": "wpl/HF-LOCUST-WASP__hola.waypoints",
}
ZONES = 3
"""Zones laid across each mission's longest legs."""
ACCEPTANCE_M = 2.0
"""The vehicle's acceptance radius (it turns for the next waypoint within it), metres."""
FLOWN_NAV_ITEMS = 2
"""A loop that repeats forever is followed for this many times its user's NAV items (two passes)."""
_ENDS = frozenset(
    {Command.NAV_LAND, Command.NAV_RETURN_TO_LAUNCH, Command.NAV_LOITER_UNLIM, 85}  # 85 VTOL_LAND
)


def for_autopilot(mission: Mission, flavour: Flavour) -> Mission:
    """``mission`` as planned for ``flavour``'s vehicle (its firmware type, as ``--flavour``)."""
    return replace(mission, info=replace(mission.info, firmware_type=flavour.autopilot))


@cache
def routed(name: str, flavour: Flavour) -> MissionRoute:
    """Mission ``name`` for ``flavour``, zones across its legs, routed (once per session)."""
    user = for_autopilot(read_mission(REAL / MISSIONS[name]), flavour)
    return route_mission(zones_across(user, ZONES), Planner("shortest"))


def flown_order(entries: tuple[Entry, ...]) -> list[int]:
    """The NAV entries of ``entries`` in the order a vehicle flies them: the test's own oracle.

    A DO_JUMP (``param1`` = target entry) jumps while it has jumped fewer times than its
    repeat count, forever for -1 or 65535 (ArduPilot's AP_Mission and PX4's navigator count
    alike, PX4's 65535 being as good as forever here); the
    flight ends at the end of the list, at a landing, RTL or unlimited loiter, or after
    :data:`FLOWN_NAV_ITEMS` times as many NAV items as the list holds (a loop that repeats
    forever).
    """
    most = FLOWN_NAV_ITEMS * sum(e.item.command <= NAV_LAST for e in entries)
    runs: dict[int, int] = {}
    out: list[int] = []
    i = 0
    while i < len(entries) and len(out) < most:
        item = entries[i].item
        target = jump_target(entries[i], len(entries))
        if target is not None:
            if repeats_forever(item) or runs.get(i, 0) < item.param2:
                runs[i] = runs.get(i, 0) + 1
                i = target
                continue
        elif item.command <= NAV_LAST:
            out.append(i)
            if item.command in _ENDS:
                break
        i += 1
    return out


def _clearances(route: MissionRoute, track: LineString) -> float:
    """The least distance from the flown ``track`` to any zone, metres."""
    assert route.workspace is not None
    return min(track.distance(zone) for zone in route.workspace.no_fly)


@pytest.mark.parametrize("flavour", [Flavour.ARDUPILOT, Flavour.PX4], ids=lambda f: f.value)
@pytest.mark.parametrize("name", list(MISSIONS))
def test_real_mission_flies_around_its_zones(
    name: str, flavour: Flavour, make_sim: MakeSim
) -> None:
    route = routed(name, flavour)
    user: Mission = route.original
    mission = route.mission
    ws = route.workspace
    assert ws is not None and len(ws.no_fly) >= 1
    assert any(leg.status == "rerouted" for leg in route.legs) or route.regenerated
    if route.regenerated:
        # A survey or corridor scan the zones cross is planned anew (the corridor of
        # camera-rtl): its new items, labelled, stand for the file's. No jump to renumber.
        user = replace(user, entries=tuple(e for e in mission.entries if e.label))
        assert all(e.item.command != Command.DO_JUMP for e in user.entries)
    # The user's entries are the labelled ones (inserted waypoints and jumps have no label).
    kept = [i for i, e in enumerate(mission.entries) if e.label]
    assert [mission.entries[i].label for i in kept] == [e.label for e in user.entries]
    expected = flown_order(user.entries)
    offset = 1 if flavour is Flavour.ARDUPILOT else 0  # ArduPilot's item 0 is home
    last = kept[expected[-1]] + offset
    sim = make_sim(
        flavour=flavour,
        home=(*mission.home, mission.home_amsl_m),
        speed_m_s=15.0,
        climb_m_s=5.0,
        acceptance_radius_m=ACCEPTANCE_M,
        time_scale=1000.0,
        position_rate_hz=50.0,
    )
    with connect(sim.client_url, timeout_s=5, target_system=1) as vehicle:
        sent = upload_mission(vehicle, mission, timeout_s=30.0)
        vehicle.arm()
        vehicle.start_mission()
        flight = vehicle.follow(last, timeout_s=30.0, times=expected.count(expected[-1]))
    assert sent.counts["mission"] == len(mission.entries) + offset
    assert sent.counts["fence"] >= len(ws.no_fly)
    # No leg of the streamed track enters a zone or leaves the area (clearance 0) ...
    strict = Workspace.from_local(ws.fence, ws.no_fly, clearance_m=0.0, frame=ws.frame)
    check = check_flight(flight, strict)
    assert check.ok, f"legs {check.violations} of the flown track breach"
    # ... nor touches one, and the clearance holds but for the corners cut within the radius.
    nearest = _clearances(route, LineString(check.track))
    assert nearest > ws.clearance_m - ACCEPTANCE_M > 0
    assert shapely.covers(ws.fence, LineString(check.track))
    # The user's NAV items are reached in the order their jumps fly them.
    index = {i + offset: k for k, i in enumerate(kept)}
    reached = [index[s] for s in check.reached if s in index]
    assert [k for k in reached if user.entries[k].item.command <= NAV_LAST] == expected


def _fly(make_sim: MakeSim, mission: Mission, flavour: Flavour) -> tuple[int, ...]:
    """Upload ``mission`` to a ``flavour`` vehicle and fly it to its last item: legs that breach.

    Breaches are against the mission's own zones and area at clearance 0.
    """
    ws = Workspace.from_mission(replace(mission, clearance_m=0.0))
    flight = fly_mission(make_sim, mission, flavour, mission.home_amsl_m)
    return check_flight(flight, ws).violations


def test_takeoff_away_from_home_is_planned_as_each_autopilot_flies_it(make_sim: MakeSim) -> None:
    """A zone on the line home → first waypoint, clear of home → take-off → first waypoint.

    ArduPilot climbs where it stands, so its route reroutes the line home → first waypoint; PX4
    flies to the take-off first, so its route keeps every leg. Each flies clear; the PX4 route
    uploaded to ArduPilot is refused by the upload's own check (it would cross the zone).
    """
    user = read_mission(REAL / MISSIONS["px4-vtol"])  # VTOL_TAKEOFF 155 m from home
    frame = LocalFrame(*user.frame_origin)
    centre, half = np.array([148.0, -23.6]), 8.0  # on the chord, 26 m from the PX4 legs
    square = centre + half * np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]])
    ring = tuple((float(la), float(lo)) for la, lo in frame.to_geo(square))
    zoned = replace(user, no_fly=(ring,))
    for flavour, rerouted in ((Flavour.ARDUPILOT, 1), (Flavour.PX4, 0)):
        route = route_mission(for_autopilot(zoned, flavour), Planner("shortest"))
        assert sum(leg.status == "rerouted" for leg in route.legs) == rerouted
        assert _fly(make_sim, route.mission, flavour) == ()
    px4_route = route_mission(for_autopilot(zoned, Flavour.PX4), Planner("shortest"))
    with pytest.raises(RouteError, match=r"leg 0 of \d+ \(home → item 2\)"):
        _fly(make_sim, px4_route.mission, Flavour.ARDUPILOT)
