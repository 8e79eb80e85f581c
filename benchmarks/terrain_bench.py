"""Safe heights over a synthetic DEM: legs checked, worst margin, waypoints added, time.

    python benchmarks/terrain_bench.py [--repeats 5] [--png profile.png] [--zones-only]

Missions: the bundled ``missions/examples/mavsdk_survey.plan`` (44 items, PX4) over a 2 m DEM
(a LiDAR-like terrain model, posts every 2 m, made in memory) and, when the test corpus is
there, ``tests/data/real/plan/pathplanning__FT02.plan`` (267 items) over a 1″ SRTM tile written
to a temporary ``.hgt`` file and read back. The ground: the mission's home height, a ridge across
the mission 60 m high (150 m wide), and rolling hills of ±15 m; DEM accuracy 2 m (LiDAR) and
16 m (SRTM). Each row is one profile × autopilot frame, the band 30–120 m AGL, the median time
of ``apply_terrain`` (the fit and the independent check) over the repeats.

Over or around (the first table): an inspection mission of a multicopter (PX4), 50 m above
home, three 1 km legs in a zigzag ending in a landing, across five U-space zones with AGL
ceilings (:func:`_inspection` says which and why), routed with the exact ``shortest`` planner
over flat ground at home and over the synthetic ground above (2 m posts, ±2 m); the band
30–120 m AGL, the vertical margin 10 m, 15 m/s, climb 2.5 m/s, descent 1.5 m/s. Per case: the legs a zone blocks, how many go over and around, the
flight time the over-flights save against their detours, the worst vertical margin of the
independent 3D check (:func:`uav_planner.terrain.zones.check_zones`) and the median time of
``route_mission`` (+ ``apply_terrain`` over the DEM).
"""

from __future__ import annotations

import argparse
import math
import statistics
import tempfile
import time
from dataclasses import replace
from datetime import UTC
from pathlib import Path

import numpy as np

from uav_planner.airspace.model import Layer, Reference, Restriction, UasZone, Volume
from uav_planner.errors import MissionError
from uav_planner.geometry.frames import LocalFrame
from uav_planner.io import read_mission
from uav_planner.mission import Entry, Mission, MissionInfo, MissionItem, Ring, deg_e7
from uav_planner.planning.missions import route_mission
from uav_planner.planning.over_zones import vertical_zones
from uav_planner.planning.planners import Planner
from uav_planner.shipped import shipped_path
from uav_planner.terrain import Profile, Terrain, TerrainOptions, apply_terrain
from uav_planner.terrain.check import home_ground
from uav_planner.terrain.dem import Grid, read_hgt
from uav_planner.terrain.zones import check_zones, flat_terrain, zone_bands
from uav_planner.vocabulary import Autopilot, Command, Frame

CORPUS = Path(__file__).resolve().parent.parent / "tests/data/real/plan/pathplanning__FT02.plan"


def _ground(mission: Mission, lat: np.ndarray, lon: np.ndarray, base: float) -> np.ndarray:
    """Home's height, a 60 m ridge across the mission's middle and ±15 m hills, metres AMSL."""
    pts = np.array([(e.item.lat, e.item.lon) for e in mission.entries if e.item.has_position])
    mid = (pts.min(0) + pts.max(0)) / 2
    y = (lat - mid[0]) * 111_320.0
    x = (lon - mid[1]) * 111_320.0 * math.cos(math.radians(mid[0]))
    ridge = 60.0 * np.exp(-(((x + 0.3 * y) / 150.0) ** 2))
    hills = 15.0 * np.sin(2 * np.pi * x / 370.0) * np.cos(2 * np.pi * y / 290.0)
    return base + ridge + hills


def _lidar(mission: Mission, step_m: float = 2.0) -> Terrain:
    lat0, lon0 = mission.home
    dlat = step_m / 111_320.0
    dlon = step_m / (111_320.0 * math.cos(math.radians(lat0)))
    n = 1001
    top, left = lat0 + n // 2 * dlat, lon0 - n // 2 * dlon
    rows, cols = np.indices((n, n), dtype=np.float64)
    h = _ground(mission, top - rows * dlat, left + cols * dlon, mission.home_amsl_m)
    return Terrain([Grid(h, (dlon, 0.0, left, 0.0, -dlat, top), None, "2 m synthetic", 2.0)])


