"""Write the plane demo mission ``missions/plane/farmland_plane.plan`` (deterministic).

    python missions/make_plane_mission.py

A fixed wing's whole mission over the farmland demo site (:func:`make_demo_missions.farmland`:
its fence, zones and wind turbines), written as a QGroundControl ``.plan`` for ArduPilot with
``vehicleType`` 1 (fixed wing): a take-off, three waypoints, two turns of a 120 m loiter and a
return home. Three of its legs cross the site's zones or the fence, so that routing it for a
plane matters; the loiter circle itself is clear. The clearance is 20 m.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
from make_demo_missions import farmland, mission_of

from uav_planner.flown import LOITER_TURNS
from uav_planner.geometry.frames import LocalFrame
from uav_planner.io.qgc_plan import write_plan_mission
from uav_planner.mission import Entry, Mission, MissionInfo, MissionItem, deg_e7
from uav_planner.vocabulary import Command, Frame

HERE = Path(__file__).resolve().parent
FILE = HERE / "plane" / "farmland_plane.plan"
CLEARANCE_M = 20.0
ALTITUDE_M = 100.0
WAYPOINTS = ((400.0, -60.0), (1700.0, 650.0))
"""Local ``(x east, y north)`` metres of the waypoints before the loiter."""
LOITER = ((1500.0, 1650.0), 120.0, 2.0)
"""The loiter's centre (metres), radius (metres, clockwise) and turns."""
LAST = (300.0, 1300.0)
"""The waypoint after the loiter, metres."""


def plane_mission() -> Mission:
    """The farmland site with the plane's items: ArduPilot, fixed wing, clearance 20 m."""
    layout = farmland()
    site, _ = mission_of(layout)
    frame = LocalFrame(*layout.home_latlon, 0.0)
    rel = Frame.GLOBAL_RELATIVE_ALT_INT

    def at(x: float, y: float, command: int = Command.NAV_WAYPOINT) -> MissionItem:
        lat, lon = frame.to_geo(np.array([[x, y]]))[0]
        return MissionItem(command, rel, deg_e7(lat), deg_e7(lon), ALTITUDE_M)

    (cx, cy), radius, turns = LOITER
    items = [
        MissionItem(Command.NAV_TAKEOFF, rel, 0, 0, 60.0, param1=10.0),  # 10° climb-out pitch
        *(at(x, y) for x, y in WAYPOINTS),
        replace(at(cx, cy, LOITER_TURNS), param1=turns, param3=radius),
        at(*LAST),
        MissionItem(Command.NAV_RETURN_TO_LAUNCH, Frame.MISSION),
    ]
    entries = tuple(Entry(it, label=f"mission.items[{i}]") for i, it in enumerate(items))
    return replace(
        site,
        name="Farmland plane survey flight (Emsland)",
        entries=entries,
        clearance_m=CLEARANCE_M,
        altitude_m=ALTITUDE_M,
        info=MissionInfo(firmware_type=3, vehicle_type=1, cruise_speed_m_s=20.0),
    )


def main() -> None:
    """Write the plane mission next to the other demo missions."""
    FILE.parent.mkdir(exist_ok=True)
    write_plan_mission(FILE, plane_mission())
    print(f"wrote {FILE}")


if __name__ == "__main__":
    main()
