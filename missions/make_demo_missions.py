"""Write the demo missions ``missions/*.plan`` (deterministic; run from the repository root).

    python missions/make_demo_missions.py

Each layout is drawn in local metres (x east, y north) around a home point and written as a
QGroundControl ``.plan``: the geofence and no-fly zones (polygons, some concave, and circles),
home as ``plannedHomePosition``, one waypoint at the goal, rally points, and the clearance in the
``uavPlanner`` key. The layouts are illustrative, not surveys of the places they are set in.
Every mission is checked here: start and goal in free space, connected, and not in sight of each
other (so that planning matters).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import shapely
from shapely import affinity
from shapely.geometry import Point, Polygon

from uav_planner.geometry.frames import LOCAL_MAP_ORIGIN, LocalFrame
from uav_planner.geometry.workspace import Workspace
from uav_planner.io import write_plan
from uav_planner.items import DEFAULT_ACCEPTANCE_RADIUS_M
from uav_planner.mission import DEFAULT_ALTITUDE_M, GeoCircle, Mission, MissionItem, deg_e7
from uav_planner.vocabulary import Command, Frame

HERE = Path(__file__).resolve().parent
CLEARANCE_M = 5.0

XY = tuple[float, float]
"""A local point ``(x east, y north)``, metres."""


@dataclass(frozen=True)
class Layout:
    """A demo site in local metres around its home (the start) ``(lat, lon)`` at ``home_amsl_m``."""

    file: str
    name: str
    home_latlon: tuple[float, float]
    home_amsl_m: float
    fence: Polygon
    zones: list[Polygon]
    circles: list[tuple[XY, float]]
    goal: XY
    rally: list[XY]


def rect(cx: float, cy: float, w: float, h: float, angle_deg: float = 0.0) -> Polygon:
    """A ``w`` × ``h`` m rectangle centred at ``(cx, cy)``, turned by ``angle_deg``."""
    box = shapely.box(cx - w / 2, cy - h / 2, cx + w / 2, cy + h / 2)
    return affinity.rotate(box, angle_deg, origin="centroid")


def ring(vertices: str) -> Polygon:
    """A polygon from ``"x y, x y, ..."`` metres (the vertex list of a WKT polygon)."""
    poly = shapely.from_wkt(f"POLYGON (({vertices}, {vertices.split(',')[0]}))")
    assert isinstance(poly, Polygon)
    return poly


def regular(cx: float, cy: float, r: float, n: int, phase_deg: float = 0.0) -> Polygon:
    """A regular ``n``-gon of circumradius ``r`` m centred at ``(cx, cy)``."""
    a = np.radians(phase_deg) + np.arange(n) * 2 * math.pi / n
    return Polygon(np.c_[cx + r * np.cos(a), cy + r * np.sin(a)])


def industrial_park() -> Layout:
    """Industrial park around PX4 SITL's default home (Zurich), so simulators start at home."""
    return Layout(
        file="default.plan",
        name="Industrial park (Zurich, PX4 SITL home)",
        home_latlon=(LOCAL_MAP_ORIGIN[0], LOCAL_MAP_ORIGIN[1]),
        home_amsl_m=LOCAL_MAP_ORIGIN[2],
        fence=ring(
            "-150 -200, 1150 -200, 1150 350, 1000 350, 1000 800, 300 800, 300 600, -150 600"
        ),
        zones=[
            rect(445, 200, 50, 640),  # rail freight terminal, fenced track bed
            ring("80 150, 260 150, 260 220, 150 220, 150 380, 80 380"),  # hall A, L-shaped
            rect(200, -60, 160, 60, 15),  # warehouse B
            # Chemical plant, U-shaped around its loading yard.
            ring("560 40, 760 40, 760 260, 700 260, 700 100, 620 100, 620 260, 560 260"),
            rect(850, -80, 90, 70),  # substation
            regular(550, 460, 20, 8),  # chimney stack
            rect(760, 480, 200, 80, -10),  # logistics hall C
            regular(1050, 0, 60, 6, 30),  # tank farm bund
            ring("60 470, 240 470, 240 520, 130 520, 130 560, 60 560"),  # offices
            rect(880, 650, 60, 120),  # crane yard
            rect(-50, 350, 120, 80),  # parking deck
        ],
        circles=[((900, 200), 45.0), ((990, 120), 35.0)],  # cooling towers
        goal=(960.0, 760.0),
        rally=[(-100.0, -150.0), (1080.0, 250.0)],
    )


def harbour() -> Layout:
    """Container terminal and quays (illustrative layout, Port of Hamburg, Waltershof)."""
    return Layout(
        file="harbour.plan",
        name="Harbour container terminal (Hamburg)",
        home_latlon=(53.531200, 9.915400),
        home_amsl_m=6.0,
        fence=ring("-100 -100, 1900 -100, 1900 800, 1400 1300, 500 1300, 500 900, -100 900"),
        zones=[
            rect(800, 10, 1200, 50),  # ship-to-shore crane rail along the south quay
            ring("1450 -60, 1720 -60, 1760 -37, 1720 -14, 1450 -14"),  # berthed container ship
            rect(700, 380, 1300, 40),  # rail yard with overhead gantries
            ring("900 520, 1100 520, 1100 580, 960 580, 960 720, 900 720"),  # ferry terminal
            # Customs warehouse, U-shaped around its inspection yard.
            ring("1300 500, 1500 500, 1500 700, 1450 700, 1450 560, 1350 560, 1350 700, 1300 700"),
            rect(1650, 450, 80, 260, 20),  # ro-ro ramp and vessel
            rect(200, 200, 140, 90),  # reefer stack with power towers
            rect(800, 1150, 300, 60, 5),  # cruise terminal roof
            regular(1700, 200, 45, 7),  # straddle-carrier workshop
        ],
        circles=[
            ((280, 620), 30.0),  # fuel tanks
            ((360, 620), 30.0),
            ((280, 700), 30.0),
            ((360, 700), 30.0),
            ((1150, 950), 50.0),  # radar mast
        ],
        goal=(1400.0, 1000.0),
        rally=[(50.0, 800.0), (1750.0, 650.0)],
    )