def _srtm(mission: Mission, folder: Path) -> Terrain:
    lat0, lon0 = (math.floor(v) for v in mission.home)
    n = 3601
    rows, cols = np.indices((n, n), dtype=np.float64)
    h = _ground(mission, lat0 + 1 - rows / (n - 1), lon0 + cols / (n - 1), mission.home_amsl_m)
    name = (
        f"{'N' if lat0 >= 0 else 'S'}{abs(lat0):02d}{'E' if lon0 >= 0 else 'W'}{abs(lon0):03d}.hgt"
    )
    np.round(h).astype(">i2").tofile(folder / name)
    return Terrain([read_hgt(folder / name)])


def _rows(name: str, mission: Mission, terrain: Terrain, repeats: int) -> list[str]:
    out = []
    cases = [
        ("PX4 AMSL", Autopilot.PX4, False),
        ("ArduPilot relative", Autopilot.ARDUPILOTMEGA, False),
        ("ArduPilot terrain frame", Autopilot.ARDUPILOTMEGA, True),
    ]
    for profile in Profile:
        for label, firmware, terrain_frame in cases:
            m = replace(mission, info=replace(mission.info, firmware_type=firmware))
            opts = TerrainOptions(profile=profile, terrain_frame=terrain_frame)
            times = []
            try:
                for _ in range(repeats):
                    began = time.perf_counter()
                    _, report = apply_terrain(m, terrain, opts)
                    times.append(time.perf_counter() - began)
            except MissionError as e:
                out.append(f"| {name} | {profile.value} | {label} | refused: {e} ||||")
                continue
            out.append(
                f"| {name} | {profile.value} | {label} | {len(report.legs)} | "
                f"{report.worst_margin_m:.1f} | {report.added} | {1000 * statistics.median(times):.0f} |"
            )
    return out


def _inspection() -> tuple[Mission, list[UasZone]]:
    """The zigzag mission and its zones (local metres east, north of home)."""
    home = (47.3977424, 8.545599)
    frame = LocalFrame(*home)

    def ll(x: float, y: float) -> tuple[float, float]:
        lat, lon = frame.to_geo(np.array([[x, y]]))[0]
        return float(lat), float(lon)

    def box(x0: float, y0: float, x1: float, y1: float) -> Ring:
        return (ll(x0, y0), ll(x1, y0), ll(x1, y1), ll(x0, y1))

    rel = Frame.GLOBAL_RELATIVE_ALT_INT
    corners = [(-500, 100), (500, 100), (500, 500), (-500, 500), (-500, 900), (500, 900)]
    items = [MissionItem(Command.NAV_TAKEOFF, rel, 0, 0, 50.0)]
    for k, (x, y) in enumerate(corners):
        lat, lon = ll(x, y)
        command = Command.NAV_LAND if k == len(corners) - 1 else Command.NAV_WAYPOINT
        items.append(MissionItem(command, rel, deg_e7(lat), deg_e7(lon), 50.0))
    fence = box(-800, -300, 800, 990)
    zones = [  # name, box, AGL ceiling
        ("LOW30", box(100, -40, 300, 200), 30.0),  # over without a climb
        ("WIDE60", box(-450, 260, 450, 740), 60.0),  # over: the detour is long
        ("TALL150", box(450, 150, 550, 230), 150.0),  # above 120 m AGL: around
        ("HIGH100", box(-100, 830, 200, 970), 100.0),  # a 60 m climb costs more: around
        ("STRIP60", box(300, 860, 320, 940), 60.0),  # narrow: around
    ]
    uas = [
        UasZone(name, Restriction.PROHIBITED, (Volume((ring,), Layer(0.0, Reference.AGL, top,
                Reference.AGL)),), (), UTC, ring[0])
        for name, ring, top in zones
    ]  # fmt: skip
    mission = Mission(
        "inspection", home, ll(*corners[-1]),
        entries=tuple(Entry(it, label=f"mission.items[{i}]") for i, it in enumerate(items)),
        fence=(fence,), no_fly=tuple(r for _, r, _ in zones), clearance_m=5.0,
        home_amsl_m=489.0, info=MissionInfo(vehicle_type=2, firmware_type=Autopilot.PX4),
    )  # fmt: skip
    return mission, uas


