"""Safe heights over a synthetic DEM: legs checked, worst margin, waypoints added, time.

    python benchmarks/terrain_bench.py [--repeats 5] [--png profile.png]

Missions: the bundled ``missions/examples/mavsdk_survey.plan`` (44 items, PX4) over a 2 m DEM
(a LiDAR-like terrain model, posts every 2 m, made in memory) and, when the test corpus is
there, ``tests/data/real/plan/pathplanning__FT02.plan`` (267 items) over a 1″ SRTM tile written
to a temporary ``.hgt`` file and read back. The ground: the mission's home height, a ridge across
the mission 60 m high (150 m wide), and rolling hills of ±15 m; DEM accuracy 2 m (LiDAR) and
16 m (SRTM). Each row is one profile × autopilot frame, the band 30–120 m AGL, the median time
of ``apply_terrain`` (the fit and the independent check) over the repeats.
"""

from __future__ import annotations

import argparse
import math
import statistics
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from uav_planner.errors import MissionError
from uav_planner.io import read_mission
from uav_planner.mission import Mission
from uav_planner.shipped import shipped_path
from uav_planner.terrain import Profile, Terrain, TerrainOptions, apply_terrain
from uav_planner.terrain.dem import Grid, read_hgt
from uav_planner.vocabulary import Autopilot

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


def main() -> None:
    """Print the table (markdown) and write the profile figure if asked."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--png", type=Path, help="write the survey's vertical profile here")
    args = parser.parse_args()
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
