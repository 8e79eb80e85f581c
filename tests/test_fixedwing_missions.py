"""A plane's whole mission: rerouted legs a fixed wing can fly, checked on its flown track."""

from __future__ import annotations

import math

import numpy as np

from uav_planner.bench.corpus import closest_approach, lost_items
from uav_planner.geometry.frames import LocalFrame
from uav_planner.mission import Entry, Mission, MissionInfo, MissionItem, deg_e7
from uav_planner.planning.missions import route_mission
from uav_planner.planning.planners import Planner
from uav_planner.vehicle import Airframe, Firmware, VehicleKind
from uav_planner.vocabulary import Command, Frame

HOME = (47.0, 8.0)
FRAME = LocalFrame(HOME[0], HOME[1], 0.0)
REL = Frame.GLOBAL_RELATIVE_ALT_INT


def _ll(x: float, y: float) -> tuple[float, float]:
    lat, lon = FRAME.to_geo(np.array([[x, y]]))[0]
    return float(lat), float(lon)


def _wp(x: float, y: float) -> MissionItem:
    lat, lon = _ll(x, y)
    return MissionItem(Command.NAV_WAYPOINT, REL, deg_e7(lat), deg_e7(lon), 100.0, 0, 0, 0, 0)


def _plane_mission(firmware: int) -> Mission:
    items = [
        MissionItem(Command.NAV_TAKEOFF, REL, 0, 0, 60.0, param1=10.0),
        _wp(0, 600),
        _wp(2000, 600),
        _wp(2000, -600),
        MissionItem(Command.NAV_RETURN_TO_LAUNCH, Frame.MISSION),
    ]
    zone = tuple(_ll(x, y) for x, y in ((900, 350), (1100, 350), (1100, 850), (900, 850)))
    entries = tuple(Entry(it, label=f"mission.items[{i}]") for i, it in enumerate(items))
    return Mission(
        "plane", HOME, _ll(2000, -600), entries=entries, no_fly=(zone,), clearance_m=20.0,
        info=MissionInfo(format="plan", firmware_type=firmware, vehicle_type=1),
    )  # fmt: skip


def test_a_plane_mission_gets_a_route_it_can_fly() -> None:
    for firmware, fw in ((3, Firmware.ARDUPLANE), (12, Firmware.PX4)):
        m = _plane_mission(firmware)
        airframe = Airframe(kind=VehicleKind.FIXED_WING, firmware=fw, cruise_m_s=20.0)
        r = route_mission(m, Planner("shortest"), airframe=airframe)
        assert [leg.status for leg in r.legs] == ["kept", "rerouted", "kept", "kept"]
        assert lost_items(m, r.mission) == []
        # The detour's waypoints carry the turn leads that make the firmware fly the arcs.
        inserted = [e.item for e in r.mission.entries if not e.label]
        assert inserted and all(math.isfinite(it.param2) for it in inserted)
        assert closest_approach(r.mission) >= 20.0 - 0.02
        assert "turn radius route" in r.legs[1].reason


def test_a_multicopter_route_is_not_a_plane_route() -> None:
    """Without an airframe the same leg is shaped for a multicopter: tighter, shorter."""
    m = _plane_mission(3)
    copter = route_mission(m, Planner("shortest"))
    plane = route_mission(
        m, Planner("shortest"), airframe=Airframe(kind=VehicleKind.FIXED_WING, cruise_m_s=20.0)
    )
    assert copter.legs[1].new_length_m < plane.legs[1].new_length_m