def _over_rows(repeats: int) -> list[str]:
    """The over-or-around table's rows: flat ground, then the 2 m synthetic DEM."""
    mission, zones = _inspection()
    out = []
    flat = flat_terrain(mission.home_amsl_m, [p for r in mission.no_fly for p in r])
    lidar = _lidar(mission)
    cases = [
        ("flat at home", flat, False, TerrainOptions()),
        ("2 m DEM", lidar, True, TerrainOptions()),
        ("2 m DEM, max 180 m AGL", lidar, True, TerrainOptions(max_agl_m=180.0)),
    ]
    for name, ground, dem, opts in cases:
        bands = [b for z in zones for b in zone_bands(z, ground)]
        vertical = vertical_zones(mission, bands, ground, home_ground(mission, ground), opts)
        times = []
        for _ in range(repeats):
            began = time.perf_counter()
            route = route_mission(mission, Planner("shortest"), vertical=vertical)
            routed = route.mission
            if dem:
                routed, _ = apply_terrain(
                    routed, ground, opts, zones=route.passed, clearance_m=route.clearance_m
                )
            times.append(time.perf_counter() - began)
        blocked = [leg for leg in route.legs if leg.vertical]
        over = [leg for leg in blocked if leg.status in ("over", "under")]
        saved = sum(dict(leg.times_s)["around"] - dict(leg.times_s)[leg.status] for leg in over
                    if math.isfinite(dict(leg.times_s)["around"]))  # fmt: skip
        checks = check_zones(
            routed, route.passed, ground, home_ground(mission, ground),
            clearance_m=route.clearance_m,
        )  # fmt: skip
        worst = min((c.margin_m for c in checks), default=math.nan)
        chosen = ", ".join(
            f"{leg.start.split('[')[-1].rstrip(']')}→{leg.end.split('[')[-1].rstrip(']')} "
            + leg.vertical.split(" (")[0].replace(" m AMSL", " m")
            for leg in blocked
        )
        out.append(
            f"| inspection, {name} | {len(route.legs)} | {len(blocked)} | {len(over)} | "
            f"{len(blocked) - len(over)} | {saved:.0f} | {worst:.2f} | "
            f"{1000 * statistics.median(times):.0f} | {chosen} |"
        )
    return out


def main() -> None:
    """Print the table (markdown) and write the profile figure if asked."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--png", type=Path, help="write the survey's vertical profile here")
    parser.add_argument("--zones-only", action="store_true", help="only the over-or-around table")
    args = parser.parse_args()
    print("| mission | legs | blocked | over | around | time saved (s) | worst margin (m) | "
          "time (ms) | per blocked leg |")  # fmt: skip
    print("|---|---|---|---|---|---|---|---|---|")
    for row in _over_rows(args.repeats):
        print(row)
    if args.zones_only:
        return
    print()
    survey = read_mission(shipped_path("missions", "examples", "mavsdk_survey.plan"))
    print("| mission | profile | frame | legs checked | worst margin (m) | added | time (ms) |")
    print("|---|---|---|---|---|---|---|")
    lidar = _lidar(survey)
    for row in _rows("mavsdk_survey (44 items), 2 m DEM", survey, lidar, args.repeats):
        print(row)
    ft02, srtm = survey, lidar
    if CORPUS.is_file():
        ft02 = read_mission(CORPUS)
        with tempfile.TemporaryDirectory() as tmp:
            srtm = _srtm(ft02, Path(tmp))
        for row in _rows(f"FT02 ({len(ft02.entries)} items), 1″ SRTM", ft02, srtm, args.repeats):
            print(row)
    if args.png:
        from uav_planner.viz.profile import plot_profile, profile_along

        # FT02 where the corpus is there (its ridge crossings show), else the bundled survey.
        shown, dem = (survey, lidar) if not CORPUS.is_file() else (ft02, srtm)
        out, report = apply_terrain(shown, dem)
        p = profile_along(out, dem, report.home_ground_m, 30.0, 120.0)
        title = f"{Path(CORPUS if shown is not survey else 'mavsdk_survey.plan').name}: "
        plot_profile(p, args.png, title + "; ".join(report.lines()[:1]))
        print(f"wrote {args.png}")


if __name__ == "__main__":
    main()