def farmland() -> Layout:
    """Farmland with a village, a wind farm and a power line (illustrative, Emsland, Germany)."""
    return Layout(
        file="farmland.plan",
        name="Farmland with wind farm (Emsland)",
        home_latlon=(52.621500, 7.297800),
        home_amsl_m=24.0,
        fence=ring("-150 -150, 2650 -150, 2650 1250, 2050 2050, 750 2050, 750 1450, -150 1450"),
        zones=[
            # Village.
            ring(
                "1000 750, 1500 750, 1550 900, 1400 950, 1450 1200, 1150 1250, 1100 1050, 950 1000"
            ),
            rect(880, 400, 40, 800),  # power line corridor (gap at both ends)
            ring("350 250, 650 250, 650 500, 580 500, 580 320, 420 320, 420 500, 350 500"),  # farm
            ring("2100 350, 2350 350, 2350 420, 2170 420, 2170 600, 2100 600"),  # farmstead, L
            rect(1850, 1350, 220, 90, 25),  # livestock barns
            # Wetland bird reserve.
            ring("300 900, 600 850, 700 1000, 600 1150, 450 1050, 350 1200, 200 1100"),
            regular(1750, 250, 70, 6),  # biogas plant
            rect(2400, 100, 300, 200),  # solar farm
            rect(1100, 1650, 100, 60),  # church and graveyard
        ],
        # Wind turbines, rotor radius plus margin.
        circles=[((x, 1050.0 + 0.25 * (x - 1800)), 70.0) for x in (1800, 2000, 2200, 2400)],
        goal=(1900.0, 1850.0),
        rally=[(100.0, 1300.0), (2500.0, 900.0)],
    )


LAYOUTS = (industrial_park, harbour, farmland)


def mission_of(layout: Layout) -> tuple[Mission, list[MissionItem]]:
    """The layout as a WGS84 mission and its request items (one waypoint at the goal)."""
    frame = LocalFrame(*layout.home_latlon, 0.0)

    def geo(points: object) -> tuple[tuple[float, float], ...]:
        return tuple((float(a), float(b)) for a, b in frame.to_geo(np.asarray(points)))

    def outline(poly: Polygon) -> tuple[tuple[float, float], ...]:
        return geo(np.round(np.asarray(poly.exterior.coords)[:-1], 3))

    (goal,) = geo([layout.goal])
    mission = Mission(
        name=layout.name,
        home=layout.home_latlon,
        goal=goal,
        altitude_m=DEFAULT_ALTITUDE_M,
        clearance_m=CLEARANCE_M,
        fence=(outline(layout.fence),),
        no_fly=tuple(outline(z) for z in layout.zones),
        no_fly_circles=tuple(GeoCircle(geo([c])[0], r) for c, r in layout.circles),
        home_amsl_m=layout.home_amsl_m,
        rally=tuple((*p, DEFAULT_ALTITUDE_M) for p in geo(layout.rally)),
    )
    items = [
        MissionItem(
            Command.NAV_WAYPOINT,
            Frame.GLOBAL_RELATIVE_ALT_INT,
            deg_e7(goal[0]),
            deg_e7(goal[1]),
            DEFAULT_ALTITUDE_M,
            param2=DEFAULT_ACCEPTANCE_RADIUS_M,
            param4=math.nan,
        )
    ]
    return mission, items


def check(mission: Mission) -> None:
    """Raise unless the mission is one worth planning: valid, connected, goal out of sight."""
    ws = Workspace.from_mission(mission)
    q = ws.mission_query(mission)
    parts = list(getattr(ws.free, "geoms", [ws.free]))
    home_part = next(p for p in parts if p.covers(Point(q.start)))
    if not home_part.covers(Point(q.goal)):
        raise AssertionError(f"{mission.name}: start and goal are not connected")
    if not ws.path_violations(np.stack([q.start, q.goal])):
        raise AssertionError(f"{mission.name}: the start sees the goal")
    if not 5 <= len(mission.no_fly) <= 20:
        raise AssertionError(f"{mission.name}: {len(mission.no_fly)} no-fly polygons")
    xmin, ymin, xmax, ymax = ws.fence.bounds
    if not 500 <= max(xmax - xmin, ymax - ymin) <= 3000:
        raise AssertionError(f"{mission.name}: area of {xmax - xmin:.0f} × {ymax - ymin:.0f} m")
    for p in ws.frame.to_local(np.asarray([r[:2] for r in mission.rally])):
        if not ws.points_free(p[None])[0]:
            raise AssertionError(f"{mission.name}: rally point {p} is not in free space")


def main() -> None:
    """Build, check and write every layout's ``.plan`` next to this script."""
    for make in LAYOUTS:
        layout = make()
        mission, items = mission_of(layout)
        check(mission)
        write_plan(HERE / layout.file, mission, items)
        print(f"wrote {HERE / layout.file}")


if __name__ == "__main__":
    main()
